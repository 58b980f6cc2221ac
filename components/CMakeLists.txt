# Shared by every process: configuration and process plumbing (no DDS), then the DDS layer.
add_library(trep_config STATIC src/config.cpp src/paths.cpp src/log.cpp src/shutdown.cpp src/process.cpp src/temp_dir.cpp src/shm_files.cpp src/duration_histogram.cpp src/exit_guard.cpp src/realtime.cpp src/command_line.cpp)
target_include_directories(trep_config PUBLIC include)
target_compile_definitions(trep_config PRIVATE TREP_SOURCE_DIR="${TREP_SOURCE_DIR}")
target_link_libraries(trep_config PUBLIC yaml-cpp fmt::fmt spdlog::spdlog Threads::Threads CLI11::CLI11)

add_library(trep_dds STATIC src/dds.cpp src/topics.cpp src/convert.cpp src/app.cpp src/lifecycle.cpp src/security.cpp)
target_link_libraries(trep_dds PUBLIC trep_config trep_model trep_idl trep_foxglove_idl fastrtps fastcdr CLI11::CLI11 PRIVATE OpenSSL::Crypto)
add_subdirectory(plant)
add_subdirectory(inspect)
