# Benchmarks: speed and memory are measured and printed here, never asserted in tests.
add_executable(bench_body bench_body.cc)
target_link_libraries(bench_body PRIVATE stagecap_body)
add_executable(bench_session bench_session.cc)
target_link_libraries(bench_session PRIVATE stagecap_io)
add_executable(bench_segmentation bench_segmentation.cc)
target_link_libraries(bench_segmentation PRIVATE stagecap_segmentation stagecap_sim CLI11::CLI11)
add_executable(bench_detection bench_detection.cc)
target_link_libraries(bench_detection PRIVATE stagecap_detection CLI11::CLI11 Threads::Threads)
# Agreement with OpenPose on the Pose2Sim demo footage (a measurement, not a test).
add_executable(detection_agreement detection_agreement.cc)
target_link_libraries(detection_agreement PRIVATE stagecap_detection CLI11::CLI11 opencv_imgcodecs opencv_videoio)
add_executable(bench_acquisition bench_acquisition.cc)
target_link_libraries(bench_acquisition PRIVATE stagecap_acquisition)
