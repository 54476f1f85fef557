"""facebake for Blender: bake muscle-driven shape keys onto a head mesh.

Select the head (one mesh, or its parts: skin, eyes, teeth, tongue) and click
"Bake with facebake" in the 3D view's sidebar (N), tab facebake. The add-on exports
the selection as glTF, runs `facebake bake` on it and puts the result onto the
selected objects as shape keys. Every clip becomes a muted NLA strip on its own track
and no action is left active, so the shape-key sliders work; the panel lists the
keys by set (muscles, AUs, expressions, ARKit, visemes) with a search box, and plays
a clip with one click. File > Import > facebake bake (.glb) gives a file made by
`facebake bake` the same treatment.

The facebake binary is the one set in the add-on's preferences, else `facebake` on
PATH. Install this add-on with `facebake blender-addon -o facebake_blender.zip`,
then Edit > Preferences > Add-ons > Install... and pick the zip.
"""

bl_info = {
    "name": "facebake",
    "author": "facebake",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "View3D > Sidebar > facebake; File > Import > facebake bake (.glb)",
    "description": "Muscle-driven facial shape keys and clips from the facebake command",
    "category": "Animation",
}

import base64
import json
import math
import os
import shlex
import shutil
import struct
import subprocess
import tempfile
import warnings

import bpy
from bpy.props import EnumProperty, StringProperty
from bpy_extras.io_utils import ImportHelper
from mathutils import Matrix, Quaternion, Vector, kdtree


# The sets of the panel, in order: (identifier, label, description).
SETS = [
    ("ALL", "All", "Every shape key"),
    ("muscles", "Muscles", "Unit muscle contractions and relaxations (M_), jaw in-betweens (JAW_)"),
    ("facs", "AUs", "FACS Action Units, left and right (AU..)"),
    ("expressions", "Expressions", "The six basic expressions (EXPR_)"),
    ("arkit", "ARKit", "Apple ARKit's 52 blendshapes"),
    ("visemes", "Visemes", "Oculus visemes (viseme_) and VRM presets"),
    ("other", "Other", "Keys facebake did not make"),
]
VRM_PRESETS = {"aa", "ih", "ou", "ee", "oh", "happy", "angry", "sad", "relaxed", "surprised", "blink",
               "blinkLeft", "blinkRight", "lookUp", "lookDown", "lookLeft", "lookRight", "neutral"}
# A vertex of the selection farther than this from every baked vertex gets no shape.
MATCH_M = 1e-4


def set_of(name):
    """The set a facebake target name belongs to, by its prefix."""
    if name.startswith(("M_", "JAW_")):
        return "muscles"
    if name.startswith("AU") and name[2:4].isdigit():
        return "facs"
    if name.startswith("EXPR_"):
        return "expressions"
    if name.startswith("viseme_") or name in VRM_PRESETS:
        return "visemes"
    if name[:1].islower() and name.isalnum():
        return "arkit"
    return "other"


# ---------------------------------------------------------------- reading a bake

def numpy():
    """numpy, with `numpy.bool` restored for Blender 3.4's glTF add-on (numpy 1.24
    removed it)."""
    import numpy as np
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if not hasattr(np, "bool"):
            np.bool = bool
    return np


def read_gltf(path):
    """The glTF JSON and its buffers (GLB BIN chunk, files beside it, data URIs)."""
    with open(path, "rb") as f:
        data = f.read()
    doc, bin_chunk = None, None
    if data[:4] == b"glTF":
        offset = 12
        while offset + 8 <= len(data):
            length, kind = struct.unpack_from("<II", data, offset)
            chunk = data[offset + 8: offset + 8 + length]
            if kind == 0x4E4F534A:
                doc = json.loads(chunk)
            elif kind == 0x004E4942:
                bin_chunk = chunk
            offset += 8 + length
    else:
        doc = json.loads(data)
    if doc is None:
        raise ValueError(f"{path}: no glTF JSON")
    buffers = []
    for b in doc.get("buffers", []):
        uri = b.get("uri")
        if uri is None:
            buffers.append(bin_chunk)
        elif uri.startswith("data:"):
            buffers.append(base64.b64decode(uri.split(",", 1)[1]))
        else:
            from urllib.parse import unquote
            with open(os.path.join(os.path.dirname(path), unquote(uri)), "rb") as f:
                buffers.append(f.read())
    return doc, buffers


