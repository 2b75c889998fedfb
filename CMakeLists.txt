cmake_minimum_required(VERSION 3.25)
project(modslam VERSION 0.1.0 LANGUAGES CXX)

# Every dependency comes from Debian packages (bringup/install-deps.sh); nothing is vendored or downloaded.
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(MODSLAM_BUILD_TESTS "Build the GoogleTest suite" ON)
option(MODSLAM_BUILD_BENCH "Build the Google Benchmark micro-benchmarks" ON)
set(MODSLAM_SANITIZER "" CACHE STRING "Sanitizer build: '', 'address' (ASan+UBSan) or 'thread' (TSan)")

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc features2d calib3d imgcodecs rgbd)
find_package(Ceres 2.1 REQUIRED)
find_package(spdlog REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)
find_package(Threads REQUIRED)

# Warnings are errors for our own targets only (set per target so generated and third-party code is unaffected).
add_library(modslam_warnings INTERFACE)
target_compile_options(modslam_warnings INTERFACE -Wall -Wextra -Werror)

if(MODSLAM_SANITIZER STREQUAL "address")
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
elseif(MODSLAM_SANITIZER STREQUAL "thread")
  # moodycamel's queue uses std::atomic_thread_fence, which GCC warns TSan cannot model; keep the warning
  # visible but not fatal, and rely on the TSan run itself to report real races.
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer -Wno-error=tsan)
  add_link_options(-fsanitize=thread)
elseif(NOT MODSLAM_SANITIZER STREQUAL "")
  message(FATAL_ERROR "MODSLAM_SANITIZER must be '', 'address' or 'thread', not '${MODSLAM_SANITIZER}'")
endif()

# Binary-descriptor matching is a popcount loop; every x86-64 CPU since 2008 has the instruction, but the
# baseline ABI does not assume it (std::popcount would become a library call). ARM64 has it natively.
option(MODSLAM_X86_POPCNT "Use the POPCNT instruction on x86-64" ON)
if(MODSLAM_X86_POPCNT AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  add_compile_options(-mpopcnt)
endif()

# Output binaries in one place so scripts find them regardless of the source folder they come from.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# Dependency direction is enforced by targets: core <- components <- services.
add_subdirectory(idl)
add_subdirectory(core)
add_subdirectory(components)
add_subdirectory(services)

if(MODSLAM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MODSLAM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
