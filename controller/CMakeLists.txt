add_library(trep_controller_lib STATIC src/pivs.cpp src/laws.cpp src/friction_model.cpp src/base_estimator.cpp)
target_include_directories(trep_controller_lib PUBLIC include)
target_link_libraries(trep_controller_lib PUBLIC trep_model trep_config)

# The node and its flags: the process's main and a composed deployment's container run the same.
add_library(trep_controller_node STATIC src/controller_node.cpp src/controller_app.cpp)
target_link_libraries(trep_controller_node PUBLIC trep_controller_lib trep_trajectory_msg trep_dds)

add_executable(trep_controller src/main.cpp)
target_link_libraries(trep_controller PRIVATE trep_controller_node)
