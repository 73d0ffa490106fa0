"""stagecap live: drives a Blender armature from a stagecap skeleton stream.

The live counterpart of the BVH that `stagecap sub --bvh` writes. Install it
as an add-on (Edit > Preferences > Add-ons > Install..., this file), then in
the 3D view's sidebar (N), tab "stagecap": the endpoint of stagecapd's
stream (publish.endpoint, e.g. tcp://127.0.0.1:5555), optionally an actor
(topic), Connect. Needs python3-zmq and python3-protobuf, which Debian's
Blender (on the system Python) imports, and the stream's .proto (found next
to this file's folder when installed, share/stagecap/proto, or given in
STAGECAP_PROTO); its bindings are generated with protoc at first connect.

What it does:
- creates (or reuses) an armature object named after the actor from the
  stream header: one bone per joint, heads at the rest skeleton's joints
  (the header's rest offsets; stagecap's world frame is Blender's: z up,
  right-handed, metres), and rebuilds it when the header's skeleton changes
  (and says so);
- every 1/60 s (bpy.app.timers, on Blender's main thread) it drains the
  socket without blocking and poses the armature with the newest frame:
  pose rotation = B^T L B for a bone whose rest matrix is B and whose
  streamed local rotation is L (stagecap's joint frames are the world axes
  at rest), the root's location from the streamed pelvis;
- optionally records every received frame into an action (keyframes at
  scene frame = stream frame - first frame + 1);
- survives stagecapd restarts: ZeroMQ reconnects by itself, and a header
  with a new stream start is read again (a changed skeleton rebuilds the
  armature). Frames that arrive before any header are counted and skipped.

Everything the UI shows is also on `stagecap_live.LINK` (frames applied,
last frame, messages), which the tests read.
"""
import importlib
import os
import subprocess
import sys
import tempfile
import time

import bpy
from mathutils import Matrix, Quaternion, Vector

bl_info = {
    "name": "stagecap live",
    "author": "stagecap developers",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "View3D > Sidebar > stagecap",
    "description": "Drive an armature live from a stagecap skeleton stream (ZeroMQ)",
    "category": "Animation",
}

PROTOCOL_VERSION = 1
TICK_S = 1.0 / 60


def find_proto():
    here = os.path.dirname(os.path.abspath(__file__))
    candidates = [os.environ.get("STAGECAP_PROTO", ""),
                  os.path.join(here, "..", "proto", "stagecap.proto"),        # share/stagecap
                  os.path.join(here, "..", "..", "proto", "stagecap.proto"),  # source tree
                  "/usr/share/stagecap/proto/stagecap.proto"]
    for c in candidates:
        if c and os.path.isfile(c):
            return os.path.abspath(c)
    raise RuntimeError("stagecap live: stagecap.proto not found (set STAGECAP_PROTO); looked in "
                       + ", ".join(c for c in candidates if c))


_PB = None


def bindings():
    """The stream's Python bindings, generated once per Blender session."""
    global _PB
    if _PB is None:
        proto = find_proto()
        out = tempfile.mkdtemp(prefix="stagecap_pb_")
        subprocess.run(["protoc", f"--proto_path={os.path.dirname(proto)}",
                        f"--python_out={out}", proto], check=True)
        sys.path.insert(0, out)
        _PB = importlib.import_module("stagecap_pb2")
    return _PB


def skeleton_key(header):
    return tuple((j.name, j.parent, round(j.rest_offset.x, 6), round(j.rest_offset.y, 6),
                  round(j.rest_offset.z, 6)) for j in header.joints)


def build_armature(header, name):
    """An armature object for the header's skeleton (replacing one of that name)."""
    old = bpy.data.objects.get(name)
    if old is not None:
        data = old.data
        bpy.data.objects.remove(old, do_unlink=True)
        if isinstance(data, bpy.types.Armature) and data.users == 0:
            bpy.data.armatures.remove(data)
    arm = bpy.data.armatures.new(name)
    obj = bpy.data.objects.new(name, arm)
    bpy.context.scene.collection.objects.link(obj)
    heads, children = [], {}
    for k, j in enumerate(header.joints):
        off = Vector((j.rest_offset.x, j.rest_offset.y, j.rest_offset.z))
        heads.append(off if j.parent < 0 else heads[j.parent] + off)
        children.setdefault(j.parent, []).append(k)
    # Edit bones need the object active in edit mode.
    view_layer = bpy.context.view_layer
    view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    bones = []
    for k, j in enumerate(header.joints):
        b = arm.edit_bones.new(j.name)
        kids = children.get(k, [])
        tail = None
        if len(kids) == 1 and (heads[kids[0]] - heads[k]).length > 1e-3:
            tail = heads[kids[0]]
        if tail is None:  # several children or a leaf: along its own offset, or up
            own = heads[k] - (heads[j.parent] if j.parent >= 0 else Vector((0, 0, 0)))
            d = own.normalized() if own.length > 1e-3 and j.parent >= 0 else Vector((0, 0, 1))
            tail = heads[k] + 0.05 * d
        b.head, b.tail = heads[k], tail
        if j.parent >= 0:
            b.parent = bones[j.parent]
            b.use_connect = False
        bones.append(b)
    bpy.ops.object.mode_set(mode="OBJECT")
    for pb in obj.pose.bones:
        pb.rotation_mode = "QUATERNION"
    return obj


