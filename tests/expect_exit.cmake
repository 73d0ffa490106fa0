# Runs CMD (a ;-list) and checks its exit code and output.
#   -DCMD=prog;arg;...  -DEXPECT_CODE=N
#   [-DEXPECT_STDERR_FILE=f]  every non-empty line of f must occur in stderr
#   [-DEXPECT_STDOUT=regex]   stdout must match
#   [-DREQUIRE_PATH=p]        print SKIPPED and succeed when p does not exist
if(DEFINED REQUIRE_PATH AND NOT EXISTS "${REQUIRE_PATH}")
  message("SKIPPED: ${REQUIRE_PATH} is absent (developer/CI data)")
  return()
endif()
execute_process(COMMAND ${CMD} RESULT_VARIABLE code OUTPUT_VARIABLE out ERROR_VARIABLE err)
message("${out}")
message("${err}")
if(NOT code EQUAL EXPECT_CODE)
  message(FATAL_ERROR "exit code ${code}, expected ${EXPECT_CODE}")
endif()
if(DEFINED EXPECT_STDERR_FILE)
  file(STRINGS "${EXPECT_STDERR_FILE}" lines)
  foreach(line IN LISTS lines)
    string(FIND "${err}" "${line}" pos)
    if(pos EQUAL -1)
      message(FATAL_ERROR "stderr lacks: ${line}")
    endif()
  endforeach()
endif()
if(DEFINED EXPECT_STDOUT)
  if(NOT out MATCHES "${EXPECT_STDOUT}")
    message(FATAL_ERROR "stdout does not match: ${EXPECT_STDOUT}")
  endif()
endif()
