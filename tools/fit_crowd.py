#!/usr/bin/env python3
"""MakeHuman characters with their topology taken away, to check `facebake fit`.

For each character (anny's CC0 hm08 data, blended as tools/characters.py does;
chosen far apart: child, old, heavy, thin, each sex) this writes
  NAME-native.obj   the body without helpers, with eyes, teeth and tongue
                    (facebake recognises it by topology: the native hm08 rig)
  NAME-TOPO.obj     its head (faces above the neck) remeshed with pymeshlab:
                    `iso` isotropic remeshing (~3.5 k vertices), `mid` the same
                    to ~15 k, `dec` quadric decimation to ~2.5 k, `fine`
                    remeshing to ~100 k; vertex and face order
                    shuffled; then rotated, scaled (mm, cm or m) and moved. The eyes,
                    teeth and tongue follow as objects EyeL, EyeR, TeethUpper,
                    TeethLower, Tongue (moved the same way, not remeshed).
  NAME-TOPO.lm.toml the landmark set (src/fit/landmarks.rs) as positions on it
  NAME-TOPO.json    the transform: remeshed = scale * R * native + translation, unit
and prints one line per remeshed file: native, remeshed, landmarks, transform, unit.

  tools/fit_crowd.py --out target/fit-crowd [--anny WHEEL] [--topologies iso,dec,fine]

Needs numpy and pymeshlab (tools/requirements.txt, in target/venv). Generated
meshes are test data: never commit them.
"""

import argparse
import json
import os
import re
import sys

import numpy as np
import pymeshlab

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import characters as ch  # noqa: E402

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
# (stem, gender, age, weight, muscle): far apart in shape.
CAST = [
    ("child-f", 0.1, 0.15, 0.5, 0.5),
    ("child-m", 0.9, 0.15, 0.6, 0.5),
    ("old-f", 0.05, 1.0, 0.5, 0.3),
    ("old-m", 0.95, 1.0, 0.6, 0.4),
    ("heavy-m", 0.9, 0.5, 1.0, 0.5),
    ("heavy-f", 0.1, 0.5, 1.0, 0.3),
    ("thin-f", 0.1, 0.5, 0.0, 0.2),
    ("thin-m", 0.9, 0.55, 0.0, 0.8),
]
UNITS = [("mm", 0.001, 100.0), ("cm", 0.01, 10.0), ("m", 1.0, 0.1)]  # name, metres per unit, units per dm


def landmarks():
    text = open(os.path.join(ROOT, "src/fit/landmarks.rs")).read()
    return [(n, int(h)) for n, h in re.findall(r'lm\("(\w+)", (\d+), "\w+"\)', text)]


