# stagecapd: the capture daemon, a thin main over libs/pipeline.
add_executable(stagecapd stagecapd/main.cc)
target_link_libraries(stagecapd PRIVATE stagecap_pipeline CLI11::CLI11 spdlog::spdlog fmt::fmt)
target_include_directories(stagecapd PRIVATE ${PROJECT_SOURCE_DIR})
