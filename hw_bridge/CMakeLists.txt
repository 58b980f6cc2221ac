# The device protocol (PROTOCOL.md): codec, device config, conversions and UDP endpoint. No DDS.
find_package(ZLIB REQUIRED)
add_library(trep_hw_protocol STATIC src/protocol.cpp src/device_config.cpp src/conversions.cpp src/udp_link.cpp)
target_include_directories(trep_hw_protocol PUBLIC include)
target_link_libraries(trep_hw_protocol PUBLIC trep_config trep_model PRIVATE ZLIB::ZLIB fmt::fmt)
