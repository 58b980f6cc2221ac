# The supervisor (deploy config, process table, lifecycle readiness) and, above it, the experiment
# runner of the main job (deploy/experiment); trep_launch is the main job's program.
add_library(trep_deploy_lib STATIC src/launch_config.cpp src/supervisor.cpp)
target_include_directories(trep_deploy_lib PUBLIC include)
target_link_libraries(trep_deploy_lib PUBLIC trep_config trep_dds trep_controller_lib trep_trajectory_lib trep_trajectory_msg
                      trep_plant_node trep_hw_protocol)

add_subdirectory(experiment)
add_subdirectory(composed)

add_executable(trep_launch src/main.cpp)
target_link_libraries(trep_launch PRIVATE trep_experiment)
