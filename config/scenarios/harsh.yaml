# Harsh: sudden switches, strong colour casts, cluttered room, noise, noisier detections.
stagecap_scenario: 1
name: harsh
description: Lights switch abruptly between a cold blue cast, darkness with a red spot, and an overexposed warm flood; cluttered walls; strong sensor noise; noisy detections.
frames: 300
seed: 3
cameras:
  count: 4
  ring: {radius_m: 3.4, height_m: 1.5, look_at: [0.0, 0.0, 0.95], start_angle_deg: 10}
  width: 640
  height: 480
  fps: 30
  hfov_deg: 64
  distortion: [-0.12, 0.03, 0.0005, -0.0005, 0.0]
  gain_spread: 0.2
  white_balance_spread: 0.1
  timestamp_jitter_ms: 1.5
actor: {file: default}
motion:
  bvh: /usr/share/assimp/models/BVH/01_01.bvh
  joint_map: auto
  start_s: 2.0
  center: true
lighting:
  ambient: [0.10, 0.14, 0.30]
  lights:
    - {type: directional, direction: [-0.3, 0.5, -1.0], color: [0.4, 0.6, 1.0], intensity: 0.9}
    - {type: spot, position: [0.0, 3.0, 3.0], direction: [0.0, -0.7, -0.7], color: [1.0, 0.1, 0.05], intensity: 0.0,
       spot_inner_deg: 10, spot_outer_deg: 18}
    - {type: point, position: [1.5, -2.0, 2.5], color: [1.0, 0.75, 0.4], intensity: 0.0, range_m: 5.0}
  keyframes:
    - {t: 0.0, ambient: [0.10, 0.14, 0.30], lights: [{intensity: 0.9}, {intensity: 0.0}, {intensity: 0.0}]}
    - {t: 3.0, switch: true, ambient: [0.02, 0.02, 0.02], lights: [{intensity: 0.0}, {intensity: 3.0}, {intensity: 0.0}]}
    - {t: 6.0, switch: true, ambient: [0.45, 0.35, 0.25], lights: [{intensity: 0.0}, {intensity: 0.0}, {intensity: 2.5}]}
    - {t: 8.0, switch: true, ambient: [0.10, 0.14, 0.30], lights: [{intensity: 0.9}, {intensity: 1.5}, {intensity: 0.0}]}
  flicker: {frequency_hz: 120, depth: 0.35, light: 0}
room:
  size_m: [8.0, 8.0, 3.0]
  floor: {pattern: clutter, color: [0.35, 0.30, 0.25], tile_m: 0.4}
  walls: {pattern: clutter, color: [0.50, 0.45, 0.40]}
distractors:
  - {type: bystander, path: {center: [-2.6, 2.2, 0.0]}, start_s: 12.0, colors: "shirt=#b03020,trousers=#202a60"}
  - {type: box, size_m: [0.5, 0.5, 1.1], surface: {pattern: clutter, color: [0.6, 0.3, 0.2]},
     path: {center: [2.2, -2.0, 0.0], radius_m: 0.8, period_s: 5.0}}
  - {type: box, size_m: [0.3, 0.6, 1.6], surface: {pattern: plain, color: [0.7, 0.15, 0.1]},
     path: {center: [-2.0, -2.5, 0.0], radius_m: 0.6, period_s: 7.0, phase_deg: 90}}
motion_blur: {samples: 3, shutter: 0.6}
noise: {read_sigma_dn: 4.0, shot_gain: 0.08}
detections: {sigma_px: 4.0, outlier_prob: 0.05, swap_prob: 0.03, miss_prob: 0.05, occluded_sigma_scale: 2.5}
