# The default skeleton is config/actor/skeleton.yaml, compiled in so that
# installs need no config directory.
file(READ ${PROJECT_SOURCE_DIR}/config/actor/skeleton.yaml STAGECAP_SKELETON_YAML)
configure_file(default_skeleton_yaml.h.in ${PROJECT_BINARY_DIR}/libs/body/default_skeleton_yaml.h @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/config/actor/skeleton.yaml)

stagecap_add_library(NAME body
  SRCS actor.cc body_mesh.cc bvh.cc makehuman.cc materials.cc mesh.cc render.cc retarget.cc skeleton.cc skeleton_bvh.cc skinning.cc sog.cc
  DEPS core
  LINK yaml-cpp opencv_core opencv_imgproc
  PRIVATE_LINK nlohmann_json::nlohmann_json)

stagecap_add_test(NAME body_skeleton SRCS skeleton_test.cc DEPS body)
stagecap_add_test(NAME body_bvh SRCS bvh_test.cc retarget_test.cc skeleton_bvh_test.cc DEPS body)
stagecap_add_test(NAME body_model SRCS body_model_test.cc DEPS body)
stagecap_add_test(NAME body_makehuman SRCS makehuman_test.cc DEPS body)
