pelvis: Hips
l_hip: [LeftUpLeg, LeftHip]
l_knee: LeftLeg
l_ankle: LeftFoot
