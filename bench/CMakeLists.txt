# trep_bench: every performance figure of issue 12 in one run (--json out/bench/bench.json): the
# lockstep budget against the real graph, the recorder, real time beside cyclictest. Not a test.
add_library(trep_bench_support STATIC bench_stats.cpp cyclictest.cpp circle_plan.cpp)
target_include_directories(trep_bench_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(trep_bench_support PUBLIC nlohmann_json::nlohmann_json)

add_executable(trep_bench trep_bench.cpp alloc_counter.cpp)
target_link_libraries(trep_bench PRIVATE trep_bench_support trep_dds trep_mcap trep_controller_lib trep_plant_sim_lib
                      trep_trajectory_lib trep_hw_bridge_lib)
# Simbody headers must not see NDEBUG (see the top CMakeLists).
target_compile_options(trep_bench PRIVATE -UNDEBUG)
# The programs it runs: the graph through the launcher, the logger's benches, the bridge's.
add_dependencies(trep_bench trep_launch trep_composed trep_controller trep_trajectory trep_plant_sim trep_logger trep_mcap_bench
                 trep_logger_flood_bench trep_bridge_bench)

# trep_bridge_bench: the bridge's 1 kHz loop against the emulated robot beside cyclictest (rt-tests).
add_executable(trep_bridge_bench bridge_bench.cpp)
target_link_libraries(trep_bridge_bench PRIVATE trep_bench_support trep_dds nlohmann_json::nlohmann_json)
add_dependencies(trep_bridge_bench trep_launch trep_controller trep_trajectory trep_hw_bridge trep_robot_emulator)

# The statistics and the cyclictest parsing the figures rest on (a unit test; nothing timed).
add_executable(test_bench_support test_bench_support.cpp)
target_link_libraries(test_bench_support PRIVATE trep_bench_support GTest::gtest GTest::gtest_main)
include(GoogleTest)
gtest_discover_tests(test_bench_support PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)
