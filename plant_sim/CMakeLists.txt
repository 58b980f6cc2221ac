# Simbody plant model (library only). Simbody TUs must not see NDEBUG (see the top CMakeLists).
add_library(trep_plant_sim_lib STATIC src/simbody_plant.cpp)
target_include_directories(trep_plant_sim_lib PUBLIC include)
target_link_libraries(trep_plant_sim_lib PUBLIC trep_model PRIVATE SimTKsimbody SimTKmath SimTKcommon)
# Guard against build types that add -DNDEBUG (RelWithDebInfo, MinSizeRel).
target_compile_options(trep_plant_sim_lib PRIVATE -UNDEBUG)

add_executable(trep_plant_sim src/main.cpp src/plant_node.cpp)
target_compile_options(trep_plant_sim PRIVATE -UNDEBUG)
target_link_libraries(trep_plant_sim PRIVATE trep_plant_sim_lib trep_dds)
