trep_add_test(test_mcap SOURCES test_mcap.cpp LIBS trep_mcap trep_config)
