#!/usr/bin/env python3
"""NumPy peer of facebake's model evaluation, for `cargo bench` (benches/pipeline.rs).

Implements the same equations as src/model (Waters linear muscles eqs. 1-3,
elliptical sphincters eq. 4, the jaw eq. 5, and the default rig's extensions:
feathered falloffs, the lid (with its wrap), vertical and protrude options of the sphincter, the
geometric bulges; docs/MODEL.md §2b and §11) on the resolved rig that
`facebake rig --json` prints, vectorised per muscle, and times

* a full pose: every muscle at contraction K plus the jaw at THETA degrees,
  evaluated from the equations;
* the same pose combined from precomputed unit fields (sum of k * field at k = 1,
  the jaw still evaluated by eq. 5).

Usage: numpy_peer.py RIG.json REST.obj UNIT_M POSE.obj K THETA RUNS
REST.obj / POSE.obj: the rest and posed mesh as facebake writes OBJ (metres); the
script checks its pose against POSE.obj and prints one JSON line.
"""
import json
import sys
import time

import numpy as np

HALF_PI = np.pi / 2


def obj_vertices(path, unit_m):
    with open(path) as f:
        rows = [line.split()[1:4] for line in f if line.startswith("v ")]
    return np.array(rows, dtype=np.float64) / unit_m


def linear(m, p, k):
    """Eqs. (1)-(3): displacement of the points p (n x 3) at contraction k."""
    v1, v2 = np.array(m["v1"]), np.array(m["v2"])
    axis = (v2 - v1) / np.linalg.norm(v2 - v1)
    v1p = p - v1
    d = np.linalg.norm(v1p, axis=1)
    safe = np.where(d > 0, d, 1.0)
    a = np.arccos(np.clip(v1p @ axis / safe, -1.0, 1.0))
    rs, rf, b = m["rs"], m["rf"], m["half_angle"]
    r = np.where(d <= rs, np.cos((1 - d / rs) * HALF_PI), np.cos((d - rs) / (rf - rs) * HALF_PI))
    w = np.where((d > 0) & (d < rf) & (a < b), r * np.cos(a / b * HALF_PI), 0.0)
    if m["falloff"] == "feathered":
        w = w * w
    return -(k * m["scale"] * w / safe)[:, None] * v1p


def smoothstep(t):
    return t * t * (3 - 2 * t)


def sphincter(m, p, k):
    """Eq. (4) with facebake's depth limits, half ellipses, core, directions (plane,
    centre, lid, vertical), falloffs, protrude and opens."""
    c, x, y = np.array(m["centre"]), np.array(m["x_axis"]), np.array(m["y_axis"])
    k = -k if m["opens"] else k
    n = np.cross(x, y)
    op = p - c
    depth = op @ n
    px, py0, pz = op @ x, op @ y, depth
    lid = m["direction"] == "lid"
    if lid and m.get("wrap"):
        # The lid's stations wrap round the eyeball (docs/MODEL.md §2c): Px·(ρ/r)^w,
        # ρ and w those of the corner on the point's side, r its radius about ŷ.
        (rho_minus, w_minus), (rho_plus, w_plus) = m["wrap"]
        rho, w_wrap = np.where(px < 0, rho_minus, rho_plus), np.where(px < 0, w_minus, w_plus)
        r_xz = np.hypot(px, pz)
        wraps = (w_wrap > 0) & (r_xz > 0)
        px = np.where(wraps, px * (rho / np.where(r_xz > 0, r_xz, 1.0)) ** w_wrap, px)
    arc = np.sqrt(np.clip(1 - (px / m["lx"]) ** 2, 0, None))
    line = m["lid_line"] - m["lid_sag"] * arc
    py = py0 - line
    half = {"whole": np.ones_like(py, bool), "upper": py >= 0, "lower": py <= 0}[m["part"]]
    if lid:
        t = arc - np.abs(py) / m["ly"]
    else:
        t = 1 - np.sqrt((px / m["lx"]) ** 2 + (py / m["ly"]) ** 2)
    inside = (depth >= m["depth"][0]) & (depth <= m["depth"][1]) & half & (t > 0)
    t = np.where(inside, t, 0.0)
    w = smoothstep(t) if m["falloff"] == "feathered" else t
    core_r = m["core"]

    def core_of(r):
        return np.where(r < core_r, r / core_r if core_r > 0 else 1.0, 1.0)

    if lid:
        core = core_of(np.abs(py0 - line))
        r = np.sqrt(py0 ** 2 + pz ** 2)
        safe_r = np.where(r > 0, r, 1.0)
        angle = np.arctan2(py0, pz)
        fade = m.get("press_fade", 0.0)
        press = m["press"] * (np.minimum(1.0, arc / fade) ** m.get("press_power", 1.0) if fade > 0 else 1.0)
        aim = line - {"upper": 1.0, "lower": -1.0, "whole": 0.0}[m["part"]] * press
        to_line = angle - np.arcsin(np.clip(aim / safe_r, -1, 1))
        travel = 2 * m["scale"] * w * core
        chord = 2 * np.arcsin(np.minimum(travel / (2 * safe_r), 1))
        # Soft landing (docs/MODEL.md §2b): the turn is α·tanh(β/α), the motion k × the chord.
        away = np.abs(to_line)
        turn = np.where(away > 0, away * np.tanh(chord / np.where(away > 0, away, 1.0)), 0.0)
        end = angle - np.where(to_line >= 0, 1.0, -1.0) * turn
        lid_chord = np.outer(safe_r * np.sin(end) - py0, y) + np.outer(safe_r * np.cos(end) - pz, n)
        lid_chord[(r == 0) | (w <= 0)] = 0
        return k * (lid_chord + m["protrude"] * np.linalg.norm(lid_chord, axis=1)[:, None] * n)
    elif m["direction"] == "vertical":
        core = core_of(np.abs(py0))
        towards = -np.outer(py0, y)
    else:
        towards = -(op - np.outer(depth, n)) if m["direction"] == "plane" else -op
        core = core_of(np.linalg.norm(towards, axis=1))
    length = np.linalg.norm(towards, axis=1)
    unit = towards / np.where(length > 0, length, 1.0)[:, None]
    mag = np.where((length > 0) & (w > 0), 2 * k * m["scale"] * w * core, 0.0)
    return mag[:, None] * (unit + m["protrude"] * n)