def accessor(doc, buffers, index):
    """A float32 accessor (dense or sparse) as a (count, components) array."""
    np = numpy()
    a = doc["accessors"][index]
    ncomp = {"SCALAR": 1, "VEC3": 3}.get(a["type"])
    if a["componentType"] != 5126 or ncomp is None:
        raise ValueError(f"accessor {index}: expected float32 SCALAR or VEC3")

    def view(view_index, byte_offset, dtype, n, count):
        v = doc["bufferViews"][view_index]
        elem = np.dtype(dtype).itemsize * n
        stride = v.get("byteStride") or elem
        start = v.get("byteOffset", 0) + byte_offset
        raw = np.frombuffer(buffers[v["buffer"]], dtype=np.uint8)
        rows = np.lib.stride_tricks.as_strided(raw[start:], shape=(count, elem), strides=(stride, 1))
        return np.frombuffer(rows.tobytes(), dtype=np.dtype(dtype).newbyteorder("<")).reshape(count, n)

    count = a["count"]
    if "bufferView" in a:
        out = view(a["bufferView"], a.get("byteOffset", 0), np.float32, ncomp, count).copy()
    else:
        out = np.zeros((count, ncomp), dtype=np.float32)
    s = a.get("sparse")
    if s:
        itype = {5121: np.uint8, 5123: np.uint16, 5125: np.uint32}[s["indices"]["componentType"]]
        idx = view(s["indices"]["bufferView"], s["indices"].get("byteOffset", 0), itype, 1, s["count"])[:, 0]
        out[idx.astype(np.int64)] = view(s["values"]["bufferView"], s["values"].get("byteOffset", 0),
                                         np.float32, ncomp, s["count"])
    return out


def node_matrix(node):
    """A glTF node's local matrix (glTF axes)."""
    if "matrix" in node:
        m = node["matrix"]
        return Matrix([m[0:4], m[4:8], m[8:12], m[12:16]]).transposed()
    t = Vector(node.get("translation", [0, 0, 0]))
    x, y, z, w = node.get("rotation", [0, 0, 0, 1])
    s = Vector(node.get("scale", [1, 1, 1]))
    return Matrix.LocRotScale(t, Quaternion((w, x, y, z)), s)


class Bake:
    """What a facebake file holds: the rest positions and target deltas of its first
    mesh (glTF axes, the node's transform applied, in the units of the mesh it was
    baked from), target names and sets, clips."""

    def __init__(self, path):
        np = numpy()
        doc, buffers = read_gltf(path)
        meshes = doc.get("meshes") or []
        if not meshes:
            raise ValueError(f"{path}: no mesh")
        mesh = meshes[0]
        extras = mesh.get("extras") or {}
        self.path = path
        self.names = list(extras.get("targetNames") or [])
        records = (extras.get("facebake") or {}).get("targets") or []
        self.sets = {r["name"]: r.get("set", set_of(r["name"])) for r in records if "name" in r}
        for n in self.names:
            self.sets.setdefault(n, set_of(n))
        prims = [p for p in mesh["primitives"] if len(p.get("targets", [])) == len(self.names)]
        if not self.names or not prims:
            raise ValueError(f"{path}: no named morph targets (not a facebake bake?)")
        base = np.concatenate([accessor(doc, buffers, p["attributes"]["POSITION"]) for p in prims])
        deltas = np.stack([np.concatenate([accessor(doc, buffers, p["targets"][k]["POSITION"]) for p in prims])
                           for k in range(len(self.names))])
        node = next((n for n in doc.get("nodes", []) if n.get("mesh") == 0), {})
        m = np.array(node_matrix(node), dtype=np.float64)
        # A bake is in metres; the mesh it was baked from was in `unit` metres per
        # unit (detected from a MakeHuman head's size, or --unit).
        source = ((doc.get("asset", {}).get("extras") or {}).get("facebake") or {}).get("mesh") or {}
        self.unit = float((source.get("hm08") or source).get("unit_m") or 1.0)
        self.base = (base.astype(np.float64) @ m[:3, :3].T + m[:3, 3]) / self.unit
        self.deltas = (deltas.astype(np.float64) @ m[:3, :3].T) / self.unit
        self.clips = []
        for a in doc.get("animations", []):
            ch = next((c for c in a["channels"] if c["target"].get("path") == "weights"), None)
            if ch is None:
                continue
            sampler = a["samplers"][ch["sampler"]]
            times = accessor(doc, buffers, sampler["input"])[:, 0].astype(np.float64)
            values = accessor(doc, buffers, sampler["output"])[:, 0].astype(np.float64)
            interpolation = sampler.get("interpolation", "LINEAR")
            if interpolation == "CUBICSPLINE":  # (in-tangent, value, out-tangent) per key
                values = values.reshape(len(times), 3, len(self.names))[:, 1, :]
            else:
                values = values.reshape(len(times), len(self.names))
            self.clips.append({"name": a.get("name") or f"animation_{len(self.clips)}", "times": times,
                               "values": values, "interpolation": interpolation})


