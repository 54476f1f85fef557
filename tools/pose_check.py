#!/usr/bin/env python3
"""The pose `facebake fit` found without landmarks, against the true one.

  tools/pose_check.py FOUND.lm.toml TRUE.lm.toml TRANSFORM.json [MAX_DEG MAX_MM]

FOUND is what `fit --save-landmarks` wrote; TRUE and TRANSFORM are
tools/fit_crowd.py's landmark file and transform for the head. The found points
are fitted rigidly onto the true ones (Horn 1987, by SVD): the rotation's angle
and the centroids' distance are the pose error. Prints both and the points'
median and worst distance, and exits 1 when the angle is over MAX_DEG (default 5)
or the distance over MAX_MM (default 5): a face turned or mirrored the wrong way
is tens of degrees and centimetres off.
"""

import json
import sys

import numpy as np


def points(path):
    out = {}
    for line in open(path):
        if "= [" in line and not line.lstrip().startswith("#"):
            name, value = line.split("=", 1)
            out[name.strip()] = np.array([float(x) for x in value.strip().strip("[]").split(",")])
    return out


def main():
    if len(sys.argv) not in (4, 6):
        sys.exit(__doc__)
    found, truth = points(sys.argv[1]), points(sys.argv[2])
    mm = json.load(open(sys.argv[3]))["unit_m"] * 1000.0
    max_deg, max_mm = (float(sys.argv[4]), float(sys.argv[5])) if len(sys.argv) == 6 else (5.0, 5.0)
    names = [n for n in found if n in truth]
    if len(names) < 3:
        sys.exit(f"{sys.argv[1]}: {len(names)} landmarks in common with {sys.argv[2]}")
    a = np.array([found[n] for n in names])
    b = np.array([truth[n] for n in names])
    ca, cb = a.mean(0), b.mean(0)
    u, _, vt = np.linalg.svd((a - ca).T @ (b - cb))
    d = np.sign(np.linalg.det(vt.T @ u.T))
    r = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    deg = float(np.degrees(np.arccos(np.clip((np.trace(r) - 1.0) / 2.0, -1.0, 1.0))))
    shift = float(np.linalg.norm(ca - cb) * mm)
    err = np.linalg.norm(a - b, axis=1) * mm
    worst = int(err.argmax())
    print(f"pose {deg:.2f}° and {shift:.2f} mm off; points: median {np.median(err):.1f} mm, worst {err[worst]:.1f} mm ({names[worst]})")
    sys.exit(0 if deg <= max_deg and shift <= max_mm else 1)


if __name__ == "__main__":
    main()
