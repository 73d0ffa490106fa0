# The `stagecap` command-line tool: a thin main over the libraries; each
# subcommand lives in its own *_command.cc.
add_executable(stagecap
  main.cc
  calib_check_command.cc
  demo_command.cc
  version_command.cc)
target_link_libraries(stagecap PRIVATE stagecap_calibration CLI11::CLI11)
target_include_directories(stagecap PRIVATE ${PROJECT_SOURCE_DIR})
