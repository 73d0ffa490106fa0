# Fuzz harnesses, one per reader of outside input (tests/fuzz/*_fuzz.cc).
# STAGECAP_FUZZ (Clang): libFuzzer programs, run by scripts/fuzz.sh and, a
# fixed number of runs each, by the CTest entries "fuzz smoke: NAME".
# Otherwise: plain programs (replay_main.cc) that CTest runs on the seeds and
# the regression inputs ("fuzz regressions: NAME"): every input that ever
# crashed a reader stays a test in every build.
set(STAGECAP_FUZZ_HARNESSES
  bvh:body
  obj:body
  mhclo:body
  joint_map:body
  calibration_toml:core
  opencv_calibration:core
  scenario:sim
  studio_config:acquisition
  service_config:pipeline
  board:calibration
  session:io
  pose_jsonl:io
  openpose_json:io
  trc:io
  stream_message:pipeline
  control_request:pipeline
  node_message:pipeline
  external_detection:detection)
set(STAGECAP_FUZZ_RUNS 3000 CACHE STRING "Fuzzer runs per harness in the CTest smoke (STAGECAP_FUZZ)")

if(NOT STAGECAP_BUILD_TESTS AND NOT STAGECAP_FUZZ)
  return()
endif()
add_library(stagecap_fuzz_support STATIC fuzz_support.cc)
target_link_libraries(stagecap_fuzz_support PUBLIC stagecap_core)
if(NOT STAGECAP_FUZZ)
  add_library(stagecap_fuzz_replay STATIC replay_main.cc)
endif()

set(fuzz_dir ${CMAKE_CURRENT_SOURCE_DIR})
foreach(entry IN LISTS STAGECAP_FUZZ_HARNESSES)
  string(REPLACE ":" ";" parts "${entry}")
  list(GET parts 0 name)
  list(GET parts 1 lib)
  set(target fuzz_${name})
  add_executable(${target} ${name}_fuzz.cc)
  set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  target_link_libraries(${target} PRIVATE stagecap_fuzz_support stagecap_${lib})
  if(name STREQUAL "node_message")
    target_link_libraries(${target} PRIVATE stagecap_node_proto)  # builds its seeds' kind of input
  endif()
  set(inputs ${fuzz_dir}/seeds/${name})
  if(EXISTS ${fuzz_dir}/regressions/${name})
    list(APPEND inputs ${fuzz_dir}/regressions/${name})
  endif()
  if(STAGECAP_FUZZ)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
    # A fixed number of runs from the seeds, no corpus written back.
    # libFuzzer adds new inputs to its first corpus directory: one in the
    # build, never the source tree. A finding's input lands in
    # fuzz/findings/NAME/ of the build.
    set(smoke_corpus ${PROJECT_BINARY_DIR}/fuzz/smoke_corpus/${name})
    file(MAKE_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz/findings/${name} ${smoke_corpus})
    add_test(NAME "fuzz smoke: ${name}"
      COMMAND ${target} -runs=${STAGECAP_FUZZ_RUNS} -seed=1 -max_len=65536 -rss_limit_mb=2048
              -timeout=20 -artifact_prefix=${PROJECT_BINARY_DIR}/fuzz/findings/${name}/
              ${smoke_corpus} ${inputs})
    set_tests_properties("fuzz smoke: ${name}" PROPERTIES LABELS fuzz TIMEOUT 600)
  else()
    target_link_libraries(${target} PRIVATE stagecap_fuzz_replay)
    add_test(NAME "fuzz regressions: ${name}" COMMAND ${target} ${inputs})
    set_tests_properties("fuzz regressions: ${name}" PROPERTIES LABELS unit
      PASS_REGULAR_EXPRESSION "[1-9][0-9]* inputs replayed")
  endif()
endforeach()