# ---------------------------------------------------------------- shape keys and clips

def gltf_from_blender(v):
    """(n, 3) Blender world coordinates (+Z up) to glTF axes (+Y up)."""
    np = numpy()
    return np.stack([v[:, 0], v[:, 2], -v[:, 1]], axis=1)


def blender_from_gltf(v):
    np = numpy()
    return np.stack([v[:, 0], -v[:, 2], v[:, 1]], axis=1)


def put_shape_keys(obj, bake):
    """Adds (or replaces) one shape key per target on `obj`, matching each vertex to
    the baked vertex at its position. Returns (matched vertices, largest distance m)."""
    np = numpy()
    me = obj.data
    if me.shape_keys is None:
        obj.shape_key_add(name="Basis", from_mix=False)
    kbs = me.shape_keys.key_blocks
    n = len(me.vertices)
    rest = np.empty(n * 3, dtype=np.float32)
    me.shape_keys.reference_key.data.foreach_get("co", rest)
    rest = rest.reshape(n, 3).astype(np.float64)
    mw = np.array(obj.matrix_world, dtype=np.float64)
    world = gltf_from_blender(rest @ mw[:3, :3].T + mw[:3, 3])
    tree = kdtree.KDTree(len(bake.base))
    for i, p in enumerate(bake.base):
        tree.insert(p.tolist(), i)
    tree.balance()
    nearest = [tree.find(p.tolist()) for p in world]
    index = np.array([i for _, i, _ in nearest])
    dist = np.array([d for _, _, d in nearest])
    matched = dist <= MATCH_M
    to_local = np.linalg.inv(mw[:3, :3])
    lo = {k: min([0.0] + [float(c["values"][:, j].min()) for c in bake.clips]) for j, k in enumerate(bake.names)}
    hi = {k: max([1.0] + [float(c["values"][:, j].max()) for c in bake.clips]) for j, k in enumerate(bake.names)}
    for j, name in enumerate(bake.names):
        d = blender_from_gltf(bake.deltas[j][index]) @ to_local.T
        d[~matched] = 0.0
        kb = kbs.get(name) or obj.shape_key_add(name=name, from_mix=False)
        kb.slider_min, kb.slider_max = max(-10.0, lo[name]), min(10.0, hi[name])
        kb.data.foreach_set("co", (rest + d).astype(np.float32).ravel())
        kb.value = 0.0
    me.update()
    obj["facebake_sets"] = json.dumps(bake.sets)
    return int(matched.sum()), float(dist.max()) if len(dist) else 0.0


def new_fcurve(action, slot, data_path):
    """An F-curve on `action` (Blender 5's layered actions need a slot's channel bag)."""
    if hasattr(action, "fcurves"):
        return action.fcurves.new(data_path)
    layer = action.layers[0] if action.layers else action.layers.new("facebake")
    strip = layer.strips[0] if layer.strips else layer.strips.new(type="KEYFRAME")
    return strip.channelbag(slot, ensure=True).fcurves.new(data_path)


def clear_clips(key, names):
    """Clears the active action of shape keys `key` and removes the NLA tracks named
    in `names` (the clips of a bake, or of the glTF importer), and the actions
    nothing else uses; other tracks stay."""
    ad = key.animation_data
    if ad is None:
        return
    ours = [t for t in ad.nla_tracks if t.name in names]
    actions = {ad.action} | {s.action for t in ours for s in t.strips}
    ad.action = None
    for t in ours:
        ad.nla_tracks.remove(t)
    for a in actions:
        if a is not None and a.users == 0:
            bpy.data.actions.remove(a)


