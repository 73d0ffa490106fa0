stagecap_scenario: 1
name: typo
cameras:
  count: 2
  ring: {radius_m: 3.0, hieght_m: 1.6}
motion: {bvh: /usr/share/assimp/models/BVH/01_01.bvh}
