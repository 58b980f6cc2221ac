trep_add_test(test_mcap SOURCES test_mcap.cpp LIBS trep_mcap trep_config)
trep_add_test(test_log_tools SOURCES test_log_tools.cpp LIBS trep_log_lib trep_config)
trep_add_test(test_payload_fuzz SOURCES test_payload_fuzz.cpp LIBS trep_fuzz_support trep_log_lib trep_dds)
