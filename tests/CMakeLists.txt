# Unit tests mirror the source layout; integration tests start real processes on real DDS.
# trep_unit_tests builds every unit-test executable (and nothing else; scripts/sanitize.sh).
add_custom_target(trep_unit_tests)
function(trep_add_test name)
  cmake_parse_arguments(ARG "" "LABEL" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE TREP_MODEL_FILE="${TREP_MODEL_FILE}"
                             TREP_SOURCE_DIR="${TREP_SOURCE_DIR}" TREP_BINARY_DIR="${CMAKE_BINARY_DIR}")
  if(NOT ARG_LABEL)
    set(ARG_LABEL unit)
  endif()
  if(ARG_LABEL STREQUAL "unit")
    add_dependencies(trep_unit_tests ${name})
  endif()
  gtest_discover_tests(${name} PROPERTIES LABELS ${ARG_LABEL} DISCOVERY_TIMEOUT 60)
endfunction()

# Seeded CDR garbage for every topic (unit and integration fuzz tests), with a raw writer type.
add_library(trep_fuzz_support STATIC support/cdr_fuzz.cpp)
target_link_libraries(trep_fuzz_support PUBLIC trep_dds trep_inspect)

add_subdirectory(components)
add_subdirectory(model)
add_subdirectory(plant_sim)
add_subdirectory(hw_bridge)
add_subdirectory(controller)
add_subdirectory(trajectory)
add_subdirectory(deploy)
add_subdirectory(logger)
add_subdirectory(integration)
add_subdirectory(tools)
