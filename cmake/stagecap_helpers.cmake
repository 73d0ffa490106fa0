# Helpers in the spirit of COLMAP_ADD_LIBRARY / COLMAP_ADD_TEST.
#
# stagecap_add_library(NAME <name> SRCS <files...>
#                      [DEPS <stagecap libs...>] [LINK <external targets...>]
#                      [PRIVATE_LINK <external targets...>])
#   Defines target stagecap_<name> (alias stagecap::<name>). DEPS are lower
#   stagecap layers (without the prefix); each must already be defined, which
#   makes the layering explicit and cycles impossible: a library can only use
#   libraries added before it in libs/CMakeLists.txt.
#
# stagecap_add_test(NAME <name> SRCS <files...> [DEPS ...] [LINK ...]
#                   [LABELS ...] [FIXTURES ...] [RESOURCE_LOCK <name>])
#   A Catch2 v2 test executable registered in CTest per test case. Tests that
#   print "SKIPPED:" (data in ../shared absent) are reported as skipped.
#   FIXTURES names CTest fixtures (FIXTURES_SETUP tests in tests/) the test
#   cases need, e.g. a simulated session rendered once for all of them.
#   RESOURCE_LOCK serializes test cases that share a host resource (e.g. the
#   fake GigE camera's GVCP port) under ctest -j.

set_property(GLOBAL PROPERTY STAGECAP_LIBRARIES "")

function(stagecap_add_library)
  cmake_parse_arguments(ARG "" "NAME" "SRCS;DEPS;LINK;PRIVATE_LINK" ${ARGN})
  if(NOT ARG_NAME)
    message(FATAL_ERROR "stagecap_add_library: NAME is required")
  endif()
  get_property(defined GLOBAL PROPERTY STAGECAP_LIBRARIES)
  set(dep_targets "")
  foreach(dep IN LISTS ARG_DEPS)
    if(NOT dep IN_LIST defined)
      message(FATAL_ERROR
        "stagecap_add_library(${ARG_NAME}): dependency '${dep}' is not a lower "
        "layer (defined so far: ${defined}). Reorder libs/CMakeLists.txt or "
        "remove the dependency.")
    endif()
    list(APPEND dep_targets stagecap_${dep})
  endforeach()
  add_library(stagecap_${ARG_NAME} ${ARG_SRCS})
  add_library(stagecap::${ARG_NAME} ALIAS stagecap_${ARG_NAME})
  target_include_directories(stagecap_${ARG_NAME} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/libs>
    $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/libs>)
  target_link_libraries(stagecap_${ARG_NAME} PUBLIC ${dep_targets} ${ARG_LINK}
    PRIVATE ${ARG_PRIVATE_LINK})
  set_property(GLOBAL APPEND PROPERTY STAGECAP_LIBRARIES ${ARG_NAME})
endfunction()

function(stagecap_add_test)
  if(NOT STAGECAP_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "NAME;RESOURCE_LOCK" "SRCS;DEPS;LINK;LABELS;FIXTURES" ${ARGN})
  set(dep_targets "")
  foreach(dep IN LISTS ARG_DEPS)
    list(APPEND dep_targets stagecap_${dep})
  endforeach()
  set(target test_${ARG_NAME})
  add_executable(${target} ${ARG_SRCS})
  set_target_properties(${target} PROPERTIES
    RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  target_link_libraries(${target} PRIVATE ${dep_targets} ${ARG_LINK}
    stagecap_testing Catch2::Catch2WithMain)
  if(NOT ARG_LABELS)
    set(ARG_LABELS unit)
  endif()
  set(extra "")
  if(ARG_FIXTURES)
    set(extra FIXTURES_REQUIRED "${ARG_FIXTURES}")
  endif()
  if(ARG_RESOURCE_LOCK)
    list(APPEND extra RESOURCE_LOCK "${ARG_RESOURCE_LOCK}")
  endif()
  # -w NoTests: a CTest entry whose name Catch does not match (a name that
  # CTest split, e.g. at a ';') fails instead of passing without running.
  catch_discover_tests(${target}
    TEST_PREFIX "${ARG_NAME}: "
    EXTRA_ARGS -w NoTests
    PROPERTIES LABELS "${ARG_LABELS}" SKIP_REGULAR_EXPRESSION "SKIPPED:" ${extra}
    DISCOVERY_TIMEOUT 30)
endfunction()

# Multiplies the TIMEOUT of every test added so far in the calling directory
# by STAGECAP_TEST_TIMEOUT_SCALE (sanitizer builds run several times slower).
# Call at the end of a directory's CMakeLists.txt.
function(stagecap_scale_test_timeouts)
  if(NOT STAGECAP_TEST_TIMEOUT_SCALE OR STAGECAP_TEST_TIMEOUT_SCALE EQUAL 1)
    return()
  endif()
  get_property(tests DIRECTORY PROPERTY TESTS)
  foreach(t IN LISTS tests)
    get_test_property("${t}" TIMEOUT seconds)
    if(seconds)
      math(EXPR seconds "${seconds} * ${STAGECAP_TEST_TIMEOUT_SCALE}")
      set_tests_properties("${t}" PROPERTIES TIMEOUT ${seconds})
    endif()
  endforeach()
endfunction()
