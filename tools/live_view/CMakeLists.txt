# trep_live_view: a Foxglove WebSocket server (foxglove_bridge-style) forwarding the live graph.
find_path(WEBSOCKETPP_INCLUDE_DIR websocketpp/server.hpp REQUIRED)  # libwebsocketpp-dev (header only)
find_path(ASIO_INCLUDE_DIR asio.hpp REQUIRED)                       # libasio-dev, standalone
add_library(trep_live_view_lib STATIC src/protocol.cpp src/server.cpp src/live_view.cpp)
target_include_directories(trep_live_view_lib PUBLIC include PRIVATE ${WEBSOCKETPP_INCLUDE_DIR} ${ASIO_INCLUDE_DIR})
target_link_libraries(trep_live_view_lib PUBLIC trep_dds trep_inspect PRIVATE trep_idl_text nlohmann_json::nlohmann_json
                      fmt::fmt spdlog::spdlog Threads::Threads)
# Only server.cpp includes websocketpp; standalone asio instead of Boost's.
set_source_files_properties(src/server.cpp PROPERTIES COMPILE_DEFINITIONS "ASIO_STANDALONE;_WEBSOCKETPP_CPP11_STL_")

add_executable(trep_live_view src/main.cpp)
target_link_libraries(trep_live_view PRIVATE trep_live_view_lib CLI11::CLI11)
