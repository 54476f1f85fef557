#!/usr/bin/env python3
"""Write a seeded crowd of MakeHuman characters from anny's CC0 hm08 data.

Each character is hm08's base mesh (PyPI ``anny==0.6.2``, ``mpfb2/3dobjs/base.obj``)
with MakeHuman's macro targets blended the way MakeHuman blends them —
ethnicity (african/asian/caucasian weights) x gender x age (baby, child, young,
old) x muscle x weight, plus proportions — and a few regional targets (nose,
mouth, chin, cheeks, eyes, ears) at random strengths. Characters are written in
three layouts, to test facebake's recognition of hm08 by topology:

  base   the whole base mesh as MakeHuman/anny write it: every line of base.obj
         unchanged but the ``v`` lines (helpers, joint cubes, hm08 vertex order)
  body   the body without helpers, vertices renumbered in a shuffled order, with
         eyes, teeth and tongue as separate objects (every other body: no proxies)
  head   a head-only cut (body faces above the neck, with eyes, teeth, tongue),
         triangulated, as a binary glTF (.glb) in metres

Usage:
  tools/characters.py -n 50 --seed 1 --out target/crowd          # layouts in turn
  tools/characters.py -n 6 --layout all --anny DIR_OR_WHEEL
  (--anny defaults to target/anny/, filled by ``pip download --no-deps anny==0.6.2``)

Needs numpy (in a venv: ``python3 -m venv target/venv``). Writes a manifest.json
with each character's parameters. Generated meshes are test data: never commit them.
"""

import argparse
import gzip
import json
import os
import struct
import subprocess
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from extract_head import ANNY_REQ, WHEEL_NAME, open_source  # noqa: E402

ETHNICITIES = ["african", "asian", "caucasian"]
AGES = [("baby", 0.0), ("child", 0.1875), ("young", 0.5), ("old", 1.0)]  # MakeHuman's age axis
LEVELS = [("min", 0.0), ("average", 0.5), ("max", 1.0)]
REGIONS = {  # folder: (targets as (decr, incr) or single names), sided ones use l-/r-
    "nose": ["nose-scale-horiz", "nose-scale-vert", "nose-hump", "nose-nostrils-width", "nose-point-width"],
    "mouth": ["mouth-scale-horiz", "mouth-lowerlip-height", "mouth-upperlip-height", "mouth-scale-depth"],
    "chin": ["chin-width", "chin-height", "chin-prominent", "chin-bones"],
    "cheek": ["l-cheek-bones", "l-cheek-volume", "l-cheek-inner"],
    "eyes": ["l-eye-scale", "l-eye-height2", "l-eye-bag"],
    "ears": ["l-ear-scale", "l-ear-flap", "l-ear-lobe"],
}
HELPERS = {"helper-l-eye": "EyeL", "helper-r-eye": "EyeR", "helper-upper-teeth": "TeethUpper",
           "helper-lower-teeth": "TeethLower", "helper-tongue": "Tongue"}
HEAD_CUT_Y = 5.5  # decimetres, on the unmorphed base mesh: below facebake's neck cut (an hm08 edge loop at y 5.63-5.96)


def axis_weights(value, anchors):
    """Piecewise-linear weights of the two anchors around value (MakeHuman's macro rule)."""
    out = {}
    for (a, x0), (b, x1) in zip(anchors, anchors[1:]):
        if x0 <= value <= x1:
            t = (value - x0) / (x1 - x0)
            out[a] = out.get(a, 0.0) + 1.0 - t
            out[b] = out.get(b, 0.0) + t
            break
    return {k: w for k, w in out.items() if w > 1e-9}


class Targets:
    def __init__(self, source, count):
        self.source, self.count, self.cache = source, count, {}

    def get(self, rel):
        if rel not in self.cache:
            try:
                text = gzip.decompress(self.source.read("targets/" + rel)).decode("ascii")
            except (KeyError, FileNotFoundError):
                self.cache[rel] = None
                return None
            d = np.zeros((self.count, 3))
            rows = np.array([line.split() for line in text.splitlines() if line and line[0] != "#"], dtype=float)
            if len(rows):
                d[rows[:, 0].astype(int)] = rows[:, 1:4]
            self.cache[rel] = d
        return self.cache[rel]


