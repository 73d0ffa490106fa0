# Kicks (CMU 131_01: front and side kicks, feet at up to 7.7 m/s) under the
# stage_lights rig. The clip is developer data (../shared/data/motion/cmu,
# not a Debian package), so this scenario is not built in: run it from the
# repository root, `stagecap simulate --scenario docs/scenarios/kicks_131.yaml`.
stagecap_scenario: 1
name: kicks_131
description: CMU 131_01's kicks (feet at up to 7.7 m/s) under coloured moving lights; detections with 4 px noise, 4 % outliers, 2 % left/right swaps.
frames: 240
seed: 9
cameras:
  count: 4
  ring: {radius_m: 3.6, height_m: 1.7, look_at: [0.0, 0.0, 0.95], start_angle_deg: 30}
  width: 640
  height: 480
  fps: 30
  hfov_deg: 62
  distortion: [-0.08, 0.01, 0.0, 0.0, 0.0]
  gain_spread: 0.08
  white_balance_spread: 0.04
  timestamp_jitter_ms: 0.5
actor: {file: default}
motion:
  bvh: ../shared/data/motion/cmu/131_01.bvh
  joint_map: auto
  start_s: 0.0
  center: true
lighting:
  ambient: [0.05, 0.05, 0.07]
  lights:
    - {type: directional, direction: [-0.3, 0.5, -1.0], color: [1.0, 0.2, 0.15], intensity: 1.4}
    - {type: spot, position: [2.5, 2.5, 3.0], direction: [-0.6, -0.6, -0.8], color: [0.9, 0.2, 1.0], intensity: 2.0,
       spot_inner_deg: 12, spot_outer_deg: 22}
    - {type: point, position: [-2.5, -1.0, 2.8], color: [1.0, 0.95, 0.85], intensity: 0.6, range_m: 4.0}
  keyframes:
    - {t: 0.0, lights: [{color: [1.0, 0.2, 0.15]}, {position: [2.5, 2.5, 3.0]}]}
    - {t: 2.7, lights: [{color: [0.1, 1.0, 0.2]}, {position: [-2.5, 2.5, 3.0]}]}
    - {t: 5.4, lights: [{color: [0.1, 0.2, 1.0]}, {position: [-2.5, -2.5, 3.0]}]}
    - {t: 8.0, lights: [{color: [1.0, 0.8, 0.3]}, {position: [2.5, -2.5, 3.0]}]}
  flicker: {frequency_hz: 100, depth: 0.25, light: 2}
room:
  size_m: [9.0, 9.0, 3.2]
  floor: {pattern: tiles, color: [0.30, 0.28, 0.26], tile_m: 0.6}
  walls: {pattern: clutter, color: [0.40, 0.40, 0.42]}
motion_blur: {samples: 3, shutter: 0.5}
noise: {read_sigma_dn: 1.5, shot_gain: 0.03}
detections: {sigma_px: 4.0, outlier_prob: 0.04, swap_prob: 0.02, miss_prob: 0.03}
