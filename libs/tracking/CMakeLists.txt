stagecap_add_library(NAME tracking
  SRCS detection_consensus.cc detector_offsets.cc energy.cc image_sog.cc left_right.cc pose_filter.cc self_penetration.cc skeleton_fit.cc sog_colors.cc sog_refine.cc tracker.cc triangulate.cc view_segmentation.cc
  DEPS core body io detection segmentation
  LINK TBB::tbb Ceres::ceres
  PRIVATE_LINK fmt::fmt yaml-cpp)

stagecap_add_test(NAME tracking_skeleton_fit SRCS skeleton_fit_test.cc DEPS tracking)
stagecap_add_test(NAME tracking_energy SRCS energy_test.cc image_sog_test.cc detector_offsets_test.cc sog_colors_test.cc left_right_test.cc detection_consensus_test.cc self_penetration_test.cc view_segmentation_test.cc DEPS tracking)
stagecap_add_test(NAME tracking_tracker SRCS tracker_test.cc DEPS tracking)
stagecap_add_test(NAME tracking_pose_filter SRCS pose_filter_test.cc DEPS tracking)
