"""Installs the facebake Blender add-on from its zip in headless Blender and runs its
operators the way a user clicks them:

  BLENDER_USER_SCRIPTS=DIR blender -b --factory-startup --python tools/blender_addon_check.py -- \\
      facebake_blender.zip FACEBAKE NEUTRAL.obj HAPPY.obj BAKED.glb [CHARACTER.obj|.glb ...]

* NEUTRAL.obj and HAPPY.obj are the built-in head at rest and at EXPR_happiness
  (`facebake eval --au 12=0`, `facebake eval --expression happiness`): the head is
  imported from NEUTRAL.obj and baked with "Bake with facebake"; with the slider
  EXPR_happiness at 1 and a `frame_set`, every vertex must be where HAPPY.obj has it.
* BAKED.glb (`facebake bake`, the built-in head at its base) goes through File >
  Import > facebake bake: the same slider check, and the head must stand on the origin.
* Each CHARACTER (a MakeHuman crowd character) is baked like the head: shape keys,
  a slider that moves the mesh, the NLA tracks.

Every object must end with one shape key per target of the file, every clip on its
own muted NLA track with one strip, and no active action; playing a clip moves the
mesh and "Stop and reset" puts it back. Prints one line per check; exits 1 on a
failure. BLENDER_USER_SCRIPTS keeps the installed add-on out of the user's own
Blender folders. Tested with Debian's Blender 3.4.1.
"""

import json
import os
import struct
import sys
import warnings

import numpy

# Blender 3.4's glTF add-on uses `np.bool`, which numpy 1.24 (Debian 12) removed.
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    if not hasattr(numpy, "bool"):
        numpy.bool = bool

import addon_utils  # noqa: E402
import bpy  # noqa: E402
from mathutils import kdtree  # noqa: E402

np = numpy
# Largest position error accepted against `facebake eval` (float32 files, metres).
TOLERANCE_M = 1e-5
failures = []


def check(condition, message):
    print(f"blender_addon_check: {'ok  ' if condition else 'FAIL'} {message}", flush=True)
    if not condition:
        failures.append(message)
    return condition


def gltf_json(path):
    """The JSON chunk of a .glb."""
    with open(path, "rb") as f:
        data = f.read()
    length, kind = struct.unpack_from("<II", data, 12)
    if data[:4] != b"glTF" or kind != 0x4E4F534A:
        raise ValueError(f"{path}: not a .glb")
    return json.loads(data[20:20 + length])


def obj_positions(path):
    """The `v` lines of an OBJ, in Blender's axes (the importer's default -Z forward,
    Y up: Blender (x, -z, y))."""
    with open(path) as f:
        v = np.array([[float(x) for x in line.split()[1:4]] for line in f if line.startswith("v ")])
    return np.stack([v[:, 0], -v[:, 2], v[:, 1]], axis=1)


def world(obj, evaluated=True):
    """World positions of `obj`'s vertices, with its shape keys and NLA evaluated."""
    src = obj.evaluated_get(bpy.context.evaluated_depsgraph_get()) if evaluated else obj
    me = src.to_mesh()
    co = np.empty(len(me.vertices) * 3)
    me.vertices.foreach_get("co", co)
    src.to_mesh_clear()
    m = np.array(obj.matrix_world)
    return co.reshape(-1, 3) @ m[:3, :3].T + m[:3, 3]


def nearest(points, onto):
    """Index into `onto` of the point nearest each of `points`, and the distances."""
    tree = kdtree.KDTree(len(onto))
    for i, p in enumerate(onto):
        tree.insert(p.tolist(), i)
    tree.balance()
    found = [tree.find(p.tolist()) for p in points]
    return np.array([i for _, i, _ in found]), np.array([d for _, _, d in found])


def clear_scene():
    for o in list(bpy.data.objects):
        bpy.data.objects.remove(o, do_unlink=True)
    for a in list(bpy.data.actions):
        bpy.data.actions.remove(a)
    bpy.context.scene.frame_set(1)


def select(objs):
    for o in bpy.context.view_layer.objects:
        o.select_set(o in objs)
    bpy.context.view_layer.objects.active = objs[0]


def import_mesh(path):
    """Imports an OBJ (an object per `o` line: skin, eyes, teeth, tongue) or a glTF;
    returns the new mesh objects."""
    before = set(bpy.data.objects)
    if path.lower().endswith(".obj"):
        bpy.ops.wm.obj_import(filepath=path)
    else:
        bpy.ops.import_scene.gltf(filepath=path)
    return [o for o in bpy.data.objects if o not in before and o.type == "MESH"]