def put_clips(obj, bake, scene):
    """One action per clip, each on its own muted NLA track; no active action."""
    np = numpy()
    key = obj.data.shape_keys
    before = [c["name"] for c in json.loads(obj.get("facebake_clips", "[]"))]
    clear_clips(key, set(before) | {c["name"] for c in bake.clips})
    ad = key.animation_data or key.animation_data_create()
    fps = scene.render.fps / scene.render.fps_base
    mode = {"STEP": "CONSTANT", "CUBICSPLINE": "BEZIER"}
    clips = []
    for clip in bake.clips:
        action = bpy.data.actions.new(clip["name"])
        action.id_root = "KEY"
        slot = action.slots.new(id_type="KEY", name=key.name) if hasattr(action, "slots") else None
        frames = 1.0 + clip["times"] * fps
        for j, name in enumerate(bake.names):
            if key.key_blocks.get(name) is None:
                continue
            fc = new_fcurve(action, slot, f'key_blocks["{name}"].value')
            fc.keyframe_points.add(len(frames))
            fc.keyframe_points.foreach_set("co", np.stack([frames, clip["values"][:, j]], 1).ravel().tolist())
            for kp in fc.keyframe_points:
                kp.interpolation = mode.get(clip["interpolation"], "LINEAR")
            fc.update()
        track = ad.nla_tracks.new()
        track.name = clip["name"]
        strip = track.strips.new(clip["name"], int(frames[0]), action)
        if slot is not None and hasattr(strip, "action_slot"):
            strip.action_slot = slot
        track.mute = True
        clips.append({"name": clip["name"], "start": int(frames[0]), "end": int(math.ceil(frames[-1]))})
    ad.action = None
    for kb in key.key_blocks[1:]:
        kb.value = 0.0
    obj["facebake_clips"] = json.dumps(clips)
    return len(clips)


def keyed_objects(context):
    """The objects the panel drives: the selected meshes with facebake keys, the
    active object first."""
    objs = [context.active_object] + list(context.selected_objects)
    seen, out = set(), []
    for o in objs:
        if o is not None and o.name not in seen and o.type == "MESH" and "facebake_sets" in o:
            seen.add(o.name)
            out.append(o)
    return out


# ---------------------------------------------------------------- operators

def binary_path(context):
    prefs = context.preferences.addons[__name__].preferences
    given = bpy.path.abspath(prefs.binary) if prefs.binary else ""
    found = given or shutil.which("facebake")
    if not found or not os.path.isfile(found):
        raise RuntimeError("the facebake binary was not found: set it in Edit > Preferences > Add-ons > facebake, "
                           "or put `facebake` on PATH (cargo install facebake)")
    return found


def export_joined(context, objs, path):
    """Exports `objs` as one glTF mesh (a joined copy, removed afterwards): facebake
    recognises a MakeHuman head and its parts best as one mesh."""
    numpy()
    selected, active = list(context.selected_objects), context.view_layer.objects.active
    copies = []
    for o in objs:
        c = o.copy()
        c.data = o.data.copy()
        if c.data.shape_keys:
            c.shape_key_clear()
        c.animation_data_clear()
        context.scene.collection.objects.link(c)
        copies.append(c)
    for o in selected:
        o.select_set(False)
    for c in copies:
        c.select_set(True)
    context.view_layer.objects.active = copies[0]
    names = [(c.name, c.data.name) for c in copies]
    try:
        if len(copies) > 1:
            bpy.ops.object.join()
        joined = context.view_layer.objects.active
        result = bpy.ops.export_scene.gltf(filepath=path, export_format="GLB", use_selection=True,
                                           export_apply=False, export_normals=False, export_morph=False,
                                           export_animations=False, export_skins=False,
                                           export_materials="NONE", export_yup=True)
    finally:
        for name, mesh in names:
            if name in bpy.data.objects:
                bpy.data.objects.remove(bpy.data.objects[name], do_unlink=True)
            if mesh in bpy.data.meshes and bpy.data.meshes[mesh].users == 0:
                bpy.data.meshes.remove(bpy.data.meshes[mesh])
        for o in selected:
            o.select_set(True)
        context.view_layer.objects.active = active
    if result != {"FINISHED"}:
        raise RuntimeError(f"glTF export failed: {result}")


