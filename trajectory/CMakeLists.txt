add_library(trep_trajectory_lib STATIC src/trajectory.cpp)
target_include_directories(trep_trajectory_lib PUBLIC include)
target_link_libraries(trep_trajectory_lib PUBLIC trep_model trep_config)

add_library(trep_trajectory_msg STATIC src/plan_message.cpp)
target_link_libraries(trep_trajectory_msg PUBLIC trep_trajectory_lib trep_idl)

# The node and its flags: the process's main and a composed deployment's container run the same.
add_library(trep_trajectory_node STATIC src/trajectory_node.cpp src/trajectory_app.cpp)
target_link_libraries(trep_trajectory_node PUBLIC trep_trajectory_msg trep_dds)

add_executable(trep_trajectory src/main.cpp)
target_link_libraries(trep_trajectory PRIVATE trep_trajectory_node)
