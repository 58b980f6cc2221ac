trep_add_test(test_config SOURCES test_config.cpp LIBS trep_config)
trep_add_test(test_plant_driver SOURCES test_plant_driver.cpp LIBS trep_plant)
trep_add_test(test_duration_histogram SOURCES test_duration_histogram.cpp LIBS trep_config)
trep_add_test(test_topics SOURCES test_topics.cpp LIBS trep_dds trep_inspect)
