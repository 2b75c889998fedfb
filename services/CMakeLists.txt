# modslam_services: dataset readers, the synthetic renderer, evaluation, the thread groups and the DDS
# adapters; plus the executables (tools/) built on them.
file(GLOB_RECURSE MODSLAM_SERVICE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER MODSLAM_SERVICE_SOURCES EXCLUDE REGEX "/tools/")
add_library(modslam_services ${MODSLAM_SERVICE_SOURCES})
target_link_libraries(modslam_services
  PUBLIC modslam_components modslam_idl opencv_imgcodecs nlohmann_json::nlohmann_json
  PRIVATE modslam_warnings opencv_rgbd)

# One executable per file in tools/: tools/modslam_eval.cpp -> bin/modslam_eval.
file(GLOB MODSLAM_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tools/*.cpp)
foreach(tool_source ${MODSLAM_TOOL_SOURCES})
  get_filename_component(tool_name ${tool_source} NAME_WE)
  add_executable(${tool_name} ${tool_source})
  target_link_libraries(${tool_name} PRIVATE modslam_services CLI11::CLI11 modslam_warnings)
endforeach()
# modslam_bench finds the shipped configs and reference values in the source tree.
target_compile_definitions(modslam_bench PRIVATE MODSLAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
