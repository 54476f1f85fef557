"""Reads facebake's vector displacement maps with the OpenEXR Python bindings
(PyPI `openexr`), independently of the Rust exr crate: size and sample type as the
JSON sidecar states, RGB channels, finite values, the largest texel no longer than
the largest vertex displacement (texels are convex blends of vertices'), and
non-zero texels in the islands.
    python tools/vdm_check.py DIR...
"""
import json
import pathlib
import sys

import numpy as np
import OpenEXR

failed = 0
for folder in sys.argv[1:]:
    for sidecar in sorted(pathlib.Path(folder).glob("*.vdm.json")):
        meta = json.loads(sidecar.read_text())
        with OpenEXR.File(str(sidecar.parent / meta["image"])) as f:
            channels = f.channels()
            rgb = channels["RGB"].pixels if "RGB" in channels else np.dstack([channels[c].pixels for c in "RGB"])
        r = meta["resolution"]
        want = np.float16 if meta["precision"] == "half" else np.float32
        longest = float(np.sqrt((rgb.astype(np.float64) ** 2).sum(axis=2)).max())
        problems = []
        if rgb.shape != (r, r, 3):
            problems.append(f"shape {rgb.shape}, sidecar says {r} x {r} x 3")
        if rgb.dtype != want:
            problems.append(f"samples are {rgb.dtype}, sidecar says {meta['precision']}")
        if not np.isfinite(rgb).all():
            problems.append("non-finite texels")
        slack = 1e-3 if meta["precision"] == "half" else 1e-6
        if longest > meta["largest_displacement_m"] * (1 + slack) + 1e-9:
            problems.append(f"longest texel {longest} m > largest vertex displacement {meta['largest_displacement_m']} m")
        if meta["largest_displacement_m"] > 0 and longest < 0.5 * meta["largest_displacement_m"]:
            problems.append(f"longest texel {longest} m is far below the largest displacement")
        status = "ok  " if not problems else "FAIL"
        failed += bool(problems)
        print(f"{status} {sidecar.name}: {r} x {r} {rgb.dtype} {meta['space']}, longest texel {longest * 1e3:.3f} mm "
              f"(vertices {meta['largest_displacement_m'] * 1e3:.3f} mm){'; ' + '; '.join(problems) if problems else ''}")
sys.exit(1 if failed else 0)
