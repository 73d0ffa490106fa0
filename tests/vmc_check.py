#!/usr/bin/python3
"""Checks oscdump's print-out of stagecap's VMC output against the stream.

    vmc_check.py DUMP STREAMED_JSONL FRAMES [OTHER_DUMP]

DUMP: `oscdump -L PORT` lines (TIMETAG PATH TYPES ARGS...). A frame is one
bundle: /VMC/Ext/Root/Pos, /VMC/Ext/Bone/Pos per bone, /VMC/Ext/OK,
/VMC/Ext/T. STREAMED_JSONL: the canonical joints of the same stream
(`stagecap sub --jsonl`), matched to a VMC frame by its /VMC/Ext/T time.

Checks: FRAMES frames, each with the 22 Unity bones; every bone's local
position constant over the frames (the rest skeleton); the local rotations,
applied to that rest skeleton from Hips, give bone directions within 2 deg of
the streamed joints' (mirrored into Unity's frame: x, z, y); with
OTHER_DUMP, the same bone values frame for frame (daemon vs bridge).
"""
import json
import math
import sys

BONES = ["Hips", "Spine", "Chest", "UpperChest", "Neck", "Head",
         "LeftShoulder", "LeftUpperArm", "LeftLowerArm", "LeftHand",
         "RightShoulder", "RightUpperArm", "RightLowerArm", "RightHand",
         "LeftUpperLeg", "LeftLowerLeg", "LeftFoot", "LeftToes",
         "RightUpperLeg", "RightLowerLeg", "RightFoot", "RightToes"]
PARENT = {"Spine": "Hips", "Chest": "Spine", "UpperChest": "Chest", "Neck": "UpperChest",
          "Head": "Neck", "LeftShoulder": "UpperChest", "LeftUpperArm": "LeftShoulder",
          "LeftLowerArm": "LeftUpperArm", "LeftHand": "LeftLowerArm",
          "RightShoulder": "UpperChest", "RightUpperArm": "RightShoulder",
          "RightLowerArm": "RightUpperArm", "RightHand": "RightLowerArm",
          "LeftUpperLeg": "Hips", "LeftLowerLeg": "LeftUpperLeg", "LeftFoot": "LeftLowerLeg",
          "LeftToes": "LeftFoot", "RightUpperLeg": "Hips", "RightLowerLeg": "RightUpperLeg",
          "RightFoot": "RightLowerLeg", "RightToes": "RightFoot"}
# Bones whose head is a canonical joint of the pose file.
JOINT = {"Hips": "pelvis", "Spine": "spine", "Chest": "chest", "Neck": "neck", "Head": "head",
         "LeftUpperArm": "l_shoulder", "LeftLowerArm": "l_elbow", "LeftHand": "l_wrist",
         "RightUpperArm": "r_shoulder", "RightLowerArm": "r_elbow", "RightHand": "r_wrist",
         "LeftUpperLeg": "l_hip", "LeftLowerLeg": "l_knee", "LeftFoot": "l_ankle",
         "LeftToes": "l_toe", "RightUpperLeg": "r_hip", "RightLowerLeg": "r_knee",
         "RightFoot": "r_ankle", "RightToes": "r_toe"}


def fail(msg):
    print("FAIL:", msg)
    sys.exit(1)


def read_dump(path):
    frames, cur = [], None
    for line in open(path):
        parts = line.split()
        if len(parts) < 3 or not parts[1].startswith("/VMC/"):
            continue
        path_, args = parts[1], parts[3:]
        if path_ == "/VMC/Ext/Root/Pos":
            cur = {"bones": {}, "order": []}
        elif cur is None:
            continue
        elif path_ == "/VMC/Ext/Bone/Pos":
            name = args[0].strip('"')
            cur["bones"][name] = [float(a) for a in args[1:8]]
            cur["order"].append(name)
        elif path_ == "/VMC/Ext/OK":
            cur["ok"] = [int(a) for a in args]
        elif path_ == "/VMC/Ext/T":
            cur["t"] = float(args[0])
            frames.append(cur)
            cur = None
    return frames


def qmul(a, b):  # (x, y, z, w)
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)


def qrot(q, v):
    x, y, z, w = q
    p = qmul(qmul(q, (v[0], v[1], v[2], 0.0)), (-x, -y, -z, w))
    return p[:3]


def angle_deg(a, b):
    na, nb = math.sqrt(sum(x * x for x in a)), math.sqrt(sum(x * x for x in b))
    c = sum(x * y for x, y in zip(a, b)) / (na * nb)
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def main():
    dump, streamed, want = sys.argv[1], sys.argv[2], int(sys.argv[3])
    frames = read_dump(dump)
    if len(frames) != want:
        fail(f"{dump}: {len(frames)} VMC frames, expected {want}")
    for k, f in enumerate(frames):
        if f["order"] != BONES:
            fail(f"{dump}: frame {k}: bones {f['order']}")
        if f.get("ok") != [1, 3, 0, 1]:
            fail(f"{dump}: frame {k}: /VMC/Ext/OK {f.get('ok')}")
    rest = {b: frames[0]["bones"][b][:3] for b in BONES}
    for k, f in enumerate(frames):
        for b in BONES[1:]:
            if max(abs(x - y) for x, y in zip(f["bones"][b][:3], rest[b])) > 1e-5:
                fail(f"frame {k}: {b}'s local position moved: not a rest skeleton")
    poses = {}
    for line in open(streamed):
        p = json.loads(line)
        poses[round(p["timestamp_ns"] / 1e6)] = p["joints"]
    worst, checked = 0.0, 0
    for k, f in enumerate(frames):
        joints = poses.get(round(f["t"] * 1e3))
        if joints is None:
            fail(f"frame {k}: no streamed pose at t = {f['t']:.4f} s")
        rot = {}
        for b in BONES:
            q = tuple(f["bones"][b][3:7])
            rot[b] = q if b == "Hips" else qmul(rot[PARENT[b]], q)
        for b in BONES[1:]:
            a, p = JOINT.get(b), JOINT.get(PARENT[b])
            if a is None or p is None:
                continue
            d_vmc = qrot(rot[PARENT[b]], rest[b])
            w = [x - y for x, y in zip(joints[a], joints[p])]
            d_stream = (w[0], w[2], w[1])  # Unity from the studio's frame
            worst = max(worst, angle_deg(d_vmc, d_stream))
            checked += 1
    if worst > 2.0:
        fail(f"bone directions: worst {worst:.3f} deg (> 2)")
    print(f"vmc check: {len(frames)} frames x {len(BONES)} bones; {checked} bone directions, "
          f"worst {worst:.4f} deg from the stream")
    if len(sys.argv) > 4:
        other = read_dump(sys.argv[4])
        if len(other) != len(frames):
            fail(f"{sys.argv[4]}: {len(other)} frames, {dump}: {len(frames)}")
        for k, (f, g) in enumerate(zip(frames, other)):
            if f["bones"] != g["bones"] or f["t"] != g["t"]:
                fail(f"frame {k} differs between {dump} and {sys.argv[4]}")
        print(f"vmc check: {sys.argv[4]} carries the same bones frame for frame")
    print("vmc check: OK")


if __name__ == "__main__":
    main()
