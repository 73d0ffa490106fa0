# End-to-end tests of the command-line tools. Unit tests live next to the
# code they test (libs/*/*_test.cc).
set(STAGECAP_BIN $<TARGET_FILE:stagecap>)
set(SHARED ${STAGECAP_SHARED_DATA_DIR})

add_subdirectory(fuzz)

add_test(NAME "cli: version" COMMAND stagecap version)
set_tests_properties("cli: version" PROPERTIES PASS_REGULAR_EXPRESSION "stagecap [0-9]+\\.[0-9]+\\.[0-9]+")

add_test(NAME "cli: demo self-check" COMMAND stagecap demo --frames 10 --out ${PROJECT_BINARY_DIR}/test_tmp/demo)
set_tests_properties("cli: demo self-check" PROPERTIES PASS_REGULAR_EXPRESSION "self-check: PASSED")

add_test(NAME "cli: usage error exits 2"
  COMMAND ${CMAKE_COMMAND} -DCMD=$<TARGET_FILE:stagecap>\;calib-check\;--bogus -DEXPECT_CODE=2
          -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)

# Bad calibration files: one clear error naming file, camera and field; exit 1.
foreach(case missing_field bad_matrix wrong_type)
  add_test(NAME "cli: calib-check rejects ${case}"
    COMMAND ${CMAKE_COMMAND}
      -DCMD=$<TARGET_FILE:stagecap>\;calib-check\;--calib\;${CMAKE_CURRENT_SOURCE_DIR}/data/bad_calib_${case}.toml
      -DEXPECT_CODE=1 -DEXPECT_STDERR_FILE=${CMAKE_CURRENT_SOURCE_DIR}/data/bad_calib_${case}.expect
      -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
endforeach()

# Real data: Pose2Sim's markers vs OpenPose keypoints (skipped without ../shared).
set(P2S ${SHARED}/real/pose2sim_single)
add_test(NAME "cli: calib-check on Pose2Sim"
  COMMAND ${CMAKE_COMMAND}
    -DCMD=$<TARGET_FILE:stagecap>\;calib-check\;--calib\;${P2S}/calibration/Calib_qualisys.toml\;--points\;${P2S}/pose2sim_3d/S00_P00_T01_BalancingTrial_0-100.trc\;--keypoints\;${P2S}/openpose_2d_associated
    -DREQUIRE_PATH=${P2S} -DEXPECT_CODE=0 "-DEXPECT_STDOUT=points [(]z, x, y[)]"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
set_tests_properties("cli: calib-check on Pose2Sim" PROPERTIES SKIP_REGULAR_EXPRESSION "SKIPPED:")

# Shared fixture: the simulator's test session, rendered once for the sim tests.
add_test(NAME "fixture: simulate the test session"
  COMMAND ${CMAKE_COMMAND}
    -DCMD=$<TARGET_FILE:stagecap>\;simulate\;--scenario\;${CMAKE_CURRENT_SOURCE_DIR}/data/sim_test_switch.yaml\;--out\;${PROJECT_BINARY_DIR}/test_fixtures/sim_switch\;--preview
    -DREQUIRE_PATH=/usr/share/assimp/models/BVH/01_01.bvh -DEXPECT_CODE=0
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
set_tests_properties("fixture: simulate the test session" PROPERTIES FIXTURES_SETUP sim_session)
add_test(NAME "fixture: clean the test session"
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${PROJECT_BINARY_DIR}/test_fixtures/sim_switch)
set_tests_properties("fixture: clean the test session" PROPERTIES FIXTURES_SETUP sim_session_clean)
set_tests_properties("fixture: simulate the test session" PROPERTIES FIXTURES_REQUIRED sim_session_clean)

# A real file other tools accept: Debian's Boxing_Toes.bvh has one frame row
# more than it declares; it is read with a warning, simulated and rendered.
add_test(NAME "cli: simulate Debian's Boxing_Toes.bvh"
  COMMAND ${CMAKE_COMMAND}
    -DCMD=$<TARGET_FILE:stagecap>\;simulate\;--scenario\;${CMAKE_CURRENT_SOURCE_DIR}/data/sim_boxing_toes.yaml\;--out\;${PROJECT_BINARY_DIR}/test_tmp/sim_boxing_toes\;--preview
    -DREQUIRE_PATH=/usr/share/assimp/models/BVH/Boxing_Toes.bvh -DEXPECT_CODE=0
    -DEXPECT_STDERR_FILE=${CMAKE_CURRENT_SOURCE_DIR}/data/sim_boxing_toes.expect
    "-DEXPECT_STDOUT=wrote .*sim_boxing_toes: 10 frames x 3 cameras"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
set_tests_properties("cli: simulate Debian's Boxing_Toes.bvh" PROPERTIES SKIP_REGULAR_EXPRESSION "SKIPPED:")

# Bad scenario input: unknown keys are rejected with their path, exit code 1.
add_test(NAME "cli: simulate rejects an unknown scenario key"
  COMMAND ${CMAKE_COMMAND}
    -DCMD=$<TARGET_FILE:stagecap>\;simulate\;--scenario\;${CMAKE_CURRENT_SOURCE_DIR}/data/bad_scenario_typo.yaml\;--out\;${PROJECT_BINARY_DIR}/test_tmp/bad_scenario
    -DEXPECT_CODE=1 -DEXPECT_STDERR_FILE=${CMAKE_CURRENT_SOURCE_DIR}/data/bad_scenario_typo.expect
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)

# stagecap detect: a bad model stops the command at start-up, naming the file.
add_test(NAME "cli: detection rejects a missing model"
  COMMAND ${CMAKE_COMMAND}
    -DCMD=$<TARGET_FILE:stagecap>\;detect\;--session\;${PROJECT_BINARY_DIR}/test_tmp/none\;--out\;${PROJECT_BINARY_DIR}/test_tmp/detect_bad\;--model-dir\;${PROJECT_BINARY_DIR}/test_tmp/no_models
    -DEXPECT_CODE=1 -DEXPECT_STDERR_FILE=${CMAKE_CURRENT_SOURCE_DIR}/data/detect_missing_model.expect
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
add_test(NAME "cli: detection rejects a corrupt model"
  COMMAND ${CMAKE_COMMAND}
    -DCMD=$<TARGET_FILE:stagecap>\;detect\;--session\;${PROJECT_BINARY_DIR}/test_tmp/none\;--out\;${PROJECT_BINARY_DIR}/test_tmp/detect_bad\;--landmark-model\;${CMAKE_CURRENT_SOURCE_DIR}/data/not_a_model.txt
    -DEXPECT_CODE=1 -DEXPECT_STDERR_FILE=${CMAKE_CURRENT_SOURCE_DIR}/data/detect_corrupt_model.expect
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
# BlazePose on the simulated test session (skipped when the models could not be fetched).
add_test(NAME "cli: detection on the simulated session"
  COMMAND ${CMAKE_COMMAND}
    -DCMD=$<TARGET_FILE:stagecap>\;detect\;--session\;${PROJECT_BINARY_DIR}/test_fixtures/sim_switch\;--out\;${PROJECT_BINARY_DIR}/test_tmp/detect_sim\;--model\;lite\;--frames\;5
    -DREQUIRE_PATH=${STAGECAP_MODEL_DIR}/pose_landmark_lite.onnx -DEXPECT_CODE=0
    "-DEXPECT_STDOUT=person found in [0-9]+/[0-9]+.*l_wrist"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
set_tests_properties("cli: detection on the simulated session" PROPERTIES
  FIXTURES_REQUIRED sim_session SKIP_REGULAR_EXPRESSION "SKIPPED:")
# Cameras: listing, checking a studio config, recording with a bad camera.
add_test(NAME "cli: cameras --fake lists the Fake camera"
  COMMAND ${CMAKE_COMMAND} -DCMD=$<TARGET_FILE:stagecap>\;cameras\;--fake -DEXPECT_CODE=0
    "-DEXPECT_STDOUT=aravis +Fake_1" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
add_test(NAME "cli: cameras --config names the camera that fails"
  COMMAND ${CMAKE_COMMAND}
    -DCMD=$<TARGET_FILE:stagecap>\;cameras\;--fake\;--config\;${CMAKE_CURRENT_SOURCE_DIR}/data/studio_bad_camera.yaml
    -DEXPECT_CODE=1 "-DEXPECT_STDOUT=cam_01 +ok.*cam_02 +FAILED +camera 'cam_02'"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
add_test(NAME "cli: record goes on without the camera that fails"
  COMMAND ${CMAKE_COMMAND}
    -DCMD=$<TARGET_FILE:stagecap>\;record\;--config\;${CMAKE_CURRENT_SOURCE_DIR}/data/studio_bad_camera.yaml\;--out\;${PROJECT_BINARY_DIR}/test_tmp/record_bad_camera\;--duration\;1
    -DEXPECT_CODE=0 -DEXPECT_STDERR_FILE=${CMAKE_CURRENT_SOURCE_DIR}/data/studio_bad_camera.expect
    "-DEXPECT_STDOUT=recorded 30 framesets.*cam_01 +30 +0 +0 +0 +0.*cam_02 +30 +30"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)

# A session without ground truth (real footage): track, segment, calibrate,
# export-bvh and detect (where the models are) work on it; eval says why not.
add_test(NAME "cli: every session command on a session without ground truth"
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/no_ground_truth_e2e.sh ${PROJECT_BINARY_DIR}/bin
    ${PROJECT_BINARY_DIR}/test_fixtures/sim_switch ${PROJECT_BINARY_DIR}/test_tmp/no_ground_truth
    ${STAGECAP_MODEL_DIR})
set_tests_properties("cli: every session command on a session without ground truth"
  PROPERTIES LABELS e2e FIXTURES_REQUIRED sim_session PASS_REGULAR_EXPRESSION "PASSED" TIMEOUT 600)

# The capture service end to end: a simulated session replayed through
# stagecapd, received by `stagecap sub` and the Python subscriber, evaluated
# against ground truth and against offline `stagecap track` (same table).
add_test(NAME "service: replay through stagecapd streams what offline track computes"
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/service_e2e.sh ${PROJECT_BINARY_DIR}/bin
    ${PROJECT_BINARY_DIR}/test_fixtures/sim_switch ${PROJECT_BINARY_DIR}/test_tmp/service_e2e
    ${PROJECT_SOURCE_DIR} full 25655)
set_tests_properties("service: replay through stagecapd streams what offline track computes"
  PROPERTIES LABELS e2e FIXTURES_REQUIRED sim_session FIXTURES_SETUP service_stream
  PASS_REGULAR_EXPRESSION "service e2e: PASSED" TIMEOUT 600)

# VMC output: stagecapd's publish.vmc and the `stagecap vmc` bridge, decoded
# by liblo's oscdump (liblo-tools, a test tool), every bone of every frame
# checked against the stream; unknown hosts, bad ports, a broken stream.
add_test(NAME "service: VMC output decoded by oscdump reproduces the stream's bones"
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/vmc_e2e.sh ${PROJECT_BINARY_DIR}/bin
    ${PROJECT_BINARY_DIR}/test_fixtures/sim_switch ${PROJECT_BINARY_DIR}/test_tmp/vmc_e2e
    ${PROJECT_SOURCE_DIR} 27655)
set_tests_properties("service: VMC output decoded by oscdump reproduces the stream's bones"
  PROPERTIES LABELS e2e FIXTURES_REQUIRED sim_session PASS_REGULAR_EXPRESSION "vmc e2e: PASSED"
  SKIP_REGULAR_EXPRESSION "SKIPPED:" TIMEOUT 300)

# The Blender live add-on in Blender's event loop (a window on Xvfb), driven
# by stagecapd: bone heads vs the stream, frames arriving while the loop
# runs, a stagecapd restart with another skeleton, record-to-action.
add_test(NAME "service: the Blender live add-on drives an armature from stagecapd"
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/blender_live_e2e.sh ${PROJECT_BINARY_DIR}/bin
    ${PROJECT_BINARY_DIR}/test_fixtures/sim_switch ${PROJECT_BINARY_DIR}/test_tmp/blender_live
    ${PROJECT_SOURCE_DIR} 27755)
set_tests_properties("service: the Blender live add-on drives an armature from stagecapd"
  PROPERTIES LABELS e2e FIXTURES_REQUIRED sim_session
  PASS_REGULAR_EXPRESSION "blender live e2e: PASSED" SKIP_REGULAR_EXPRESSION "SKIPPED:"
  TIMEOUT 300)

# The web monitor in headless Chromium (chromium, chromium-driver,
# python3-selenium: test tools): images that change, the neck equal to the
# stream's, no console errors, the Record button's session opens; writes
# test_tmp/monitor_browser/monitor.png.
add_test(NAME "service: the web monitor works in a real browser"
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/monitor_browser_e2e.sh ${PROJECT_BINARY_DIR}/bin
    ${PROJECT_BINARY_DIR}/test_fixtures/sim_switch ${PROJECT_BINARY_DIR}/test_tmp/monitor_browser
    ${PROJECT_SOURCE_DIR} 28055)
set_tests_properties("service: the web monitor works in a real browser"
  PROPERTIES LABELS e2e FIXTURES_REQUIRED sim_session
  PASS_REGULAR_EXPRESSION "monitor browser e2e: PASSED" SKIP_REGULAR_EXPRESSION "SKIPPED:"
  TIMEOUT 300)

# Installed stagecap (cmake/stagecap_install.cmake), run from a temporary
# prefix and from the extracted Debian package with the build and source
# trees hidden (a mount namespace): version, simulate + track + eval,
# stagecapd on the shipped example config, the Python subscriber, BlazePose
# from the installed models; the .deb's listing, control files and lintian.
add_test(NAME "install: cmake --install into a temporary prefix runs without the build tree"
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install_e2e.sh prefix ${PROJECT_BINARY_DIR}
    ${PROJECT_SOURCE_DIR} 26055)
add_test(NAME "install: the Debian package (lintian, extracted) runs without the build tree"
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install_e2e.sh deb ${PROJECT_BINARY_DIR}
    ${PROJECT_SOURCE_DIR} 26155)
set_tests_properties("install: cmake --install into a temporary prefix runs without the build tree"
  PROPERTIES LABELS e2e PASS_REGULAR_EXPRESSION "install e2e [(]prefix[)]: PASSED"
  SKIP_REGULAR_EXPRESSION "SKIPPED:" TIMEOUT 600)
set_tests_properties("install: the Debian package (lintian, extracted) runs without the build tree"
  PROPERTIES LABELS e2e PASS_REGULAR_EXPRESSION "install e2e [(]deb[)]: PASSED"
  SKIP_REGULAR_EXPRESSION "SKIPPED:" TIMEOUT 900)

# The BVH that `stagecap sub --bvh` wrote, imported by Blender's own importer
# (headless): one bone per joint, one frame per message.
find_program(STAGECAP_BLENDER blender)
if(STAGECAP_BLENDER)
  add_test(NAME "service: BVH from stagecap sub imports into Blender"
    COMMAND ${STAGECAP_BLENDER} -b --factory-startup -P ${CMAKE_CURRENT_SOURCE_DIR}/blender_bvh_check.py
      -- ${PROJECT_BINARY_DIR}/test_tmp/service_e2e/streamed.bvh file 30)
  set_tests_properties("service: BVH from stagecap sub imports into Blender" PROPERTIES
    LABELS e2e FIXTURES_REQUIRED service_stream PASS_REGULAR_EXPRESSION "blender bvh: OK")
else()
  add_test(NAME "service: BVH from stagecap sub imports into Blender"
    COMMAND ${CMAKE_COMMAND} -E echo "SKIPPED: blender is not installed (scripts/setup.sh --with-test-tools)")
  set_tests_properties("service: BVH from stagecap sub imports into Blender" PROPERTIES
    SKIP_REGULAR_EXPRESSION "SKIPPED:")
endif()

# stagecapd's start-up errors: a bad config names the file and key, exit 1.
add_test(NAME "service: stagecapd rejects a bad config"
  COMMAND ${CMAKE_COMMAND}
    -DCMD=$<TARGET_FILE:stagecapd>\;--config\;${CMAKE_CURRENT_SOURCE_DIR}/data/daemon_bad_key.yaml
    -DEXPECT_CODE=1 -DEXPECT_STDERR_FILE=${CMAKE_CURRENT_SOURCE_DIR}/data/daemon_bad_key.expect
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
add_test(NAME "service: stagecapd usage error exits 2"
  COMMAND ${CMAKE_COMMAND} -DCMD=$<TARGET_FILE:stagecapd>\;--bogus -DEXPECT_CODE=2
          -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)

# export-bvh: a pose file (here the ground truth) -> skeleton fit -> BVH. With
# the actor's skeleton the fit reproduces the joints (sub-mm RMS).
add_test(NAME "cli: export-bvh fits the actor's skeleton to a pose file"
  COMMAND ${CMAKE_COMMAND}
    -DCMD=$<TARGET_FILE:stagecap>\;export-bvh\;--poses\;${PROJECT_BINARY_DIR}/test_fixtures/sim_switch/gt/joints3d.jsonl\;--actor\;${PROJECT_BINARY_DIR}/test_fixtures/sim_switch/actor/actor.yaml\;--out\;${PROJECT_BINARY_DIR}/test_tmp/export_gt.bvh
    -DEXPECT_CODE=0 "-DEXPECT_STDOUT=export-bvh: 30 frames, 26 joints, skeleton fit median RMS 0\\.[0-9] mm"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
set_tests_properties("cli: export-bvh fits the actor's skeleton to a pose file" PROPERTIES
  FIXTURES_REQUIRED sim_session FIXTURES_SETUP exported_bvh)
if(STAGECAP_BLENDER)
  add_test(NAME "cli: BVH from export-bvh imports into Blender"
    COMMAND ${STAGECAP_BLENDER} -b --factory-startup -P ${CMAKE_CURRENT_SOURCE_DIR}/blender_bvh_check.py
      -- ${PROJECT_BINARY_DIR}/test_tmp/export_gt.bvh file 30)
  set_tests_properties("cli: BVH from export-bvh imports into Blender" PROPERTIES
    FIXTURES_REQUIRED exported_bvh PASS_REGULAR_EXPRESSION "blender bvh: OK")
endif()

# Detections from another process over ZeroMQ (a studio's own detector):
# stagecapd tracks with them exactly as offline tracking with the same
# detections from the session.
add_test(NAME "service: external detections over ZeroMQ drive the tracker"
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/external_detections_e2e.sh ${PROJECT_BINARY_DIR}/bin
    ${PROJECT_BINARY_DIR}/test_fixtures/sim_switch ${PROJECT_BINARY_DIR}/test_tmp/external_e2e
    ${PROJECT_SOURCE_DIR} 25755)
set_tests_properties("service: external detections over ZeroMQ drive the tracker"
  PROPERTIES LABELS e2e FIXTURES_REQUIRED sim_session
  PASS_REGULAR_EXPRESSION "external detections e2e: PASSED" TIMEOUT 600)

# SIGTERM: the daemon finishes what is in flight and exits 0.
add_test(NAME "service: stagecapd stops cleanly on SIGTERM"
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/daemon_signal.sh ${PROJECT_BINARY_DIR}/bin
    ${PROJECT_BINARY_DIR}/test_tmp/daemon_signal 25855)
set_tests_properties("service: stagecapd stops cleanly on SIGTERM" PROPERTIES
  LABELS integration PASS_REGULAR_EXPRESSION "daemon signal: PASSED")

# stagecap calibrate (docs/calibration.md). Rendered ChArUco views from a ring of
# known cameras, then the board extrinsics must recover them in the floor
# board's world frame (no alignment).
set(CALIB_BOARDS ${PROJECT_BINARY_DIR}/test_fixtures/calib_boards)
add_test(NAME "fixture: calibrate simulate-board"
  COMMAND stagecap calibrate simulate-board --out ${CALIB_BOARDS} --board-type charuco --cols 7
          --rows 5 --square 0.16 --frames 9 --ring-height 3.0)
set_tests_properties("fixture: calibrate simulate-board" PROPERTIES FIXTURES_SETUP calib_boards)
add_test(NAME "cli: calibrate extrinsics --method board recovers the rendered cameras"
  COMMAND ${CMAKE_COMMAND}
    -DCMD=$<TARGET_FILE:stagecap>\;calibrate\;extrinsics\;--method\;board\;--intrinsics\;${CALIB_BOARDS}/truth.toml\;--board-type\;charuco\;--cols\;7\;--rows\;5\;--square\;0.16\;--images\;${CALIB_BOARDS}/cam_01\;--images\;${CALIB_BOARDS}/cam_02\;--images\;${CALIB_BOARDS}/cam_03\;--images\;${CALIB_BOARDS}/cam_04\;--reference-frame\;0\;--out\;${CALIB_BOARDS}/board.toml\;--png\;${CALIB_BOARDS}/board.png\;--truth\;${CALIB_BOARDS}/truth.toml\;--truth-no-align\;--max-center-cm\;1.0\;--max-rotation-deg\;0.2
    -DEXPECT_CODE=0 "-DEXPECT_STDOUT=within tolerance"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
set_tests_properties("cli: calibrate extrinsics --method board recovers the rendered cameras"
  PROPERTIES FIXTURES_REQUIRED calib_boards)
# Bad input: a folder whose images show no board of the given kind: each is
# listed with the reason and the command fails with the counts.
add_test(NAME "cli: calibrate intrinsics without a usable view is a clear error"
  COMMAND ${CMAKE_COMMAND}
    -DCMD=$<TARGET_FILE:stagecap>\;calibrate\;intrinsics\;--images\;${CALIB_BOARDS}/cam_01
    -DEXPECT_CODE=1 -DEXPECT_STDERR_FILE=${CMAKE_CURRENT_SOURCE_DIR}/data/calibrate_no_board.expect
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
set_tests_properties("cli: calibrate intrinsics without a usable view is a clear error"
  PROPERTIES FIXTURES_REQUIRED calib_boards)
# Person calibration on the simulator's small test session (3 cameras, 30
# frames at 320x240: loose tolerance; the accuracy claim is the unit test's).
add_test(NAME "cli: calibrate extrinsics --method person on the simulated session"
  COMMAND ${CMAKE_COMMAND}
    -DCMD=$<TARGET_FILE:stagecap>\;calibrate\;extrinsics\;--method\;person\;--session\;${PROJECT_BINARY_DIR}/test_fixtures/sim_switch\;--height\;1.6\;--out\;${PROJECT_BINARY_DIR}/test_tmp/calib_person.toml\;--truth\;${PROJECT_BINARY_DIR}/test_fixtures/sim_switch/calibration.toml\;--max-center-cm\;6\;--max-rotation-deg\;2.5
    -DREQUIRE_PATH=/usr/share/assimp/models/BVH/01_01.bvh -DEXPECT_CODE=0 "-DEXPECT_STDOUT=within tolerance"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
set_tests_properties("cli: calibrate extrinsics --method person on the simulated session"
  PROPERTIES FIXTURES_REQUIRED sim_session SKIP_REGULAR_EXPRESSION "SKIPPED:")
# Real data (skipped without ../shared): intrinsics of the Pose2Sim cameras and
# the person calibration from their OpenPose keypoints vs the Qualisys one.
add_test(NAME "cli: calibrate intrinsics on the Pose2Sim images"
  COMMAND ${CMAKE_COMMAND}
    -DCMD=$<TARGET_FILE:stagecap>\;calibrate\;intrinsics\;--cols\;4\;--rows\;7\;--square\;0.06\;--images\;${P2S}/calibration/intrinsics/int_cam01_img\;--images\;${P2S}/calibration/intrinsics/int_cam02_img\;--out\;${PROJECT_BINARY_DIR}/test_tmp/p2s_intrinsics.toml
    -DREQUIRE_PATH=${P2S} -DEXPECT_CODE=0 "-DEXPECT_STDOUT=cam_02: 1088x1920  fx 167[0-9]"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
set_tests_properties("cli: calibrate intrinsics on the Pose2Sim images" PROPERTIES SKIP_REGULAR_EXPRESSION "SKIPPED:")
add_test(NAME "cli: calibrate extrinsics --method person on Pose2Sim keypoints"
  COMMAND ${CMAKE_COMMAND}
    -DCMD=$<TARGET_FILE:stagecap>\;calibrate\;extrinsics\;--method\;person\;--intrinsics\;${P2S}/calibration/Calib_qualisys.toml\;--keypoints\;${P2S}/openpose_2d_associated\;--out\;${PROJECT_BINARY_DIR}/test_tmp/p2s_person.toml\;--truth\;${P2S}/calibration/Calib_qualisys.toml\;--max-center-cm\;6\;--max-rotation-deg\;1.5
    -DREQUIRE_PATH=${P2S} -DEXPECT_CODE=0 "-DEXPECT_STDOUT=within tolerance"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
set_tests_properties("cli: calibrate extrinsics --method person on Pose2Sim keypoints" PROPERTIES SKIP_REGULAR_EXPRESSION "SKIPPED:")
add_test(NAME "cli: calibrate board prints the default board"
  COMMAND stagecap calibrate board)
set_tests_properties("cli: calibrate board prints the default board" PROPERTIES
  PASS_REGULAR_EXPRESSION "type: chessboard.*cols: 9.*rows: 6.*square_m: 0.025")
add_test(NAME "cli: calibrate report reprojects the rendered boards with the true cameras"
  COMMAND ${CMAKE_COMMAND}
    -DCMD=$<TARGET_FILE:stagecap>\;calibrate\;report\;--calib\;${CALIB_BOARDS}/truth.toml\;--board-type\;charuco\;--cols\;7\;--rows\;5\;--square\;0.16\;--images\;${CALIB_BOARDS}/cam_01\;--images\;${CALIB_BOARDS}/cam_02\;--images\;${CALIB_BOARDS}/cam_03\;--images\;${CALIB_BOARDS}/cam_04\;--png\;${CALIB_BOARDS}/report.png
    -DEXPECT_CODE=0 "-DEXPECT_STDOUT=overall median 0\\.[01][0-9] px"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
set_tests_properties("cli: calibrate report reprojects the rendered boards with the true cameras"
  PROPERTIES FIXTURES_REQUIRED calib_boards)

# Sanitizer builds: every TIMEOUT above times STAGECAP_TEST_TIMEOUT_SCALE.
stagecap_scale_test_timeouts()

# Scale-out on loopback: 2 capture nodes + a fusion node against single-process
# (the same poses), a capture node killed and restarted, bad node configs.
add_test(NAME "service: scale-out over capture nodes and a fusion node"
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scaleout_e2e.sh ${PROJECT_BINARY_DIR}/bin
    ${PROJECT_BINARY_DIR}/test_tmp/scaleout 28110)
set_tests_properties("service: scale-out over capture nodes and a fusion node"
  PROPERTIES LABELS e2e PASS_REGULAR_EXPRESSION "scaleout e2e: PASSED" TIMEOUT 300)
