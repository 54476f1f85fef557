"""Imports a baked file with Blender's glTF importer (headless), checks that every
target name is a shape key and every animation an action, then sets a few shape keys
to 1 one at a time (the targets tools/gltf_expect.mjs's pickTargets names) and plays
2-3 actions, and writes the evaluated vertex positions for `facebake validate FILE --external OUT.json`
to compare with direct evaluation of the model.

  blender -b --factory-startup --python tools/blender_check.py -- FILE.glb OUT.json

Tested with Debian's blender 3.4.1 (`apt-get install blender python3-numpy`: the
importer needs numpy, which the package does not depend on) and with the PyPI wheel
`bpy==5.0.1` run as `python3 tools/blender_check.py FILE.glb OUT.json`.

Positions are the depsgraph-evaluated mesh in its object's space (glTF mesh space:
the importer puts a node's transform, such as `bake --origin base`'s translation, on
the object), converted back from Blender's +Z up to glTF's +Y up: glTF (x, y, z) = Blender (x, z, -y), which is exact
in float32. The JSON has the layout of tools/threejs_check.mjs (`base` and
`positions` per glTF primitive) when Blender kept every glTF vertex in order (its
importer concatenates primitives into one mesh, dropping unused vertices; with
"merge vertices" off, the default, nothing else changes). Otherwise `base` and
`positions` are per Blender mesh object, per Blender vertex, and each base entry is
the exact glTF rest position nearest to that vertex, which is how facebake validate
matches vertices anyway; `"layout"` in the JSON says which was written.

The glTF importer turns CUBICSPLINE samplers into Bezier curves with automatic
handles (it drops the file's tangents), so a CUBICSPLINE file is not expected to
match; the script says so. Prints one line per check; exits 1 on a failure.
"""

import json
import math
import os
import struct
import sys
import time
import warnings

import numpy

# Blender 3.4's glTF importer uses `np.bool`, which numpy 1.24 (Debian 12) removed.
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    if not hasattr(numpy, "bool"):
        numpy.bool = bool

import bpy  # noqa: E402
from mathutils import kdtree  # noqa: E402

np = numpy

# The first clips tools/threejs_check.mjs picks, at the same fractions of each clip.
PICKS = ["onset_happiness", "offset_surprise", "emotion_01_surprise",
         "emotion_33_determination", "timeline_story"]
MAX_CLIPS = 3
FRACTIONS = [0.13, 0.37, 0.5, 0.71, 0.94]
# A Blender vertex farther than this from every glTF rest position is a failure.
SNAP_M = 1e-6

failures = []