class FACEBAKE_OT_bake(bpy.types.Operator):
    """Export the selected head as glTF, bake it with facebake and add the result as shape keys and clips"""
    bl_idname = "facebake.bake"
    bl_label = "Bake with facebake"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        o = context.active_object
        return o is not None and o.type == "MESH" and context.mode == "OBJECT"

    def execute(self, context):
        objs = [o for o in context.selected_objects if o.type == "MESH"] or [context.active_object]
        prefs = context.preferences.addons[__name__].preferences
        try:
            binary = binary_path(context)
        except RuntimeError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        folder = tempfile.mkdtemp(prefix="facebake_")
        source = os.path.join(folder, "head.glb")
        try:
            export_joined(context, objs, source)
        except RuntimeError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        out = os.path.join(folder, "out")
        cmd = [binary, "bake", source, "--out-dir", out, "--origin", "keep"] + shlex.split(prefs.arguments)
        self.report({"INFO"}, "running " + " ".join(shlex.quote(c) for c in cmd))
        try:
            run = subprocess.run(cmd, capture_output=True, text=True)
        except OSError as e:
            self.report({"ERROR"}, f"cannot run {binary}: {e}")
            return {"CANCELLED"}
        if run.returncode != 0:
            lines = (run.stderr or run.stdout).strip().splitlines()
            self.report({"ERROR"}, "facebake bake failed: " + (lines[-1] if lines else f"exit {run.returncode}"))
            print(run.stdout, run.stderr)
            return {"CANCELLED"}
        baked = os.path.join(out, "head.glb")
        return self.finish(context, objs, baked)

    def finish(self, context, objs, baked):
        try:
            bake = Bake(baked)
        except (OSError, ValueError, KeyError) as e:
            self.report({"ERROR"}, f"cannot read {baked}: {e}")
            return {"CANCELLED"}
        total = 0
        for o in objs:
            matched, farthest = put_shape_keys(o, bake)
            print(f"facebake: {o.name}: {matched} of {len(o.data.vertices)} vertices in the bake "
                  f"(farthest {farthest * 1e3:.3f} mm)")
            total += matched
            put_clips(o, bake, context.scene)
            o["facebake_file"] = baked
        unmatched = sum(len(o.data.vertices) for o in objs) - total
        note = f"; {unmatched} vertices not in the bake stay still" if unmatched else ""
        self.report({"INFO"}, f"facebake: {len(bake.names)} shape keys and {len(bake.clips)} clips on "
                              f"{', '.join(o.name for o in objs)} from {baked}{note}")
        return {"FINISHED"}


class FACEBAKE_OT_import(bpy.types.Operator, ImportHelper):
    """Import a .glb made by `facebake bake`: shape keys, clips as muted NLA strips, no active action"""
    bl_idname = "facebake.import_bake"
    bl_label = "Import facebake bake"
    bl_options = {"REGISTER", "UNDO"}
    filename_ext = ".glb"
    filter_glob: StringProperty(default="*.glb;*.gltf", options={"HIDDEN"})

    def execute(self, context):
        try:
            bake = Bake(self.filepath)
        except (OSError, ValueError, KeyError) as e:
            self.report({"ERROR"}, f"cannot read {self.filepath}: {e}")
            return {"CANCELLED"}
        numpy()
        before = set(bpy.data.objects)
        if bpy.ops.import_scene.gltf(filepath=self.filepath) != {"FINISHED"}:
            self.report({"ERROR"}, f"the glTF importer failed on {self.filepath}")
            return {"CANCELLED"}
        objs = [o for o in bpy.data.objects if o not in before and o.type == "MESH" and o.data.shape_keys]
        if not objs:
            self.report({"ERROR"}, f"{self.filepath}: no mesh with shape keys was imported")
            return {"CANCELLED"}
        for o in objs:
            o["facebake_sets"] = json.dumps(bake.sets)
            put_clips(o, bake, context.scene)
            o["facebake_file"] = self.filepath
        context.view_layer.objects.active = objs[0]
        self.report({"INFO"}, f"facebake: {len(bake.names)} shape keys and {len(bake.clips)} clips on "
                              f"{', '.join(o.name for o in objs)}")
        return {"FINISHED"}


class FACEBAKE_OT_play(bpy.types.Operator):
    """Play one clip: its NLA track alone is unmuted and the scene's range is set to it"""
    bl_idname = "facebake.play_clip"
    bl_label = "Play clip"
    clip: StringProperty()

    def execute(self, context):
        scene = context.scene
        span = None
        for o in keyed_objects(context):
            ad = o.data.shape_keys.animation_data
            for t in ad.nla_tracks if ad else []:
                t.mute = t.name != self.clip
            span = span or next((c for c in json.loads(o.get("facebake_clips", "[]")) if c["name"] == self.clip), None)
        if span is None:
            self.report({"ERROR"}, f"no clip `{self.clip}` on the selection")
            return {"CANCELLED"}
        scene.frame_start, scene.frame_end = span["start"], max(span["end"], span["start"] + 1)
        scene.frame_set(span["start"])
        if not bpy.app.background and context.screen and not context.screen.is_animation_playing:
            bpy.ops.screen.animation_play()
        return {"FINISHED"}


