add_subdirectory(stagecap)
