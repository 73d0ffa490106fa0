# Libraries, lower layers first. A library may only depend on libraries added
# above it (stagecap_add_library enforces this), so the data path reads top to
# bottom: core -> body -> io -> eval (scores poses) -> acquisition -> detection
# -> segmentation -> tracking -> calibration -> sim (renders boards for
# calibration) -> pipeline.
add_subdirectory(core)
add_subdirectory(body)
add_subdirectory(io)
add_subdirectory(eval)
add_subdirectory(acquisition)
add_subdirectory(detection)
add_subdirectory(segmentation)
add_subdirectory(tracking)
add_subdirectory(calibration)
add_subdirectory(sim)
add_subdirectory(pipeline)
