# Test scenario (libs/sim/simulator_test.cc): short, small, with a light switch at 0.5 s.
stagecap_scenario: 1
name: test_switch
frames: 30
seed: 5
cameras:
  count: 3
  ring: {radius_m: 3.6, height_m: 1.7, look_at: [0.0, 0.0, 0.95], start_angle_deg: 30}
  width: 320
  height: 240
  fps: 30
  hfov_deg: 62
  distortion: [-0.08, 0.01, 0.0, 0.0, 0.0]
  gain_spread: 0.1
  timestamp_jitter_ms: 1.0
motion: {bvh: /usr/share/assimp/models/BVH/01_01.bvh, start_s: 2.0}
lighting:
  ambient: [0.2, 0.2, 0.2]
  lights:
    - {type: directional, direction: [-0.3, 0.5, -1.0], color: [1.0, 0.9, 0.8], intensity: 0.9}
  keyframes:
    - {t: 0.0, ambient: [0.2, 0.2, 0.2], lights: [{color: [1.0, 0.9, 0.8]}]}
    - {t: 0.5, switch: true, ambient: [0.02, 0.02, 0.1], lights: [{color: [0.1, 0.2, 1.0]}]}
room: {walls: {pattern: clutter}}
noise: {read_sigma_dn: 2.0, shot_gain: 0.05}
detections: {sigma_px: 2.0, outlier_prob: 0.0, swap_prob: 0.0, miss_prob: 0.0}
