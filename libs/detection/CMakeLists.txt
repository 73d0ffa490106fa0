# 2D joint detectors (BlazePose on OpenCV DNN, recorded detections, external
# detections over ZeroMQ).
#
# The BlazePose models are not in the repository: the detection_models target
# fetches @mediapipe/pose with npm (checksum in tools/models/mediapipe_pose.lock)
# and converts it to ONNX into ${STAGECAP_MODEL_DIR} once. Without network the
# step prints "SKIPPED:" and the tests that need the models skip.
option(STAGECAP_FETCH_MODELS "Fetch and convert the BlazePose models at build time" ON)
set(STAGECAP_MODEL_DIR "${PROJECT_BINARY_DIR}/models/mediapipe_pose" CACHE PATH
  "Converted BlazePose ONNX models (default for --model-dir)")

# XNNPACK (Debian's libxnnpack-dev, BSD) runs the BlazePose landmark net
# about 3x faster than OpenCV's DNN module on these CPUs; libonnx-dev (MIT)
# reads the converted ONNX files for it (xnnpack_net.h).
find_package(ONNX REQUIRED)
find_library(XNNPACK_LIBRARY NAMES XNNPACK REQUIRED)
find_library(PTHREADPOOL_LIBRARY NAMES pthreadpool REQUIRED)
stagecap_add_library(NAME detection
  SRCS joint_detector.cc blazepose.cc file_detector.cc overlay.cc external_detector.cc schedule.cc
    xnnpack_net.cc
  DEPS core io
  LINK opencv_dnn opencv_imgproc
  PRIVATE_LINK fmt::fmt cppzmq nlohmann_json::nlohmann_json onnx_proto ${XNNPACK_LIBRARY}
    ${PTHREADPOOL_LIBRARY})
target_compile_definitions(stagecap_detection PRIVATE
  STAGECAP_DEFAULT_MODEL_DIR="${STAGECAP_MODEL_DIR}")

if(STAGECAP_FETCH_MODELS)
  set(models_dir ${PROJECT_SOURCE_DIR}/tools/models)
  add_custom_command(OUTPUT ${STAGECAP_MODEL_DIR}/stamp
    COMMAND bash ${models_dir}/fetch_models.sh ${STAGECAP_MODEL_DIR}
    DEPENDS ${models_dir}/fetch_models.sh ${models_dir}/mediapipe_pose.lock
            ${models_dir}/tflite_reader.py ${models_dir}/tflite_to_onnx.py
            ${models_dir}/tflite_reference.py ${models_dir}/make_reference.py
    COMMENT "BlazePose models: npm pack, verify, convert to ONNX"
    VERBATIM)
  add_custom_target(detection_models ALL DEPENDS ${STAGECAP_MODEL_DIR}/stamp)
endif()

stagecap_add_test(NAME detection
  SRCS blazepose_test.cc file_detector_test.cc onnx_reference_test.cc external_detector_test.cc
    schedule_test.cc xnnpack_net_test.cc
  DEPS detection
  LINK opencv_imgcodecs opencv_videoio cppzmq)
if(TARGET test_detection)
  target_compile_definitions(test_detection PRIVATE
    STAGECAP_MODEL_DIR_FOR_TESTS="${STAGECAP_MODEL_DIR}")
endif()

# The TFLite tooling's unit tests (reference interpreter ops, densify, reader).
if(STAGECAP_BUILD_TESTS)
  add_test(NAME "detection: tflite tools (python unittest)"
    COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tools/models/test_tflite_tools.py)
  set_tests_properties("detection: tflite tools (python unittest)" PROPERTIES
    ENVIRONMENT PYTHONDONTWRITEBYTECODE=1 LABELS unit)
endif()
