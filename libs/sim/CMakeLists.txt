# Built-in scenarios: config/scenarios/*.yaml compiled in, so `stagecap
# simulate --scenario stage_lights` works on any install.
file(GLOB STAGECAP_SCENARIO_FILES ${PROJECT_SOURCE_DIR}/config/scenarios/*.yaml)
list(SORT STAGECAP_SCENARIO_FILES)
set(STAGECAP_SCENARIO_ENTRIES "")
foreach(f IN LISTS STAGECAP_SCENARIO_FILES)
  get_filename_component(name ${f} NAME_WE)
  file(READ ${f} text)
  string(APPEND STAGECAP_SCENARIO_ENTRIES "    {\"${name}\", R\"stagecap_yaml(${text})stagecap_yaml\"},\n")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${f})
endforeach()
configure_file(builtin_scenarios.h.in ${PROJECT_BINARY_DIR}/libs/sim/builtin_scenarios.h @ONLY)

stagecap_add_library(NAME sim
  SRCS board_render.cc room.cc scenario.cc simulator.cc
  DEPS core body io calibration tracking
  LINK TBB::tbb opencv_imgcodecs
  PRIVATE_LINK nlohmann_json::nlohmann_json)

stagecap_add_test(NAME sim_scenario SRCS scenario_test.cc DEPS sim)
stagecap_add_test(NAME sim_simulator SRCS simulator_test.cc DEPS sim LABELS e2e FIXTURES sim_session)
