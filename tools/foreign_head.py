#!/usr/bin/env python3
"""MediaPipe's canonical face mesh as an OBJ: a head no one here made.

The mesh is the `canonical_mesh` of MediaPipe's face geometry metadata
(mediapipe/modules/face_geometry/data/geometry_pipeline_metadata_landmarks.binarypb,
a GeometryPipelineMetadata protobuf: Mesh3d with a VERTEX_PT vertex buffer of
x, y, z, u, v floats in centimetres and a triangle index buffer), which the npm
package @mediapipe/face_mesh (Apache-2.0, Google) ships inside its packed assets.
The packed assets' loader names each file with its byte range.

  tools/foreign_head.py PACKAGE_DIR OUT.obj

Python's standard library only: the protobuf is read by hand (wire format).
"""

import json
import re
import struct
import sys

NAME = "geometry_pipeline_metadata_landmarks.binarypb"


def varint(b, i):
    r = s = 0
    while True:
        c = b[i]
        i += 1
        r |= (c & 0x7F) << s
        s += 7
        if c < 0x80:
            return r, i


def fields(b):
    i = 0
    while i < len(b):
        key, i = varint(b, i)
        number, wire = key >> 3, key & 7
        if wire == 0:
            value, i = varint(b, i)
        elif wire == 2:
            n, i = varint(b, i)
            value, i = b[i : i + n], i + n
        elif wire == 5:
            value, i = b[i : i + 4], i + 4
        elif wire == 1:
            value, i = b[i : i + 8], i + 8
        else:
            sys.exit(f"{NAME}: unexpected protobuf wire type {wire}")
        yield number, wire, value


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    pkg, out = sys.argv[1], sys.argv[2]
    loader = open(f"{pkg}/face_mesh_solution_packed_assets_loader.js").read()
    entry = next(json.loads(m) for m in re.findall(r"\{[^{}]*\"start\"[^{}]*\}", loader) if NAME in m)
    data = open(f"{pkg}/face_mesh_solution_packed_assets.data", "rb").read()[entry["start"] : entry["end"]]
    mesh = next(v for f, w, v in fields(data) if f == 1 and w == 2)  # canonical_mesh
    floats, index = [], []
    for f, w, v in fields(mesh):
        if f == 1 and v != 0:
            sys.exit(f"{NAME}: vertex type {v}, expected VERTEX_PT (0)")
        if f == 2 and v != 0:
            sys.exit(f"{NAME}: primitive type {v}, expected TRIANGLE (0)")
        if f == 3:
            floats += list(struct.unpack(f"<{len(v) // 4}f", v)) if w == 2 else [struct.unpack("<f", v)[0]]
        if f == 4:
            if w == 2:
                i = 0
                while i < len(v):
                    x, i = varint(v, i)
                    index.append(x)
            else:
                index.append(v)
    n = len(floats) // 5
    if len(floats) % 5 or len(index) % 3 or not n or max(index) >= n:
        sys.exit(f"{NAME}: {len(floats)} floats and {len(index)} indices do not make a VERTEX_PT triangle mesh")
    lines = [
        "# MediaPipe canonical face mesh (Apache-2.0, Google), from the npm package",
        "# @mediapipe/face_mesh: modules/face_geometry/data/" + NAME + ", centimetres",
        "o Face",
    ]
    lines += ["v %.6f %.6f %.6f" % tuple(floats[5 * i : 5 * i + 3]) for i in range(n)]
    lines += ["vt %.6f %.6f" % (floats[5 * i + 3], 1.0 - floats[5 * i + 4]) for i in range(n)]
    lines += ["f %d/%d %d/%d %d/%d" % (a + 1, a + 1, b + 1, b + 1, c + 1, c + 1) for a, b, c in zip(*[iter(index)] * 3)]
    with open(out, "w") as fh:
        fh.write("\n".join(lines) + "\n")
    print(f"{out}: {n} vertices, {len(index) // 3} triangles")


if __name__ == "__main__":
    main()
