# trep_bench: latency budget of the lockstep loop (DDS round trip, plant step, law) against the
# real graph. Prints figures; not a test.
add_executable(trep_bench trep_bench.cpp alloc_counter.cpp)
target_link_libraries(trep_bench PRIVATE trep_dds trep_controller_lib trep_plant_sim_lib trep_trajectory_lib)
# Simbody headers must not see NDEBUG (see the top CMakeLists).
target_compile_options(trep_bench PRIVATE -UNDEBUG)
# The scenario part runs the launcher and the programs it starts.
add_dependencies(trep_bench trep_launch trep_controller trep_trajectory trep_plant_sim)

# trep_bridge_bench: the bridge's 1 kHz loop against the emulated robot beside cyclictest (rt-tests).
add_executable(trep_bridge_bench bridge_bench.cpp)
target_link_libraries(trep_bridge_bench PRIVATE trep_dds nlohmann_json::nlohmann_json)
add_dependencies(trep_bridge_bench trep_launch trep_controller trep_trajectory trep_hw_bridge trep_robot_emulator)
