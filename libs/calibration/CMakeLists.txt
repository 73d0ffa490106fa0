stagecap_add_library(NAME calibration
  SRCS reprojection_check.cc
  DEPS core io)

stagecap_add_test(NAME calibration_reprojection SRCS reprojection_check_test.cc DEPS calibration)
