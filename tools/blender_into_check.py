"""Imports a `bake --into` output (tests/into.rs leaves them in target/into-check)
with Blender's glTF importer, headless, and checks that the head object has
facebake's shape keys (and the body and hat none), the skeleton, materials and the
user's own animation came through, and that each checked shape key at 1, in world
space, lands on `facebake eval` of the same pose (DIR/eval_*.obj, glTF's +Y up:
glTF (x, y, z) = Blender (x, z, -y)).

  blender -b --factory-startup --python tools/blender_into_check.py -- [DIR]

Tested with Debian's blender 3.4.1 (`apt-get install blender python3-numpy`).
Exits 1 on a failure.
"""

import os
import sys
import warnings

import numpy

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    if not hasattr(numpy, "bool"):
        numpy.bool = bool

import bpy  # noqa: E402
from mathutils import kdtree  # noqa: E402

TOLERANCE_MM = 0.005
EVALS = ["EXPR_happiness", "happy", "blink", "aa"]
argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
folder = argv[0] if argv else "target/into-check"
failures = []


def check(ok, message):
    print(f"blender_into_check: {'ok  ' if ok else 'FAIL'} {message}", flush=True)
    if not ok:
        failures.append(message)


def read_obj(path):
    with open(path) as f:
        return [tuple(float(x) for x in line.split()[1:4]) for line in f if line.startswith("v ")]


path = os.path.join(folder, "out", "character.glb")
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=path)
objects = list(bpy.data.objects)
meshes = [o for o in objects if o.type == "MESH"]
keyed = [o for o in meshes if o.data.shape_keys and "EXPR_happiness" in o.data.shape_keys.key_blocks]
check(len(keyed) == 1, f"{path}: one object with facebake's shape keys (got {[o.name for o in keyed]})")
others = [o for o in meshes if o not in keyed]
check(all(o.data.shape_keys is None for o in others),
      f"the other meshes ({', '.join(o.name for o in others)}) have no shape keys")
armatures = [o for o in objects if o.type == "ARMATURE"]
bones = sum(len(a.data.bones) for a in armatures)
check(bones >= 17, f"the skeleton: {bones} bones in {len(armatures)} armature(s)")
materials = sorted(m.name for m in bpy.data.materials)
check(all(n in materials for n in ["Face", "Inner", "Cloth", "Felt"]), f"materials {materials}")
check(bpy.data.images and len(bpy.data.images) >= 1, f"images: {[i.name for i in bpy.data.images]}")
actions = [a.name for a in bpy.data.actions]
check(any(a.startswith("Nod") for a in actions) and any(a.startswith("onset_happiness") for a in actions),
      f"{len(actions)} actions incl. the user's Nod and onset_happiness")
if not keyed:
    sys.exit(1)
head = keyed[0]
blocks = head.data.shape_keys.key_blocks
print(f"blender_into_check: {head.name}: {len(blocks) - 1} shape keys, {len(head.data.vertices)} vertices, "
      f"parent {head.parent.name if head.parent else None}")
# The importer makes a clip the active action; sliders hold only without it.
for o in objects:
    if o.animation_data:
        o.animation_data.action = None
if head.data.shape_keys.animation_data:
    head.data.shape_keys.animation_data.action = None
# The skeleton at the file's rest: the user's Nod at its first key (no rotation).
nod = next(a for a in bpy.data.actions if a.name.startswith("Nod"))
for a in armatures:
    a.animation_data_create().action = nod
bpy.context.scene.frame_set(int(nod.frame_range[0]))


def world_positions():
    bpy.context.view_layer.update()
    graph = bpy.context.evaluated_depsgraph_get()
    ev = head.evaluated_get(graph)
    mesh = ev.to_mesh()
    m = ev.matrix_world
    out = [tuple((m @ v.co)) for v in mesh.vertices]
    ev.to_mesh_clear()
    return [(x, z, -y) for x, y, z in out]


for b in blocks:
    b.value = 0.0
rest = read_obj(os.path.join(folder, "eval_rest.obj"))
tree = kdtree.KDTree(len(rest))
for i, p in enumerate(rest):
    tree.insert(p, i)
tree.balance()
at_rest = world_positions()
matched = []
worst_rest = 0.0
for p in at_rest:
    _, i, d = tree.find(p)
    matched.append(i)
    worst_rest = max(worst_rest, d)
check(worst_rest <= 1e-5, f"every vertex at rest on facebake eval's rest, largest gap {worst_rest * 1000:.5f} mm")
for name in EVALS:
    for b in blocks:
        b.value = 1.0 if b.name == name else 0.0
    want = read_obj(os.path.join(folder, f"eval_{name}.obj"))
    got = world_positions()
    err = max(max(abs(g[c] - want[i][c]) for c in range(3)) for g, i in zip(got, matched)) * 1000
    check(err <= TOLERANCE_MM, f"{name} at 1 against facebake eval in the file's space: {err:.5f} mm")
sys.exit(1 if failures else 0)