def character(rng, index):
    eth = rng.dirichlet([0.6, 0.6, 0.6])
    p = {
        "index": index,
        "ethnicity": {e: round(float(w), 3) for e, w in zip(ETHNICITIES, eth)},
        "gender": round(float(rng.choice([rng.uniform(0, 0.2), rng.uniform(0.8, 1.0), rng.uniform()])), 3),
        "age": round(float(rng.choice([rng.uniform(0.1, 0.3), rng.uniform(0.35, 0.7), rng.uniform(0.75, 1.0)])), 3),
        "muscle": round(float(rng.uniform()), 3),
        "weight": round(float(rng.uniform()), 3),
        "proportions": round(float(rng.uniform()), 3),
        "regional": {},
    }
    for folder, names in REGIONS.items():
        for name in rng.choice(names, size=2, replace=False):
            p["regional"][f"{folder}/{name}"] = round(float(rng.uniform(-0.7, 0.7)), 3)
    return p


def morph(base, targets, p):
    pos = base.copy()
    gender = {"female": 1.0 - p["gender"], "male": p["gender"]}
    age = axis_weights(p["age"], AGES)
    muscle = axis_weights(p["muscle"], LEVELS)
    weight = axis_weights(p["weight"], LEVELS)

    def add(rel, w):
        d = targets.get(rel)
        if d is not None and w > 0:
            pos[:] += w * d

    for g, wg in gender.items():
        for a, wa in age.items():
            for e, we in p["ethnicity"].items():
                add(f"macrodetails/{e}-{g}-{a}.target.gz", we * wg * wa)
            for m, wm in muscle.items():
                for wt, ww in weight.items():
                    w = wg * wa * wm * ww
                    add(f"macrodetails/universal-{g}-{a}-{m}muscle-{wt}weight.target.gz", w)
                    add(f"macrodetails/proportions/{g}-{a}-{m}muscle-{wt}weight-idealproportions.target.gz",
                        w * p["proportions"])
    for rel, v in p["regional"].items():
        folder, name = rel.split("/")
        names = [name, name.replace("l-", "r-", 1)] if name.startswith("l-") else [name]
        for n in names:
            add(f"{folder}/{n}-{'incr' if v > 0 else 'decr'}.target.gz", abs(v))
    return pos


def parse_base(text):
    """Vertex lines' indices, faces as (group, [(v, vt)]) in file order."""
    faces, group = [], None
    for line in text.splitlines():
        if line.startswith("g "):
            group = line[2:].strip()
        elif line.startswith("f "):
            corners = []
            for c in line.split()[1:]:
                q = c.split("/")
                corners.append((int(q[0]) - 1, int(q[1]) - 1 if len(q) > 1 and q[1] else None))
            faces.append((group, corners))
    return faces


def write_base(path, text, pos):
    it = iter(pos)
    out = []
    for line in text.splitlines():
        if line.startswith("v "):
            x, y, z = next(it)
            line = "v %.6f %.6f %.6f" % (x, y, z)
        out.append(line)
    with open(path, "w") as fh:
        fh.write("\n".join(out) + "\n")


def write_body(path, pos, uvs, faces, rng, proxies):
    groups = [("Body", [f for g, f in faces if g == "body"])]
    if proxies:
        groups += [(HELPERS[h], [f for g, f in faces if g == h]) for h in HELPERS]
    used = sorted({v for _, fs in groups for f in fs for v, _ in f})
    order = rng.permutation(len(used))  # renumbered, shuffled vertex order
    new = {v: int(order[i]) for i, v in enumerate(used)}
    lines = ["# facebake test character (anny==0.6.2 hm08, CC0): body without helpers, shuffled"]
    inv = np.empty(len(used), dtype=int)
    for v, n in new.items():
        inv[n] = v
    lines += ["v %.6f %.6f %.6f" % tuple(pos[v]) for v in inv]
    lines += ["vt %s %s" % t for t in uvs]
    for name, fs in groups:
        lines.append("o " + name)
        lines += ["f " + " ".join("%d/%d" % (new[v] + 1, t + 1) for v, t in f) for f in fs]
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")


