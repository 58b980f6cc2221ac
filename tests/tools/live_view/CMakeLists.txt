trep_add_test(test_live_view_protocol SOURCES test_live_view_protocol.cpp LIBS trep_live_view_lib nlohmann_json::nlohmann_json)
# trep_live_view alone (bad flags, a port in use) and in a launched graph with Foxglove's Node client
# (live_view_client.mjs; its packages: package-lock.json, installed by scripts/setup.sh). Domains
# 190-193. Runs alone: it measures a real-time graph's 1 kHz rate.
add_executable(test_live_view test_live_view.cpp)
target_link_libraries(test_live_view PRIVATE trep_test_support nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
target_compile_definitions(test_live_view PRIVATE TREP_SOURCE_DIR="${TREP_SOURCE_DIR}" TREP_BINARY_DIR="${CMAKE_BINARY_DIR}")
add_dependencies(test_live_view trep_launch trep_controller trep_trajectory trep_plant_sim trep_logger trep_live_view trep-log)
gtest_discover_tests(test_live_view PROPERTIES LABELS integration RUN_SERIAL TRUE DISCOVERY_TIMEOUT 60)
# The server alone on loopback sockets (ports 18795-18896), with a hand-made client that stops reading.
trep_add_test(test_live_view_server SOURCES test_live_view_server.cpp LIBS trep_live_view_lib nlohmann_json::nlohmann_json
              LABEL integration)
