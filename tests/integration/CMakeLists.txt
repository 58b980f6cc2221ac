add_library(trep_test_support STATIC ../support/programs.cpp)
target_link_libraries(trep_test_support PUBLIC trep_config)
target_compile_definitions(trep_test_support PRIVATE TREP_SOURCE_DIR="${TREP_SOURCE_DIR}" TREP_BINARY_DIR="${CMAKE_BINARY_DIR}")

set(graph_programs trep_launch trep_controller trep_trajectory trep_plant_sim)
trep_add_test(test_scenario SOURCES test_scenario.cpp LIBS trep_test_support nlohmann_json::nlohmann_json LABEL integration)
add_dependencies(test_scenario ${graph_programs})
trep_add_test(test_bad_input SOURCES test_bad_input.cpp LIBS trep_test_support LABEL integration)
add_dependencies(test_bad_input ${graph_programs})
