trep_add_test(test_pivs SOURCES test_pivs.cpp LIBS trep_controller_lib trep_trajectory_lib trep_plant_sim_lib)
trep_add_test(test_laws SOURCES test_laws.cpp LIBS trep_controller_lib trep_trajectory_lib trep_plant_sim_lib)
# The base estimate on the emulator's sensor model through the bridge's StateEstimator (hw_bridge).
trep_add_test(test_base_estimator SOURCES test_base_estimator.cpp ../support/sensor_run.cpp
              LIBS trep_controller_lib trep_trajectory_lib trep_plant_sim_lib trep_hw_protocol)
trep_add_test(test_friction_model SOURCES test_friction_model.cpp LIBS trep_controller_lib)
