# Constant white studio light: the easy case.
stagecap_scenario: 1
name: studio_constant
description: Four cameras on a ring, constant white key and fill lights, plain room.
frames: 300
seed: 1
cameras:
  count: 4
  ring: {radius_m: 3.6, height_m: 1.7, look_at: [0.0, 0.0, 0.95], start_angle_deg: 30}
  width: 640
  height: 480
  fps: 30
  hfov_deg: 62
  distortion: [-0.08, 0.01, 0.0, 0.0, 0.0]
  gain_spread: 0.05
  white_balance_spread: 0.02
  timestamp_jitter_ms: 0.5
actor: {file: default}
motion:
  bvh: /usr/share/assimp/models/BVH/01_01.bvh
  joint_map: auto
  start_s: 2.0
  center: true
lighting:
  ambient: [0.30, 0.30, 0.30]
  lights:
    - {type: directional, direction: [-0.3, 0.5, -1.0], color: [1.0, 1.0, 1.0], intensity: 0.8}
    - {type: directional, direction: [0.6, -0.4, -0.6], color: [1.0, 1.0, 1.0], intensity: 0.35}
room:
  size_m: [9.0, 9.0, 3.2]
  floor: {pattern: tiles, color: [0.45, 0.43, 0.40], tile_m: 0.6}
  walls: {pattern: plain, color: [0.55, 0.55, 0.57]}
noise: {read_sigma_dn: 1.0, shot_gain: 0.02}
detections: {sigma_px: 2.0, outlier_prob: 0.01, swap_prob: 0.005, miss_prob: 0.01}
