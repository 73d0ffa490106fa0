execute_process(
  COMMAND git -C ${PROJECT_SOURCE_DIR} describe --always --dirty --abbrev=10
  OUTPUT_VARIABLE STAGECAP_GIT_REVISION OUTPUT_STRIP_TRAILING_WHITESPACE
  ERROR_QUIET)
if(NOT STAGECAP_GIT_REVISION)
  set(STAGECAP_GIT_REVISION "unknown")
endif()
configure_file(version.h.in ${PROJECT_BINARY_DIR}/libs/core/version.h @ONLY)

stagecap_add_library(NAME core
  SRCS
    calibration_io.cc
    camera.cc
    camera_ring.cc
    camera_self_check.cc
    logging.cc
    install_layout.cc
    malloc_tuning.cc
    options.cc
    rigid3.cc
    triangulation.cc
    yaml_map.cc
  LINK Eigen3::Eigen opencv_core spdlog::spdlog fmt::fmt yaml-cpp
  PRIVATE_LINK tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json)

stagecap_add_test(NAME core_camera SRCS camera_test.cc DEPS core LINK opencv_calib3d)
stagecap_add_test(NAME core_calibration_io SRCS calibration_io_test.cc DEPS core)
stagecap_add_test(NAME core_misc SRCS rigid3_test.cc options_test.cc triangulation_test.cc
                  camera_self_check_test.cc install_layout_test.cc DEPS core)
