# A composed deployment's container: the graph's components as threads of one process. Floor 5:
# it links the trajectory, controller, plant_sim and logger libraries (floors 3-4).
add_library(trep_composed_lib STATIC src/container.cpp)
target_include_directories(trep_composed_lib PUBLIC include)
target_link_libraries(trep_composed_lib PUBLIC fmt::fmt)

add_executable(trep_composed src/main.cpp)
target_link_libraries(trep_composed PRIVATE trep_composed_lib trep_trajectory_node trep_controller_node trep_plant_sim_node
                      trep_logger_node)
target_compile_options(trep_composed PRIVATE -UNDEBUG)
