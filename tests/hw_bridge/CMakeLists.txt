# hw_bridge: the protocol library (unit) and the emulator process driven by a test bridge (integration).
trep_add_test(test_hw_protocol SOURCES test_protocol.cpp ../../bench/alloc_counter.cpp LIBS trep_hw_protocol)
trep_add_test(test_hw_device SOURCES test_device.cpp ../../bench/alloc_counter.cpp LIBS trep_hw_protocol trep_test_support)
