#!/usr/bin/env python3
"""Checks a baked file and eval OBJs with three Python readers, and writes positions
for `facebake validate FILE --external OUT.json` to compare with the model.

  python3 tools/python_check.py out/facebake_head.glb out/happiness.obj [more.obj ...] \
      --positions out/pygltflib.json

- trimesh loads the glTF and each OBJ: vertex and triangle counts as the files declare
  (OBJ quads count as corners - 2 triangles), bounds in metres (head 0.2-0.3 m tall,
  |x| <= 0.1 m), no degenerate triangles (area < DEGENERATE_M2).
- pymeshlab loads each OBJ and the glTF (its build reads .glb/.gltf into one layer):
  the same vertex and triangle counts.
- pygltflib reads the glTF; the accessors, sparse ones included, are decoded here
  with numpy from the bufferViews (pygltflib does not decode them), checked against
  their declared min/max; morph targets and animation samplers are checked, the
  samplers are evaluated with the specification's STEP / LINEAR / CUBICSPLINE
  interpolation (implemented here), and the positions base + sum(w_j * delta_j) at
  0.13, 0.37, 0.5, 0.71, 0.94 of the clips tools/threejs_check.mjs picks are written
  in the JSON format of src/validate/external.rs.

Prints one line per check; exits 1 if any check fails, 2 on bad usage.
Packages: tools/requirements.txt. Also reads .gltf files (external .bin or data URIs).
"""

import argparse
import base64
import json
import os
import sys
import warnings
from importlib.metadata import version

import numpy as np

# trimesh's texture code warns on all-NaN vertex colours; it is not a finding here.
warnings.filterwarnings("ignore", category=RuntimeWarning, module=r"trimesh\..*")

import pygltflib  # noqa: E402
import pymeshlab  # noqa: E402
import trimesh  # noqa: E402

# The same clips and clip fractions as tools/threejs_check.mjs.
PICKS = ["onset_happiness", "offset_surprise", "emotion_01_surprise",
         "emotion_33_determination", "timeline_story"]
FRACTIONS = [0.13, 0.37, 0.5, 0.71, 0.94]
# Head height (y extent) and half width in metres.
HEIGHT_M = (0.2, 0.3)
HALF_WIDTH_M = 0.1
# A triangle with less area than this (1e-4 mm^2) is degenerate; none is allowed.
# (The built-in head's smallest triangle is about 0.055 mm^2.)
DEGENERATE_M2 = 1e-10

failures = []


def ok(message):
    print(f"python_check: ok   {message}", flush=True)


def fail(message):
    failures.append(message)
    print(f"python_check: FAIL {message}", flush=True)


def check(condition, message):
    (ok if condition else fail)(message)
    return condition


# ------------------------------------------------------------------ declared counts

def obj_declared(path):
    """Vertices (`v` lines), polygons (`f` lines) and triangles (sum of corners - 2)."""
    vertices = polygons = triangles = 0
    with open(path, encoding="utf-8") as f:
        for line in f:
            parts = line.split()
            if not parts:
                continue
            if parts[0] == "v":
                vertices += 1
            elif parts[0] == "f":
                polygons += 1
                triangles += len(parts) - 3
    return vertices, polygons, triangles


# ------------------------------------------------------------------ glTF decoding

COMPONENT = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16,
             5125: np.uint32, 5126: np.float32}
COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}


def load_buffers(gltf, path):
    """The bytes of every buffer: the GLB's BIN chunk, an external file or a data URI."""
    out = []
    for i, b in enumerate(gltf.buffers):
        if b.uri is None:
            if i != 0:
                raise ValueError(f"buffer {i} has no uri and is not the GLB's first buffer")
            data = gltf.binary_blob()
            if data is None:
                raise ValueError("buffer 0 has no uri and the file has no BIN chunk")
        elif b.uri.startswith("data:"):
            data = base64.b64decode(b.uri.split(",", 1)[1])
        else:
            from urllib.parse import unquote
            with open(os.path.join(os.path.dirname(path), unquote(b.uri)), "rb") as f:
                data = f.read()
        if len(data) < b.byteLength:
            raise ValueError(f"buffer {i}: {len(data)} bytes, byteLength {b.byteLength}")
        out.append(np.frombuffer(data, dtype=np.uint8))
    return out


