# Benchmarks: speed and memory are measured and printed here, never asserted in tests.
add_executable(bench_body bench_body.cc)
target_link_libraries(bench_body PRIVATE stagecap_body)
add_executable(bench_session bench_session.cc)
target_link_libraries(bench_session PRIVATE stagecap_io)
add_executable(bench_acquisition bench_acquisition.cc)
target_link_libraries(bench_acquisition PRIVATE stagecap_acquisition)
