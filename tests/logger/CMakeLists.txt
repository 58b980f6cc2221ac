trep_add_test(test_mcap SOURCES test_mcap.cpp LIBS trep_mcap trep_config)
trep_add_test(test_payload_fuzz SOURCES test_payload_fuzz.cpp LIBS trep_fuzz_support trep_experiment trep_idl_text trep_dds)
trep_add_test(test_export SOURCES test_export.cpp LIBS trep_log_export trep_config)
