# modslam_core: the framework's vocabulary and plumbing (entities, correspondences, role interfaces, geometry,
# cameras, queues, snapshots, composition registry, timing, logging). No algorithms live here.
file(GLOB_RECURSE MODSLAM_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(modslam_core ${MODSLAM_CORE_SOURCES})
target_include_directories(modslam_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(modslam_core
  PUBLIC Eigen3::Eigen opencv_core opencv_imgproc opencv_calib3d spdlog::spdlog yaml-cpp Threads::Threads
  PRIVATE modslam_warnings)
