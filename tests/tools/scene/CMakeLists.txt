trep_add_test(test_scene SOURCES test_scene.cpp LIBS trep_scene_lib trep_trajectory_lib trep_inspect trep_idl_text)
trep_add_test(test_scene_layout SOURCES test_scene_layout.cpp LIBS trep_test_support trep_dds trep_inspect nlohmann_json::nlohmann_json)
# trep_scene alone and in a launched lockstep run, its log read by the reference TypeScript readers
# (tests/interop: read_scene.mjs, foxglove_idl.mjs; packages from its package-lock.json, installed
# by scripts/setup.sh). Domains 200-202.
add_executable(test_scene_graph test_scene_graph.cpp)
target_link_libraries(test_scene_graph PRIVATE trep_test_support trep_model fmt::fmt nlohmann_json::nlohmann_json
                      GTest::gtest GTest::gtest_main)
target_compile_definitions(test_scene_graph PRIVATE TREP_SOURCE_DIR="${TREP_SOURCE_DIR}" TREP_BINARY_DIR="${CMAKE_BINARY_DIR}")
add_dependencies(test_scene_graph trep_launch trep_controller trep_trajectory trep_plant_sim trep_logger trep_scene trep-log)
gtest_discover_tests(test_scene_graph PROPERTIES LABELS integration DISCOVERY_TIMEOUT 60)
