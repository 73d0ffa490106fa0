# The `stagecap` command-line tool: a thin main over the libraries; each
# subcommand lives in its own *_command.cc.
add_executable(stagecap
  main.cc
  actor_command.cc
  calib_check_command.cc
  calibrate_command.cc
  cameras_command.cc
  demo_command.cc
  detect_command.cc
  import_command.cc
  keypoint_dirs.cc
  record_command.cc
  render_command.cc
  segment_command.cc
  simulate_command.cc
  skeleton_command.cc
  stream_commands.cc
  track_command.cc
  version_command.cc)
target_link_libraries(stagecap PRIVATE stagecap_eval stagecap_calibration stagecap_body stagecap_sim stagecap_segmentation stagecap_acquisition stagecap_detection stagecap_tracking stagecap_pipeline CLI11::CLI11 nlohmann_json::nlohmann_json opencv_imgcodecs)
target_include_directories(stagecap PRIVATE ${PROJECT_SOURCE_DIR})
