# Test executables, one per folder: tests/<area>/*_test.cpp -> modslam_<area>_tests. CTest labels let a quick
# subset run (`ctest -LE slow`) and the threaded tests run alone under TSan (`ctest -L threads`).
find_package(GTest REQUIRED)
include(GoogleTest)

set(MODSLAM_SHARED_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Shared real datasets (tests that need them report clearly when absent)")

function(modslam_test_folder area)
  cmake_parse_arguments(ARG "" "LABEL" "LIBRARIES" ${ARGN})
  if(NOT ARG_LABEL)
    set(ARG_LABEL ${area})
  endif()
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/*_test.cpp)
  if(NOT sources)
    return()
  endif()
  set(target modslam_${area}_tests)
  add_executable(${target} ${sources})
  target_link_libraries(${target} PRIVATE ${ARG_LIBRARIES} GTest::gtest_main modslam_warnings)
  target_compile_definitions(${target} PRIVATE
    MODSLAM_SHARED_DATA_DIR="${MODSLAM_SHARED_DATA_DIR}"
    MODSLAM_BINARY_DIR="${CMAKE_BINARY_DIR}"
    MODSLAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # One label per folder: gtest_discover_tests passes PROPERTIES through unquoted, so a list of labels
  # would be split into bogus property names.
  gtest_discover_tests(${target} TEST_PREFIX "${area}." PROPERTIES LABELS ${ARG_LABEL} DISCOVERY_TIMEOUT 60)
endfunction()

# Each folder's executable links the libraries its tests exercise.
modslam_test_folder(core LIBRARIES modslam_core)
modslam_test_folder(concurrency LABEL threads LIBRARIES modslam_offline modslam_evaluation modslam_synthetic)
modslam_test_folder(services LIBRARIES modslam_daemon modslam_offline modslam_io modslam_recording modslam_synthetic
                    modslam_evaluation modslam_baselines modslam_benchmarking modslam_charts)
modslam_test_folder(components LIBRARIES modslam_components opencv_imgcodecs SQLite::SQLite3)
modslam_test_folder(slow LABEL slow LIBRARIES modslam_offline modslam_evaluation modslam_synthetic SQLite::SQLite3)

# The DDS processes as users run them (modslamd, modslam_play, modslam_record): a shell script, since it is
# about separate processes, their exit codes and what they leave behind.
add_test(NAME integration.dds_processes
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/dds_processes_test.sh
                 $<TARGET_FILE_DIR:modslamd> ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/integration/dds_processes)
# RUN_SERIAL: it plays at 30 Hz in real time and checks every frame's pose arrives; sharing the 2 cores with
# another test would make the live daemon drop frames by design (drop_oldest input).
set_tests_properties(integration.dds_processes PROPERTIES LABELS slow TIMEOUT 300 RUN_SERIAL TRUE)

# Issue 17: SIGKILL at 20 random moments of a daemon autosaving its map every 2 s; the file is complete after
# each. Separate processes and a kill, so a script as well.
add_test(NAME integration.map_crash_safety
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/map_crash_safety_test.sh
                 $<TARGET_FILE_DIR:modslamd> ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/integration/map_crash_safety 20)
set_tests_properties(integration.map_crash_safety PROPERTIES LABELS slow TIMEOUT 400 RUN_SERIAL TRUE)
