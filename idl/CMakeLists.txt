# modslam_idl: DDS types generated from idl/*.idl by fastddsgen at build time (never committed).
find_program(FASTDDSGEN fastddsgen REQUIRED)
file(GLOB MODSLAM_IDL_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.idl)
set(generated_dir ${CMAKE_CURRENT_BINARY_DIR}/generated/modslam_idl)
file(MAKE_DIRECTORY ${generated_dir})
set(generated_sources)
foreach(idl ${MODSLAM_IDL_FILES})
  get_filename_component(stem ${idl} NAME_WE)
  set(outputs ${generated_dir}/${stem}.h ${generated_dir}/${stem}.cxx
              ${generated_dir}/${stem}PubSubTypes.h ${generated_dir}/${stem}PubSubTypes.cxx)
  add_custom_command(
    OUTPUT ${outputs}
    COMMAND ${FASTDDSGEN} -replace -I ${CMAKE_CURRENT_SOURCE_DIR} -d ${generated_dir} ${idl}
    DEPENDS ${idl} ${MODSLAM_IDL_FILES}
    COMMENT "fastddsgen ${stem}.idl"
    VERBATIM)
  list(APPEND generated_sources ${generated_dir}/${stem}.cxx ${generated_dir}/${stem}PubSubTypes.cxx)
endforeach()
add_library(modslam_idl ${generated_sources})
# Consumers include "modslam_idl/<stem>.h"; generated files include each other without a prefix.
target_include_directories(modslam_idl PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/generated ${generated_dir})
target_link_libraries(modslam_idl PUBLIC fastrtps fastcdr)
