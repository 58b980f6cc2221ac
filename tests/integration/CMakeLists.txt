add_library(trep_test_support STATIC ../support/programs.cpp ../support/machine_floor.cpp ../support/capture.cpp)
target_link_libraries(trep_test_support PUBLIC trep_config)
target_compile_definitions(trep_test_support PRIVATE TREP_SOURCE_DIR="${TREP_SOURCE_DIR}" TREP_BINARY_DIR="${CMAKE_BINARY_DIR}")

set(graph_programs trep_launch trep_controller trep_trajectory trep_plant_sim trep_logger trep_scene trep_composed)
trep_add_test(test_scenario SOURCES test_scenario.cpp LIBS trep_test_support nlohmann_json::nlohmann_json LABEL integration)
add_dependencies(test_scenario ${graph_programs})
trep_add_test(test_bad_input SOURCES test_bad_input.cpp LIBS trep_test_support LABEL integration)
add_dependencies(test_bad_input ${graph_programs} trep-log trep-topic trep_hw_bridge trep_robot_emulator)
add_executable(test_realtime test_realtime.cpp)
target_compile_definitions(test_realtime PRIVATE TREP_SOURCE_DIR="${TREP_SOURCE_DIR}" TREP_BINARY_DIR="${CMAKE_BINARY_DIR}")
target_link_libraries(test_realtime PRIVATE trep_test_support trep_model nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
add_dependencies(test_realtime ${graph_programs} trep-log)
gtest_discover_tests(test_realtime PROPERTIES LABELS integration RUN_SERIAL TRUE DISCOVERY_TIMEOUT 60)
trep_add_test(test_loopback_only SOURCES test_loopback_only.cpp LIBS trep_test_support fmt::fmt LABEL integration)
add_dependencies(test_loopback_only ${graph_programs})
# Runs alone: its SIGKILL test measures the recorder's flush timing, which other tests' load would blur.
add_executable(test_logger test_logger.cpp)
target_link_libraries(test_logger PRIVATE trep_test_support trep_experiment trep_dds nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
target_compile_definitions(test_logger PRIVATE TREP_SOURCE_DIR="${TREP_SOURCE_DIR}" TREP_BINARY_DIR="${CMAKE_BINARY_DIR}")
add_dependencies(test_logger ${graph_programs} trep-log)
gtest_discover_tests(test_logger PROPERTIES LABELS integration RUN_SERIAL TRUE DISCOVERY_TIMEOUT 60)
trep_add_test(test_laws_graph SOURCES test_laws_graph.cpp LIBS trep_test_support nlohmann_json::nlohmann_json LABEL integration)
add_dependencies(test_laws_graph ${graph_programs})
# The hardware path: bridge + emulator. Runs alone: its real-time tests measure watchdog periods.
add_executable(test_hw_path test_hw_path.cpp)
target_link_libraries(test_hw_path PRIVATE trep_test_support trep_hw_protocol trep_dds nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
target_compile_definitions(test_hw_path PRIVATE TREP_SOURCE_DIR="${TREP_SOURCE_DIR}" TREP_BINARY_DIR="${CMAKE_BINARY_DIR}" TREP_MODEL_FILE="${TREP_MODEL_FILE}")
add_dependencies(test_hw_path ${graph_programs} trep_hw_bridge trep_robot_emulator)
gtest_discover_tests(test_hw_path PROPERTIES LABELS integration RUN_SERIAL TRUE DISCOVERY_TIMEOUT 60)
# Runs alone: it compares /dev/shm before and after, and segments carry no domain.
add_executable(test_supervision test_supervision.cpp)
target_link_libraries(test_supervision PRIVATE trep_test_support trep_dds GTest::gtest GTest::gtest_main)
target_compile_definitions(test_supervision PRIVATE TREP_SOURCE_DIR="${TREP_SOURCE_DIR}" TREP_BINARY_DIR="${CMAKE_BINARY_DIR}")
add_dependencies(test_supervision ${graph_programs})
gtest_discover_tests(test_supervision PROPERTIES LABELS integration RUN_SERIAL TRUE DISCOVERY_TIMEOUT 60)
trep_add_test(test_wire SOURCES test_wire.cpp LIBS trep_test_support LABEL integration)
add_dependencies(test_wire ${graph_programs})
# trep-topic against real processes. Runs alone: it measures a real-time graph's 1 kHz rate.
add_executable(test_topic test_topic.cpp)
target_link_libraries(test_topic PRIVATE trep_test_support trep_dds nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
target_compile_definitions(test_topic PRIVATE TREP_SOURCE_DIR="${TREP_SOURCE_DIR}" TREP_BINARY_DIR="${CMAKE_BINARY_DIR}")
add_dependencies(test_topic ${graph_programs} trep-log trep-topic)
gtest_discover_tests(test_topic PROPERTIES LABELS integration RUN_SERIAL TRUE DISCOVERY_TIMEOUT 60)
# Cyclone DDS reads our graph and trep-topic reads Cyclone: a C reader/writer whose type support idlc generates from our own IDL
# (final: Fast DDS 2.9 writes plain XCDR1). Optional only where Cyclone is not installed
# (scripts/setup.sh installs it).
find_package(CycloneDDS CONFIG QUIET)
find_program(CYCLONE_IDLC idlc)
if(CycloneDDS_FOUND AND CYCLONE_IDLC)
  enable_language(C)
  set(cyclone_gen_dir ${CMAKE_CURRENT_BINARY_DIR}/cyclone_generated)
  add_custom_command(
    OUTPUT ${cyclone_gen_dir}/trep.c ${cyclone_gen_dir}/trep.h
    COMMAND ${CMAKE_COMMAND} -E make_directory ${cyclone_gen_dir}
    COMMAND ${CYCLONE_IDLC} -x final -o ${cyclone_gen_dir} ${TREP_SOURCE_DIR}/idl/trep.idl
    DEPENDS ${TREP_SOURCE_DIR}/idl/trep.idl
    COMMENT "idlc: generating Cyclone DDS trep types"
    VERBATIM)
  add_executable(cyclone_plant_state ../interop/cyclone_plant_state.c ${cyclone_gen_dir}/trep.c)
  target_include_directories(cyclone_plant_state PRIVATE ${cyclone_gen_dir})
  target_link_libraries(cyclone_plant_state PRIVATE CycloneDDS::ddsc)
  add_executable(test_cyclone test_cyclone.cpp)
  target_link_libraries(test_cyclone PRIVATE trep_test_support nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
  target_compile_definitions(test_cyclone PRIVATE TREP_SOURCE_DIR="${TREP_SOURCE_DIR}" TREP_BINARY_DIR="${CMAKE_BINARY_DIR}")
  add_dependencies(test_cyclone ${graph_programs} trep-log trep-topic cyclone_plant_state)
  gtest_discover_tests(test_cyclone PROPERTIES LABELS integration DISCOVERY_TIMEOUT 60)
else()
  message(STATUS "Cyclone DDS (cyclonedds-dev, cyclonedds-tools) not found: test_cyclone is not built")
endif()
# The seeded fuzz of every topic's payload into the controller, trajectory, plant and logger.
trep_add_test(test_fuzz SOURCES test_fuzz.cpp LIBS trep_test_support trep_fuzz_support trep_trajectory_msg trep_model LABEL integration)
add_dependencies(test_fuzz ${graph_programs} trep-log)
# Every process's lifecycle on trep/lifecycle, observed from outside.
trep_add_test(test_lifecycle SOURCES test_lifecycle.cpp LIBS trep_test_support trep_dds trep_experiment LABEL integration)
add_dependencies(test_lifecycle ${graph_programs} trep-topic)
# trep-log play against a real reader.
trep_add_test(test_play SOURCES test_play.cpp LIBS trep_test_support trep_dds trep_experiment LABEL integration)
add_dependencies(test_play ${graph_programs} trep-log)
# DDS Security: the secure graph, and who it refuses (domains 180-185). Runs alone.
add_executable(test_security test_security.cpp)
target_link_libraries(test_security PRIVATE trep_test_support trep_dds GTest::gtest GTest::gtest_main)
target_compile_definitions(test_security PRIVATE TREP_SOURCE_DIR="${TREP_SOURCE_DIR}" TREP_BINARY_DIR="${CMAKE_BINARY_DIR}")
add_dependencies(test_security ${graph_programs} trep-topic)
gtest_discover_tests(test_security PROPERTIES LABELS integration RUN_SERIAL TRUE DISCOVERY_TIMEOUT 60)
# The graph split across two network namespaces (domains 186-189, 222-228). Runs alone: it times leases.
# A link delay in user space (the kernel has no sch_netem), between the split graph's two hosts.
add_executable(trep_delay_link ../support/delay_link.cpp)
target_link_libraries(trep_delay_link PRIVATE trep_config)
add_executable(test_multihost test_multihost.cpp)
target_link_libraries(test_multihost PRIVATE trep_test_support GTest::gtest GTest::gtest_main)
target_compile_definitions(test_multihost PRIVATE TREP_SOURCE_DIR="${TREP_SOURCE_DIR}" TREP_BINARY_DIR="${CMAKE_BINARY_DIR}")
add_dependencies(test_multihost ${graph_programs} trep_delay_link trep-topic)
gtest_discover_tests(test_multihost PROPERTIES LABELS integration RUN_SERIAL TRUE DISCOVERY_TIMEOUT 60)
# A sweep's variants side by side through the launcher (domains 170-173).
trep_add_test(test_sweep SOURCES test_sweep.cpp LIBS trep_test_support nlohmann_json::nlohmann_json LABEL integration)
add_dependencies(test_sweep ${graph_programs})
# A composed deployment (trep_composed) against the process graph (domains 210-217).
trep_add_test(test_composed SOURCES test_composed.cpp LIBS trep_test_support LABEL integration)
add_dependencies(test_composed ${graph_programs})
trep_add_test(test_lockstep_transport SOURCES test_lockstep_transport.cpp LIBS trep_test_support trep_mcap trep_dds LABEL integration)
add_dependencies(test_lockstep_transport ${graph_programs})
