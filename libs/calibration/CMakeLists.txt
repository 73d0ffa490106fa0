stagecap_add_library(NAME calibration
  SRCS board.cc bundle_adjustment.cc extrinsics.cc intrinsics.cc report.cc reprojection_check.cc
  DEPS core io
  LINK opencv_calib3d opencv_aruco opencv_imgcodecs opencv_videoio Ceres::ceres)

stagecap_add_test(NAME calibration_reprojection SRCS reprojection_check_test.cc DEPS calibration)
# Calibration tests render boards and project actors with the simulator (a
# test, not a library, may use the higher layer) to compare with exact truth.
stagecap_add_test(NAME calibration_intrinsics SRCS intrinsics_test.cc DEPS calibration sim)
stagecap_add_test(NAME calibration_extrinsics SRCS extrinsics_test.cc DEPS calibration sim)
