# stage_lights with a weak detector: for stretches of a second or more the
# detector loses the arms (or the legs) in three of the four views, as a real
# detector does with motion blur, unusual clothing or a prop in front. Here
# the 2D detections cannot carry the fit alone; this is where the material
# segmentation has to hold the limbs (the seed's BT+Det vs full comparison).
stagecap_scenario: 1
name: detector_dropout
description: stage_lights (coloured moving lights, clutter) with long stretches where the detector loses the arms or the legs in three of four views.
frames: 300
seed: 2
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
  bvh: /usr/share/assimp/models/BVH/01_01.bvh
  joint_map: auto
  start_s: 2.0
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
    - {t: 3.3, lights: [{color: [0.1, 1.0, 0.2]}, {position: [-2.5, 2.5, 3.0]}]}
    - {t: 6.6, lights: [{color: [0.1, 0.2, 1.0]}, {position: [-2.5, -2.5, 3.0]}]}
    - {t: 10.0, lights: [{color: [1.0, 0.8, 0.3]}, {position: [2.5, -2.5, 3.0]}]}
  flicker: {frequency_hz: 100, depth: 0.25, light: 2}
room:
  size_m: [9.0, 9.0, 3.2]
  floor: {pattern: tiles, color: [0.30, 0.28, 0.26], tile_m: 0.6}
  walls: {pattern: clutter, color: [0.40, 0.40, 0.42]}
distractors:
  - {type: box, size_m: [0.6, 0.6, 0.9], surface: {pattern: clutter, color: [0.5, 0.5, 0.5]},
     path: {center: [2.4, 2.4, 0.0], radius_m: 0.5, period_s: 6.0}}
noise: {read_sigma_dn: 1.5, shot_gain: 0.03}
detections:
  sigma_px: 4.0
  outlier_prob: 0.04
  swap_prob: 0.02
  miss_prob: 0.05
  dropouts:
    - {cameras: [0, 1, 2], joints: [l_elbow, l_wrist, r_elbow, r_wrist], from_s: 1.0, to_s: 2.5}
    - {cameras: [1, 2, 3], joints: [l_knee, l_ankle, l_toe, r_knee, r_ankle, r_toe], from_s: 3.5, to_s: 4.5}
    - {cameras: [0, 2, 3], joints: [l_elbow, l_wrist, r_elbow, r_wrist], from_s: 5.5, to_s: 7.0}
    - {cameras: [0, 1, 3], joints: [l_elbow, l_wrist, l_knee, l_ankle, l_toe], from_s: 8.0, to_s: 9.5}
