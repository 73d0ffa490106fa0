stagecap_add_library(NAME io
  SRCS openpose.cc trc.cc
  DEPS core
  PRIVATE_LINK nlohmann_json::nlohmann_json)

stagecap_add_test(NAME io_formats SRCS trc_test.cc openpose_test.cc DEPS io)