class Link:
    """One subscription; poll() runs on Blender's main thread (the timer)."""

    def __init__(self, endpoint, topic="", armature_name="", record=False):
        import zmq
        self.pb = bindings()
        self.endpoint, self.topic = endpoint, topic
        self.armature_name, self.record = armature_name, record
        self.ctx = zmq.Context.instance()
        self.sock = self.ctx.socket(zmq.SUB)
        self.sock.setsockopt(zmq.RCVHWM, 1000)
        self.sock.setsockopt(zmq.SUBSCRIBE, topic.encode())
        self.sock.connect(endpoint)
        self.zmq = zmq
        self.header = None
        self.key = None
        self.stream_start = None
        self.obj = None
        self.rest = {}  # bone name -> (B 3x3, rest head)
        self.frames_received = self.frames_applied = self.before_header = 0
        self.searching = self.malformed = self.rebuilds = self.restarts = 0
        self.first_frame = None
        self.last_frame = None  # the SkeletonFrame last applied
        self.last_receive = time.monotonic()
        self.messages = []
        self.action = None

    def say(self, text):
        self.messages.append(text)
        print("stagecap live:", text, flush=True)

    def close(self):
        self.sock.close(0)

    def use_header(self, h):
        if h.protocol_version != PROTOCOL_VERSION:
            if self.header is None or self.header.protocol_version != h.protocol_version:
                self.say(f"{self.endpoint} speaks stream protocol version {h.protocol_version}; "
                         f"this add-on reads version {PROTOCOL_VERSION}: frames skipped")
            self.header = h
            return
        if self.stream_start is not None and h.stream_start_host_ns != self.stream_start:
            self.restarts += 1
            self.say(f"the stream restarted ({h.source}): header read again")
        self.stream_start = h.stream_start_host_ns
        self.header = h
        key = skeleton_key(h)
        if key == self.key and self.obj is not None and self.obj.name in bpy.data.objects:
            return
        name = self.armature_name or f"stagecap_{h.actor}"
        reuse = bpy.data.objects.get(name)
        if self.key is None and reuse is not None and self._matches(reuse, h):
            self.obj = reuse
            self.say(f"reusing armature '{name}' ({len(h.joints)} joints)")
        else:
            if self.key is not None:
                self.rebuilds += 1
                self.say(f"the stream's skeleton changed: armature '{name}' rebuilt")
            self.obj = build_armature(h, name)
            if self.key is None:
                self.say(f"armature '{name}' from the stream header ({len(h.joints)} joints)")
        self.key = key
        self.rest = {b.name: (b.matrix_local.to_3x3(), b.head_local.copy())
                     for b in self.obj.data.bones}
        for pb in self.obj.pose.bones:
            pb.rotation_mode = "QUATERNION"

    @staticmethod
    def _matches(obj, h):
        if obj.type != "ARMATURE" or len(obj.data.bones) != len(h.joints):
            return False
        heads = []
        for j in h.joints:
            off = Vector((j.rest_offset.x, j.rest_offset.y, j.rest_offset.z))
            heads.append(off if j.parent < 0 else heads[j.parent] + off)
        for j, head in zip(h.joints, heads):
            b = obj.data.bones.get(j.name)
            if b is None or (b.head_local - head).length > 1e-4:
                return False
        return True

    def apply(self, f):
        h = self.header
        bones = self.obj.pose.bones
        for k, j in enumerate(h.joints):
            pb = bones.get(j.name)
            if pb is None:
                continue
            s = f.joints[k]
            B, head = self.rest[j.name]
            q = s.local_rotation
            L = Quaternion((q.w, q.x, q.y, q.z)).to_matrix()
            pb.rotation_quaternion = (B.transposed() @ L @ B).to_quaternion()
            if j.parent < 0:
                p = Vector((s.position.x, s.position.y, s.position.z))
                pb.location = B.transposed() @ (p - head)
        if self.record:
            if self.first_frame is None:
                self.first_frame = f.frame
                self.obj.animation_data_create()
            at = f.frame - self.first_frame + 1
            for k, j in enumerate(h.joints):
                pb = bones.get(j.name)
                if pb is None:
                    continue
                pb.keyframe_insert("rotation_quaternion", frame=at)
                if j.parent < 0:
                    pb.keyframe_insert("location", frame=at)
            if self.obj.animation_data and self.obj.animation_data.action:
                self.action = self.obj.animation_data.action
        self.frames_applied += 1
        self.last_frame = f

    def poll(self, max_messages=500):
        """Drains what arrived; applies the newest frame (every frame when recording)."""
        newest = None
        for _ in range(max_messages):
            try:
                parts = self.sock.recv_multipart(flags=self.zmq.NOBLOCK)
            except self.zmq.Again:
                break
            self.last_receive = time.monotonic()
            m = self.pb.StreamMessage()
            try:
                if len(parts) != 2:
                    raise ValueError("not [topic, message]")
                m.ParseFromString(parts[1])
            except Exception:
                self.malformed += 1
                continue
            if m.HasField("header"):
                self.use_header(m.header)
                continue
            if not m.HasField("frame"):
                continue
            f = m.frame
            self.frames_received += 1
            if self.header is None or self.header.protocol_version != PROTOCOL_VERSION \
                    or self.obj is None:
                self.before_header += 1
                continue
            if len(f.joints) == 0:
                self.searching += 1
                continue
            if len(f.joints) != len(self.header.joints):
                self.malformed += 1
                continue
            if self.record:
                self.apply(f)
            newest = f
        if newest is not None and not self.record:
            self.apply(newest)
        return newest is not None


