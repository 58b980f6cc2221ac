# The IDL is the single source of truth: fastddsgen generates the type support at build time.
set(TREP_IDL_FILES ${CMAKE_CURRENT_SOURCE_DIR}/trep.idl)
set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/generated)
find_program(FASTDDSGEN fastddsgen REQUIRED)
# trep_idl_types(TARGET FILE [FLAGS...]): the type support fastddsgen makes of FILE, a static library.
function(trep_idl_types target idl)
  get_filename_component(name ${idl} NAME_WE)
  set(sources ${gen_dir}/${name}.cxx ${gen_dir}/${name}PubSubTypes.cxx ${gen_dir}/${name}TypeObject.cxx)
  set(headers ${gen_dir}/${name}.h ${gen_dir}/${name}PubSubTypes.h ${gen_dir}/${name}TypeObject.h)
  add_custom_command(
    OUTPUT ${sources} ${headers}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${gen_dir}
    # -ppDisable: no C preprocessor run (the IDL has no directives), so no temporary file in /tmp.
    COMMAND ${FASTDDSGEN} ${ARGN} -ppDisable -typeobject -replace -d ${gen_dir} ${idl}
    DEPENDS ${idl}
    COMMENT "fastddsgen: generating the ${name} types"
    VERBATIM)
  add_library(${target} STATIC ${sources})
  target_include_directories(${target} PUBLIC ${gen_dir})
  target_link_libraries(${target} PUBLIC fastrtps fastcdr)
  target_compile_options(${target} PRIVATE -w)
  set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()
trep_idl_types(trep_idl ${TREP_IDL_FILES})

# Foxglove's scene schemas (idl/foxglove/, one file per type as @foxglove/schemas generates them,
# each #including what it uses). Concatenated in dependency order without the #include lines into
# one self-contained file: the MCAP schema / live-view schema of foxglove::SceneUpdate (Foxglove's
# omgidl parser resolves no #include) and one fastddsgen call for the type support.
# -cs: fastddsgen 2.3.0 otherwise rejects a member named as its type in another case (Pose pose).
set(FOXGLOVE_IDL_TYPES Time Duration Vector3 Quaternion Pose Color KeyValuePair Point3
    SceneEntityDeletionType SceneEntityDeletion ArrowPrimitive CubePrimitive SpherePrimitive
    CylinderPrimitive LineType LinePrimitive TriangleListPrimitive TextPrimitive ModelPrimitive
    SceneEntity SceneUpdate)
set(FOXGLOVE_IDL_TEXT "")
foreach(type ${FOXGLOVE_IDL_TYPES})
  set(file ${CMAKE_CURRENT_SOURCE_DIR}/foxglove/${type}.idl)
  file(READ ${file} text)
  string(REGEX REPLACE "#include [^\n]*\n" "" text "${text}")
  string(APPEND FOXGLOVE_IDL_TEXT "${text}")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${file})
endforeach()
set(foxglove_idl ${CMAKE_CURRENT_BINARY_DIR}/foxglove.idl)
file(WRITE ${foxglove_idl}.tmp "${FOXGLOVE_IDL_TEXT}")
configure_file(${foxglove_idl}.tmp ${foxglove_idl} COPYONLY)  # touched only when it changes
trep_idl_types(trep_foxglove_idl ${foxglove_idl} -cs)

# The IDL text itself, embedded for the logger and the live view: the MCAP schema of every topic
# (trep.idl for the trep types, the concatenated foxglove.idl for foxglove::SceneUpdate).
file(READ ${TREP_IDL_FILES} TREP_IDL_TEXT)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${TREP_IDL_FILES})
configure_file(idl_text.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/idl_text.cpp @ONLY)
add_library(trep_idl_text STATIC ${CMAKE_CURRENT_BINARY_DIR}/idl_text.cpp)
target_include_directories(trep_idl_text PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