def read_view(gltf, buffers, view_index, byte_offset, dtype, ncomp, count, what):
    """`count` elements of `ncomp` components of `dtype` from a bufferView, with its stride."""
    view = gltf.bufferViews[view_index]
    dtype = np.dtype(dtype).newbyteorder("<")
    elem = dtype.itemsize * ncomp
    if ncomp in (4, 9) and dtype.itemsize < 4 and what.startswith("MAT"):
        raise NotImplementedError(f"{what}: padded matrix columns are not decoded")
    stride = view.byteStride or elem
    start = (view.byteOffset or 0) + (byte_offset or 0)
    end = start + (stride * (count - 1) + elem if count else 0)
    if end > (view.byteOffset or 0) + view.byteLength:
        raise ValueError(f"{what}: reads past the end of bufferView {view_index}")
    if start % dtype.itemsize:
        raise ValueError(f"{what}: offset {start} not aligned to {dtype.itemsize} bytes")
    raw = buffers[view.buffer][start:end]
    if stride == elem:
        return np.frombuffer(raw.tobytes(), dtype=dtype).reshape(count, ncomp)
    rows = np.lib.stride_tricks.as_strided(raw, shape=(count, elem), strides=(stride, 1))
    return np.frombuffer(rows.tobytes(), dtype=dtype).reshape(count, ncomp)


def normalize(values, ctype):
    """glTF's normalized integer to float conversion."""
    if ctype == 5121:
        return values / 255.0
    if ctype == 5123:
        return values / 65535.0
    if ctype == 5120:
        return np.maximum(values / 127.0, -1.0)
    if ctype == 5122:
        return np.maximum(values / 32767.0, -1.0)
    raise ValueError(f"componentType {ctype} cannot be normalized")


def decode_accessor(gltf, buffers, index, stats):
    """An accessor as a (count, components) array, sparse substitution applied."""
    a = gltf.accessors[index]
    what = f"accessor {index}"
    ncomp = COMPONENTS[a.type]
    dtype = COMPONENT[a.componentType]
    if a.bufferView is not None:
        out = read_view(gltf, buffers, a.bufferView, a.byteOffset, dtype, ncomp, a.count,
                        f"{a.type} {what}").copy()
    else:
        out = np.zeros((a.count, ncomp), dtype=dtype)
    if a.sparse is not None:
        s = a.sparse
        idx = read_view(gltf, buffers, s.indices.bufferView, s.indices.byteOffset,
                        COMPONENT[s.indices.componentType], 1, s.count,
                        f"{what} sparse indices")[:, 0].astype(np.int64)
        vals = read_view(gltf, buffers, s.values.bufferView, s.values.byteOffset, dtype,
                         ncomp, s.count, f"{what} sparse values")
        if s.count and (np.any(np.diff(idx) <= 0) or idx[-1] >= a.count or idx[0] < 0):
            raise ValueError(f"{what}: sparse indices not strictly increasing within count")
        out[idx] = vals
        stats["sparse"] += 1
        stats["sparse_values"] += s.count
    else:
        stats["dense"] += 1
    if (a.min or a.max) and a.count:  # pygltflib gives [] for an absent min/max
        stats["bounded"] += 1
        for name, want, got in (("min", a.min, out.min(axis=0)), ("max", a.max, out.max(axis=0))):
            if not want:
                continue
            want = np.asarray(want, dtype=np.float64).astype(dtype)
            if not np.array_equal(want, got):
                stats["bound_mismatch"].append(
                    f"{what} {name} {want.tolist()} decoded {got.tolist()}")
    if a.normalized:
        out = normalize(out.astype(np.float64), a.componentType)
    return out


