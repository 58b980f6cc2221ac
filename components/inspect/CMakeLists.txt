# Inspecting samples with no code per type: the raw pass-through topic type and the DynamicTypes
# decoder/encoder. The logger records through it; trep-log and trep-topic decode through it.
add_library(trep_inspect STATIC src/raw_type.cpp src/decode.cpp)
target_include_directories(trep_inspect PUBLIC include)
target_link_libraries(trep_inspect PUBLIC trep_idl fastrtps fastcdr PRIVATE yaml-cpp fmt::fmt nlohmann_json::nlohmann_json)