LINK = None


def tick():
    """The timer: one poll per call, never blocking Blender's UI."""
    if LINK is None:
        return None
    try:
        LINK.poll()
    except Exception as e:  # keep the UI alive; say it once per kind
        text = f"error: {e}"
        if not LINK.messages or LINK.messages[-1] != text:
            LINK.say(text)
    return TICK_S


def connect(endpoint, topic="", armature_name="", record=False):
    global LINK
    disconnect()
    LINK = Link(endpoint, topic, armature_name, record)
    LINK.say(f"connected to {endpoint}" + (f" (actor {topic})" if topic else ""))
    if not bpy.app.timers.is_registered(tick):
        bpy.app.timers.register(tick, first_interval=0.0, persistent=True)
    return LINK


def disconnect():
    global LINK
    if LINK is not None:
        LINK.close()
        LINK = None
    if bpy.app.timers.is_registered(tick):
        bpy.app.timers.unregister(tick)


class STAGECAP_OT_connect(bpy.types.Operator):
    bl_idname = "stagecap.connect"
    bl_label = "Connect"
    bl_description = "Subscribe to the stagecap stream and drive the armature"

    def execute(self, context):
        s = context.scene
        try:
            connect(s.stagecap_endpoint, s.stagecap_topic, s.stagecap_armature, s.stagecap_record)
        except Exception as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        return {"FINISHED"}


class STAGECAP_OT_disconnect(bpy.types.Operator):
    bl_idname = "stagecap.disconnect"
    bl_label = "Disconnect"

    def execute(self, context):
        disconnect()
        return {"FINISHED"}


class STAGECAP_PT_live(bpy.types.Panel):
    bl_label = "stagecap live"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "stagecap"

    def draw(self, context):
        s, col = context.scene, self.layout.column()
        col.prop(s, "stagecap_endpoint")
        col.prop(s, "stagecap_topic")
        col.prop(s, "stagecap_armature")
        col.prop(s, "stagecap_record")
        if LINK is None:
            col.operator("stagecap.connect")
            return
        col.operator("stagecap.disconnect")
        col.label(text=f"frames {LINK.frames_applied} applied, {LINK.frames_received} received")
        if LINK.last_frame is not None:
            col.label(text=f"stream frame {LINK.last_frame.frame}")
        if LINK.messages:
            col.label(text=LINK.messages[-1])


_CLASSES = (STAGECAP_OT_connect, STAGECAP_OT_disconnect, STAGECAP_PT_live)


def register():
    T = bpy.types.Scene
    T.stagecap_endpoint = bpy.props.StringProperty(name="Endpoint", default="tcp://127.0.0.1:5555")
    T.stagecap_topic = bpy.props.StringProperty(name="Actor", default="",
                                                description="Topic; empty: every actor")
    T.stagecap_armature = bpy.props.StringProperty(
        name="Armature", default="", description="Object name; empty: stagecap_<actor>")
    T.stagecap_record = bpy.props.BoolProperty(
        name="Record to action", default=False, description="Keyframe every received frame")
    for c in _CLASSES:
        bpy.utils.register_class(c)


def unregister():
    disconnect()
    for c in reversed(_CLASSES):
        bpy.utils.unregister_class(c)
    for p in ("stagecap_endpoint", "stagecap_topic", "stagecap_armature", "stagecap_record"):
        delattr(bpy.types.Scene, p)


if __name__ == "__main__":
    register()
