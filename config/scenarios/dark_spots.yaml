# A dark stage lit only by moving coloured spots, with fast arm motion (a
# boxer's punches, hands at up to 7 m/s): the case where colour alone and
# detections alone lose a limb (issue 23). The spots sweep across the actor,
# so a limb passes from light into near darkness within a few frames.
stagecap_scenario: 1
name: dark_spots
description: Dark stage lit by three moving coloured spots; a boxer's fast punches (Debian's Boxing_Toes.bvh); detections with 4 px noise, 5 % outliers and 3 % left/right swaps.
frames: 300
seed: 5
cameras:
  count: 4
  ring: {radius_m: 3.6, height_m: 1.7, look_at: [0.0, 0.0, 0.95], start_angle_deg: 15}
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
  bvh: /usr/share/assimp/models/BVH/Boxing_Toes.bvh
  joint_map: auto
  start_s: 3.0
  center: true
lighting:
  ambient: [0.015, 0.015, 0.02]
  lights:
    - {type: spot, position: [2.5, 1.5, 3.0], direction: [-0.7, -0.4, -0.9], color: [1.0, 0.15, 0.1], intensity: 3.0,
       spot_inner_deg: 10, spot_outer_deg: 20}
    - {type: spot, position: [-2.5, 1.5, 3.0], direction: [0.7, -0.4, -0.9], color: [0.1, 0.3, 1.0], intensity: 3.0,
       spot_inner_deg: 10, spot_outer_deg: 20}
    - {type: spot, position: [0.0, -2.8, 3.0], direction: [0.0, 0.8, -0.9], color: [0.2, 1.0, 0.3], intensity: 2.5,
       spot_inner_deg: 8, spot_outer_deg: 16}
  keyframes:
    - {t: 0.0, lights: [{direction: [-0.7, -0.4, -0.9]}, {direction: [0.7, -0.4, -0.9]}, {direction: [0.0, 0.8, -0.9]}]}
    - {t: 1.5, lights: [{direction: [-0.9, 0.1, -0.9], color: [1.0, 0.6, 0.1]}, {direction: [0.5, -0.8, -0.9]},
                        {direction: [0.4, 0.8, -0.9]}]}
    - {t: 3.0, lights: [{direction: [-0.5, -0.7, -0.9]}, {direction: [0.9, 0.1, -0.9], color: [0.8, 0.1, 1.0]},
                        {direction: [-0.4, 0.8, -0.9], intensity: 0.5}]}
    - {t: 4.5, lights: [{direction: [-0.7, -0.4, -0.9], color: [1.0, 0.15, 0.1]}, {direction: [0.6, -0.5, -0.9]},
                        {direction: [0.0, 0.8, -0.9], intensity: 2.5}]}
    - {t: 6.0, lights: [{direction: [-1.0, 0.2, -0.9], intensity: 0.8}, {direction: [0.7, -0.4, -0.9], color: [0.1, 0.3, 1.0]},
                        {direction: [0.5, 0.9, -0.9]}]}
    - {t: 7.5, lights: [{direction: [-0.6, -0.6, -0.9], intensity: 3.0}, {direction: [0.9, 0.2, -0.9]},
                        {direction: [-0.3, 0.8, -0.9], color: [1.0, 1.0, 0.3]}]}
    - {t: 9.0, lights: [{direction: [-0.8, -0.2, -0.9]}, {direction: [0.6, -0.6, -0.9]}, {direction: [0.2, 0.8, -0.9]}]}
room:
  size_m: [9.0, 9.0, 3.2]
  floor: {pattern: tiles, color: [0.30, 0.28, 0.26], tile_m: 0.6}
  walls: {pattern: clutter, color: [0.40, 0.40, 0.42]}
motion_blur: {samples: 3, shutter: 0.5}
noise: {read_sigma_dn: 3.0, shot_gain: 0.06}
detections: {sigma_px: 4.0, outlier_prob: 0.05, swap_prob: 0.03, miss_prob: 0.03}
