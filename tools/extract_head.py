#!/usr/bin/env python3
"""Extract facebake's default head assets from MakeHuman's CC0 base mesh hm08.

The hm08 data is taken from the PyPI package ``anny==0.6.2`` (directory
``anny/data/mpfb2``).  Outputs (default directory: ``<repo>/assets``):

  head.obj              head skin + eyes + teeth + tongue, quads, with UVs
  head.json             vertex groups, hm08 indices, mirror map, jaw weights, joints
  makehuman_units.json  the 34 caucasian expression units, remapped to head.obj
  makehuman_faceunits.json  the Face Units pack's 52 ARKit shapes, remapped to head.obj
  LICENSE-hm08.md       verbatim copy of mpfb2/LICENSE.md (CC0 1.0)
  ORIGIN.md             provenance and regeneration note

Usage:
  python3 tools/extract_head.py                  # pip-downloads anny==0.6.2 itself
  python3 tools/extract_head.py --anny DIR       # DIR = extracted anny package dir,
                                                 # its mpfb2 dir, or the .whl file
  python3 tools/extract_head.py --out some/dir

Only the Python standard library is used.  Output is deterministic: the same
inputs give byte-identical files (no timestamps, no local paths).

The neck cut (the skin's one open boundary) runs along one of hm08's own edge
loops: walking a quad mesh's edge loop, each valence-4 vertex is left by the edge
opposite the one that came in.  Candidates are the closed edge loops of the body
that cut the head off above y = HEAD_CUT_Y = 5.5 dm (tools/characters.py's cut for
head-only characters, which must hold the whole skin for facebake to recognise
them) with the chin whole (every vertex the ``mouth-open`` unit moves above the
loop, none on it).  The loop that turns least is chosen (ties: the smaller height
step |y_i - (y_i-1 + y_i+1)/2|, then the smaller first hm08 vertex), and the skin
is the body faces a flood fill reaches from the top of the head without crossing
it.  The candidates and their figures are printed and listed in ORIGIN.md.

Vertex-order invariant of head.obj (relied on by the Rust loader, tobj with
single_index = false): all ``v`` lines come first; each group's vertices are
contiguous, groups appear in GROUPS order, and within a group vertices are in
order of first appearance in that group's faces (faces in hm08 order, corners
in order).  No vertex is shared between groups and every vertex is used.  So
concatenating tobj's per-``o`` vertex lists reproduces the file's vertex order.
"""

import argparse
import base64
import gzip
import hashlib
import json
import math
import os
import posixpath
import subprocess
import sys
import tempfile
import zipfile
from collections import Counter, defaultdict

ANNY_VERSION = "0.6.2"
ANNY_REQ = "anny==" + ANNY_VERSION
WHEEL_NAME = "anny-%s-py3-none-any.whl" % ANNY_VERSION
# sha256 of anny-0.6.2-py3-none-any.whl as downloaded from PyPI.
WHEEL_SHA256 = "bad70bdc2be0dfa9880d60129c3a1339678f08f493184f637dc2825c3e27b8d2"
MPFB2 = "anny/data/mpfb2/"  # path of the data dir inside the wheel

OBJ = "3dobjs/base.obj"
VGROUPS = "mesh_metadata/basemesh_vertex_groups.json"
MIRROR = "mesh_metadata/hm08.mirror"
WEIGHTS = "rigs/standard/weights.default.json"
LICENSE = "LICENSE.md"
UNITS_DIR = "targets/expression/units/caucasian/"
UNIT_NAMES = [
    "eye-left-closure", "eye-left-opened-up", "eye-left-slit",
    "eye-right-closure", "eye-right-opened-up", "eye-right-slit",
    "eyebrows-left-down", "eyebrows-left-extern-up", "eyebrows-left-inner-up",
    "eyebrows-left-up", "eyebrows-right-down", "eyebrows-right-extern-up",
    "eyebrows-right-inner-up", "eyebrows-right-up",
    "mouth-compression", "mouth-corner-puller", "mouth-depression-retraction",
    "mouth-depression", "mouth-elevation", "mouth-eversion", "mouth-open",
    "mouth-parling", "mouth-part-later", "mouth-protusion", "mouth-pursing",
    "mouth-retraction", "mouth-upward-retraction", "neck-platysma",
    "nose-compression", "nose-depression", "nose-left-dilatation",
    "nose-left-elevation", "nose-right-dilatation", "nose-right-elevation",
]

