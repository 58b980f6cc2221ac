# The IDL is the single source of truth: fastddsgen generates the type support at build time.
set(TREP_IDL_FILES ${CMAKE_CURRENT_SOURCE_DIR}/trep.idl)
set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(gen_sources
  ${gen_dir}/trep.cxx ${gen_dir}/trepPubSubTypes.cxx ${gen_dir}/trepTypeObject.cxx)
set(gen_headers
  ${gen_dir}/trep.h ${gen_dir}/trepPubSubTypes.h ${gen_dir}/trepTypeObject.h)
find_program(FASTDDSGEN fastddsgen REQUIRED)
add_custom_command(
  OUTPUT ${gen_sources} ${gen_headers}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${gen_dir}
  # -ppDisable: no C preprocessor run (the IDL has no directives), so no temporary file in /tmp.
  COMMAND ${FASTDDSGEN} -ppDisable -typeobject -replace -d ${gen_dir} ${TREP_IDL_FILES}
  DEPENDS ${TREP_IDL_FILES}
  COMMENT "fastddsgen: generating trep types"
  VERBATIM)
add_library(trep_idl STATIC ${gen_sources})
target_include_directories(trep_idl PUBLIC ${gen_dir})
target_link_libraries(trep_idl PUBLIC fastrtps fastcdr)
target_compile_options(trep_idl PRIVATE -w)
set_target_properties(trep_idl PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The IDL text itself, embedded for the logger: it is the MCAP schema of every recorded topic.
file(READ ${TREP_IDL_FILES} TREP_IDL_TEXT)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${TREP_IDL_FILES})
configure_file(idl_text.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/idl_text.cpp @ONLY)
add_library(trep_idl_text STATIC ${CMAKE_CURRENT_BINARY_DIR}/idl_text.cpp)
target_include_directories(trep_idl_text PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
