# Inspecting samples with no code per type: the raw pass-through topic type, the DynamicTypes
# decoder/encoder, DynamicTypes from IDL text (Cyclone DDS's IDL parser) and the conversion of a
# sample between two versions of a type. The logger records through it; trep-log and trep-topic decode through it.
find_package(CycloneDDS CONFIG REQUIRED)  # cyclonedds-dev: the target CycloneDDS::idl is libcycloneddsidl
add_library(trep_inspect STATIC src/raw_type.cpp src/decode.cpp src/cdr_value.cpp src/payload.cpp src/idl_types.cpp src/idl_tree.c
            src/sample_converter.cpp)
target_include_directories(trep_inspect PUBLIC include)
target_link_libraries(trep_inspect PUBLIC trep_idl trep_foxglove_idl fastrtps fastcdr PRIVATE CycloneDDS::idl yaml-cpp fmt::fmt nlohmann_json::nlohmann_json)
