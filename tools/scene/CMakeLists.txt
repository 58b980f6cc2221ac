# trep_scene: the robot as a Foxglove 3D scene (foxglove::SceneUpdate on trep/viz/scene).
# trep_scene_math: the pure geometry (no DDS); trep_scene_lib: the SceneUpdate converter and the node.
add_library(trep_scene_math STATIC src/scene.cpp)
target_include_directories(trep_scene_math PUBLIC include)
target_link_libraries(trep_scene_math PUBLIC trep_model)

add_library(trep_scene_lib STATIC src/scene_message.cpp src/scene_node.cpp)
target_link_libraries(trep_scene_lib PUBLIC trep_scene_math trep_foxglove_idl trep_trajectory_msg trep_dds
                      PRIVATE fmt::fmt spdlog::spdlog)

add_executable(trep_scene src/main.cpp)
target_link_libraries(trep_scene PRIVATE trep_scene_lib CLI11::CLI11)
