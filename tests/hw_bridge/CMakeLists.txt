# hw_bridge: the protocol library (unit) and the emulator process driven by a test bridge (integration).
trep_add_test(test_hw_protocol SOURCES test_protocol.cpp ../../bench/alloc_counter.cpp LIBS trep_hw_protocol)
trep_add_test(test_hw_device SOURCES test_device.cpp ../../bench/alloc_counter.cpp LIBS trep_hw_protocol trep_test_support)
trep_add_test(test_robot_emulator_parts SOURCES test_emulator_parts.cpp LIBS trep_robot_emulator_lib trep_test_support)
target_compile_options(test_robot_emulator_parts PRIVATE -UNDEBUG)
trep_add_test(test_state_estimator SOURCES test_state_estimator.cpp ../support/sensor_run.cpp ../../bench/alloc_counter.cpp
              LIBS trep_hw_protocol trep_plant_sim_lib trep_controller_lib trep_trajectory_lib trep_test_support)
trep_add_test(test_robot_emulator SOURCES test_emulator.cpp LIBS trep_hw_protocol trep_test_support LABEL integration)
add_dependencies(test_robot_emulator trep_robot_emulator)
# On the wall clock: alone, so that other tests' load does not make its 1 ms periods late.
add_executable(test_robot_emulator_realtime test_emulator_realtime.cpp)
target_compile_definitions(test_robot_emulator_realtime PRIVATE TREP_MODEL_FILE="${TREP_MODEL_FILE}"
                           TREP_SOURCE_DIR="${TREP_SOURCE_DIR}" TREP_BINARY_DIR="${CMAKE_BINARY_DIR}")
target_link_libraries(test_robot_emulator_realtime PRIVATE trep_hw_protocol trep_test_support GTest::gtest GTest::gtest_main)
add_dependencies(test_robot_emulator_realtime trep_robot_emulator)
gtest_discover_tests(test_robot_emulator_realtime PROPERTIES LABELS integration RUN_SERIAL TRUE DISCOVERY_TIMEOUT 60)