def pick_targets(names):
    """tools/gltf_expect.mjs's pickTargets: EXPR_happiness when present, and the first, a
    third of the way, two thirds and the last target."""
    n = len(names)
    at = [names.index("EXPR_happiness") if "EXPR_happiness" in names else -1, 0, n // 3, (2 * n) // 3, n - 1]
    return [names[i] for i in dict.fromkeys(i for i in at if 0 <= i < n)]


def say(kind, message):
    print(f"blender_check: {kind} {message}", flush=True)


def check(condition, message):
    if condition:
        say("ok  ", message)
    else:
        failures.append(message)
        say("FAIL", message)
    return condition


def read_gltf(path):
    """The glTF JSON and its buffers (GLB BIN chunk, external files, data URIs)."""
    with open(path, "rb") as f:
        data = f.read()
    bin_chunk = None
    if data[:4] == b"glTF":
        offset = 12
        doc = None
        while offset < len(data):
            length, kind = struct.unpack_from("<II", data, offset)
            chunk = data[offset + 8: offset + 8 + length]
            if kind == 0x4E4F534A:
                doc = json.loads(chunk)
            elif kind == 0x004E4942:
                bin_chunk = chunk
            offset += 8 + length
    else:
        doc = json.loads(data)
    buffers = []
    for b in doc.get("buffers", []):
        uri = b.get("uri")
        if uri is None:
            buffers.append(bin_chunk)
        elif uri.startswith("data:"):
            import base64
            buffers.append(base64.b64decode(uri.split(",", 1)[1]))
        else:
            from urllib.parse import unquote
            with open(os.path.join(os.path.dirname(path), unquote(uri)), "rb") as f:
                buffers.append(f.read())
    return doc, buffers


def float_vec3(doc, buffers, index):
    """A float32 VEC3 accessor (dense or sparse) as a (count, 3) float32 array."""
    a = doc["accessors"][index]
    if a["componentType"] != 5126 or a["type"] != "VEC3":
        raise ValueError(f"accessor {index} is not float32 VEC3")

    def view(view_index, byte_offset, dtype, ncomp, count):
        v = doc["bufferViews"][view_index]
        elem = np.dtype(dtype).itemsize * ncomp
        stride = v.get("byteStride") or elem
        start = v.get("byteOffset", 0) + byte_offset
        raw = np.frombuffer(buffers[v["buffer"]], dtype=np.uint8)
        rows = np.lib.stride_tricks.as_strided(raw[start:], shape=(count, elem), strides=(stride, 1))
        return np.frombuffer(rows.tobytes(), dtype=np.dtype(dtype).newbyteorder("<")).reshape(count, ncomp)

    count = a["count"]
    if "bufferView" in a:
        out = view(a["bufferView"], a.get("byteOffset", 0), np.float32, 3, count).copy()
    else:
        out = np.zeros((count, 3), dtype=np.float32)
    s = a.get("sparse")
    if s:
        itype = {5121: np.uint8, 5123: np.uint16, 5125: np.uint32}[s["indices"]["componentType"]]
        idx = view(s["indices"]["bufferView"], s["indices"].get("byteOffset", 0), itype, 1, s["count"])[:, 0]
        out[idx.astype(np.int64)] = view(s["values"]["bufferView"], s["values"].get("byteOffset", 0),
                                         np.float32, 3, s["count"])
    return out


def action_fcurves(act):
    """An action's F-curves: `action.fcurves` before Blender 5.0, channel bags after."""
    if hasattr(act, "fcurves"):
        return list(act.fcurves)
    return [fc for layer in act.layers for strip in layer.strips
            for bag in strip.channelbags for fc in bag.fcurves]


def assign_action(key, act):
    """Plays `act` on shape keys `key` (Blender 4.4+ also needs the action's slot)."""
    ad = key.animation_data or key.animation_data_create()
    ad.action = act
    if act is not None and hasattr(ad, "action_slot") and ad.action_slot is None and len(act.slots):
        ad.action_slot = act.slots[0]


def mesh_gltf(co):
    """(n, 3) Blender mesh coordinates -> glTF axes (float32)."""
    w = co.astype(np.float64)
    return np.stack([w[:, 0], w[:, 2], -w[:, 1]], axis=1).astype(np.float32) + np.float32(0.0)


def mesh_co(mesh):
    co = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", co)
    return co.reshape(-1, 3)


def main(argv):
    if len(argv) != 2:
        print("usage: blender -b --factory-startup --python tools/blender_check.py -- FILE.glb OUT.json",
              file=sys.stderr)
        return 2
    path, out_path = argv
    doc, buffers = read_gltf(path)
    gmesh = doc["meshes"][0]
    names = (gmesh.get("extras") or {}).get("targetNames") or []
    anims = doc.get("animations") or []

    # ---- import
    for o in list(bpy.data.objects):
        bpy.data.objects.remove(o, do_unlink=True)
    t0 = time.time()
    result = bpy.ops.import_scene.gltf(filepath=os.path.abspath(path))
    if not check(result == {"FINISHED"}, f"Blender {bpy.app.version_string} imported {path} in "
                 f"{time.time() - t0:.1f} s ({result})"):
        return 1
    objs = [o for o in bpy.data.objects if o.type == "MESH"]
    keyed = [o for o in objs if o.data.shape_keys]
    check(len(objs) > 0 and keyed == objs,
          "mesh objects: " + ", ".join(f"{o.name} ({len(o.data.vertices)} vertices, "
                                       f"{len(o.data.polygons)} faces, "
                                       f"{len(o.data.shape_keys.key_blocks) if o.data.shape_keys else 0} shape keys)"
                                       for o in objs))
    if not keyed:
        return 1

    # ---- target names are shape keys
    missing = [(o.name, n) for o in keyed for n in names if n not in o.data.shape_keys.key_blocks]
    check(names and not missing, f"{len(names)} targetNames are shape keys on "
          f"{', '.join(o.name for o in keyed)}" + (f"; missing {missing[:5]}" if missing else ""))

    # ---- animations are actions: `<animation>` or `<animation>_<object>` (63-byte ID names)
    actions = {}
    by_track = []
    lost = []
    for a in anims:
        want = {a["name"][:63]} | {f"{a['name']}_{o.name}"[:63] for o in keyed}
        found = {o.name: bpy.data.actions.get(n) for o in keyed for n in want if bpy.data.actions.get(n)}
        if not found:  # the NLA track keeps the exact animation name
            for o in keyed:
                ad = o.data.shape_keys.animation_data
                for tr in (ad.nla_tracks if ad else []):
                    if tr.name == a["name"] and tr.strips:
                        found[o.name] = tr.strips[0].action
                        by_track.append(a["name"])
        if found:
            actions[a["name"]] = found
        else:
            lost.append(a["name"])
    example = next(iter(actions.items()), None)
    check(not lost, f"{len(anims)} animations are actions among {len(bpy.data.actions)}"
          + (f" (e.g. {example[0]} -> {[x.name for x in example[1].values()]})" if example else "")
          + (f"; {len(by_track)} found by NLA track name" if by_track else "")
          + (f"; missing {lost[:5]}" if lost else ""))

    # Weights outside a shape key's slider range are clamped by Blender.
    clamped = 0
    for found in actions.values():
        for oname, act in found.items():
            kbs = bpy.data.objects[oname].data.shape_keys.key_blocks
            for fc in action_fcurves(act):
                kb = kbs.get(fc.data_path.split('"')[1]) if '"' in fc.data_path else None
                if kb is None:
                    continue
                vals = np.empty(len(fc.keyframe_points) * 2, dtype=np.float32)
                fc.keyframe_points.foreach_get("co", vals)
                v = vals[1::2]
                clamped += int(np.count_nonzero((v < kb.slider_min - 1e-6) | (v > kb.slider_max + 1e-6)))
    check(clamped == 0, f"{clamped} keyframe values outside their shape key's slider range (would be clamped)")

    # ---- rest positions and the vertex layout
    prims = gmesh["primitives"]
    gbase = [float_vec3(doc, buffers, p["attributes"]["POSITION"]) for p in prims]
    counts = [len(b) for b in gbase]
    concat = np.concatenate(gbase)
    bbase = {o.name: mesh_gltf(mesh_co(o.data)) for o in keyed}
    if len(keyed) == 1 and np.array_equal(bbase[keyed[0].name], concat):
        layout = "primitives"
        bounds = np.cumsum([0] + counts)
        split = lambda a: [a[bounds[i]:bounds[i + 1]] for i in range(len(counts))]  # noqa: E731
        base = split(concat)
        check(True, f"Blender kept all {len(concat)} glTF vertices in primitive order "
              f"({' + '.join(map(str, counts))}); writing per-primitive layout")
        order = [o.name for o in keyed]
    else:
        layout = "blender-vertices"
        tree = kdtree.KDTree(len(concat))
        for i, p in enumerate(concat):
            tree.insert(p.tolist(), i)
        tree.balance()
        base, worst = [], 0.0
        for o in keyed:
            nearest = [tree.find(p.tolist()) for p in bbase[o.name]]
            worst = max([worst] + [d for _, _, d in nearest])
            base.append(concat[[i for _, i, _ in nearest]])
        check(worst <= SNAP_M, f"Blender has {sum(len(b) for b in base)} vertices in {len(keyed)} object(s) for "
              f"{len(concat)} glTF vertices; each keyed by the nearest glTF rest position "
              f"(largest distance {worst:.3g} m, limit {SNAP_M:g} m); writing per-Blender-vertex layout")
        order = [o.name for o in keyed]
        split = lambda a: [a]  # noqa: E731

    # ---- evaluate a few frames of 2-3 actions
    scene = bpy.context.scene
    fps = scene.render.fps / scene.render.fps_base
    picks = [n for n in PICKS if n in actions][:MAX_CLIPS] or list(actions)[:2]
    interp = {a["name"]: a["samplers"][a["channels"][0]["sampler"]].get("interpolation", "LINEAR")
              for a in anims if a.get("channels")}
    cubic = [n for n in picks if interp.get(n) == "CUBICSPLINE"]
    if cubic:
        say("note", f"{', '.join(cubic)}: CUBICSPLINE; Blender's importer drops the tangents (Bezier, "
            "automatic handles), so these positions are not expected to match")
    samples = []

    def evaluated():
        dg = bpy.context.evaluated_depsgraph_get()
        per_obj = []
        for o in keyed:
            ev = o.evaluated_get(dg)
            me = ev.to_mesh()
            per_obj.append(mesh_gltf(mesh_co(me)))
            ev.to_mesh_clear()
        return split(per_obj[0]) if layout == "primitives" else per_obj

    for o in keyed:
        assign_action(o.data.shape_keys, None)
    for target in pick_targets(names):
        for o in keyed:
            for kb in o.data.shape_keys.key_blocks[1:]:
                kb.value = 1.0 if kb.name == target else 0.0
        scene.frame_set(scene.frame_current)
        samples.append({"target": target,
                        "positions": [p.astype(np.float64).ravel().tolist() for p in evaluated()]})
    for name in picks:
        a = next(x for x in anims if x["name"] == name)
        duration = max(doc["accessors"][s["input"]]["max"][0] for s in a["samplers"])
        defaults = gmesh.get("weights") or [0.0] * len(names)
        for o in keyed:
            # Keys the action does not animate would keep the last clip's values.
            for j, n in enumerate(names):
                kb = o.data.shape_keys.key_blocks.get(n)
                if kb is not None:
                    kb.value = defaults[j]
            assign_action(o.data.shape_keys, actions[name].get(o.name))
        for f in FRACTIONS:
            t = f * duration
            frame = t * fps
            whole = math.floor(frame)
            scene.frame_set(int(whole), subframe=frame - whole)
            samples.append({"clip": name, "t": t,
                            "positions": [p.astype(np.float64).ravel().tolist() for p in evaluated()]})
    for o in keyed:
        assign_action(o.data.shape_keys, None)
    rest = np.concatenate([b.astype(np.float64).ravel() for b in base])
    moved = max((float(np.abs(np.concatenate(s["positions"]) - rest).max()) for s in samples), default=0.0)
    check(len(samples) > 0 and moved > 0,
          f"{len(samples)} samples: {len(pick_targets(names))} shape keys at 1, {len(picks)} actions ({', '.join(picks)}) at {fps:g} fps, "
          f"subframes; largest displacement from rest {moved * 1e3:.2f} mm")

    addon = next((m for m in __import__("addon_utils").modules() if m.__name__ == "io_scene_gltf2"), None)
    addon_v = ".".join(map(str, addon.bl_info["version"])) if addon else "?"
    out = {"reader": f"Blender {bpy.app.version_string} glTF importer {addon_v}", "file": path,
           "layout": layout, "objects": order,
           "base": [b.astype(np.float64).ravel().tolist() for b in base], "samples": samples}
    with open(out_path, "w", encoding="utf-8") as fh:
        json.dump(out, fh)
    check(True, f"wrote {out_path} ({os.path.getsize(out_path) / 1e6:.1f} MB, layout {layout})")
    return 1 if failures else 0


def script_args():
    argv = sys.argv
    if "--" in argv:
        return argv[argv.index("--") + 1:]
    return argv[1:] if argv and argv[0].endswith(".py") else []  # python3 blender_check.py ...


if __name__ == "__main__":
    try:
        code = main(script_args())
    except Exception as e:  # Blender exits 0 after an uncaught exception: exit 1 instead
        import traceback
        traceback.print_exc()
        say("FAIL", f"{type(e).__name__}: {e}")
        code = 1
    if failures:
        print(f"blender_check: {len(failures)} check(s) failed", file=sys.stderr)
    sys.stdout.flush()
    sys.exit(code)