# ------------------------------------------------------------------ interpolation

def sample(interpolation, times, outputs, t):
    """The glTF 2.0 sampler value at `t` (Appendix C). `outputs` is (keys, width), or
    (keys, 3, width) [in-tangent, value, out-tangent] for CUBICSPLINE. Before the first
    key the first value holds; after the last key, the last value."""
    n = len(times)
    value = (lambda k: outputs[k, 1]) if interpolation == "CUBICSPLINE" else (lambda k: outputs[k])
    if t <= times[0]:
        return value(0).astype(np.float64)
    if t >= times[n - 1]:
        return value(n - 1).astype(np.float64)
    k = int(np.searchsorted(times, t, side="right")) - 1  # t_k <= t < t_{k+1}
    td = float(times[k + 1]) - float(times[k])
    u = (t - float(times[k])) / td
    v0 = value(k).astype(np.float64)
    v1 = value(k + 1).astype(np.float64)
    if interpolation == "STEP":
        return v0
    if interpolation == "LINEAR":
        return (1.0 - u) * v0 + u * v1
    if interpolation == "CUBICSPLINE":
        b0 = outputs[k, 2].astype(np.float64)  # out-tangent of key k
        a1 = outputs[k + 1, 0].astype(np.float64)  # in-tangent of key k + 1
        u2, u3 = u * u, u * u * u
        return ((2 * u3 - 3 * u2 + 1) * v0 + td * (u3 - 2 * u2 + u) * b0
                + (-2 * u3 + 3 * u2) * v1 + td * (u3 - u2) * a1)
    raise ValueError(f"unknown interpolation {interpolation}")


def interpolation_self_test():
    """Known answers: STEP holds, LINEAR blends, CUBICSPLINE with tangents equal to the
    slope of a line reproduces the line, and with zero tangents gives smoothstep."""
    times = np.array([0.0, 1.0, 3.0], dtype=np.float32)
    vals = np.array([[0.0, 2.0], [1.0, 0.0], [5.0, 4.0]], dtype=np.float32)
    errs = []

    def near(got, want, label):
        if not np.allclose(got, want, atol=1e-12):
            errs.append(f"{label}: got {got}, want {want}")

    near(sample("STEP", times, vals, 0.99), vals[0], "STEP")
    near(sample("STEP", times, vals, 2.0), vals[1], "STEP")
    near(sample("LINEAR", times, vals, 2.0), [3.0, 2.0], "LINEAR")
    near(sample("LINEAR", times, vals, -1.0), vals[0], "LINEAR before")
    near(sample("LINEAR", times, vals, 9.0), vals[2], "LINEAR after")
    line = lambda t: np.array([2.0 * t + 1.0, -0.5 * t])  # noqa: E731
    slope = np.array([2.0, -0.5])
    cubic = np.stack([np.stack([slope, line(t), slope]) for t in times])
    for t in (0.25, 1.7, 2.9):
        near(sample("CUBICSPLINE", times, cubic, t), line(t), f"CUBICSPLINE line t={t}")
    flat = np.stack([np.stack([[0.0], [v], [0.0]]) for v in (0.0, 1.0, 1.0)])
    u = 0.3
    near(sample("CUBICSPLINE", times, flat, u), [3 * u * u - 2 * u ** 3], "CUBICSPLINE smoothstep")
    return errs


# ------------------------------------------------------------------ the checks

def check_bounds(label, lo, hi):
    height = hi[1] - lo[1]
    check(HEIGHT_M[0] <= height <= HEIGHT_M[1]
          and -HALF_WIDTH_M <= lo[0] and hi[0] <= HALF_WIDTH_M,
          f"{label}: bounds in metres: height {height:.4f} m (want {HEIGHT_M[0]}-{HEIGHT_M[1]}),"
          f" x {lo[0]:+.4f}..{hi[0]:+.4f} m (want within +-{HALF_WIDTH_M})")


