add_library(trep_deploy_lib STATIC src/metrics.cpp src/launch_config.cpp)
target_include_directories(trep_deploy_lib PUBLIC include)
target_link_libraries(trep_deploy_lib PUBLIC trep_config trep_controller_lib trep_trajectory_lib nlohmann_json::nlohmann_json)

add_executable(trep_launch src/main.cpp src/launcher.cpp)
target_link_libraries(trep_launch PRIVATE trep_deploy_lib trep_log_lib trep_plant_node)
