# Run by tools/godot_check.sh inside a throwaway Godot 3 project that holds the
# imported .glb and expect.json (tools/gltf_expect.mjs: what the file's glTF JSON
# says). Instances the imported scene and checks: each node's MeshInstance has
# every blend shape name exactly once, in file order; the AnimationPlayer has every
# animation by name, one value track per target, ending at the file's last key; and
# after AnimationPlayer.seek(t, true) between two keys, every
# get("blend_shapes/NAME") equals the glTF LINEAR weight. Writes res://positions.bin
# for tools/godot_positions.mjs: each surface's rest positions and, for every target
# in expect.json's positionTargets, its positions at weight 1 (the others at 0), in
# world space, float32 as Godot holds them. Exit 0 pass, 1 mismatch, 2 unreadable input.
extends SceneTree

# float32 key times and weights (Godot 3 stores animation times as float).
const TOLERANCE = 1e-5

var expect_file = "res://expect.json"
var finished = false


func _fail(code, message):
	printerr("godot_check: %s: %s" % [expect_file, message])
	finished = true
	quit(code)


# A script error stops _initialize without quitting: the first frame ends the run.
func _idle(_delta):
	if not finished:
		_fail(1, "stopped on a script error (above)")


func _initialize():
	var f = File.new()
	if f.open(expect_file, File.READ) != OK:
		return _fail(2, "cannot be read")
	var parsed = JSON.parse(f.get_as_text())
	f.close()
	if parsed.error != OK:
		return _fail(2, "not JSON: %s" % parsed.error_string)
	var expect = parsed.result
	expect_file = expect["file"]
	var res = "res://" + expect_file.get_file()
	var packed = load(res)
	if packed == null:
		return _fail(1, "Godot did not import %s" % res)
	var scene = packed.instance()
	get_root().add_child(scene)
	var instances = {}
	for m in expect["meshes"]:
		var mi = scene.find_node(m["nodeName"], true, false)
		if not mi is MeshInstance:
			return _fail(1, "node %s: no MeshInstance of that name" % m["nodeName"])
		var names = m["targetNames"]
		var count = mi.mesh.get_blend_shape_count()
		if count != names.size():
			return _fail(1, "%s: %d blend shapes, the file has %d targets" % [mi.name, count, names.size()])
		for i in range(count):
			if mi.mesh.get_blend_shape_name(i) != names[i]:
				return _fail(1, "%s: blend shape %d is '%s', the file's targetNames[%d] is '%s'"
						% [mi.name, i, mi.mesh.get_blend_shape_name(i), i, names[i]])
		if mi.mesh.get_surface_count() != int(m["primitives"]):
			return _fail(1, "%s: %d surfaces for %d glTF primitives" % [mi.name, mi.mesh.get_surface_count(), m["primitives"]])
		instances[m["nodeName"]] = mi
	var meshes = PoolStringArray()
	for m in expect["meshes"]:
		meshes.append("%s (%d blend shapes in order, %d surfaces)" % [m["nodeName"], m["targetNames"].size(), m["primitives"]])
	var written = _positions(instances[expect["meshes"][0]["nodeName"]], expect["positionTargets"])
	if finished:
		return
	var report = "no animations: no weight sampled"
	if expect["animations"].size() > 0:
		report = _animations(scene, instances, expect)
		if finished:
			return
	print("godot_check: %s: MeshInstance %s; %s; %s" % [expect_file, meshes.join(", "), report, written])
	finished = true
	quit(0)