def rotation(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def remesh(verts, tris, topo, edge):
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=verts, face_matrix=tris))
    if topo == "iso":
        ms.meshing_isotropic_explicit_remeshing(iterations=6, targetlen=pymeshlab.PureValue(edge * 1.3))
    elif topo == "mid":
        ms.meshing_isotropic_explicit_remeshing(iterations=6, targetlen=pymeshlab.PureValue(edge * 0.6))
    elif topo == "dec":
        ms.meshing_decimation_quadric_edge_collapse(targetfacenum=4000, preserveboundary=True, preservenormal=True)
    else:
        ms.meshing_isotropic_explicit_remeshing(iterations=4, targetlen=pymeshlab.PureValue(edge * 0.21))
    m = ms.current_mesh()
    return m.vertex_matrix(), m.face_matrix()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="target/fit-crowd")
    ap.add_argument("--anny")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--topologies", default="iso,dec,fine")
    ap.add_argument("--upright", action="store_true", help="scale and move only: keep +Y up, +Z front")
    ap.add_argument("--cast", type=int, default=len(CAST), help="how many of the cast (default all)")
    ap.add_argument("--only", help="these of the cast, by name (e.g. child-f,old-m)")
    a = ap.parse_args()
    source, _ = ch.open_source(a.anny or ch.default_anny(), None)
    text = source.read("3dobjs/base.obj").decode("utf-8")
    base = np.array([line.split()[1:4] for line in text.splitlines() if line.startswith("v ")], dtype=float)
    uvs = [tuple(line.split()[1:3]) for line in text.splitlines() if line.startswith("vt ")]
    faces = ch.parse_base(text)
    targets = ch.Targets(source, len(base))
    rng = np.random.default_rng(a.seed)
    os.makedirs(a.out, exist_ok=True)
    marks = landmarks()
    for k, (stem, gender, age, weight, muscle) in enumerate(CAST[: a.cast]):
        if a.only and stem not in a.only.split(","):
            continue
        p = ch.character(rng, k)
        p.update(gender=gender, age=age, weight=weight, muscle=muscle)
        pos = ch.morph(base, targets, p)
        native = os.path.join(a.out, stem + "-native.obj")
        ch.write_body(native, pos, uvs, faces, rng, proxies=True)
        body = [f for g, f in faces if g == "body"]
        eye = np.mean([pos[v] for g, f in faces if g == "helper-l-eye" for v, _ in f], axis=0)
        top = max(pos[v][1] for f in body for v, _ in f)
        cut = eye[1] - 1.5 * (top - eye[1])
        head = [f for f in body if all(pos[v][1] > cut for v, _ in f)]
        used = sorted({v for f in head for v, _ in f})
        index = {v: i for i, v in enumerate(used)}
        verts = pos[used]
        tris = np.array([[index[f[0][0]], index[f[i][0]], index[f[i + 1][0]]] for f in head for i in range(1, len(f) - 1)])
        edge = np.mean(np.linalg.norm(verts[tris[:, 0]] - verts[tris[:, 1]], axis=1))
        parts = [(name, [f for g, f in faces if g == h]) for h, name in ch.HELPERS.items()]
        for t, topo in enumerate(a.topologies.split(",")):
            rv, rf = remesh(verts, tris, topo, edge)
            order = rng.permutation(len(rv))
            inv = np.argsort(order)
            rv, rf = rv[order], inv[rf]
            rf = rf[rng.permutation(len(rf))]
            unit, unit_m, per_dm = UNITS[(k + t) % 3]
            rot = np.eye(3) if a.upright else rotation(rng)
            scale = per_dm
            shift = rng.normal(size=3) * 3.0 * per_dm
            move = lambda x: scale * (np.asarray(x) @ rot.T) + shift  # noqa: E731
            name = f"{stem}-{topo}"
            path = os.path.join(a.out, name + ".obj")
            lines = [f"# facebake fit test head (anny==0.6.2 hm08, CC0), remeshed ({topo}), in {unit}"]
            lines += ["v %.7g %.7g %.7g" % tuple(q) for q in move(rv)]
            lines.append("o Head")
            lines += ["f %d %d %d" % tuple(f + 1) for f in rf]
            offset = len(rv)
            for pname, pf in parts:
                pv = sorted({v for f in pf for v, _ in f})
                pi = {v: offset + i for i, v in enumerate(pv)}
                lines += ["v %.7g %.7g %.7g" % tuple(q) for q in move(pos[pv])]
                lines.append("o " + pname)
                lines += ["f " + " ".join(str(pi[v] + 1) for v, _ in f) for f in pf]
                offset += len(pv)
            with open(path, "w") as fh:
                fh.write("\n".join(lines) + "\n")
            lm = os.path.join(a.out, name + ".lm.toml")
            with open(lm, "w") as fh:
                fh.write('format = "facebake-landmarks-1"\n[points]\n')
                for n, h in marks:
                    fh.write("%s = [%.7g, %.7g, %.7g]\n" % ((n,) + tuple(move(pos[h]))))
            tf = os.path.join(a.out, name + ".json")
            with open(tf, "w") as fh:
                json.dump({"scale": scale, "rotation": rot.tolist(), "translation": shift.tolist(),
                           "unit_m": unit_m, "vertices": len(rv), "native_unit_m": 0.1}, fh)
            print(native, path, lm, tf, unit_m, len(rv))


if __name__ == "__main__":
    main()
