# hw_bridge: the protocol library (unit) and the emulator process driven by a test bridge (integration).
trep_add_test(test_hw_protocol SOURCES test_protocol.cpp ../../bench/alloc_counter.cpp LIBS trep_hw_protocol)
trep_add_test(test_hw_device SOURCES test_device.cpp ../../bench/alloc_counter.cpp LIBS trep_hw_protocol trep_test_support)
trep_add_test(test_robot_emulator_parts SOURCES test_emulator_parts.cpp LIBS trep_robot_emulator_lib trep_test_support)
target_compile_options(test_robot_emulator_parts PRIVATE -UNDEBUG)
trep_add_test(test_robot_emulator SOURCES test_emulator.cpp LIBS trep_hw_protocol trep_test_support LABEL integration)
add_dependencies(test_robot_emulator trep_robot_emulator)
