# Test support shared by every Catch2 test (linked by stagecap_add_test).
add_library(stagecap_testing STATIC shared_data.cc)
target_include_directories(stagecap_testing PUBLIC ${PROJECT_SOURCE_DIR}/tests)
target_compile_definitions(stagecap_testing PRIVATE
  STAGECAP_SHARED_DATA_DIR="${STAGECAP_SHARED_DATA_DIR}"
  STAGECAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  STAGECAP_BINARY_DIR="${PROJECT_BINARY_DIR}")
