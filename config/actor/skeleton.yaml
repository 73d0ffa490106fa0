# stagecap default skeleton: joint hierarchy, rotation DOFs and joint limits.
#
# Compiled into stagecap (libs/body) as the default; `--skeleton FILE` style
# options load an edited copy. Frames: at rest every joint frame is aligned
# with the world: x = actor's right, y = forward (the actor faces +y),
# z = up, metres. "l_" is the actor's left (-x side).
#
# joints: parents before children. Each joint has
#   name    the 19 canonical joints of SPEC.md must exist; others are internal
#   parent  name of the parent joint (omitted for the root)
#   offset  rest position relative to the parent joint, metres (a 1.75 m actor
#           in T-pose); actors override these with their own bone lengths
#   dofs    rotation DOFs applied in the listed order, R = R1 R2 R3, each
#           [axis, min_deg, max_deg] with axis rx|ry|rz (about the joint's
#           x/y/z axis) or -rx|-ry|-rz; the root also has tx, ty, tz
#           (world translation, unlimited)
# Orders keep Euler singularities away from common poses: shoulders are
# elevation (ry), then forward/back swing (rz), then twist (rx), singular only
# with the arm straight forward/back; hips, spine and neck are singular only
# at a 90 degree sideways bend.
joints:
  - name: pelvis
    offset: [0.0, 0.0, 0.98]
    dofs: [tx, ty, tz, [rz, -720, 720], [rx, -90, 90], [ry, -90, 90]]
  - name: spine
    parent: pelvis
    offset: [0.0, -0.01, 0.11]
    dofs: [[rx, -50, 30], [ry, -30, 30], [rz, -35, 35]]
  - name: chest
    parent: spine
    offset: [0.0, 0.0, 0.20]
    dofs: [[rx, -40, 20], [ry, -25, 25], [rz, -30, 30]]
  - name: neck
    parent: chest
    offset: [0.0, 0.0, 0.21]
    dofs: [[rx, -60, 40], [ry, -40, 40], [rz, -70, 70]]
  - name: head
    parent: neck
    offset: [0.0, 0.01, 0.10]
    dofs: [[rx, -40, 40], [rz, -50, 50]]
  - name: head_top
    parent: head
    offset: [0.0, 0.0, 0.17]
  - name: l_clavicle
    parent: chest
    offset: [-0.03, 0.0, 0.16]
    dofs: [[ry, -20, 35], [rz, -25, 25]]
  - name: l_shoulder
    parent: l_clavicle
    offset: [-0.15, 0.0, 0.0]
    dofs: [[ry, -135, 110], [rz, -150, 60], [rx, -100, 100]]
  - name: l_elbow
    parent: l_shoulder
    offset: [-0.28, 0.0, 0.0]
    dofs: [[-rz, -5, 150]]
  - name: l_wrist
    parent: l_elbow
    offset: [-0.26, 0.0, 0.0]
    dofs: [[rx, -90, 90], [ry, -80, 80], [rz, -45, 45]]
  - name: l_hand
    parent: l_wrist
    offset: [-0.17, 0.0, 0.0]
  - name: r_clavicle
    parent: chest
    offset: [0.03, 0.0, 0.16]
    dofs: [[ry, -35, 20], [rz, -25, 25]]
  - name: r_shoulder
    parent: r_clavicle
    offset: [0.15, 0.0, 0.0]
    dofs: [[ry, -110, 135], [rz, -60, 150], [rx, -100, 100]]
  - name: r_elbow
    parent: r_shoulder
    offset: [0.28, 0.0, 0.0]
    dofs: [[rz, -5, 150]]
  - name: r_wrist
    parent: r_elbow
    offset: [0.26, 0.0, 0.0]
    dofs: [[rx, -90, 90], [ry, -80, 80], [rz, -45, 45]]
  - name: r_hand
    parent: r_wrist
    offset: [0.17, 0.0, 0.0]
  - name: l_hip
    parent: pelvis
    offset: [-0.09, 0.0, -0.06]
    dofs: [[rx, -45, 125], [ry, -30, 70], [rz, -50, 50]]
  - name: l_knee
    parent: l_hip
    offset: [0.0, 0.0, -0.42]
    dofs: [[-rx, -5, 155]]
  - name: l_ankle
    parent: l_knee
    offset: [0.0, 0.0, -0.41]
    dofs: [[rx, -55, 65], [ry, -50, 50]]
  - name: l_toe
    parent: l_ankle
    offset: [0.0, 0.14, -0.06]
    dofs: [[rx, -50, 70]]
  - name: l_toe_end
    parent: l_toe
    offset: [0.0, 0.06, 0.0]
  - name: r_hip
    parent: pelvis
    offset: [0.09, 0.0, -0.06]
    dofs: [[rx, -45, 125], [ry, -70, 30], [rz, -50, 50]]
  - name: r_knee
    parent: r_hip
    offset: [0.0, 0.0, -0.42]
    dofs: [[-rx, -5, 155]]
  - name: r_ankle
    parent: r_knee
    offset: [0.0, 0.0, -0.41]
    dofs: [[rx, -55, 65], [ry, -50, 50]]
  - name: r_toe
    parent: r_ankle
    offset: [0.0, 0.14, -0.06]
    dofs: [[rx, -50, 70]]
  - name: r_toe_end
    parent: r_toe
    offset: [0.0, 0.06, 0.0]
