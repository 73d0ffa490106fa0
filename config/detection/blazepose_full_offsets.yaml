# Detector joint offsets (stagecap detect-offsets): where the detector's 2D points
# sit relative to stagecap's joints, in each joint's frame, metres
# (libs/tracking/detector_offsets.h). Use: stagecap track --detection-offsets FILE.
detector: "blazepose full (@mediapipe/pose 0.5.1675469404)"
source: "simulated harsh session (150 frames, stagecap simulate --scenario harsh) + stagecap detect --model full; stagecap detect-offsets"
offsets:
  pelvis: [-0.0000, 0.0018, -0.0208]
  spine: [0.0052, 0.0216, 0.0512]
  chest: [0.0065, -0.0123, 0.0210]
  neck: [0.0105, -0.0139, -0.0164]
  head: [0.0020, 0.0191, 0.0651]
  l_shoulder: [-0.0266, 0.0079, -0.0125]
  l_elbow: [-0.0434, 0.0293, 0.0122]
  l_wrist: [-0.0131, 0.0121, 0.0075]
  r_shoulder: [0.0215, -0.0072, -0.0088]
  r_elbow: [0.0255, 0.0312, 0.0049]
  r_wrist: [0.0155, 0.0059, 0.0099]
  l_hip: [-0.0092, 0.0214, 0.0360]
  l_knee: [-0.0012, -0.0487, 0.0335]
  l_ankle: [0.0136, 0.0158, 0.0478]
  l_toe: [-0.0009, -0.0036, 0.0107]
  r_hip: [0.0021, 0.0043, 0.0359]
  r_knee: [-0.0058, -0.0454, 0.0323]
  r_ankle: [0.0094, 0.0300, 0.0479]
  r_toe: [0.0005, 0.0144, 0.0112]