class FACEBAKE_OT_stop(bpy.types.Operator):
    """Stop the clip: every track muted and every facebake slider at 0"""
    bl_idname = "facebake.stop"
    bl_label = "Stop and reset"

    def execute(self, context):
        if not bpy.app.background and context.screen and context.screen.is_animation_playing:
            bpy.ops.screen.animation_cancel(restore_frame=False)
        for o in keyed_objects(context):
            key = o.data.shape_keys
            for t in key.animation_data.nla_tracks if key.animation_data else []:
                t.mute = True
            for kb in key.key_blocks[1:]:
                kb.value = 0.0
        context.scene.frame_set(context.scene.frame_current)
        return {"FINISHED"}


# ---------------------------------------------------------------- panel

def shown(context, name, sets):
    scene = context.scene
    wanted = scene.facebake_set
    search = scene.facebake_search.lower()
    return (wanted == "ALL" or sets.get(name, "other") == wanted) and (not search or search in name.lower())


class FACEBAKE_UL_keys(bpy.types.UIList):
    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index):
        row = layout.row(align=True)
        row.label(text=item.name)
        row.prop(item, "value", text="", slider=True)

    def filter_items(self, context, data, propname):
        keys = getattr(data, propname)
        sets = json.loads(context.active_object.get("facebake_sets", "{}"))
        flags = [self.bitflag_filter_item if i > 0 and shown(context, k.name, sets) else 0
                 for i, k in enumerate(keys)]
        return flags, []


class FACEBAKE_PT_panel(bpy.types.Panel):
    bl_label = "facebake"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "facebake"

    def draw(self, context):
        layout = self.layout
        layout.operator(FACEBAKE_OT_bake.bl_idname, icon="SHAPEKEY_DATA")
        layout.operator(FACEBAKE_OT_import.bl_idname, icon="IMPORT")
        o = context.active_object
        if o is None or o.type != "MESH" or "facebake_sets" not in o or o.data.shape_keys is None:
            layout.label(text="Select a head mesh to bake")
            return
        scene = context.scene
        layout.prop(scene, "facebake_set", text="Set")
        layout.prop(scene, "facebake_search", text="", icon="VIEWZOOM")
        layout.template_list("FACEBAKE_UL_keys", "", o.data.shape_keys, "key_blocks", o, "active_shape_key_index",
                             rows=12)
        layout.operator(FACEBAKE_OT_stop.bl_idname, icon="LOOP_BACK")
        clips = json.loads(o.get("facebake_clips", "[]"))
        search = scene.facebake_search.lower()
        box = layout.box()
        box.label(text=f"Clips ({len(clips)})")
        col = box.column(align=True)
        for c in clips:
            if not search or search in c["name"].lower():
                col.operator(FACEBAKE_OT_play.bl_idname, text=c["name"], icon="PLAY").clip = c["name"]


class FACEBAKE_Preferences(bpy.types.AddonPreferences):
    bl_idname = __name__
    binary: StringProperty(name="facebake binary", subtype="FILE_PATH", default="",
                           description="The facebake program; empty: `facebake` on PATH")
    arguments: StringProperty(name="Extra bake arguments", default="",
                              description="Added to `facebake bake`, e.g. --sets muscles,facs,arkit --clips onsets")

    def draw(self, context):
        self.layout.prop(self, "binary")
        self.layout.prop(self, "arguments")


def menu_import(self, context):
    self.layout.operator(FACEBAKE_OT_import.bl_idname, text="facebake bake (.glb)")


CLASSES = (FACEBAKE_Preferences, FACEBAKE_OT_bake, FACEBAKE_OT_import, FACEBAKE_OT_play, FACEBAKE_OT_stop,
           FACEBAKE_UL_keys, FACEBAKE_PT_panel)


def register():
    for c in CLASSES:
        bpy.utils.register_class(c)
    bpy.types.Scene.facebake_set = EnumProperty(name="Set", items=SETS, default="ALL")
    bpy.types.Scene.facebake_search = StringProperty(name="Search", description="Show the keys and clips whose "
                                                     "name holds this text", options={"TEXTEDIT_UPDATE"})
    bpy.types.TOPBAR_MT_file_import.append(menu_import)


def unregister():
    bpy.types.TOPBAR_MT_file_import.remove(menu_import)
    del bpy.types.Scene.facebake_search
    del bpy.types.Scene.facebake_set
    for c in reversed(CLASSES):
        bpy.utils.unregister_class(c)
