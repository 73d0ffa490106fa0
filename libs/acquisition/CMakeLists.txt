# Camera acquisition and synchronization: the camera interface and buffer
# pool, the Aravis / V4L2 / replay backends, the synchronizer, the studio
# config and the recorder.
find_package(PkgConfig REQUIRED)
pkg_check_modules(ARAVIS REQUIRED IMPORTED_TARGET aravis-0.8)
pkg_check_modules(V4LCONVERT REQUIRED IMPORTED_TARGET libv4lconvert)

stagecap_add_library(NAME acquisition
  SRCS frame.cc camera_device.cc pixel_convert.cc synchronizer.cc aravis_camera.cc camera_group.cc
    fake_gv_process.cc replay_camera.cc studio_config.cc v4l2_camera.cc
    recorder.cc
  DEPS core io
  LINK opencv_imgproc opencv_imgcodecs Threads::Threads
  PRIVATE_LINK PkgConfig::ARAVIS PkgConfig::V4LCONVERT)

stagecap_add_test(NAME acquisition_sync SRCS synchronizer_test.cc DEPS acquisition)
stagecap_add_test(NAME acquisition_frame SRCS frame_test.cc DEPS acquisition)
stagecap_add_test(NAME acquisition_aravis SRCS aravis_camera_test.cc DEPS acquisition)
stagecap_add_test(NAME acquisition_gige SRCS gige_test.cc DEPS acquisition
  LABELS integration RESOURCE_LOCK fake_gige_gvcp)
stagecap_add_test(NAME acquisition_v4l2 SRCS v4l2_camera_test.cc v4l2_fake_device.cc DEPS acquisition)
stagecap_add_test(NAME acquisition_record SRCS replay_record_test.cc DEPS acquisition)
