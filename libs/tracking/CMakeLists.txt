stagecap_add_library(NAME tracking
  SRCS skeleton_fit.cc
  DEPS core body)

stagecap_add_test(NAME tracking_skeleton_fit SRCS skeleton_fit_test.cc DEPS tracking)
