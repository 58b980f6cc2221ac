trep_add_test(test_model SOURCES test_model.cpp LIBS trep_model)
