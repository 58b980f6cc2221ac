cmake_minimum_required(VERSION 3.22)
project(trep_r LANGUAGES CXX C)  # C: the shim over Cyclone DDS's C-only IDL parser headers (components/inspect)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
# Debian's SimTKcommon is built without NDEBUG: defining it changes class layouts and crashes
# Simbody programs, so Release keeps assertions' macro off everywhere (Eigen's are off below).
set(CMAKE_CXX_FLAGS_RELEASE "-O2")
add_compile_options(-Wall -Wextra)

# Sanitized builds (scripts/sanitize.sh): e.g. -DTREP_SANITIZE=address,undefined or thread.
# Every target of the tree is instrumented; the Debian libraries (Fast DDS, Simbody) are not.
set(TREP_SANITIZE "" CACHE STRING "Sanitizers for every target (-fsanitize=...): address,undefined or thread; empty: none")
if(TREP_SANITIZE)
  set(trep_sanitize_flags -fsanitize=${TREP_SANITIZE} -fno-omit-frame-pointer)
  if(TREP_SANITIZE MATCHES "undefined")
    # A UB report fails the test instead of printing and carrying on.
    list(APPEND trep_sanitize_flags -fno-sanitize-recover=undefined)
  endif()
  add_compile_options(${trep_sanitize_flags} -O1 -g)
  add_link_options(${trep_sanitize_flags})
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
find_package(Simbody REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(Threads REQUIRED)
find_package(OpenSSL REQUIRED)  # DDS Security: checking identities before Fast DDS uses them

# Paths the programs fall back to when no flag names them (the repo's own data files).
set(TREP_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR})

enable_testing()
include(GoogleTest)
find_package(GTest REQUIRED)

add_subdirectory(idl)
add_subdirectory(components)
add_subdirectory(model)
add_subdirectory(trajectory)
add_subdirectory(controller)
add_subdirectory(plant_sim)
add_subdirectory(hw_bridge)
add_subdirectory(logger)
add_subdirectory(deploy)
add_subdirectory(tools)
add_subdirectory(bench)
add_subdirectory(tests)

# The process-graph diagram of the README (docs/graph.svg) from its source docs/graph.dot.
find_program(DOT_PROGRAM dot)
if(DOT_PROGRAM)
  add_custom_target(graph_diagram
    COMMAND ${DOT_PROGRAM} -Tsvg ${CMAKE_CURRENT_SOURCE_DIR}/docs/graph.dot -o ${CMAKE_CURRENT_SOURCE_DIR}/docs/graph.svg
    DEPENDS docs/graph.dot
    COMMENT "Rendering docs/graph.svg")
endif()
