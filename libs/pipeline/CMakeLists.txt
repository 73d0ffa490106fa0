# The capture service as a library: the oneTBB flow graph from framesets to
# skeletons (pipeline.h), the ZeroMQ skeleton stream (publisher.h /
# subscriber.h, protocol in proto/stagecap.proto), the control socket, the
# recording tee, stagecapd's config and run loop (capture_service.h), the
# VMC output for animation tools (vmc.h; OSC by liblo, LGPL-2.1+, linked as a
# shared library).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBLO REQUIRED IMPORTED_TARGET liblo)
# The web monitor (monitor.h): cpp-httplib (MIT, Debian libcpp-httplib-dev),
# its page compiled in from monitor_page.html.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)  # GLOBAL: bench_service too
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/monitor_page.html STAGECAP_MONITOR_PAGE)
configure_file(monitor_page.h.in ${PROJECT_BINARY_DIR}/libs/pipeline/monitor_page.h @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/monitor_page.html)
stagecap_add_library(NAME pipeline
  SRCS pipeline.cc stream_codec.cc publisher.cc subscriber.cc control.cc frameset_recorder.cc
    service_config.cc capture_service.cc vmc.cc vmc_sender.cc monitor.cc node_link.cc
    remote_camera.cc capture_node.cc
  DEPS core body io acquisition detection segmentation tracking
  LINK stagecap_proto TBB::tbb nlohmann_json::nlohmann_json
  PRIVATE_LINK stagecap_node_proto fmt::fmt spdlog::spdlog cppzmq PkgConfig::LIBLO PkgConfig::HTTPLIB
    opencv_imgcodecs)
target_include_directories(stagecap_pipeline PRIVATE ${PROJECT_BINARY_DIR}/libs/pipeline)

stagecap_add_test(NAME pipeline
  SRCS pipeline_test.cc stream_test.cc control_test.cc service_config_test.cc vmc_test.cc
    monitor_test.cc
  DEPS pipeline sim
  LINK cppzmq PkgConfig::LIBLO PkgConfig::HTTPLIB
  # service_config_test reads the simulated test session: never while the
  # fixture is being cleaned and rendered again.
  FIXTURES sim_session)

# Live cameras: Aravis' Fake cameras in-process, the fake GigE camera as a
# child process on loopback (one GVCP port per host: resource lock).
stagecap_add_test(NAME pipeline_live
  SRCS service_live_test.cc
  DEPS pipeline
  LABELS integration RESOURCE_LOCK fake_gige_gvcp)

# The node link (capture nodes <-> fusion node) in-process over loopback TCP.
stagecap_add_test(NAME pipeline_node_link
  SRCS node_link_test.cc
  DEPS pipeline
  LINK stagecap_node_proto cppzmq)
