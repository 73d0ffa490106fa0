cmake_minimum_required(VERSION 3.25)
project(stagecap VERSION 0.1.0 LANGUAGES C CXX
  DESCRIPTION "Real-time markerless multi-camera motion capture")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Everything the README promises lives in build/bin.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)

option(STAGECAP_BUILD_TESTS "Build the Catch2 tests" ON)
# The Debian package's version: <project version>-<revision>; `stagecap
# version` prints it (cmake/stagecap_install.cmake builds the package).
set(STAGECAP_DEB_RELEASE 1 CACHE STRING "Debian revision of the stagecap package")
set(STAGECAP_PACKAGE_VERSION "${PROJECT_VERSION}-${STAGECAP_DEB_RELEASE}")

add_compile_options(-Wall -Wextra -Wpedantic)

# Sanitizer builds (scripts/test.sh --sanitize address,undefined | thread):
# every target of this project instrumented; third-party libraries are not.
set(STAGECAP_SANITIZE "" CACHE STRING
  "Comma-separated -fsanitize= list for every target (e.g. address,undefined or thread); empty: none")
if(STAGECAP_SANITIZE)
  add_compile_options(-fsanitize=${STAGECAP_SANITIZE} -fno-omit-frame-pointer
    -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${STAGECAP_SANITIZE})
endif()
# CTest TIMEOUTs are multiplied by this (tests/CMakeLists.txt): a sanitized
# daemon tracks about 3x (ASan) and 5-15x (TSan) slower. Same factors as
# STAGECAP_TEST_TIME_SCALE in scripts/test.sh.
if(STAGECAP_SANITIZE MATCHES "thread")
  set(_stagecap_timeout_scale 8)
elseif(STAGECAP_SANITIZE)
  set(_stagecap_timeout_scale 3)
else()
  set(_stagecap_timeout_scale 1)
endif()
set(STAGECAP_TEST_TIMEOUT_SCALE ${_stagecap_timeout_scale} CACHE STRING
  "Factor on every test's CTest TIMEOUT (default: 8 under TSan, 3 under ASan/UBSan, else 1)")
# libFuzzer harnesses (tests/fuzz, scripts/fuzz.sh): Clang only; every target
# gets the fuzzer's coverage instrumentation. Off: the same harnesses are
# built as plain programs that replay their seed and regression inputs.
option(STAGECAP_FUZZ "Build the libFuzzer harnesses (Clang; with STAGECAP_SANITIZE=address,undefined)" OFF)
if(STAGECAP_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "STAGECAP_FUZZ needs Clang (CXX=clang++), not ${CMAKE_CXX_COMPILER_ID}")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

# --- Dependencies: all from Debian 12 packages (scripts/setup.sh installs them).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d videoio dnn aruco)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
find_package(TBB REQUIRED)
find_package(Ceres REQUIRED)  # libceres-dev: L-BFGS of the tracker, bundle adjustment
find_package(cppzmq REQUIRED)  # cppzmq-dev: header-only C++ binding of libzmq
find_package(Protobuf REQUIRED)  # libprotobuf-dev + protobuf-compiler: the skeleton stream

include(cmake/stagecap_helpers.cmake)

# Where developer/CI data lives; tests that need it skip when it is absent.
set(STAGECAP_SHARED_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data"
  CACHE PATH "Developer/CI data (../shared/data); optional")


if(STAGECAP_BUILD_TESTS)
  find_package(Catch2 2 REQUIRED)
  include(CTest)
  include(Catch)
  enable_testing()
  add_subdirectory(tests/support)
endif()

add_subdirectory(proto)
add_subdirectory(libs)
add_subdirectory(tools)
add_subdirectory(services)
if(STAGECAP_BUILD_TESTS)
  add_subdirectory(tests)
elseif(STAGECAP_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
endif()
include(cmake/stagecap_install.cmake)