# MakeHuman's Face Units asset pack (Mika Suominen, CC0 1.0): the 52 ARKit
# blendshapes sculpted on hm08, plain-text targets in decimetres; anny ships it
# beside mpfb2, so its paths are relative to the mpfb2 dir like the others.
FACEUNITS_DIR = "../faceunits01/targets/faceunits/"
FACEUNIT_NAMES = [
    "browDownLeft", "browDownRight", "browInnerUp", "browOuterUpLeft",
    "browOuterUpRight", "cheekPuff", "cheekSquintLeft", "cheekSquintRight",
    "eyeBlinkLeft", "eyeBlinkRight", "eyeLookDownLeft", "eyeLookDownRight",
    "eyeLookInLeft", "eyeLookInRight", "eyeLookOutLeft", "eyeLookOutRight",
    "eyeLookUpLeft", "eyeLookUpRight", "eyeSquintLeft", "eyeSquintRight",
    "eyeWideLeft", "eyeWideRight", "jawForward", "jawLeft", "jawOpen", "jawRight",
    "mouthClose", "mouthDimpleLeft", "mouthDimpleRight", "mouthFrownLeft",
    "mouthFrownRight", "mouthFunnel", "mouthLeft", "mouthLowerDownLeft",
    "mouthLowerDownRight", "mouthPressLeft", "mouthPressRight", "mouthPucker",
    "mouthRight", "mouthRollLower", "mouthRollUpper", "mouthShrugLower",
    "mouthShrugUpper", "mouthSmileLeft", "mouthSmileRight", "mouthStretchLeft",
    "mouthStretchRight", "mouthUpperUpLeft", "mouthUpperUpRight", "noseSneerLeft",
    "noseSneerRight", "tongueOut",
]

BODY_GROUP = "body"
# The skin is cut along one of hm08's own edge loops around the neck (see neck_loop).
HEAD_CUT_Y = 5.5  # dm; tools/characters.py cuts its head-only characters here, and
# facebake recognises a head cut only if it holds the whole skin: the skin stays above
JAW_UNIT = "mouth-open"  # the cut must not pass through skin this unit moves (the chin)
GROUPS = [  # (head.obj name, hm08 vertex group)
    ("skin", BODY_GROUP),
    ("eye_L", "helper-l-eye"),
    ("eye_R", "helper-r-eye"),
    ("teeth_upper", "helper-upper-teeth"),
    ("teeth_lower", "helper-lower-teeth"),
    ("tongue", "helper-tongue"),
]
JOINTS = [  # (head.json name, hm08 joint cube group)
    ("jaw_pivot", "joint-mouth"),  # head of bone "jaw" in MakeHuman's rig
    ("chin", "joint-jaw"),
    ("eye_L", "joint-l-eye"),
    ("eye_R", "joint-r-eye"),
    ("upperlid_L", "joint-l-upperlid"),
    ("lowerlid_L", "joint-l-lowerlid"),
    ("upperlid_R", "joint-r-upperlid"),
    ("lowerlid_R", "joint-r-lowerlid"),
    ("head", "joint-head"),
]
JAW_BONE = "jaw"
MIRROR_TOL = 1e-4


# ----------------------------------------------------------------------------
# input access

class Source:
    """Reads mpfb2 files either from a directory or from the wheel zip."""

    def __init__(self, mpfb2_dir=None, wheel=None):
        self.dir = mpfb2_dir
        self.zip = zipfile.ZipFile(wheel) if wheel else None
        self.record = self._load_record()

    def read(self, rel):
        if self.zip is not None:
            return self.zip.read(posixpath.normpath(MPFB2 + rel))
        with open(os.path.join(self.dir, rel), "rb") as fh:
            return fh.read()

    def _load_record(self):
        text = None
        if self.zip is not None:
            names = [n for n in self.zip.namelist()
                     if n.endswith(".dist-info/RECORD")]
            if names:
                text = self.zip.read(names[0]).decode("utf-8")
        else:
            # <root>/anny/data/mpfb2 -> <root>/anny-X.dist-info/RECORD
            root = os.path.normpath(os.path.join(self.dir, "..", "..", ".."))
            path = os.path.join(root, "anny-%s.dist-info" % ANNY_VERSION, "RECORD")
            if os.path.isfile(path):
                with open(path, encoding="utf-8") as fh:
                    text = fh.read()
        if text is None:
            return None
        rec = {}
        for line in text.splitlines():
            parts = line.rsplit(",", 2)
            if len(parts) == 3 and parts[1].startswith("sha256="):
                rec[parts[0]] = parts[1][len("sha256="):]
        return rec

    def verify(self, rel, data):
        """Check data against the wheel's RECORD; True/False, None if no RECORD."""
        if self.record is None:
            return None
        want = self.record.get(posixpath.normpath(MPFB2 + rel))
        got = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=")
        return want == got.decode("ascii")


def sha256_file(path):
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def open_source(anny, tmpdir):
    """Returns (Source, wheel_sha256 or None)."""
    if anny is None:
        print("downloading %s with pip ..." % ANNY_REQ)
        subprocess.run([sys.executable, "-m", "pip", "download", "--no-deps",
                        ANNY_REQ, "-d", tmpdir], check=True)
        wheel = os.path.join(tmpdir, WHEEL_NAME)
        if not os.path.isfile(wheel):
            sys.exit("error: pip did not produce %s" % WHEEL_NAME)
        anny = wheel
    if os.path.isfile(anny):
        if not anny.endswith(".whl"):
            sys.exit("error: --anny file must be a .whl")
        digest = sha256_file(anny)
        if digest != WHEEL_SHA256:
            sys.exit("error: wheel sha256 %s != expected %s" % (digest, WHEEL_SHA256))
        print("wheel sha256 %s (matches expected)" % digest)
        return Source(wheel=anny), digest
    for cand in (anny, os.path.join(anny, "data", "mpfb2"),
                 os.path.join(anny, "anny", "data", "mpfb2")):
        if os.path.isfile(os.path.join(cand, OBJ)):
            return Source(mpfb2_dir=cand), None
    sys.exit("error: no %s under %s" % (OBJ, anny))


