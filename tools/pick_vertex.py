#!/usr/bin/env python3
"""Find rig attachment vertices on the built-in head (assets/head.obj).

For each `x,y` given, prints the hm08 index, head index and position of the
frontmost skin vertex (largest z) within `--radius` of (x, y) in the XY plane.
This is how the vertices of assets/hm08.rig.toml were picked; use it to move a
muscle. Units: hm08 decimetres, +Y up, +Z front, +X the character's left.

    python3 tools/pick_vertex.py 0.27,6.61 0.62,7.0
"""
import argparse
import json
import pathlib

ROOT = pathlib.Path(__file__).resolve().parent.parent


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("points", nargs="+", help="x,y in decimetres")
    ap.add_argument("--radius", type=float, default=0.03)
    args = ap.parse_args()
    verts = [tuple(map(float, l.split()[1:4])) for l in open(ROOT / "assets/head.obj") if l.startswith("v ")]
    meta = json.load(open(ROOT / "assets/head.json"))
    start, end = meta["groups"]["skin"]
    for spec in args.points:
        x, y = map(float, spec.split(","))
        near = [i for i in range(start, end) if (verts[i][0] - x) ** 2 + (verts[i][1] - y) ** 2 <= args.radius ** 2]
        if not near:
            print(f"{spec}: no skin vertex within {args.radius}")
            continue
        i = max(near, key=lambda i: verts[i][2])
        print(f"{spec}: hm08 {meta['hm08_index'][i]} head {i} at {verts[i]}")


if __name__ == "__main__":
    main()