def bulge(m, p, k):
    """A geometric shape (docs/MODEL.md §11c): k * s * smoothstep(1 - |CP|/radius) along CP or the axis."""
    cp = p - np.array(m["centre"])
    dist = np.linalg.norm(cp, axis=1)
    t = np.clip(1 - dist / m["radius"], 0, None)
    w = smoothstep(t)
    if m["axis"] is None:
        direction = cp / np.where(dist > 0, dist, 1.0)[:, None]
    else:
        direction = np.broadcast_to(np.array(m["axis"]), cp.shape)
    return (k * m["scale"] * w)[:, None] * direction


def rotate(jaw, p, alpha):
    """Rodrigues' rotation of the points p about the jaw axis by alpha (radians)."""
    axis, pivot = np.array(jaw["axis"]), np.array(jaw["pivot"])
    q = p - pivot
    cos, sin = np.cos(alpha)[:, None], np.sin(alpha)[:, None]
    return pivot + q * cos + np.cross(axis, q) * sin + np.outer(q @ axis, axis) * (1 - cos) - p


def jaw_displacement(jaw, rest, theta_deg):
    """Eq. (5): the skin region rotates by w * alpha(d), the rigid parts by theta."""
    out = np.zeros_like(rest)
    theta = np.radians(theta_deg)
    region = np.array([v for v, _ in jaw["region"]], dtype=np.int64)
    weight = np.array([w for _, w in jaw["region"]])
    p = rest[region]
    if jaw["d_origin"] is None:
        d = np.abs((p - np.array(jaw["pivot"])) @ np.array(jaw["axis"]))
    else:
        d = np.linalg.norm(p - np.array(jaw["d_origin"]), axis=1)
    l, big_l = jaw["l"], jaw["big_l"]
    alpha = np.where(
        d <= l,
        theta * np.sqrt(np.clip(1 - 8 * d * d / (9 * l * l), 0, None)),
        np.where(d <= big_l, (d - big_l) * theta / (3 * (l - big_l)), 0.0),
    )
    np.add.at(out, region, rotate(jaw, p, weight * alpha))
    rigid = np.array(jaw["rigid"], dtype=np.int64)
    np.add.at(out, rigid, rotate(jaw, rest[rigid], np.full(len(rigid), theta)))
    return out


def pose(rig, rest, k, theta):
    out = np.zeros_like(rest)
    for m in rig["muscles"]:
        v = np.array(m["vertices"], dtype=np.int64)
        f = {"linear": linear, "sphincter": sphincter, "bulge": bulge}[m["model"]]
        np.add.at(out, v, f(m, rest[v], k))
    if rig["jaw"] is not None and theta != 0:
        out += jaw_displacement(rig["jaw"], rest, theta)
    return out


def median_ms(runs, f):
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        f()
        times.append((time.perf_counter() - start) * 1e3)
    return sorted(times)[runs // 2]


def main():
    rig_path, rest_path, unit, pose_path, k, theta, runs = sys.argv[1:8]
    unit, k, theta, runs = float(unit), float(k), float(theta), int(runs)
    with open(rig_path) as f:
        rig = json.load(f)
    rest = obj_vertices(rest_path, unit)
    want = obj_vertices(pose_path, unit)
    got = rest + pose(rig, rest, k, theta)
    deviation_mm = float(np.abs(got - want).max() * unit * 1e3)
    fields = [pose({"muscles": [m], "jaw": None}, rest, 1.0, 0.0) for m in rig["muscles"]]

    def combined():
        out = sum(k * f for f in fields)
        if rig["jaw"] is not None:
            out = out + jaw_displacement(rig["jaw"], rest, theta)
        return out

    pose_ms = median_ms(runs, lambda: pose(rig, rest, k, theta))
    fields_ms = median_ms(runs, combined)
    evaluations = sum(len(m["vertices"]) for m in rig["muscles"])
    print(json.dumps({
        "numpy": np.__version__,
        "pose_ms": pose_ms,
        "unit_fields_ms": fields_ms,
        "vertex_muscle_evaluations": evaluations,
        "max_deviation_mm": deviation_mm,
    }))


if __name__ == "__main__":
    main()
