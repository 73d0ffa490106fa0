"""Imports a BVH with Blender's own importer (run headless) and checks it.

    blender -b --factory-startup -P tests/blender_bvh_check.py -- FILE JOINTS FRAMES

JOINTS: expected bone count (the skeleton's joints; End Sites are not bones),
FRAMES: expected frame count; "file" for either takes what the BVH declares. Prints "blender bvh: OK ..." and exits 0, or
exits 1 with the mismatch.
"""
import builtins
import sys

import bpy

# Debian 12's Blender 3.4 runs on Python 3.11, which removed the 'U' file
# mode that its BVH importer still passes to open() (import_bvh.py line 101:
# "ValueError: invalid mode: 'rU'"). Drop the 'U' for the importer's call;
# the import itself is Blender's own code.
_open = builtins.open


def _open_without_u(file, mode="r", *args, **kwargs):
    if isinstance(mode, str) and "U" in mode:
        mode = mode.replace("U", "") or "r"
    return _open(file, mode, *args, **kwargs)


builtins.open = _open_without_u

argv = sys.argv[sys.argv.index("--") + 1:]
path = argv[0]
# "file": the counts the BVH itself declares (ROOT/JOINT lines, "Frames:").
with _open(path) as f:
    text = f.read().split("\n")
file_joints = sum(1 for l in text if l.strip().split(" ")[0] in ("ROOT", "JOINT"))
file_frames = next(int(l.split()[1]) for l in text if l.startswith("Frames:"))
joints = file_joints if argv[1] == "file" else int(argv[1])
frames = file_frames if argv[2] == "file" else int(argv[2])
for obj in list(bpy.data.objects):
    bpy.data.objects.remove(obj, do_unlink=True)
bpy.ops.import_anim.bvh(filepath=path, update_scene_fps=True, update_scene_duration=True)
arms = [o for o in bpy.data.objects if o.type == "ARMATURE"]
ok = True
if len(arms) != 1:
    print(f"blender bvh: expected one armature, got {len(arms)}")
    sys.exit(1)
arm = arms[0]
bones = len(arm.data.bones)
action = arm.animation_data.action if arm.animation_data else None
first, last = (action.frame_range if action else (0, -1))
n = int(round(last - first)) + 1
scene = bpy.context.scene
print(f"blender bvh: {bones} bones, action frames {first:.0f}..{last:.0f} ({n}), "
      f"scene {scene.frame_start}..{scene.frame_end} at {scene.render.fps} fps")
if bones != joints:
    print(f"blender bvh: FAIL: {bones} bones, expected {joints}")
    ok = False
if n != frames:
    print(f"blender bvh: FAIL: {n} frames, expected {frames}")
    ok = False
if ok:
    print("blender bvh: OK")
sys.exit(0 if ok else 1)
