# Forward jumps and turns on the spot played at twice their speed (the
# actor turns at up to 500 deg/s, hands and feet at 5-6 m/s), seen by six
# cameras under a coloured sweep with hard switches (issue 23).
stagecap_scenario: 1
name: fast_turns
description: CMU 01_01's forward jumps and turns at twice the speed (turns up to 500 deg/s), six cameras, coloured sweep with hard light switches; detections with 3 px noise.
frames: 300
seed: 7
cameras:
  count: 6
  ring: {radius_m: 3.8, height_m: 1.8, look_at: [0.0, 0.0, 0.95], start_angle_deg: 0}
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
  bvh: /usr/share/assimp/models/BVH/01_01.bvh
  joint_map: auto
  start_s: 7.0
  speed: 2.0
  center: true
lighting:
  ambient: [0.06, 0.05, 0.08]
  lights:
    - {type: directional, direction: [-0.3, 0.5, -1.0], color: [1.0, 0.3, 0.2], intensity: 1.2}
    - {type: spot, position: [2.5, 2.5, 3.0], direction: [-0.6, -0.6, -0.8], color: [0.2, 0.4, 1.0], intensity: 2.0,
       spot_inner_deg: 14, spot_outer_deg: 26}
    - {type: point, position: [-2.5, -1.0, 2.8], color: [1.0, 0.95, 0.85], intensity: 0.5, range_m: 4.0}
  keyframes:
    - {t: 0.0, lights: [{color: [1.0, 0.3, 0.2]}, {position: [2.5, 2.5, 3.0]}]}
    - {t: 2.5, lights: [{color: [0.2, 1.0, 0.3]}, {position: [-2.5, 2.5, 3.0]}]}
    - {t: 4.0, switch: true, ambient: [0.01, 0.01, 0.015], lights: [{intensity: 0.3}, {intensity: 3.0}, {intensity: 0.0}]}
    - {t: 6.0, switch: true, ambient: [0.25, 0.20, 0.15], lights: [{color: [0.2, 0.3, 1.0], intensity: 1.2}, {intensity: 0.5}, {intensity: 1.5}]}
    - {t: 8.0, lights: [{color: [1.0, 0.8, 0.2]}, {position: [2.5, -2.5, 3.0]}]}
    - {t: 8.5, switch: true, ambient: [0.06, 0.05, 0.08], lights: [{intensity: 1.2}, {intensity: 2.0}, {intensity: 0.5}]}
room:
  size_m: [9.0, 9.0, 3.2]
  floor: {pattern: tiles, color: [0.30, 0.28, 0.26], tile_m: 0.6}
  walls: {pattern: clutter, color: [0.40, 0.40, 0.42]}
motion_blur: {samples: 3, shutter: 0.5}
noise: {read_sigma_dn: 2.0, shot_gain: 0.04}
detections: {sigma_px: 3.0, outlier_prob: 0.03, swap_prob: 0.02, miss_prob: 0.03}
