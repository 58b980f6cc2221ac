trep_add_test(test_config SOURCES test_config.cpp LIBS trep_config)
trep_add_test(test_plant_driver SOURCES test_plant_driver.cpp LIBS trep_plant)
