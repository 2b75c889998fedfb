# Micro-benchmarks (Google Benchmark): one executable per file, bench/<name>_bench.cpp -> bin/<name>_bench.
find_package(benchmark REQUIRED)
# Benchmarks of services name their libraries; the others measure components only.
set(MODSLAM_BENCH_LIBRARIES_dds_transport_bench modslam_io)
set(MODSLAM_BENCH_LIBRARIES_orb_extractor_bench opencv_imgcodecs)
set(MODSLAM_BENCH_LIBRARIES_place_recognition_bench modslam_synthetic)
set(MODSLAM_BENCH_LIBRARIES_projection_matching_bench modslam_synthetic)
file(GLOB MODSLAM_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
foreach(bench_source ${MODSLAM_BENCH_SOURCES})
  get_filename_component(bench_name ${bench_source} NAME_WE)
  add_executable(${bench_name} ${bench_source})
  target_link_libraries(${bench_name} PRIVATE ${MODSLAM_BENCH_LIBRARIES_${bench_name}} modslam_components
                                              benchmark::benchmark modslam_warnings)
  target_compile_definitions(${bench_name} PRIVATE MODSLAM_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data"
                                                   MODSLAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
