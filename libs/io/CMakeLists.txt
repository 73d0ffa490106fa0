stagecap_add_library(NAME io
  SRCS openpose.cc pose_jsonl.cc pose_motion.cc replay.cc session.cc trc.cc
  DEPS core
  LINK opencv_videoio opencv_imgproc yaml-cpp
  PRIVATE_LINK nlohmann_json::nlohmann_json)

stagecap_add_test(NAME io_formats SRCS trc_test.cc openpose_test.cc pose_motion_test.cc DEPS io)
stagecap_add_test(NAME io_session SRCS session_test.cc DEPS io)
