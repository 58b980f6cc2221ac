# The plant seam: the backend interface and the periodic driver (no transport), then its DDS node.
add_library(trep_plant STATIC src/command_gate.cpp src/driver.cpp)
target_include_directories(trep_plant PUBLIC include)
target_link_libraries(trep_plant PUBLIC trep_model trep_config)

add_library(trep_plant_node STATIC src/plant_node.cpp)
target_link_libraries(trep_plant_node PUBLIC trep_plant trep_dds)
