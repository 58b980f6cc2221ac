add_library(trep_model STATIC src/model.cpp src/model_yaml.cpp)
target_include_directories(trep_model PUBLIC include)
target_link_libraries(trep_model PUBLIC Eigen3::Eigen trep_config)
# The loop code runs without Eigen's range assertions (NDEBUG stays off for Simbody's sake).
target_compile_definitions(trep_model PUBLIC EIGEN_NO_DEBUG)
set(TREP_MODEL_FILE ${CMAKE_CURRENT_SOURCE_DIR}/trep_r.yaml CACHE INTERNAL "")
