stagecap_add_library(NAME segmentation
  SRCS appearance.cc features.cc graph_cut.cc max_flow.cc pose_prior.cc segmenter.cc
  DEPS core body
  LINK opencv_imgproc TBB::tbb)
# The per-pixel loops take roots of values known to be >= 0: without errno
# the compiler emits sqrtps and vectorises them (the same IEEE results).
target_compile_options(stagecap_segmentation PRIVATE -fno-math-errno)

stagecap_add_test(NAME segmentation_unit SRCS segmentation_test.cc DEPS segmentation)
stagecap_add_test(NAME max_flow SRCS max_flow_test.cc DEPS segmentation)
stagecap_add_test(NAME segmentation_e2e SRCS segmenter_test.cc DEPS segmentation sim LABELS e2e FIXTURES sim_session)