def check_keys_and_clips(label, objs, baked):
    """Shape keys, NLA tracks and the active action of `objs` against the file."""
    doc = gltf_json(baked)
    names = doc["meshes"][0]["extras"]["targetNames"]
    clips = [a["name"] for a in doc.get("animations", [])]
    for o in objs:
        key = o.data.shape_keys
        have = [kb.name for kb in key.key_blocks[1:]] if key else []
        check(key is not None and set(names) <= set(have),
              f"{label}: {o.name} has {len(have)} shape keys for the file's {len(names)} targets"
              + (f"; missing {sorted(set(names) - set(have))[:5]}" if key and not set(names) <= set(have) else ""))
        ad = key.animation_data if key else None
        tracks = list(ad.nla_tracks) if ad else []
        check(ad is not None and ad.action is None, f"{label}: {o.name} has no active action")
        check(sorted(t.name for t in tracks) == sorted(clips) and all(t.mute and len(t.strips) == 1 for t in tracks)
              and all(t.strips[0].action is not None for t in tracks),
              f"{label}: {len(tracks)} NLA tracks for {len(clips)} clips, each muted with one strip")
    return names, clips


def slider_moves(label, obj, name, moves=True):
    """Sets one slider to 1 and the others to 0, changes frame, and measures; the
    mesh must move when `moves`."""
    kbs = obj.data.shape_keys.key_blocks
    for kb in kbs[1:]:
        kb.value = 0.0
    rest = world(obj)
    kbs[name].value = 1.0
    bpy.context.scene.frame_set(bpy.context.scene.frame_current + 7)
    moved = world(obj)
    largest = float(np.linalg.norm(moved - rest, axis=1).max())
    check(abs(kbs[name].value - 1.0) < 1e-6 and (largest > 1e-3 or not moves),
          f"{label}: slider {name} = 1 holds after frame_set; the mesh moves up to {largest * 1e3:.2f} "
          f"thousandths of a scene unit (mm in a scene in metres)")
    kbs[name].value = 0.0
    bpy.context.scene.frame_set(bpy.context.scene.frame_current + 1)
    return rest, moved


