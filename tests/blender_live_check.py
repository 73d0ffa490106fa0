"""Runs the stagecap live add-on inside Blender's main loop and checks it.

    xvfb-run -a blender --factory-startup --python tests/blender_live_check.py -- \
        ENDPOINT RESULT.json SECONDS [--record]

Registers the add-on (tools/blender/stagecap_live.py), connects to ENDPOINT
and lets Blender's own event loop run its timer. A second timer, every
0.25 s: evaluates the armature (view_layer.update) and compares every pose
bone's head with the joint positions of the frame the add-on last applied
(world, m), and samples how many frames have been applied, so that frames
arriving while the loop runs are seen. After SECONDS, or as soon as a file
RESULT.json.stop exists (the shell test's signal), it writes RESULT.json and
quits Blender. The shell test (blender_live_e2e.sh) judges the numbers.
"""
import json
import os
import sys
import time

import bpy
from mathutils import Vector

argv = sys.argv[sys.argv.index("--") + 1:]
endpoint, result_path, seconds = argv[0], argv[1], float(argv[2])
record = "--record" in argv
here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(here, "..", "tools", "blender"))
import stagecap_live  # noqa: E402

# The window's editors become text editors: under Xvfb every redraw of a 3D
# view is software OpenGL (about half a second here), which would make the
# event loop, not the add-on, the bottleneck. The armature is evaluated
# (depsgraph) the same without a 3D view drawing it.
for window in bpy.context.window_manager.windows:
    for area in window.screen.areas:
        area.type = "TEXT_EDITOR"
stagecap_live.register()
link = stagecap_live.connect(endpoint, record=record)
t0 = time.monotonic()
result = {"samples": [], "checked_frames": 0, "max_head_error_m": 0.0, "worst_bone": "",
          "armatures": []}
last_checked = [None]


def check():
    now = time.monotonic() - t0
    L = stagecap_live.LINK
    result["samples"].append([round(now, 3), L.frames_applied])
    f = L.last_frame
    if f is not None and L.obj is not None and f is not last_checked[0]:
        bpy.context.view_layer.update()
        M = L.obj.matrix_world
        for k, j in enumerate(L.header.joints):
            pb = L.obj.pose.bones.get(j.name)
            p = f.joints[k].position
            e = ((M @ pb.head) - Vector((p.x, p.y, p.z))).length
            if e > result["max_head_error_m"]:
                result["max_head_error_m"], result["worst_bone"] = e, j.name
        result["checked_frames"] += 1
        last_checked[0] = f
        name = L.obj.name
        if name not in [a["name"] for a in result["armatures"]]:
            result["armatures"].append({"name": name, "bones": len(L.obj.data.bones)})
    if now < seconds and not os.path.exists(result_path + ".stop"):
        return 0.25
    result.update({"frames_received": L.frames_received, "frames_applied": L.frames_applied,
                   "before_header": L.before_header, "searching": L.searching,
                   "malformed": L.malformed, "rebuilds": L.rebuilds, "restarts": L.restarts,
                   "messages": L.messages, "background": bpy.app.background})
    if record and L.obj is not None and L.obj.animation_data and L.obj.animation_data.action:
        act = L.obj.animation_data.action
        result["action"] = {"name": act.name, "fcurves": len(act.fcurves),
                            "keyframes": max((len(c.keyframe_points) for c in act.fcurves),
                                             default=0)}
    with open(result_path, "w") as out:
        json.dump(result, out, indent=1)
    stagecap_live.disconnect()
    bpy.ops.wm.quit_blender()
    return None


bpy.app.timers.register(check, first_interval=0.25)
