# trep_mcap: our own MCAP writer/reader (zstd, lz4 frame, uncompressed chunks), independent of DDS.
find_package(PkgConfig REQUIRED)
pkg_check_modules(TREP_ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(TREP_LZ4 REQUIRED IMPORTED_TARGET liblz4)
pkg_check_modules(TREP_ZLIB REQUIRED IMPORTED_TARGET zlib)

add_library(trep_mcap STATIC src/mcap_writer.cpp src/mcap_reader.cpp)
target_include_directories(trep_mcap PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(trep_mcap PUBLIC PkgConfig::TREP_ZSTD PkgConfig::TREP_LZ4 PkgConfig::TREP_ZLIB)

# trep_mcap_bench: writer throughput (MB/s of payload) for each chunk compression; not a test.
add_executable(trep_mcap_bench bench/mcap_writer_bench.cpp)
target_link_libraries(trep_mcap_bench PRIVATE trep_mcap trep_config)

# The recorder process (DDS -> MCAP); trep_log_export: a topic of a log as CSV (trep-log export).
# Both decode a log as its own schemas define the types (recorded_types.hpp).
add_library(trep_log_export STATIC src/export.cpp src/recorded_types.cpp)
target_include_directories(trep_log_export PUBLIC include)
target_link_libraries(trep_log_export PUBLIC trep_mcap trep_inspect fmt::fmt)

# The recorder and its flags: the process's main and a composed deployment's container run the same.
add_library(trep_logger_node STATIC src/recorder.cpp src/logger_app.cpp)
target_include_directories(trep_logger_node PUBLIC include)
target_link_libraries(trep_logger_node PUBLIC trep_mcap trep_dds trep_inspect trep_idl_text)

add_executable(trep_logger src/main.cpp)
target_link_libraries(trep_logger PRIVATE trep_logger_node)

# trep_logger_flood_bench: the recorder process under a flood of samples; not a test.
add_executable(trep_logger_flood_bench bench/recorder_flood_bench.cpp)
target_link_libraries(trep_logger_flood_bench PRIVATE trep_mcap trep_dds CLI11::CLI11)
add_dependencies(trep_logger_flood_bench trep_logger)
