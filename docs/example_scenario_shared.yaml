# A richer variant using the developer data in ../shared/data (not bundled):
# the MakeHuman actor in its casual suit, CMU 131_01 (3dsMax joint names),
# an HDR panorama and a photo on the walls.
#   build/bin/stagecap simulate --scenario docs/example_scenario_shared.yaml --out /tmp/mh_session --preview
stagecap_scenario: 1
name: makehuman_walk
frames: 150
seed: 4
cameras:
  count: 4
  ring: {radius_m: 3.6, height_m: 1.7, look_at: [0.0, 0.0, 0.9], start_angle_deg: 20}
  width: 640
  height: 480
  fps: 30
  hfov_deg: 62
  distortion: [-0.08, 0.01, 0.0, 0.0, 0.0]
actor: {makehuman: ../shared/data/actor/makehuman, colors: "shirt=#3a6ea5,trousers=#2b2b2b"}
motion: {bvh: ../shared/data/motion/cmu/131_01.bvh, joint_map: 3dsmax, start_s: 1.0}
lighting:
  ambient: [0.25, 0.25, 0.25]
  lights:
    - {type: directional, direction: [-0.3, 0.5, -1.0], color: [1.0, 0.95, 0.9], intensity: 0.8}
room:
  floor: {pattern: image, image: ../shared/data/backgrounds/skimage_cc0_pd/gravel.png}
  walls: {pattern: image, image: ../shared/data/backgrounds/blender_hdri_cc0/interior.exr}
noise: {read_sigma_dn: 1.5, shot_gain: 0.03}
