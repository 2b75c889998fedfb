# modslam_idl: DDS types generated from idl/*.idl by fastddsgen at build time (never committed).
find_program(FASTDDSGEN fastddsgen REQUIRED)
file(GLOB MODSLAM_IDL_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.idl)
set(generated_dir ${CMAKE_CURRENT_BINARY_DIR}/generated/modslam_idl)
file(MAKE_DIRECTORY ${generated_dir})
# One fastddsgen call for all files: it also writes the code of every file an IDL includes, so one command
# per file would have several build steps writing common.h at once.
set(generated_outputs)
set(generated_sources)
foreach(idl ${MODSLAM_IDL_FILES})
  get_filename_component(stem ${idl} NAME_WE)
  list(APPEND generated_outputs ${generated_dir}/${stem}.h ${generated_dir}/${stem}PubSubTypes.h)
  list(APPEND generated_sources ${generated_dir}/${stem}.cxx ${generated_dir}/${stem}PubSubTypes.cxx)
endforeach()
add_custom_command(
  OUTPUT ${generated_outputs} ${generated_sources}
  COMMAND ${FASTDDSGEN} -replace -I ${CMAKE_CURRENT_SOURCE_DIR} -d ${generated_dir} ${MODSLAM_IDL_FILES}
  DEPENDS ${MODSLAM_IDL_FILES}
  COMMENT "fastddsgen idl/*.idl"
  VERBATIM)
add_library(modslam_idl ${generated_sources})
# Consumers include "modslam_idl/<stem>.h"; generated files include each other without a prefix.
target_include_directories(modslam_idl SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/generated ${generated_dir})
target_link_libraries(modslam_idl PUBLIC fastrtps fastcdr)
