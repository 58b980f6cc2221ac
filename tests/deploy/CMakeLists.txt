trep_add_test(test_metrics SOURCES test_metrics.cpp LIBS trep_deploy_lib)