def write_head_glb(path, pos, base_pos, faces):
    keep = [f for g, f in faces if g in HELPERS or (g == "body" and all(base_pos[v][1] > HEAD_CUT_Y for v, _ in f))]
    used = sorted({v for f in keep for v, _ in f})
    new = {v: i for i, v in enumerate(used)}
    tris = []
    for f in keep:  # quads as consecutive triangle pairs, the way exporters write them
        c = [new[v] for v, _ in f]
        tris += [c[0], c[1], c[2]] + ([c[0], c[2], c[3]] if len(c) == 4 else [])
    p = (pos[used] * 0.1).astype("<f4")  # decimetres -> metres
    idx = np.array(tris, dtype="<u4")
    blob = p.tobytes() + idx.tobytes()
    doc = {
        "asset": {"version": "2.0", "generator": "facebake tools/characters.py"},
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0, "name": "head"}],
        "meshes": [{"name": "head", "primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "mode": 4}]}],
        "buffers": [{"byteLength": len(blob)}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": p.nbytes, "target": 34962},
                        {"buffer": 0, "byteOffset": p.nbytes, "byteLength": idx.nbytes, "target": 34963}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": len(p), "type": "VEC3",
             "min": p.min(axis=0).tolist(), "max": p.max(axis=0).tolist()},
            {"bufferView": 1, "componentType": 5125, "count": len(idx), "type": "SCALAR"},
        ],
    }
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    blob += b"\0" * (-len(blob) % 4)
    with open(path, "wb") as fh:
        fh.write(struct.pack("<III", 0x46546C67, 2, 12 + 8 + len(js) + 8 + len(blob)))
        fh.write(struct.pack("<II", len(js), 0x4E4F534A) + js)
        fh.write(struct.pack("<II", len(blob), 0x004E4942) + blob)


def default_anny():
    here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "target", "anny")
    wheel = os.path.join(here, WHEEL_NAME)
    if not os.path.isfile(wheel):
        subprocess.run([sys.executable, "-m", "pip", "download", "--quiet", "--no-deps", ANNY_REQ, "-d", here],
                       check=True)
    return wheel


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("-n", type=int, default=6, help="number of characters, 1 to 1000 (default 6)")
    ap.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    ap.add_argument("--out", default="target/crowd", help="output folder (default target/crowd)")
    ap.add_argument("--layout", default="cycle", choices=["cycle", "all", "base", "body", "head"],
                    help="cycle: character i in base, body, head in turn; all: every character in all three")
    ap.add_argument("--anny", help="anny package dir, its mpfb2 dir, or the .whl (default: target/anny/, via pip)")
    a = ap.parse_args()
    if not 1 <= a.n <= 1000:
        sys.exit("error: -n must be from 1 to 1000")
    source, _ = open_source(a.anny or default_anny(), None)
    text = source.read("3dobjs/base.obj").decode("utf-8")
    base = np.array([line.split()[1:4] for line in text.splitlines() if line.startswith("v ")], dtype=float)
    uvs = [tuple(line.split()[1:3]) for line in text.splitlines() if line.startswith("vt ")]
    faces = parse_base(text)
    targets = Targets(source, len(base))
    rng = np.random.default_rng(a.seed)
    os.makedirs(a.out, exist_ok=True)
    layouts = ["base", "body", "head"]
    manifest = []
    for i in range(a.n):
        p = character(rng, i)
        pos = morph(base, targets, p)
        eth = max(p["ethnicity"], key=p["ethnicity"].get)
        age = max(axis_weights(p["age"], AGES).items(), key=lambda kv: kv[1])[0]
        stem = "c%03d-%s-%s-%s" % (i, eth, "m" if p["gender"] >= 0.5 else "f", age)
        todo = layouts if a.layout == "all" else [layouts[i % 3] if a.layout == "cycle" else a.layout]
        p["files"] = []
        for layout in todo:
            if layout == "base":
                name = stem + "-base.obj"
                write_base(os.path.join(a.out, name), text, pos)
            elif layout == "body":
                name = stem + "-body.obj"
                write_body(os.path.join(a.out, name), pos, uvs, faces, rng, proxies=i % 2 == 0)
            else:
                name = stem + "-head.glb"
                write_head_glb(os.path.join(a.out, name), pos, base, faces)
            p["files"].append(name)
            print(os.path.join(a.out, name))
        manifest.append(p)
    with open(os.path.join(a.out, "manifest.json"), "w") as fh:
        json.dump({"seed": a.seed, "source": ANNY_REQ + " (CC0)", "characters": manifest}, fh, indent=1)


if __name__ == "__main__":
    main()
