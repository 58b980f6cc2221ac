# Simbody plant model and its backend behind the plant seam. Simbody TUs must not see NDEBUG (see the top CMakeLists).
add_library(trep_plant_sim_lib STATIC src/simbody_plant.cpp src/sim_backend.cpp)
target_include_directories(trep_plant_sim_lib PUBLIC include)
target_link_libraries(trep_plant_sim_lib PUBLIC trep_model trep_plant PRIVATE SimTKsimbody SimTKmath SimTKcommon)
# Guard against build types that add -DNDEBUG (RelWithDebInfo, MinSizeRel).
target_compile_options(trep_plant_sim_lib PRIVATE -UNDEBUG)

# The plant node over the Simbody backend and its flags: the process's main and a composed
# deployment's container run the same.
add_library(trep_plant_sim_node STATIC src/plant_sim_app.cpp)
target_link_libraries(trep_plant_sim_node PUBLIC trep_plant_sim_lib trep_plant_node)
target_compile_options(trep_plant_sim_node PRIVATE -UNDEBUG)

add_executable(trep_plant_sim src/main.cpp)
target_link_libraries(trep_plant_sim PRIVATE trep_plant_sim_node)
