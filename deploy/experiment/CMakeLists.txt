# The main job's logic above the supervisor: run matrix and sweeps, metrics, friction identification, Fig. 6 plots.
add_library(trep_experiment STATIC src/metrics.cpp src/run_log.cpp src/runner.cpp src/sweep.cpp)
target_include_directories(trep_experiment PUBLIC include)
target_link_libraries(trep_experiment PUBLIC trep_deploy_lib trep_log_export trep_mcap trep_inspect trep_controller_lib
                      trep_trajectory_msg trep_model trep_idl trep_config nlohmann_json::nlohmann_json
                      fastrtps fastcdr)
