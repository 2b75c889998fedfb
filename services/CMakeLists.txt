# The services as libraries by kind, plus the executables (tools/) built on them.
#
# One file rather than one per folder: the dependency graph between the service libraries is the point of
# the split, and here it reads in one place. Each library takes every .cpp of its folders (a file added to
# a folder joins its library without editing this file). The links are the real dependencies, PUBLIC when a
# library's headers include the other's, so a library that is not linked cannot be included by accident:
#
#   modslam_maps          maps/: the map file (SavedMap to and from SQLite); the pipeline restores and
#                         produces SavedMaps, the tools read and write the files.
#   modslam_pipeline      tracking, mapping, loop_closing, odometry, memory, pipeline: both compositions'
#                         thread groups. Knows no dataset, file format, report or benchmark.
#   modslam_reporting     reporting/ (results, reports and counters as JSON): reads the pipeline's results.
#   modslam_charts        reporting/chart.cpp: PNG plots, for the benchmark report only.
#   modslam_io            datasets/ and dds/: recorded datasets and the DDS adapters.
#   modslam_offline       offline/: runs the pipeline over a dataset and writes the run's outputs.
#   modslam_daemon        daemon/: the live DDS service (modslamd). Writes no files: no reporting.
#   modslam_recording     recording/: modslam_run's outputs from modslamd's topics (modslam_record).
#   modslam_synthetic     synthetic/: the ray-cast renderer and synthetic sequences.
#   modslam_evaluation    evaluation/: trajectory association, alignment, ATE/RPE.
#   modslam_baselines     baselines/: OpenCV's RGB-D odometry (a component) over a dataset, a reference.
#   modslam_benchmarking  benchmarking/: modslam_bench's harness (runs, figures, report).
function(modslam_service_library name)
  cmake_parse_arguments(ARG "" "" "FOLDERS;SOURCES;PUBLIC;PRIVATE" ${ARGN})
  set(sources ${ARG_SOURCES})
  foreach(folder ${ARG_FOLDERS})
    file(GLOB folder_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*.cpp)
    list(APPEND sources ${folder_sources})
  endforeach()
  add_library(${name} ${sources})
  target_link_libraries(${name} PUBLIC ${ARG_PUBLIC} PRIVATE modslam_warnings ${ARG_PRIVATE})
endfunction()

modslam_service_library(modslam_maps
  FOLDERS maps
  PUBLIC modslam_components)

modslam_service_library(modslam_pipeline
  FOLDERS tracking mapping loop_closing odometry memory pipeline
  PUBLIC modslam_components modslam_maps)

modslam_service_library(modslam_reporting
  SOURCES reporting/latency_statistics.cpp reporting/pipeline_reports.cpp
  PUBLIC modslam_pipeline nlohmann_json::nlohmann_json)

modslam_service_library(modslam_charts
  SOURCES reporting/chart.cpp
  PUBLIC modslam_core
  PRIVATE opencv_imgproc opencv_imgcodecs)

# dds/ needs datasets/ (the dataset player) and the pipeline's result types (the SLAM messages).
modslam_service_library(modslam_io
  FOLDERS datasets dds
  PUBLIC modslam_pipeline modslam_idl
  PRIVATE opencv_imgcodecs)

modslam_service_library(modslam_offline
  FOLDERS offline
  PUBLIC modslam_pipeline modslam_io modslam_reporting)

modslam_service_library(modslam_daemon
  FOLDERS daemon
  PUBLIC modslam_pipeline modslam_io)

modslam_service_library(modslam_recording
  FOLDERS recording
  PUBLIC modslam_io
  PRIVATE modslam_reporting)

modslam_service_library(modslam_synthetic
  FOLDERS synthetic
  PUBLIC modslam_core
  PRIVATE opencv_imgcodecs)

modslam_service_library(modslam_evaluation
  FOLDERS evaluation
  PUBLIC modslam_core nlohmann_json::nlohmann_json)

modslam_service_library(modslam_baselines
  FOLDERS baselines
  PUBLIC modslam_io)

modslam_service_library(modslam_benchmarking
  FOLDERS benchmarking
  PUBLIC modslam_offline modslam_baselines modslam_evaluation
  PRIVATE modslam_charts modslam_reporting opencv_imgcodecs)

# One executable per file in tools/: tools/modslam_eval.cpp -> bin/modslam_eval, linking only what it uses.
set(MODSLAM_TOOL_LIBRARIES_modslam_bench modslam_benchmarking)
set(MODSLAM_TOOL_LIBRARIES_modslam_ctl modslam_io)
set(MODSLAM_TOOL_LIBRARIES_modslam_echo modslam_io)
set(MODSLAM_TOOL_LIBRARIES_modslam_eval modslam_evaluation)
set(MODSLAM_TOOL_LIBRARIES_modslam_map modslam_maps)
set(MODSLAM_TOOL_LIBRARIES_modslam_play modslam_io)
set(MODSLAM_TOOL_LIBRARIES_modslam_record modslam_recording modslam_reporting)
set(MODSLAM_TOOL_LIBRARIES_modslam_run modslam_offline modslam_evaluation modslam_reporting)
set(MODSLAM_TOOL_LIBRARIES_modslam_synth modslam_synthetic modslam_io)
set(MODSLAM_TOOL_LIBRARIES_modslam_vocab modslam_components opencv_imgcodecs)
set(MODSLAM_TOOL_LIBRARIES_modslamd modslam_daemon modslam_io)
file(GLOB MODSLAM_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tools/*.cpp)
foreach(tool_source ${MODSLAM_TOOL_SOURCES})
  get_filename_component(tool_name ${tool_source} NAME_WE)
  if(NOT DEFINED MODSLAM_TOOL_LIBRARIES_${tool_name})
    message(FATAL_ERROR "services/CMakeLists.txt: say which libraries tools/${tool_name}.cpp links")
  endif()
  add_executable(${tool_name} ${tool_source})
  target_link_libraries(${tool_name} PRIVATE ${MODSLAM_TOOL_LIBRARIES_${tool_name}} CLI11::CLI11 modslam_warnings)
endforeach()
# modslam_bench finds the shipped configs and reference values in the source tree.
target_compile_definitions(modslam_bench PRIVATE MODSLAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