# Checks the AnimationPlayer against the file's animations and one sampled weight
# vector; returns the report, or calls _fail.
func _animations(scene, instances, expect):
	var player = scene.find_node("AnimationPlayer", true, false)
	if not player is AnimationPlayer:
		return _fail(1, "no AnimationPlayer in the imported scene")
	var listed = Array(player.get_animation_list())
	if listed.size() != expect["animations"].size():
		return _fail(1, "%d animations in the AnimationPlayer for %d in the file" % [listed.size(), expect["animations"].size()])
	var file_order = true
	for i in range(listed.size()):
		var a = expect["animations"][i]
		if listed.count(a["name"]) != 1:
			return _fail(1, "animation %s: listed %d times, expected once" % [a["name"], listed.count(a["name"])])
		file_order = file_order and listed[i] == a["name"]
		var length = player.get_animation(a["name"]).length
		if abs(length - a["duration"]) > TOLERANCE:
			return _fail(1, "animation %s: length %f s, the file's last key is at %f s" % [a["name"], length, a["duration"]])
	var sample = expect["sample"]
	var mi = instances[sample["nodeName"]]
	var anim = player.get_animation(sample["clip"])
	var shape_count = mi.mesh.get_blend_shape_count()
	var tracks = 0
	for k in range(anim.get_track_count()):
		if str(anim.track_get_path(k)).begins_with(str(scene.get_path_to(mi)) + ":blend_shapes/"):
			tracks += 1
	if tracks != shape_count:
		return _fail(1, "%s: %d blend shape tracks on %s for %d targets" % [sample["clip"], tracks, mi.name, shape_count])
	player.play(sample["clip"])
	player.seek(sample["t"], true)
	var worst = 0.0
	for i in range(shape_count):
		var name = mi.mesh.get_blend_shape_name(i)
		var got = mi.get("blend_shapes/" + name)
		if typeof(got) != TYPE_REAL:
			return _fail(1, "%s: no blend_shapes/%s property" % [mi.name, name])
		var error = abs(got - sample["weights"][i])
		if not error <= TOLERANCE:
			return _fail(1, "%s at t = %f s: blend_shapes/%s = %f, glTF LINEAR weight %f" % [sample["clip"], sample["t"], name, got, sample["weights"][i]])
		worst = max(worst, error)
	var order = "file order"
	if not file_order:
		order = "sorted by name, not in file order" if _sorted(listed) else "not in file order"
	return ("%d animations (%s, tracks %s:blend_shapes/NAME); %s at %.4f s: %d weights match the LINEAR weights (max error %.9f)"
			% [listed.size(), order, scene.get_path_to(mi), sample["clip"], sample["t"], shape_count, worst])


# Writes res://positions.bin: the target count, then per surface its vertex count and
# rest positions, then per target its name and every surface's positions at weight 1,
# in the mesh's own frame (the node's transform, e.g. `bake --origin base`'s
# translation, left out), as facebake validate compares them.
# Godot's blend shape arrays are absolute in BLEND_SHAPE_MODE_NORMALIZED (Godot 3's
# import) and deltas in RELATIVE.
func _positions(mi, targets):
	var mesh = mi.mesh
	var out = File.new()
	if out.open("res://positions.bin", File.WRITE) != OK:
		return _fail(2, "cannot write res://positions.bin")
	var relative = mesh.blend_shape_mode == Mesh.BLEND_SHAPE_MODE_RELATIVE
	var bases = []
	out.store_32(targets.size())
	out.store_32(mesh.get_surface_count())
	for s in range(mesh.get_surface_count()):
		var base = mesh.surface_get_arrays(s)[Mesh.ARRAY_VERTEX]
		bases.append(base)
		out.store_32(base.size())
		for v in base:
			out.store_float(v.x)
			out.store_float(v.y)
			out.store_float(v.z)
	for name in targets:
		var k = -1
		for i in range(mesh.get_blend_shape_count()):
			if mesh.get_blend_shape_name(i) == name:
				k = i
		if k < 0:
			return _fail(1, "no blend shape %s" % name)
		var utf8 = name.to_utf8()
		out.store_32(utf8.size())
		out.store_buffer(utf8)
		for s in range(mesh.get_surface_count()):
			var shape = mesh.surface_get_blend_shape_arrays(s)[k][Mesh.ARRAY_VERTEX]
			if shape.size() != bases[s].size():
				return _fail(1, "%s: surface %d has %d blend shape vertices for %d" % [name, s, shape.size(), bases[s].size()])
			for i in range(shape.size()):
				var v = shape[i]
				if relative:
					v = bases[s][i] + v
				out.store_float(v.x)
				out.store_float(v.y)
				out.store_float(v.z)
	out.close()
	return "positions of %d targets at weight 1 written (%s)" % [targets.size(), "relative" if relative else "normalized"]


func _sorted(names):
	var copy = names.duplicate()
	copy.sort()
	return copy == names
