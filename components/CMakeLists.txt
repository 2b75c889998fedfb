# modslam_components: the algorithms, one component per header/source pair, grouped by kind of work.
file(GLOB_RECURSE MODSLAM_COMPONENT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(MODSLAM_COMPONENT_SOURCES)
  add_library(modslam_components ${MODSLAM_COMPONENT_SOURCES})
  target_link_libraries(modslam_components
    PUBLIC modslam_core opencv_features2d Ceres::ceres
    PUBLIC SQLite::SQLite3
    PRIVATE modslam_warnings opencv_rgbd)
else()
  add_library(modslam_components INTERFACE)
  target_link_libraries(modslam_components INTERFACE modslam_core opencv_features2d Ceres::ceres)
endif()
