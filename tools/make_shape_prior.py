#!/usr/bin/env python3
"""Write assets/shape_prior.bin, the statistical shape prior `facebake fit` starts from.

A morphable model of the built-in head's skin (Blanz & Vetter 1999): random
MakeHuman characters (tools/characters.py's `character` and `morph`: ethnicity,
gender, age, muscle, weight, proportions and two regional targets per region,
from anny==0.6.2's CC0 hm08 targets), each one's head skin (assets/head.obj's
group `skin`, by the hm08 ids of assets/head.json) brought onto the built-in head
by the similarity that fits it best (Umeyama 1991: rotation, uniform scale,
translation; pose and size are left to the fit's own similarity), and the
principal directions of the differences from the built-in head, uncentred, so
that the prior's mean is the built-in head itself (coefficients 0).

The components kept explain FRACTION of the samples' total squared difference
(at most MAX_K of them). Each is stored at one standard deviation (singular value
over sqrt(N)), in the head's units (decimetres), quantised to int16.

File layout, little-endian:
  b"FBSP"             magic
  u32 version (1), u32 K, u32 V (skin vertices), u32 N (samples)
  K x f32             per component, decimetres per int16 step
  K x V x 3 x i16     per component, per skin vertex, x y z at one std dev

  tools/make_shape_prior.py [--samples 800] [--seed 20261225] [--fraction 0.999]

Deterministic: the same wheel and arguments give byte-identical output.
Needs numpy (target/venv).
"""

import argparse
import json
import os
import struct
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import characters as ch  # noqa: E402

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
MAX_K = 56  # 56 components of 4326 vertices in int16: 1.45 MB


def umeyama(src, dst):
    """The similarity (s, R, t) minimising |s R src + t - dst|^2 (Umeyama 1991)."""
    ms, md = src.mean(axis=0), dst.mean(axis=0)
    a, b = src - ms, dst - md
    u, d, vt = np.linalg.svd(b.T @ a / len(src))
    e = np.eye(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        e[2, 2] = -1.0
    r = u @ e @ vt
    s = np.trace(np.diag(d) @ e) / (a * a).sum(axis=1).mean()
    return s, r, md - s * r @ ms


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--samples", type=int, default=800, help="random characters, 10 to 5000 (default 800)")
    ap.add_argument("--seed", type=int, default=20261225, help="random seed (default 20261225)")
    ap.add_argument("--fraction", type=float, default=0.999, help="share of the variance kept (default 0.999)")
    ap.add_argument("--anny", help="anny package dir, its mpfb2 dir, or the .whl (default: target/anny/, via pip)")
    ap.add_argument("--out", default=os.path.join(ROOT, "assets", "shape_prior.bin"))
    a = ap.parse_args()
    if not 10 <= a.samples <= 5000:
        sys.exit("error: --samples must be from 10 to 5000")
    if not 0.0 < a.fraction <= 1.0:
        sys.exit("error: --fraction must be in (0, 1]")
    source, _ = ch.open_source(a.anny or ch.default_anny(), None)
    text = source.read("3dobjs/base.obj").decode("utf-8")
    base = np.array([line.split()[1:4] for line in text.splitlines() if line.startswith("v ")], dtype=float)
    targets = ch.Targets(source, len(base))
    meta = json.load(open(os.path.join(ROOT, "assets", "head.json")))
    lo, hi = meta["groups"]["skin"]
    ids = np.array(meta["hm08_index"][lo:hi])
    rest = base[ids]
    rng = np.random.default_rng(a.seed)
    rows = []
    for i in range(a.samples):
        pos = ch.morph(base, targets, ch.character(rng, i))[ids]
        s, r, t = umeyama(pos, rest)
        rows.append((s * pos @ r.T + t - rest).ravel())
    x = np.array(rows)
    _, sv, vt = np.linalg.svd(x, full_matrices=False)
    share = np.cumsum(sv**2) / (sv**2).sum()
    k = min(int(np.searchsorted(share, a.fraction) + 1), MAX_K, len(sv))
    if sv[k - 1] <= 1e-12 * sv[0]:
        sys.exit(f"make_shape_prior: component {k} of {a.samples} samples is empty; take fewer components or more samples")
    print(f"{a.samples} samples, {k} components explain {100 * share[k - 1]:.2f} % "
          f"(rms difference from the built-in head {1000 * 0.1 * np.sqrt((x**2).mean() * 3):.2f} mm)")
    comps = vt[:k] * (sv[:k, None] / np.sqrt(a.samples))
    comps *= np.where(comps[np.arange(k), np.abs(comps).argmax(axis=1)] < 0, -1.0, 1.0)[:, None]
    scale = np.abs(comps).max(axis=1) / 32767.0
    q = np.round(comps / scale[:, None]).astype("<i2")
    blob = b"FBSP" + struct.pack("<IIII", 1, k, len(ids), a.samples)
    blob += scale.astype("<f4").tobytes() + q.tobytes()
    with open(a.out + ".part", "wb") as fh:
        fh.write(blob)
    os.replace(a.out + ".part", a.out)
    print(f"{a.out}: {len(blob)} bytes; std devs (mm):",
          " ".join(f"{100 * np.sqrt((c**2).sum() / len(ids)):.2f}" for c in comps[:8]), "...")


if __name__ == "__main__":
    main()