def degenerate_report(label, meshes):
    """meshes: [(name, trimesh.Trimesh)]; zero-area triangles must be none."""
    parts = []
    total = 0
    for name, m in meshes:
        area = m.area_faces
        bad = int(np.count_nonzero(area < DEGENERATE_M2))
        total += bad
        parts.append(f"{name} {bad} (min {area.min() * 1e6:.4f} mm^2)" if len(area) else f"{name} no faces")
    check(total == 0, f"{label}: degenerate triangles (area < {DEGENERATE_M2 * 1e6:g} mm^2): "
          + ", ".join(parts))


def trimesh_obj(path, declared):
    v, polys, tris = declared
    mesh = trimesh.load(path, force="mesh", process=False, maintain_order=True)
    check(len(mesh.vertices) == v and len(mesh.faces) == tris,
          f"trimesh {path}: {len(mesh.vertices)} vertices, {len(mesh.faces)} triangles"
          f" (file: {v} v lines, {polys} f lines = {tris} triangles)")
    check_bounds(f"trimesh {path}", *mesh.bounds)
    degenerate_report(f"trimesh {path}", [("all", mesh)])


def pymeshlab_load(path, declared_v, declared_t, label):
    ms = pymeshlab.MeshSet()
    try:
        ms.load_new_mesh(path)
    except pymeshlab.PyMeshLabException as e:
        if path.lower().endswith((".glb", ".gltf")):
            print(f"python_check: skip pymeshlab {path}: this pymeshlab build cannot load it ({e})")
            return
        raise
    v = sum(ms.mesh(i).vertex_number() for i in range(ms.mesh_number()))
    t = sum(ms.mesh(i).face_number() for i in range(ms.mesh_number()))
    check(v == declared_v and t == declared_t,
          f"pymeshlab {path}: {ms.mesh_number()} layer(s), {v} vertices, {t} triangles"
          f" ({label}: {declared_v}, {declared_t})")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("gltf", metavar="GLB", help="baked .glb (or .gltf)")
    ap.add_argument("objs", metavar="OBJ", nargs="+", help="facebake eval OBJ (metres)")
    ap.add_argument("--positions", metavar="OUT.json", required=True,
                    help="where to write positions for facebake validate --external")
    args = ap.parse_args()
    path = args.gltf

    err = interpolation_self_test()
    check(not err, "STEP/LINEAR/CUBICSPLINE interpolation self-test"
          + (": " + "; ".join(err) if err else " (known answers)"))

    # ---- pygltflib: structure and the file's declared counts
    gltf = pygltflib.GLTF2().load(path)
    buffers = load_buffers(gltf, path)
    stats = {"sparse": 0, "dense": 0, "sparse_values": 0, "bounded": 0, "bound_mismatch": []}
    cache = {}

    def acc(i):
        if i not in cache:
            cache[i] = decode_accessor(gltf, buffers, i, stats)
        return cache[i]

    if not check(len(gltf.meshes) == 1 and len(gltf.nodes) >= 1 and gltf.nodes[0].mesh == 0,
                 f"pygltflib {path}: {len(gltf.meshes)} mesh, node 0 holds mesh {gltf.nodes[0].mesh}"
                 f" ({gltf.meshes[0].name!r})"):
        return
    mesh = gltf.meshes[0]
    prims = mesh.primitives
    names = (mesh.extras or {}).get("targetNames") or []
    groups = [((p.extras or {}).get("facebake") or {}).get("group", f"#{i}") for i, p in enumerate(prims)]
    declared_v = [gltf.accessors[p.attributes.POSITION].count for p in prims]
    declared_t = []
    for p in prims:
        mode = 4 if p.mode is None else p.mode
        n = gltf.accessors[p.indices].count if p.indices is not None else declared_v[len(declared_t)]
        declared_t.append(n // 3 if mode == 4 else -1)
    node = gltf.nodes[0]
    check(node.matrix is None and node.rotation is None and node.scale is None,
          f"pygltflib: node 0 has no rotation, scale or matrix (positions are mesh space; translation "
          f"{node.translation} from bake --origin)")

    # ---- trimesh: the glTF
    scene = trimesh.load(path, force="scene", process=False)
    geoms = list(scene.geometry.values())
    tv = sum(len(g.vertices) for g in geoms)
    tt = sum(len(g.faces) for g in geoms)
    check(len(geoms) == len(prims) and tv == sum(declared_v) and tt == sum(declared_t),
          f"trimesh {path}: {len(geoms)} geometries, {tv} vertices, {tt} triangles"
          f" (file: {len(prims)} primitives, {sum(declared_v)} POSITION, {sum(declared_t)} indices/3)")
    check_bounds(f"trimesh {path}", *scene.bounds)
    degenerate_report(f"trimesh {path}", list(zip(groups, geoms)) if len(geoms) == len(prims)
                      else list(scene.geometry.items()))

    # ---- pygltflib: accessors, targets, samplers
    base = [acc(p.attributes.POSITION).astype(np.float32) for p in prims]
    tris_ok = True
    for i, p in enumerate(prims):
        ind = acc(p.indices)[:, 0] if p.indices is not None else None
        if ind is not None and (ind.max() >= declared_v[i] or len(ind) % 3):
            tris_ok = False
    check(tris_ok, f"pygltflib: indices of {len(prims)} primitives in range, whole triangles")
    same = len(geoms) == len(prims) and all(
        any(g.vertices.shape == b.shape and np.array_equal(g.vertices, b.astype(np.float64))
            for g in geoms) for b in base)
    check(same, "trimesh and pygltflib decode the same POSITION values for every primitive")

    n_targets = len(names)
    counts_ok = all(len(p.targets or []) == n_targets for p in prims)
    check(n_targets > 0 and counts_ok and (mesh.weights is None or len(mesh.weights) == n_targets)
          and len(set(names)) == n_targets,
          f"pygltflib: {n_targets} unique targetNames, {[len(p.targets or []) for p in prims]}"
          f" targets per primitive, {len(mesh.weights or [])} default weights")
    if not counts_ok or n_targets == 0:
        return
    deltas = []  # per primitive: (targets, vertices, 3)
    bad = []
    for i, p in enumerate(prims):
        d = []
        for j, t in enumerate(p.targets):
            pos = acc(t["POSITION"]).astype(np.float64)
            if pos.shape != (declared_v[i], 3) or not np.isfinite(pos).all():
                bad.append(f"{groups[i]} target {j} POSITION shape {pos.shape}")
            if "NORMAL" in t:
                nrm = acc(t["NORMAL"])
                if nrm.shape != (declared_v[i], 3) or not np.isfinite(nrm).all():
                    bad.append(f"{groups[i]} target {j} NORMAL shape {nrm.shape}")
            d.append(pos)
        deltas.append(np.stack(d))
    check(not bad, f"pygltflib: morph targets decode to vertex-count VEC3 POSITION/NORMAL deltas"
          + (": " + "; ".join(bad[:5]) if bad else ""))
    max_delta = max(float(np.abs(d).max()) for d in deltas)
    moved = sum(int(np.count_nonzero(np.abs(d).sum(axis=(0, 2)))) for d in deltas)
    print(f"python_check: info largest target delta {max_delta * 1e3:.2f} mm; {moved} of "
          f"{sum(declared_v)} vertices move in some target")

    anims = gltf.animations or []
    clips = {}
    problems = []
    interps = set()
    for a in anims:
        if len(a.channels) != 1 or len(a.samplers) != 1:
            problems.append(f"{a.name}: {len(a.channels)} channels, {len(a.samplers)} samplers")
            continue
        ch = a.channels[0]
        if ch.target.node != 0 or ch.target.path != "weights" or ch.sampler != 0:
            problems.append(f"{a.name}: channel targets node {ch.target.node} {ch.target.path}")
            continue
        s = a.samplers[0]
        interp = s.interpolation or "LINEAR"
        interps.add(interp)
        times = acc(s.input)[:, 0].astype(np.float64)
        out = acc(s.output).astype(np.float64)[:, 0]
        per_key = n_targets * (3 if interp == "CUBICSPLINE" else 1)
        if len(times) == 0 or np.any(np.diff(times) <= 0) or times[0] < 0:
            problems.append(f"{a.name}: input times not strictly increasing from >= 0")
            continue
        if len(out) != per_key * len(times):
            problems.append(f"{a.name}: {len(out)} outputs for {len(times)} keys x {per_key}")
            continue
        shape = (len(times), 3, n_targets) if interp == "CUBICSPLINE" else (len(times), n_targets)
        clips[a.name] = (interp, times, out.reshape(shape))
    check(not problems and len(clips) == len(anims),
          f"pygltflib: {len(anims)} animations, each one {'/'.join(sorted(interps))} sampler on "
          f"node 0 weights, {sum(len(c[1]) for c in clips.values())} keys"
          + (": " + "; ".join(problems[:5]) if problems else ""))
    check(not stats["bound_mismatch"],
          f"pygltflib: decoded {stats['dense']} dense + {stats['sparse']} sparse accessors "
          f"({stats['sparse_values']} sparse values) from bufferViews; {stats['bounded']} declared "
          f"min/max match the decoded values"
          + (": " + "; ".join(stats["bound_mismatch"][:3]) if stats["bound_mismatch"] else ""))

    # ---- positions at the clip times three.js samples
    picks = [n for n in PICKS if n in clips] or list(clips)[:2]
    samples = []
    wmax = 0.0
    for name in picks:
        interp, times, out = clips[name]
        duration = float(times[-1])
        for f in FRACTIONS:
            t = f * duration
            w = sample(interp, times, out, t)
            wmax = max(wmax, float(np.abs(w).max()))
            positions = [(b.astype(np.float64) + np.einsum("j,jvc->vc", w, d)).ravel().tolist()
                         for b, d in zip(base, deltas)]
            samples.append({"clip": name, "t": t, "positions": positions})
    check(len(samples) > 0, f"pygltflib: {len(samples)} samples of {len(picks)} clips "
          f"({', '.join(picks)}); largest |weight| {wmax:.3f}")
    doc = {"reader": f"pygltflib {version('pygltflib')}", "file": path,
           "base": [b.astype(np.float64).ravel().tolist() for b in base], "samples": samples}
    with open(args.positions, "w", encoding="utf-8") as f:
        json.dump(doc, f)
    ok(f"wrote {args.positions} ({os.path.getsize(args.positions) / 1e6:.1f} MB)")

    # ---- pymeshlab: the glTF
    pymeshlab_load(path, sum(declared_v), sum(declared_t), "file: POSITION, indices/3")

    # ---- the OBJs
    for obj in args.objs:
        declared = obj_declared(obj)
        trimesh_obj(obj, declared)
        pymeshlab_load(obj, declared[0], declared[2], "file: v lines, triangles")

    versions = ", ".join(f"{p} {version(p)}" for p in ("trimesh", "pymeshlab", "pygltflib", "numpy"))
    if failures:
        print(f"python_check: {path}: {len(failures)} check(s) failed ({versions})", file=sys.stderr)
        for m in failures:
            print(f"  {m}", file=sys.stderr)
        return 1
    print(f"python_check: {path}: all checks passed ({versions})")
    return 0


if __name__ == "__main__":
    try:
        code = main()
    except Exception as e:  # a reader that cannot load the file at all is a failure too
        import traceback
        traceback.print_exc()
        print(f"python_check: FAIL {type(e).__name__}: {e}", file=sys.stderr)
        code = 1
    if code is None:
        code = 1 if failures else 0
    sys.exit(code)
