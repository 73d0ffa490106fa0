# Scoring poses against ground truth or a peer (SPEC.md "Evaluation
# protocol"): the figures `stagecap eval`, the benchmarks and the tests share.
stagecap_add_library(NAME eval
  SRCS pose_eval.cc
  DEPS core io
  LINK opencv_imgproc opencv_imgcodecs nlohmann_json::nlohmann_json
  PRIVATE_LINK fmt::fmt)

stagecap_add_test(NAME eval SRCS pose_eval_test.cc DEPS eval)
