# trep-topic: the live graph from the outside (list, info, echo, hz, pub), joining passively.
add_executable(trep-topic src/main.cpp src/observer.cpp)
target_link_libraries(trep-topic PRIVATE trep_dds trep_inspect nlohmann_json::nlohmann_json CLI11::CLI11)
