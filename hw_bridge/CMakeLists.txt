# The device protocol (PROTOCOL.md): codec, device config, conversions and UDP endpoint. No DDS.
find_package(ZLIB REQUIRED)
add_library(trep_hw_protocol STATIC src/protocol.cpp src/device_config.cpp src/conversions.cpp src/udp_link.cpp)
target_include_directories(trep_hw_protocol PUBLIC include)
target_link_libraries(trep_hw_protocol PUBLIC trep_config trep_model PRIVATE ZLIB::ZLIB fmt::fmt)
target_sources(trep_hw_protocol PRIVATE src/state_estimator.cpp)  # the bridge's state estimate (state_estimator.hpp)

# The emulated robot: the Simbody plant behind the protocol. Simbody TUs must not see NDEBUG.
add_library(trep_robot_emulator_lib STATIC src/emulator.cpp src/emulator_parts.cpp)
target_link_libraries(trep_robot_emulator_lib PUBLIC trep_hw_protocol trep_plant_sim_lib PRIVATE fmt::fmt spdlog::spdlog)
target_compile_options(trep_robot_emulator_lib PRIVATE -UNDEBUG)

# run_main (one-line errors, exit 2) lives in trep_dds; the emulator creates no participant.
add_executable(trep_robot_emulator src/emulator_main.cpp)
target_compile_options(trep_robot_emulator PRIVATE -UNDEBUG)
target_link_libraries(trep_robot_emulator PRIVATE trep_robot_emulator_lib trep_dds CLI11::CLI11)

# The bridge: the robot behind the plant seam (components/plant), DDS on one side, the protocol on the other.
add_library(trep_hw_bridge_lib STATIC src/bridge_backend.cpp)
target_link_libraries(trep_hw_bridge_lib PUBLIC trep_hw_protocol trep_plant PRIVATE fmt::fmt spdlog::spdlog)

add_executable(trep_hw_bridge src/bridge_main.cpp)
target_link_libraries(trep_hw_bridge PRIVATE trep_hw_bridge_lib trep_plant_node)
