add_subdirectory(stagecap)
add_subdirectory(bench)
