trep_add_test(test_mcap SOURCES test_mcap.cpp LIBS trep_mcap trep_config)
trep_add_test(test_log_tools SOURCES test_log_tools.cpp LIBS trep_log_lib trep_config)