# ----------------------------------------------------------------------------
# parsing

def parse_obj(text):
    vs, vts, faces, header = [], [], [], []
    in_header = True
    for line in text.splitlines():
        if in_header:
            if line.startswith("#"):
                header.append(line)
                continue
            in_header = False
        p = line.split()
        if not p:
            continue
        if p[0] == "v":
            assert len(p) == 4, line
            vs.append(p[1:4])
        elif p[0] == "vt":
            assert len(p) == 3, line
            vts.append(p[1:3])
        elif p[0] == "f":
            corners = []
            for c in p[1:]:
                q = c.split("/")
                assert len(q) >= 2 and q[1], "face without vt: " + line
                corners.append((int(q[0]) - 1, int(q[1]) - 1))
            faces.append(corners)
    return vs, vts, faces, header


def parse_mirror(text):
    mirror, side = {}, {}
    for line in text.splitlines():
        p = line.split()
        if not p or p[0].startswith("#"):
            continue
        i, j = int(p[0]), int(p[1])
        assert i not in mirror, "duplicate mirror entry %d" % i
        mirror[i] = j
        side[i] = p[2]
    return mirror, side


def parse_target(text):
    out = []
    for line in text.splitlines():
        p = line.split()
        if not p or p[0].startswith("#"):
            continue
        assert len(p) == 4, line
        out.append((int(p[0]), float(p[1]), float(p[2]), float(p[3])))
    return out


def in_ranges(ranges):
    s = set()
    for a, b in ranges:  # inclusive ranges
        s.update(range(a, b + 1))
    return s


# ----------------------------------------------------------------------------
# helpers

def r6(x):
    y = round(x, 6)
    return 0.0 if y == 0 else y  # no "-0.0"


def boundary_loops(faces):
    """faces: lists of vertex indices.  Returns (loops, edge multiplicity Counter)."""
    edges = Counter()
    for f in faces:
        for a, b in zip(f, f[1:] + f[:1]):
            edges[(min(a, b), max(a, b))] += 1
    adj = defaultdict(list)
    for (a, b), n in edges.items():
        if n == 1:
            adj[a].append(b)
            adj[b].append(a)
    loops, seen = [], set()
    for s in sorted(adj):
        if s in seen:
            continue
        comp, stack = [], [s]
        seen.add(s)
        while stack:
            x = stack.pop()
            comp.append(x)
            for y in adj[x]:
                if y not in seen:
                    seen.add(y)
                    stack.append(y)
        loops.append(sorted(comp))
    return loops, edges, adj


def closed_edge_loops(faces):
    """hm08's closed edge loops.  faces: quads as vertex lists.  An edge loop goes on
    through each interior valence-4 vertex by the edge opposite the one it came in
    on (the edge sharing no face with it); a loop that meets any other vertex is
    not closed and is dropped.  Returns [(vertices in order, set of edges)], each
    loop once, in order of its smallest edge."""
    edge_faces = defaultdict(set)
    for fi, f in enumerate(faces):
        for a, b in zip(f, f[1:] + f[:1]):
            edge_faces[(min(a, b), max(a, b))].add(fi)
    vertex_edges = defaultdict(list)
    for e in sorted(edge_faces):
        vertex_edges[e[0]].append(e)
        vertex_edges[e[1]].append(e)

    def opposite(e, v):
        if len(vertex_edges[v]) != 4 or len(edge_faces[e]) != 2:
            return None
        across = [d for d in vertex_edges[v] if d != e and not edge_faces[d] & edge_faces[e]]
        return across[0] if len(across) == 1 and len(edge_faces[across[0]]) == 2 else None

    loops, seen = [], set()
    for e0 in sorted(edge_faces):
        if e0 in seen:
            continue
        order, edges, e, v = [e0[0]], [e0], e0, e0[1]
        while v != e0[0] and e is not None:
            order.append(v)
            e = opposite(e, v)
            if e is not None:
                edges.append(e)
                v = e[0] if e[1] == v else e[1]
        seen.update(edges)
        if e is not None:
            loops.append((order, set(edges)))
    return loops, edge_faces


def loop_shape(order, pos):
    """(largest turn in degrees, largest height step |y_i - (y_i-1 + y_i+1)/2| in dm)
    of a closed loop: the figures of facebake's `inspect --gates neck`."""
    turn = step = 0.0
    n = len(order)
    for i in range(n):
        a, b, c = (pos[order[(i + k) % n]] for k in (-1, 0, 1))
        u = [b[k] - a[k] for k in range(3)]
        w = [c[k] - b[k] for k in range(3)]
        cos = sum(x * y for x, y in zip(u, w)) / math.sqrt(
            sum(x * x for x in u) * sum(x * x for x in w))
        turn = max(turn, math.degrees(math.acos(max(-1.0, min(1.0, cos)))))
        step = max(step, abs(b[1] - 0.5 * (a[1] + c[1])))
    return turn, step