def play_and_stop(label, obj, clip):
    rest = world(obj)
    bpy.ops.facebake.play_clip(clip=clip)
    spans = {c["name"]: c for c in json.loads(obj["facebake_clips"])}
    span = spans[clip]
    bpy.context.scene.frame_set((span["start"] + span["end"]) // 2)
    playing = float(np.linalg.norm(world(obj) - rest, axis=1).max())
    solo = [t.name for t in obj.data.shape_keys.animation_data.nla_tracks if not t.mute]
    check(solo == [clip] and playing > 1e-3, f"{label}: Play {clip}: only its track plays, frames "
          f"{span['start']}-{span['end']}; mid-clip the mesh is {playing * 1e3:.2f} mm from rest")
    bpy.ops.facebake.stop()
    back = float(np.linalg.norm(world(obj) - rest, axis=1).max())
    check(back < 1e-9 and all(t.mute for t in obj.data.shape_keys.animation_data.nla_tracks),
          f"{label}: Stop and reset: every track muted, the mesh back at rest ({back:.2g} m)")


def against_eval(label, obj, neutral, happy, moves=True):
    """EXPR_happiness at 1 against `facebake eval --expression happiness`."""
    rest, moved = slider_moves(label, obj, "EXPR_happiness", moves)
    index, dist = nearest(rest, neutral)
    check(dist.max() <= TOLERANCE_M, f"{label}: every vertex at rest is a vertex of the eval OBJ "
          f"(largest distance {dist.max():.2g} m)")
    err = np.linalg.norm(moved - happy[index], axis=1)
    check(err.max() <= TOLERANCE_M, f"{label}: EXPR_happiness at 1 matches `facebake eval --expression happiness` "
          f"within {err.max() * 1e3:.5f} mm (limit {TOLERANCE_M * 1e3:g} mm) at {len(err)} vertices")


def main(argv):
    if len(argv) < 5:
        print(__doc__, file=sys.stderr)
        return 2
    zip_path, binary, neutral_obj, happy_obj, baked = argv[:5]
    characters = argv[5:]
    bpy.ops.preferences.addon_install(filepath=os.path.abspath(zip_path), overwrite=True)
    addon_utils.enable("facebake", default_set=True)
    enabled = "facebake" in bpy.context.preferences.addons
    if not check(enabled, f"installed and enabled the add-on from {zip_path} in Blender {bpy.app.version_string}"):
        return 1
    bpy.context.preferences.addons["facebake"].preferences.binary = os.path.abspath(binary)
    neutral, happy = obj_positions(neutral_obj), obj_positions(happy_obj)

    # ---- the built-in head, baked from Blender
    clear_scene()
    objs = import_mesh(os.path.abspath(neutral_obj))
    select(objs)
    result = bpy.ops.facebake.bake()
    if check(result == {"FINISHED"}, f"built-in head: Bake with facebake on {', '.join(o.name for o in objs)}"):
        head = max(objs, key=lambda o: len(o.data.vertices))
        names, clips = check_keys_and_clips("built-in head", objs, head["facebake_file"])
        sets = json.loads(head["facebake_sets"])
        counts = {s: sum(1 for n in names if sets.get(n) == s) for s in set(sets.values())}
        check(counts.get("muscles", 0) > 0 and counts.get("facs", 0) > 0 and counts.get("expressions", 0) == 6,
              f"built-in head: keys by set {counts}")
        for o in objs:
            against_eval(f"built-in head {o.name}", o, neutral, happy, o is head)
        addon = sys.modules["facebake"]
        scene = bpy.context.scene
        scene.facebake_set, scene.facebake_search = "expressions", "happ"
        found = [n for n in names if addon.shown(bpy.context, n, sets)]
        scene.facebake_set, scene.facebake_search = "ALL", ""
        check(found == ["EXPR_happiness"], f"built-in head: the panel's set Expressions and search `happ` show {found}")
        if "onset_happiness" in clips:
            play_and_stop("built-in head", head, "onset_happiness")
        # Baking again replaces the keys and tracks instead of adding more.
        ad = head.data.shape_keys.animation_data
        ad.nla_tracks.new().name = "my own track"
        select(objs)
        again = bpy.ops.facebake.bake()
        kept = [t.name for t in ad.nla_tracks if t.name == "my own track"]
        check(again == {"FINISHED"} and len(head.data.shape_keys.key_blocks) == len(names) + 1
              and len(ad.nla_tracks) == len(clips) + 1 and kept == ["my own track"],
              f"built-in head: baking again keeps {len(head.data.shape_keys.key_blocks)} keys and "
              f"{len(ad.nla_tracks)} tracks (the clips and the user's own track)")
        ad.nla_tracks.remove(ad.nla_tracks["my own track"])

    # ---- a file made by `facebake bake`, through File > Import > facebake bake
    clear_scene()
    result = bpy.ops.facebake.import_bake(filepath=os.path.abspath(baked))
    objs = [o for o in bpy.data.objects if o.type == "MESH"]
    if check(result == {"FINISHED"} and len(objs) == 1, f"import {baked}: {len(objs)} keyed object"):
        head = objs[0]
        check_keys_and_clips("imported bake", objs, baked)
        rest = world(head)
        lo, hi = rest.min(0), rest.max(0)
        check(abs(lo[2]) < 1e-4 and abs(lo[0] + hi[0]) < 1e-3 and abs(lo[1] + hi[1]) < 1e-3,
              f"imported bake: the head stands on the origin (lowest point z = {lo[2] * 1e3:.3f} mm, centre "
              f"x {(lo[0] + hi[0]) * 500:.3f} y {(lo[1] + hi[1]) * 500:.3f} mm; top at {hi[2]:.3f} m)")
        shift = np.array(head.matrix_world.translation)
        against_eval("imported bake", head, neutral + shift, happy + shift)

    # ---- MakeHuman characters
    for path in characters:
        clear_scene()
        label = os.path.basename(path)
        objs = import_mesh(os.path.abspath(path))
        if not check(len(objs) > 0, f"{label}: imported {len(objs)} mesh object(s)"):
            continue
        select(objs)
        result = bpy.ops.facebake.bake()
        if check(result == {"FINISHED"}, f"{label}: Bake with facebake on {', '.join(o.name for o in objs)}"):
            keyed = [o for o in objs if o.data.shape_keys]
            check_keys_and_clips(label, keyed, keyed[0]["facebake_file"])
            slider_moves(label, keyed[0], "EXPR_happiness")
    return 1 if failures else 0


def script_args():
    argv = sys.argv
    return argv[argv.index("--") + 1:] if "--" in argv else []


if __name__ == "__main__":
    try:
        code = main(script_args())
    except Exception as e:  # Blender exits 0 after an uncaught exception: exit 1 instead
        import traceback
        traceback.print_exc()
        check(False, f"{type(e).__name__}: {e}")
        code = 1
    if failures:
        print(f"blender_addon_check: {len(failures)} check(s) failed", file=sys.stderr)
    sys.stdout.flush()
    sys.exit(code)
