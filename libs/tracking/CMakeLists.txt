stagecap_add_library(NAME tracking
  SRCS energy.cc image_sog.cc skeleton_fit.cc tracker.cc triangulate.cc
  DEPS core body io segmentation
  LINK TBB::tbb Ceres::ceres)

stagecap_add_test(NAME tracking_skeleton_fit SRCS skeleton_fit_test.cc DEPS tracking)
stagecap_add_test(NAME tracking_energy SRCS energy_test.cc image_sog_test.cc DEPS tracking)
stagecap_add_test(NAME tracking_tracker SRCS tracker_test.cc DEPS tracking)