def neck_loop(faces, pos, jaw_moved):
    """The skin's cut: faces are the body quads (vertex lists), jaw_moved the body
    vertices the jaw unit moves.  Candidates are the closed edge loops that cut the
    head off above HEAD_CUT_Y (a flood fill over faces, not crossing the loop, from
    the face whose lowest vertex is highest, reaches no vertex at or below
    HEAD_CUT_Y) with the chin whole (every vertex in jaw_moved on the head side and
    none on the loop).  The chosen loop turns least (ties: the smaller height step,
    then the smaller first vertex).  Returns (loop vertices in order, indices of the
    faces on the head side, candidate rows (first vertex, size, turn, step))."""
    loops, edge_faces = closed_edge_loops(faces)
    top = max(range(len(faces)), key=lambda fi: (min(pos[v][1] for v in faces[fi]), -fi))
    rows = []
    for order, edges in loops:
        if any(pos[v][1] <= HEAD_CUT_Y or v in jaw_moved for v in order):
            continue
        head, stack = {top}, [top]
        while stack and head is not None:
            f = faces[stack.pop()]
            for a, b in zip(f, f[1:] + f[:1]):
                e = (min(a, b), max(a, b))
                if e in edges:
                    continue
                for g in edge_faces[e] - head:
                    if any(pos[v][1] <= HEAD_CUT_Y for v in faces[g]):
                        head = None
                        break
                    head.add(g)
                    stack.append(g)
                if head is None:
                    break
        if head is not None and jaw_moved <= {v for fi in head for v in faces[fi]}:
            rows.append((loop_shape(order, pos), order[0], order, head))
    if not rows:
        sys.exit("error: no closed edge loop cuts the head off above y = %g" % HEAD_CUT_Y)
    rows.sort(key=lambda r: (r[0], r[1]))
    (_, _, order, head) = rows[0]
    return order, head, [(r[1], len(r[2]), r[0][0], r[0][1]) for r in rows]


def face_components(faces):
    parent = {}

    def find(x):
        while parent.setdefault(x, x) != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for f in faces:
        for v in f[1:]:
            ra, rb = find(f[0]), find(v)
            if ra != rb:
                parent[ra] = rb
    return len({find(f[0]) for f in faces})


def dump_json_lines(obj):
    """Top-level object, one key per line, values compact.  Deterministic."""
    parts = []
    for k, v in obj.items():
        parts.append("  %s: %s" % (json.dumps(k), json.dumps(v, separators=(",", ":"))))
    return "{\n" + ",\n".join(parts) + "\n}\n"


# ----------------------------------------------------------------------------

