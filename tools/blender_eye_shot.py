# Renders the character's left eye (or the mouth) of a baked file in Blender
# (Cycles on the CPU, the imported materials as they are, a sun and a grey sky;
# orthographic, 6 cm across, 7 cm for the mouth), optionally with shape keys at 1
# (`A+B` for several), as a user sees the asset after a plain import; framed from
# the eyeball's and the teeth's world positions. Made docs/images/eye_texture.png
# and (with `mouth`, EXPR_anger) docs/images/teeth.png. SHAPE_KEY `-` for none.
#   blender -b --factory-startup --python tools/blender_eye_shot.py -- FILE.glb OUT.png [SHAPE_KEY[+KEY…]] [eye|mouth]
import sys

import numpy

numpy.bool = bool  # Debian's Blender 3.4 glTF add-on still uses numpy.bool
import bpy  # noqa: E402

argv = sys.argv[sys.argv.index("--") + 1:]
if len(argv) < 2 or (len(argv) > 3 and argv[3] not in ("eye", "mouth")):
    sys.exit("usage: blender -b --python tools/blender_eye_shot.py -- FILE.glb OUT.png [SHAPE_KEY[+KEY…]|-] [eye|mouth]")
glb, out = argv[0], argv[1]
shape_keys = argv[2].split("+") if len(argv) > 2 and argv[2] != "-" else []
mouth = len(argv) > 3 and argv[3] == "mouth"
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=glb)
scene = bpy.context.scene
scene.render.engine = "CYCLES"
scene.cycles.device, scene.cycles.samples, scene.cycles.use_denoising = "CPU", 32, False
world = bpy.data.worlds.new("sky")
world.color = (0.12, 0.12, 0.12)
scene.world = world
scene.view_settings.view_transform = "Standard"
sun = bpy.data.objects.new("sun", bpy.data.lights.new("sun", "SUN"))
sun.data.energy = 2.5
sun.rotation_euler = (1.1, 0.0, 0.5)
scene.collection.objects.link(sun)
scene.render.resolution_x, scene.render.resolution_y = 640, 400
camera = bpy.data.cameras.new("eye")
camera.type, camera.ortho_scale = "ORTHO", 0.07 if mouth else 0.06
rig = bpy.data.objects.new("eye", camera)
scene.collection.objects.link(rig)
scene.camera = rig

for ob in scene.objects:
    keys = ob.data.shape_keys if ob.type == "MESH" else None
    if keys:
        # The importer puts the first clip on the shape keys; its curves key every
        # weight and would override the one set here.
        keys.animation_data_clear()
        for key in shape_keys:
            if key not in keys.key_blocks:
                sys.exit(f"{glb}: no shape key {key}")
            keys.key_blocks[key].value = 1.0


def world_points(material):
    """Every vertex of a face with `material` (the importer's name, maybe with a
    `.001` suffix), posed by the shape keys, in world coordinates: with the node's
    transform (a bake with `--origin base`, the default for the built-in head,
    moves the node)."""
    points = []
    depsgraph = bpy.context.evaluated_depsgraph_get()
    for ob in scene.objects:
        if ob.type != "MESH":
            continue
        posed = ob.evaluated_get(depsgraph)
        data = posed.to_mesh()
        slots = {i for i, m in enumerate(ob.data.materials) if m and m.name.split(".")[0] == material}
        used = {v for f in data.polygons if f.material_index in slots for v in f.vertices}
        points += [posed.matrix_world @ data.vertices[v].co for v in used]
        posed.to_mesh_clear()
    if not points:
        sys.exit(f"{glb}: no faces with the material `{material}` to frame")
    return points


def middle(points):
    lo = [min(p[k] for p in points) for k in range(3)]
    hi = [max(p[k] for p in points) for k in range(3)]
    return [(a + b) / 2 for a, b in zip(lo, hi)]


# Blender's axes: the face looks along -Y, up is +Z, the character's left +X. The
# eye: the middle of the eyeball on the character's left; the mouth: the middle of
# the teeth in the pose (both arches: between the lips). The camera looks
# along +Y from a metre in front.
if mouth:
    centre = middle(world_points("teeth"))
else:
    eyes = world_points("eye")
    mid_x = middle(eyes)[0]
    centre = middle([p for p in eyes if p.x > mid_x])
rig.location = (centre[0], centre[1] - 1.0, centre[2])
rig.rotation_euler = (1.5708, 0.0, 0.0)
scene.render.filepath = out
bpy.ops.render.render(write_still=True)
