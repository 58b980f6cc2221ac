trep_add_test(test_metrics SOURCES test_metrics.cpp LIBS trep_experiment)
trep_add_test(test_run_log SOURCES test_run_log.cpp LIBS trep_experiment trep_idl_text trep_config)
trep_add_test(test_grants SOURCES test_grants.cpp LIBS trep_test_support trep_dds)
trep_add_test(test_sweep_variants SOURCES test_sweep_variants.cpp LIBS trep_experiment trep_config)