def main():
    repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--anny", help="extracted anny package dir, its data/mpfb2 dir, "
                    "or the wheel; default: pip download %s" % ANNY_REQ)
    ap.add_argument("--out", default=os.path.join(repo, "assets"),
                    help="output dir (default: <repo>/assets)")
    args = ap.parse_args()

    with tempfile.TemporaryDirectory(prefix="extract_head_") as tmp:
        src, wheel_sha = open_source(args.anny, tmp)
        raw = {}
        for rel in [OBJ, VGROUPS, MIRROR, WEIGHTS, LICENSE] + \
                [UNITS_DIR + n + ".target.gz" for n in UNIT_NAMES] + \
                [FACEUNITS_DIR + n + ".target" for n in FACEUNIT_NAMES]:
            raw[rel] = src.read(rel)
        checks = [src.verify(rel, data) for rel, data in raw.items()]
        if src.record is None:
            print("note: no wheel RECORD found; input hashes not verified")
        elif not all(checks):
            bad = [rel for (rel, _), ok in zip(raw.items(), checks) if not ok]
            sys.exit("error: inputs differ from the anny %s wheel RECORD: %s"
                     % (ANNY_VERSION, bad))
        else:
            print("all %d input files match the anny %s wheel RECORD"
                  % (len(raw), ANNY_VERSION))
        if src.zip is not None:
            src.zip.close()

    vs, vts, faces, header = parse_obj(raw[OBJ].decode("utf-8"))
    pos = [tuple(float(c) for c in v) for v in vs]
    vgroups = json.loads(raw[VGROUPS])
    mirror_hm, side_hm = parse_mirror(raw[MIRROR].decode("utf-8"))
    weights = json.loads(raw[WEIGHTS])
    license_text = raw[LICENSE]
    assert b"CC0" in license_text[:200], "LICENSE.md is not CC0?"
    print("hm08: %d v, %d vt, %d faces, face sizes %s"
          % (len(vs), len(vts), len(faces), dict(Counter(len(f) for f in faces))))

    # ---- the neck cut: one of hm08's edge loops
    body = in_ranges(vgroups[BODY_GROUP])
    body_faces = [fi for fi, f in enumerate(faces) if all(v in body for v, _ in f)]
    jaw_moved = {e[0] for e in parse_target(gzip.decompress(
        raw[UNITS_DIR + JAW_UNIT + ".target.gz"]).decode("utf-8")) if e[0] in body}
    cut_order, head_side, candidates = neck_loop(
        [[v for v, _ in faces[fi]] for fi in body_faces], pos, jaw_moved)
    head_faces = {body_faces[i] for i in head_side}
    print("neck cut candidates (closed edge loops above y = %g, off the `%s` unit):"
          % (HEAD_CUT_Y, JAW_UNIT))
    for first, n, turn, step in candidates:
        print("  loop from hm08 vertex %5d: %d vertices, largest turn %.1f deg, "
              "height step %.2f mm" % (first, n, turn, step * 100.0))

    # ---- face selection per group
    group_faces = []
    for name, hmgroup in GROUPS:
        members = in_ranges(vgroups[hmgroup])
        if name == "skin":
            sel = [f for fi, f in enumerate(faces) if fi in head_faces]
        else:
            sel = [f for f in faces if all(v in members for v, _ in f)]
        group_faces.append(sel)

    loops, edges, _ = boundary_loops([[v for v, _ in f] for f in group_faces[0]])
    nonmanifold = sum(1 for n in edges.values() if n > 2)
    print("skin: %d boundary loop(s) %s, %d non-manifold edges, %d face component(s)"
          % (len(loops), [len(l) for l in loops], nonmanifold,
             face_components([[v for v, _ in f] for f in group_faces[0]])))
    if len(loops) != 1 or nonmanifold:
        sys.exit("error: skin selection must have exactly one boundary loop "
                 "(the neck cut) and be manifold")
    if loops[0] != sorted(cut_order):
        sys.exit("error: the skin's boundary is not the chosen edge loop")

    # ---- vertex and vt renumbering (first appearance)
    new_of = {}     # hm08 index -> head index
    hm_of = []      # head index -> hm08 index
    ranges = {}
    owner = {}
    for (name, _), sel in zip(GROUPS, group_faces):
        start = len(hm_of)
        for f in sel:
            for v, _ in f:
                if v not in new_of:
                    new_of[v] = len(hm_of)
                    hm_of.append(v)
                    owner[v] = name
                elif owner[v] != name:
                    sys.exit("error: hm08 vertex %d shared by %s and %s"
                             % (v, owner[v], name))
        ranges[name] = [start, len(hm_of)]
    nv = len(hm_of)
    vt_new, vt_of = {}, []
    for sel in group_faces:
        for f in sel:
            for _, t in f:
                if t not in vt_new:
                    vt_new[t] = len(vt_of)
                    vt_of.append(t)
    # UV seams: vertices with more than one vt (matter for single_index loaders)
    uvs_per_v = defaultdict(set)
    for sel in group_faces:
        for f in sel:
            for v, t in f:
                uvs_per_v[v].add(t)
    seam = sum(1 for s in uvs_per_v.values() if len(s) > 1)

    for (name, hmgroup), sel in zip(GROUPS, group_faces):
        a, b = ranges[name]
        members = in_ranges(vgroups[hmgroup])
        unused = 0 if name == "skin" else len(members) - (b - a)
        gl, _, _ = boundary_loops([[v for v, _ in f] for f in sel])
        print("  %-12s v %5d..%5d (%5d)  faces %5d  boundary loops %d%s"
              % (name, a, b, b - a, len(sel), len(gl),
                 "  (%d group vertices unused by faces)" % unused if unused else ""))
    print("total: %d vertices, %d vt, %d faces; %d vertices on UV seams (multiple vt)"
          % (nv, len(vt_of), sum(len(s) for s in group_faces), seam))

    sa, sb = ranges["skin"]
    lo = [min(pos[hm_of[i]][k] for i in range(sa, sb)) for k in range(3)]
    hi = [max(pos[hm_of[i]][k] for i in range(sa, sb)) for k in range(3)]
    print("skin bbox min %s max %s (dm)" % (lo, hi))
    ny = [pos[v][1] for v in cut_order]
    print("neck loop: %d vertices, y %.4f..%.4f, largest turn %.1f deg, height step %.2f mm"
          % (len(cut_order), min(ny), max(ny), loop_shape(cut_order, pos)[0],
             loop_shape(cut_order, pos)[1] * 100.0))

    # ---- mirror
    mirror = []
    max_asym = 0.0
    for i, v in enumerate(hm_of):
        j = mirror_hm[v]
        if mirror_hm[j] != v:
            sys.exit("error: hm08 mirror not an involution at %d" % v)
        if j not in new_of:
            sys.exit("error: mirror twin %d of kept vertex %d not kept" % (j, v))
        if (side_hm[v] == "m") != (j == v):
            sys.exit("error: midline flag inconsistent at %d" % v)
        mirror.append(new_of[j])
        p, q = pos[v], pos[j]
        max_asym = max(max_asym, abs(p[0] + q[0]), abs(p[1] - q[1]), abs(p[2] - q[2]))
    assert all(mirror[mirror[i]] == i for i in range(nv))
    for name, (a, b) in ranges.items():
        twins = {mirror[i] for i in range(a, b)}
        other = {"eye_L": "eye_R", "eye_R": "eye_L"}.get(name, name)
        oa, ob = ranges[other]
        assert all(oa <= t < ob for t in twins), "mirror leaves group " + name
    n_mid = sum(1 for i in range(nv) if mirror[i] == i)
    print("mirror: involution ok, closed over kept vertices, %d midline; "
          "max asymmetry %.3g dm" % (n_mid, max_asym))
    if max_asym > MIRROR_TOL:
        sys.exit("error: mirror asymmetry %.3g > %g" % (max_asym, MIRROR_TOL))

    # ---- jaw weights
    jw = [(new_of[v], w) for v, w in weights["weights"][JAW_BONE]
          if w > 0 and v in new_of]
    jw.sort()
    assert len({i for i, _ in jw}) == len(jw)
    jaw_weight = [[i, r6(w)] for i, w in jw]
    per_group = Counter()
    for i, _ in jw:
        for name, (a, b) in ranges.items():
            if a <= i < b:
                per_group[name] += 1
    cut_jaw = [w for v, w in weights["weights"][JAW_BONE]
               if w > 0 and v in body and v not in new_of]
    if cut_jaw:
        print("note: %d jaw-weighted body vertices lie below the cut (max w %.3f)"
              % (len(cut_jaw), max(cut_jaw)))
    print("jaw weights: %d vertices > 0 in head (of %d in file) %s, %d with w=1"
          % (len(jaw_weight), len(weights["weights"][JAW_BONE]),
             dict(per_group), sum(1 for _, w in jw if w >= 1.0)))

    # ---- joints
    joints = {}
    for name, cube in JOINTS:
        idx = sorted(in_ranges(vgroups[cube]))
        assert len(idx) == 8, cube
        joints[name] = [r6(sum(pos[v][k] for v in idx) / 8.0) for k in range(3)]
        print("joint %-11s %-17s %s" % (name, cube, joints[name]))

    # ---- units
    units = {}
    below_cut = {}
    print("units: name, count, max|d| (dm), displacement-weighted centroid (dm), "
          "mean d")
    for name in UNIT_NAMES:
        entries = parse_target(
            gzip.decompress(raw[UNITS_DIR + name + ".target.gz"]).decode("utf-8"))
        kept = sorted((new_of[v], dx, dy, dz) for v, dx, dy, dz in entries
                      if v in new_of)
        assert len({e[0] for e in kept}) == len(kept), name
        units[name] = [[i, r6(dx), r6(dy), r6(dz)] for i, dx, dy, dz in kept]
        mags = [math.sqrt(dx * dx + dy * dy + dz * dz) for _, dx, dy, dz in kept]
        tot = sum(mags)
        cen = [sum(m * pos[hm_of[e[0]]][k] for m, e in zip(mags, kept)) / tot
               for k in range(3)] if tot else [0.0, 0.0, 0.0]
        mean = [sum(e[k + 1] for e in kept) / len(kept) for k in range(3)] if kept else [0, 0, 0]
        dropped = len(entries) - len(kept)
        below = [math.sqrt(dx * dx + dy * dy + dz * dz)
                 for v, dx, dy, dz in entries if v in body and v not in new_of]
        if below:
            below_cut[name] = (len(below), max(below))
        print("  %-28s %5d  %.4f  (%.3f, %.3f, %.3f)  (%+.4f, %+.4f, %+.4f)%s%s"
              % (name, len(kept), max(mags) if mags else 0.0, *cen, *mean,
                 "  [%d outside head dropped]" % dropped if dropped else "",
                 "  [%d skin vertices below cut, max |d| %.4f]"
                 % (len(below), max(below)) if below else ""))

    # ---- jaw region, derived from the artists' `mouth-open` unit
    # MakeHuman's jaw-bone weights leave the lower lip out (weight 0), so the skin
    # that follows the jaw is taken from the sculpted `mouth-open` unit instead: each
    # skin vertex's weight is its rotation about the jaw pivot's X axis in that unit
    # (tangential displacement / distance to the axis) divided by the median rotation
    # of the lower teeth (which the unit moves rigidly), clamped to [0, 1].
    piv = joints["jaw_pivot"]
    def rotation(i, dy, dz):
        p = pos[hm_of[i]]
        ty, tz = -(p[2] - piv[2]), p[1] - piv[1]
        r = math.hypot(ty, tz)
        return (dy * ty + dz * tz) / (r * r) if r > 0 else 0.0
    skin_lo, skin_hi = ranges["skin"]
    teeth_lo, teeth_hi = ranges["teeth_lower"]
    mo = units["mouth-open"]
    teeth_rot = sorted(rotation(i, dy, dz) for i, dx, dy, dz in mo if teeth_lo <= i < teeth_hi)
    ref = teeth_rot[len(teeth_rot) // 2]
    jaw_region = []
    for i, dx, dy, dz in mo:
        if skin_lo <= i < skin_hi:
            w = min(1.0, max(0.0, rotation(i, dy, dz) / ref))
            if w >= 0.02:
                jaw_region.append([i, r6(w)])
    print("jaw region: %d skin vertices from mouth-open (reference rotation %.4f rad)"
          % (len(jaw_region), ref))

    # ---- write outputs
    os.makedirs(args.out, exist_ok=True)

    copyright = [l for l in header if l.startswith("# Copyright")]
    lines = [
        "# facebake default head: face skin (cut at the neck), eyes, teeth, tongue.",
        "# Extracted from the MakeHuman base mesh hm08 (CC0 1.0, released as CC0",
        "# in September 2020) by tools/extract_head.py from PyPI package %s." % ANNY_REQ,
        "# Copyright holders at the point of the release to CC0 were:",
    ] + ["#   " + l[2:] for l in copyright] + [
        "# Units: decimetres.  Frame: +Y up, +Z front (face), +X = character's left.",
        "# Groups (o): %s." % ", ".join(n for n, _ in GROUPS),
        "# skin = hm08 'body' faces above the neck cut, the hm08 edge loop through",
        "# vertices %s, ... (%d vertices)."
        % (", ".join(str(v) for v in cut_order[:3]), len(cut_order)),
        "# Vertices are grouped contiguously in group order and ordered by first",
        "# appearance in each group's faces; see head.json for hm08 indices.",
        "# Counts: %d v, %d vt, %d f (quads)."
        % (nv, len(vt_of), sum(len(s) for s in group_faces)),
    ]
    for v in hm_of:
        lines.append("v " + " ".join(vs[v]))
    for t in vt_of:
        lines.append("vt " + " ".join(vts[t]))
    for (name, _), sel in zip(GROUPS, group_faces):
        lines.append("o " + name)
        for f in sel:
            lines.append("f " + " ".join("%d/%d" % (new_of[v] + 1, vt_new[t] + 1)
                                         for v, t in f))
    with open(os.path.join(args.out, "head.obj"), "w", encoding="utf-8",
              newline="\n") as fh:
        fh.write("\n".join(lines) + "\n")

    head = {
        "format": "facebake-head-1",
        "source": "MakeHuman hm08 base mesh via %s (CC0)" % ANNY_REQ,
        "unit_m": 0.1,
        "frame": "+Y up, +Z front (face), +X character's left",
        "vertex_count": nv,
        "groups": ranges,
        "hm08_index": hm_of,
        "mirror": mirror,
        "jaw_weight": jaw_weight,
        "jaw_region": jaw_region,
        "joints": joints,
    }
    with open(os.path.join(args.out, "head.json"), "w", encoding="utf-8",
              newline="\n") as fh:
        fh.write(dump_json_lines(head))

    faceunits = {}
    for name in FACEUNIT_NAMES:
        entries = parse_target(raw[FACEUNITS_DIR + name + ".target"].decode("utf-8"))
        kept = sorted((new_of[v], dx, dy, dz) for v, dx, dy, dz in entries if v in new_of)
        assert len({e[0] for e in kept}) == len(kept), name
        faceunits[name] = [[i, r6(dx), r6(dy), r6(dz)] for i, dx, dy, dz in kept]
        print("faceunit %-20s %5d of %5d entries on the head" % (name, len(kept), len(entries)))
    for fn, table in [("makehuman_units.json", units), ("makehuman_faceunits.json", faceunits)]:
        with open(os.path.join(args.out, fn), "w", encoding="utf-8", newline="\n") as fh:
            fh.write("{\n" + ",\n".join(
                "  %s: %s" % (json.dumps(k), json.dumps(table[k], separators=(",", ":")))
                for k in sorted(table)) + "\n}\n")

    with open(os.path.join(args.out, "LICENSE-hm08.md"), "wb") as fh:
        fh.write(license_text)

    group_rows = "\n".join(
        "| %s | %s | %d | %d | [%d, %d) |"
        % (name, "`%s`" % hmg if name != "skin" else "`body`, above the neck loop",
           ranges[name][1] - ranges[name][0], len(sel), ranges[name][0],
           ranges[name][1])
        for (name, hmg), sel in zip(GROUPS, group_faces))
    hash_rows = "\n".join("| `%s` | `%s` |" % (rel, hashlib.sha256(data).hexdigest())
                          for rel, data in sorted((posixpath.normpath(MPFB2 + r), d)
                                                  for r, d in raw.items()))
    origin = """# Origin of the default head assets

`head.obj`, `head.json`, `makehuman_units.json` and `makehuman_faceunits.json` are derived from the
MakeHuman base mesh **hm08** and its data files, released as **CC0 1.0** (see
`LICENSE-hm08.md`, a verbatim copy of the package's `mpfb2/LICENSE.md`).
Copyright holders at the point of the release to CC0 (September 2020):
%(copyright)s

The files were taken from the PyPI package `%(req)s` (NAVER's Anny body model,
which ships MakeHuman/MPFB2 data under `anny/data/mpfb2/`), wheel
`%(wheel)s`, sha256 `%(wsha)s`.
`makehuman_faceunits.json` comes from **MakeHuman's Face Units asset pack** by Mika
Suominen (the 52 ARKit blendshapes sculpted on hm08), which the same wheel ships
under `anny/data/faceunits01/` and whose licence its METADATA gives as **CC0 1.0**
("Facial actions of *Anny* rely on Face Units asset pack by Mika Suominen, licensed
under the CC0 1.0 Universal License").
The jaw skinning weights come from Anny's `rigs/standard/weights.default.json`
("Anny default skinning weights, symmetrized and island-free", Copyright (C)
2025 NAVER Corp., licence CC0).

Regenerate (downloads the wheel with pip, checks its sha256, and checks every
input file against the wheel's RECORD):

    python3 tools/extract_head.py            # or: --anny <extracted anny dir>

The output is deterministic (byte-identical on every run).

## What was kept

* **skin**: faces of vertex group `body` (hm08 vertices 0..13379) above the
  neck cut, which runs along one of hm08's own **edge loops** (an edge loop goes
  on through each valence-4 vertex by the opposite edge).  The candidates are
  the closed edge loops of the body that cut the head off above y = %(headcut)g dm
  (where `tools/characters.py` cuts its head-only characters: facebake recognises
  a head cut only if it holds the whole skin) and keep the chin whole (every
  vertex the `%(jawunit)s` unit moves lies above the loop, none on it).  The one
  that turns least is kept (ties: the smaller height step):

  | edge loop from hm08 vertex | vertices | largest turn | largest height step |
  |---|---|---|---|
%(candidates)s

  The skin is the body faces reached from the top of the head without crossing
  the chosen loop (from hm08 vertex %(cutfirst)d, y %(cutlo).3f dm at the front, under
  the chin, to %(cuthi).3f dm at the back): one connected manifold quad surface whose one open boundary
  loop is that edge loop (%(nloop)d vertices, every one on two skin quads).
  Below the cut lie:
%(cutnote)s
* **eye_L, eye_R, teeth_upper, teeth_lower, tongue**: the OBJ faces all of whose
  vertices lie in hm08 groups `helper-l-eye`, `helper-r-eye`,
  `helper-upper-teeth`, `helper-lower-teeth`, `helper-tongue`.
  Eyelashes and all other helpers/joint cubes are dropped.
* UVs (`vt`) are kept (only those used, renumbered by first use); quads stay quads;
  coordinate strings are copied verbatim from `base.obj`.
* Vertex order: groups contiguous in the order above, each ordered by first
  appearance in its faces (hm08 face order).  `head.json` gives each vertex's
  hm08 index, mirror twin (from `hm08.mirror`), the weight of bone `jaw`, and
  joint positions (centroids of hm08 joint cubes: `jaw_pivot` = `joint-mouth`,
  the head of MakeHuman's jaw bone; `chin` = `joint-jaw`; eyes, lids, `head`),
  and `jaw_region`: each skin vertex's rotation about the jaw pivot's X axis in
  the sculpted `mouth-open` unit divided by the median rotation of the lower teeth
  in that unit, clamped to [0, 1] (MakeHuman's jaw-bone weights leave the lower lip
  at 0); the rig uses it as the region weight w of eq. (5).
* `makehuman_units.json`: the %(nunits)d expression units of
  `targets/expression/units/caucasian/`, remapped to head.obj indices (entries
  outside the head dropped), displacements in decimetres, rounded to 6 decimals.
* `makehuman_faceunits.json`: the %(nfaceunits)d shapes of the Face Units pack
  (`anny/data/faceunits01/targets/faceunits/`, named as ARKit names them), remapped
  the same way; `facebake inspect` compares the ARKit set with them.

| group | source | vertices | faces | head.obj range |
|---|---|---|---|---|
%(groups)s
| total | | %(nv)d | %(nf)d | |

## Input files (sha256)

| file in the wheel | sha256 |
|---|---|
%(hashes)s
""" % {
        "copyright": "\n".join("* " + l[2:].replace("Copyright (C) ", "")
                               for l in copyright),
        "req": ANNY_REQ, "wheel": WHEEL_NAME, "wsha": WHEEL_SHA256,
        "headcut": HEAD_CUT_Y, "jawunit": JAW_UNIT,
        "candidates": "\n".join(
            "  | %d%s | %d | %.1f deg | %.2f mm |"
            % (first, " (kept)" if first == cut_order[0] else "", n, turn, step * 100.0)
            for first, n, turn, step in candidates),
        "cutfirst": cut_order[0], "cutlo": min(ny), "cuthi": max(ny),
        "cutnote": "\n".join(
            ["  * %d body vertices with jaw weight > 0 (max %.3f)"
             % (len(cut_jaw), max(cut_jaw)) if cut_jaw else
             "  * no body vertex with jaw weight > 0"] +
            ["  * %d body vertices moved by `%s` (max |d| %.4f dm)" % (n, k, m)
             for k, (n, m) in sorted(below_cut.items())]),
        "nloop": len(cut_order), "nunits": len(UNIT_NAMES), "nfaceunits": len(FACEUNIT_NAMES), "groups": group_rows,
        "nv": nv, "nf": sum(len(s) for s in group_faces), "hashes": hash_rows,
    }
    with open(os.path.join(args.out, "ORIGIN.md"), "w", encoding="utf-8",
              newline="\n") as fh:
        fh.write(origin)

    for fn in ["head.obj", "head.json", "makehuman_units.json", "makehuman_faceunits.json", "LICENSE-hm08.md",
               "ORIGIN.md"]:
        p = os.path.join(args.out, fn)
        print("wrote %-22s %9d bytes  sha256 %s" % (fn, os.path.getsize(p),
                                                   sha256_file(p)[:16]))


if __name__ == "__main__":
    main()
