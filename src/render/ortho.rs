//! Orthographic id/depth buffers of a whole mesh from directions around it: what
//! `inspect` reads visibility from ([`crate::inspect::surface::classify_hidden`])
//! and what the previews' ambient occlusion reads ([`ambient_occlusion`]).

use glam::{DVec3, Vec3};
use rayon::prelude::*;

/// The 26 directions from a cube's centre to its faces, edges and corners, unit.
pub fn cube_directions() -> Vec<DVec3> {
    let mut out = Vec::new();
    for x in -1..=1 {
        for y in -1..=1 {
            for z in -1..=1 {
                if (x, y, z) != (0, 0, 0) {
                    out.push(DVec3::new(x as f64, y as f64, z as f64).normalize());
                }
            }
        }
    }
    out
}

/// An orthographic view looking along −`dir` (from the `dir` side) at a sphere
/// about `centre`, `n` × `n` pixels covering its diameter.
pub struct OrthoView {
    centre: DVec3,
    right: DVec3,
    up: DVec3,
    dir: DVec3,
    scale: f64,
    n: usize,
}

/// The nearest triangle at each pixel of an [`OrthoView`].
pub struct Buffers {
    /// Depth along the view direction (larger is nearer the viewer), −∞ where empty.
    pub depth: Vec<f64>,
    /// The index of the triangle owning the pixel, `u32::MAX` where empty.
    pub owner: Vec<u32>,
}

impl OrthoView {
    /// The view from the `dir` side (unit) of the sphere (`centre`, `radius`).
    pub fn new(dir: DVec3, centre: DVec3, radius: f64, n: usize) -> OrthoView {
        let up = if dir.y.abs() > 0.9 { DVec3::Z } else { DVec3::Y };
        let right = up.cross(dir).normalize();
        let up = dir.cross(right);
        OrthoView { centre, right, up, dir, scale: n as f64 / (2.0 * radius.max(1e-12)), n }
    }

    /// Pixel coordinates (x, y) and depth of `q`.
    pub fn project(&self, q: DVec3) -> (f64, f64, f64) {
        let r = q - self.centre;
        let half = self.n as f64 / 2.0;
        (r.dot(self.right) * self.scale + half, r.dot(self.up) * self.scale + half, r.dot(self.dir))
    }

    /// The pixel index of `q` and its depth, when inside the view.
    pub fn pixel(&self, q: DVec3) -> Option<(usize, f64)> {
        let (x, y, z) = self.project(q);
        let inside = |c: f64| c >= 0.0 && c < self.n as f64;
        (inside(x) && inside(y)).then(|| (y as usize * self.n + x as usize, z))
    }

    /// One pixel's side, mesh units.
    pub fn pixel_size(&self) -> f64 {
        1.0 / self.scale
    }

    /// Rasterizes `triangles` of `positions`: the nearest triangle at every pixel
    /// centre.
    pub fn rasterize(&self, positions: &[DVec3], triangles: &[[u32; 3]]) -> Buffers {
        let n = self.n;
        let mut depth = vec![f64::NEG_INFINITY; n * n];
        let mut owner = vec![u32::MAX; n * n];
        for (id, t) in triangles.iter().enumerate() {
            let corners = t.map(|i| self.project(positions[i as usize]));
            self.cover(
                corners,
                [0, n - 1, 0, n - 1],
                |_| true,
                |k, z| {
                    if z > depth[k] {
                        depth[k] = z;
                        owner[k] = id as u32;
                    }
                },
            );
        }
        Buffers { depth, owner }
    }

    /// Per triangle among the first `counted.len()` of `triangles`, the number of
    /// pixels it owns in [`OrthoView::rasterize`] of all `triangles`, where
    /// `counted` is set (0 elsewhere). The same counts for less work: the first
    /// triangles are drawn, then each later one only at the pixels a counted
    /// triangle still owns, and not at all when it lies wholly behind the farthest
    /// of them (a pixel goes to a later triangle when it is nearer than what the
    /// first ones put there).
    pub fn owned_pixels(&self, positions: &[DVec3], triangles: &[[u32; 3]], counted: &[bool]) -> Vec<usize> {
        let n = self.n;
        let first = counted.len().min(triangles.len());
        let Buffers { depth, owner } = self.rasterize(positions, &triangles[..first]);
        let mut live: Vec<bool> = owner.iter().map(|&o| counted.get(o as usize) == Some(&true)).collect();
        // The live pixels' window [x0, x1, y0, y1] and their farthest depth.
        let (mut window, mut farthest) = ([n, 0, n, 0], f64::INFINITY);
        for k in (0..n * n).filter(|&k| live[k]) {
            let (x, y) = (k % n, k / n);
            window = [window[0].min(x), window[1].max(x), window[2].min(y), window[3].max(y)];
            farthest = farthest.min(depth[k]);
        }
        if window[0] <= window[1] {
            let mut hidden = Vec::new();
            for t in &triangles[first..] {
                let corners = t.map(|i| self.project(positions[i as usize]));
                // Inside a triangle the depth is a weighted mean of its corners'
                // (up to rounding, well within the slack).
                let top = corners.iter().map(|c| c.2).fold(f64::NEG_INFINITY, f64::max);
                let slack = 1e-9 * corners.iter().map(|c| c.2.abs()).fold(0.0, f64::max);
                if top + slack < farthest {
                    continue;
                }
                self.cover(
                    corners,
                    window,
                    |k| live[k],
                    |k, z| {
                        if z > depth[k] {
                            hidden.push(k);
                        }
                    },
                );
                hidden.drain(..).for_each(|k| live[k] = false);
            }
        }
        let mut count = vec![0usize; first];
        for k in (0..n * n).filter(|&k| live[k]) {
            count[owner[k] as usize] += 1;
        }
        count
    }

    /// Calls `hit(k, z)` at every pixel `k` in `window` (columns `x0..=x1`, rows
    /// `y0..=y1`) that is `wanted` and whose centre the screen triangle `corners`
    /// (x, y, depth) covers, with the depth `z` there ([`depth_at`]). Each row is
    /// scanned over the triangle's span on it, a pixel wider each side, where its
    /// edges give one ([`row_span`]), else over the triangle's bounding box.
    fn cover(
        &self,
        corners: [(f64, f64, f64); 3],
        window: [usize; 4],
        wanted: impl Fn(usize) -> bool,
        mut hit: impl FnMut(usize, f64),
    ) {
        let n = self.n;
        let [a, b, c] = corners;
        let area = (b.0 - a.0) * (c.1 - a.1) - (b.1 - a.1) * (c.0 - a.0);
        if !area.is_finite() || area.abs() < 1e-12 {
            return;
        }
        let x0 = (a.0.min(b.0).min(c.0).floor().max(0.0) as usize).max(window[0]);
        let x1 = (a.0.max(b.0).max(c.0).ceil().max(0.0) as usize).min(n - 1).min(window[1]);
        let y0 = (a.1.min(b.1).min(c.1).floor().max(0.0) as usize).max(window[2]);
        let y1 = (a.1.max(b.1).max(c.1).ceil().max(0.0) as usize).min(n - 1).min(window[3]);
        for y in y0..=y1 {
            let py = y as f64 + 0.5;
            let (from, to) = row_span(corners, py).map_or((x0, x1), |(lo, hi)| {
                (((lo - 1.0).floor().max(0.0) as usize).max(x0), ((hi + 1.0).ceil().max(0.0) as usize).min(x1))
            });
            for x in from..=to {
                let k = y * n + x;
                if wanted(k) {
                    if let Some(z) = depth_at(a, b, c, area, x as f64 + 0.5, py) {
                        hit(k, z);
                    }
                }
            }
        }
    }
}

/// Where the row y = `py` crosses the screen triangle `corners`: the least and
/// greatest x of its crossings with the edges whose height range holds `py`
/// (within 1e-6 px), or `None` when fewer than two do or one of them is within
/// 1e-3 px of level (a pixel [`depth_at`] finds inside is then at most rounding
/// outside the span: a pixel further out is on the far side of an edge by its
/// distance times the edge's rise, far above the rounding).
fn row_span(corners: [(f64, f64, f64); 3], py: f64) -> Option<(f64, f64)> {
    let (mut lo, mut hi, mut crossings) = (f64::INFINITY, f64::NEG_INFINITY, 0);
    for i in 0..3 {
        let (p, q) = (corners[i], corners[(i + 1) % 3]);
        if py < p.1.min(q.1) - 1e-6 || py > p.1.max(q.1) + 1e-6 {
            continue;
        }
        let rise = q.1 - p.1;
        if rise.is_nan() || rise.abs() < 1e-3 {
            return None;
        }
        let x = p.0 + (py - p.1) * (q.0 - p.0) / rise;
        (lo, hi, crossings) = (lo.min(x), hi.max(x), crossings + 1);
    }
    (crossings >= 2 && lo.is_finite() && hi.is_finite()).then_some((lo, hi))
}

/// The depth at pixel centre (px, py) of the screen triangle a, b, c (x, y, z; twice
/// its signed area `area`), or `None` outside it.
pub(crate) fn depth_at(
    a: (f64, f64, f64),
    b: (f64, f64, f64),
    c: (f64, f64, f64),
    area: f64,
    px: f64,
    py: f64,
) -> Option<f64> {
    let w0 = ((b.0 - px) * (c.1 - py) - (b.1 - py) * (c.0 - px)) / area;
    let w1 = ((c.0 - px) * (a.1 - py) - (c.1 - py) * (a.0 - px)) / area;
    let w2 = 1.0 - w0 - w1;
    (w0 >= 0.0 && w1 >= 0.0 && w2 >= 0.0).then_some(w0 * a.2 + w1 * b.2 + w2 * c.2)
}

/// Pixels per side of an ambient-occlusion view for an image `size` pixels high or
/// wide: half of it, from 64 (a clip preview's small frames) to 128 (a close-up);
/// the built-in head's buffers then hold 2.3–4.7 mm a pixel.
pub fn occlusion_pixels(size: u32) -> usize {
    (size as usize / 2).clamp(64, 128)
}

/// Per vertex, how open its surroundings are (1 = nothing in front of it, 0 =
/// enclosed): over the [`cube_directions`] on the side its `normals` face, the
/// share, weighted by the cosine to the normal, of those from which nothing lies
/// in front of the vertex (it is within two pixels of the nearest depth there). The
/// mouth's inside, seen only through the lips' opening, gets little; an open
/// cheek nearly 1.
/// `pixels` per side of each view (see [`occlusion_pixels`]).
pub fn ambient_occlusion(positions: &[DVec3], normals: &[DVec3], triangles: &[[u32; 3]], pixels: usize) -> Vec<f32> {
    let finite: Vec<DVec3> = positions.iter().copied().filter(|p| p.is_finite()).collect();
    if finite.is_empty() || triangles.is_empty() {
        return vec![1.0; positions.len()];
    }
    let (lo, hi) = finite.iter().fold((finite[0], finite[0]), |(lo, hi), &p| (lo.min(p), hi.max(p)));
    let (centre, radius) = (0.5 * (lo + hi), 0.5 * (hi - lo).length());
    let views: Vec<(DVec3, Vec<bool>)> = cube_directions()
        .into_par_iter()
        .map(|dir| {
            let view = OrthoView::new(dir, centre, radius, pixels.max(1));
            let buffers = view.rasterize(positions, triangles);
            let slack = 2.0 * view.pixel_size();
            let open =
                positions.iter().map(|&p| view.pixel(p).is_some_and(|(k, z)| z + slack >= buffers.depth[k])).collect();
            (dir, open)
        })
        .collect();
    (0..positions.len())
        .map(|v| {
            let (mut seen, mut all) = (0.0, 0.0);
            for (dir, open) in &views {
                let w = normals.get(v).map_or(0.0, |n| n.dot(*dir));
                if w > 0.0 {
                    all += w;
                    if open[v] {
                        seen += w;
                    }
                }
            }
            if all > 0.0 {
                (seen / all) as f32
            } else {
                1.0
            }
        })
        .collect()
}

/// Light an enclosed vertex keeps: albedo × (FLOOR + (1 − FLOOR) · min(1,
/// openness / OPEN)²).
const OCCLUSION_FLOOR: f32 = 0.15;
/// Openness from which a vertex is lit in full: the exposed skin of a face (cheeks,
/// forehead) is 0.85–1 open, so only creases, the mouth's inside and the eye
/// sockets darken.
const OPEN: f32 = 0.8;

/// `colors` (linear albedo per vertex) darkened by [`ambient_occlusion`] of the
/// posed `positions`, except where `exempt` (the eyeballs and teeth,
/// [`crate::write::palette::unoccluded_vertices`]): the previews have no shadows, so the inside of an open
/// mouth, lit like the cheeks, read as a flat pink slab; engines darken it by
/// shadowing or their own ambient occlusion.
pub fn occluded_colors(
    positions: &[Vec3],
    normals: &[Vec3],
    triangles: &[[u32; 3]],
    colors: &[[f32; 3]],
    exempt: &[bool],
    pixels: usize,
) -> Vec<[f32; 3]> {
    let p: Vec<DVec3> = positions.iter().map(|q| q.as_dvec3()).collect();
    let n: Vec<DVec3> = normals.iter().map(|q| q.as_dvec3()).collect();
    let open = ambient_occlusion(&p, &n, triangles, pixels);
    colors
        .iter()
        .enumerate()
        .map(|(v, c)| {
            let a = if exempt.get(v) == Some(&true) { 1.0 } else { open.get(v).copied().unwrap_or(1.0) };
            let k = OCCLUSION_FLOOR + (1.0 - OCCLUSION_FLOOR) * (a / OPEN).min(1.0).powi(2);
            c.map(|x| x * k)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A closed, outward-wound cube of side 2 about the origin, split into
    /// `k` × `k` quads a face.
    fn cube(k: usize) -> (Vec<DVec3>, Vec<[u32; 3]>) {
        let mut p = Vec::new();
        let mut t = Vec::new();
        for axis in 0..3 {
            for sign in [-1.0, 1.0] {
                let base = p.len() as u32;
                for i in 0..=k {
                    for j in 0..=k {
                        let (u, w) = (-1.0 + 2.0 * i as f64 / k as f64, -1.0 + 2.0 * j as f64 / k as f64);
                        let mut q = [0.0; 3];
                        q[axis] = sign;
                        q[(axis + 1) % 3] = u;
                        q[(axis + 2) % 3] = w;
                        p.push(DVec3::from_array(q));
                    }
                }
                for i in 0..k as u32 {
                    for j in 0..k as u32 {
                        let at = |a: u32, b: u32| base + a * (k as u32 + 1) + b;
                        let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
                        if sign > 0.0 {
                            t.extend([[a, b, c], [a, c, d]]);
                        } else {
                            t.extend([[a, c, b], [a, d, c]]);
                        }
                    }
                }
            }
        }
        (p, t)
    }

    /// A scene to rasterize: the cube of side 2 with 5 × 5 quads a face, a fan of
    /// slivers (23 px long and a third of a pixel wide at 64 px) and triangles with
    /// edges level to within 1e-4 px, over the cube's front.
    fn scene() -> (Vec<DVec3>, Vec<[u32; 3]>) {
        let (mut p, mut t) = cube(5);
        let mut add = |corners: [DVec3; 3]| {
            let base = p.len() as u32;
            p.extend(corners);
            t.push([base, base + 1, base + 2]);
        };
        for i in 0..12 {
            let a = f64::from(i) * 0.5;
            let (c, s) = (a.cos(), a.sin());
            add([
                DVec3::new(0.0, 0.0, 1.5),
                DVec3::new(1.4 * c, 1.4 * s, 1.2),
                DVec3::new(1.4 * c - 0.02 * s, 1.4 * s + 0.02 * c, 1.2),
            ]);
        }
        for y in [-0.7, 0.013, 0.5] {
            add([DVec3::new(-1.3, y, 1.3), DVec3::new(1.1, y + 3e-6, 1.1), DVec3::new(0.2, y + 0.4, 1.4)]);
            add([DVec3::new(-0.9, y, 1.3), DVec3::new(1.2, y - 2e-6, 1.1), DVec3::new(0.1, y - 0.3, 1.25)]);
        }
        (p, t)
    }

    #[test]
    fn rasterizing_row_spans_misses_no_pixel() {
        // Every pixel centre tested against every triangle ([`depth_at`], nearest
        // kept, the first on ties) gives the same buffers as the row spans.
        let (p, t) = scene();
        for (dir, n) in
            [(DVec3::Z, 64), (DVec3::new(1.0, 1.0, 1.0).normalize(), 61), (DVec3::new(0.3, -0.2, 1.0).normalize(), 97)]
        {
            let view = OrthoView::new(dir, DVec3::new(0.1, 0.0, 0.2), 1.9, n);
            let fast = view.rasterize(&p, &t);
            let corners: Vec<[(f64, f64, f64); 3]> = t.iter().map(|t| t.map(|i| view.project(p[i as usize]))).collect();
            for k in 0..n * n {
                let (px, py) = ((k % n) as f64 + 0.5, (k / n) as f64 + 0.5);
                let (mut depth, mut owner) = (f64::NEG_INFINITY, u32::MAX);
                for (id, &[a, b, c]) in corners.iter().enumerate() {
                    let area = (b.0 - a.0) * (c.1 - a.1) - (b.1 - a.1) * (c.0 - a.0);
                    if !area.is_finite() || area.abs() < 1e-12 {
                        continue;
                    }
                    if let Some(z) = depth_at(a, b, c, area, px, py).filter(|&z| z > depth) {
                        (depth, owner) = (z, id as u32);
                    }
                }
                assert_eq!((fast.owner[k], fast.depth[k]), (owner, depth), "{dir} {n} px: pixel {k}");
            }
            // The slivers and level edges are drawn: they own pixels.
            let extra = (t.len() - 18)..t.len();
            assert!(extra.filter(|&i| fast.owner.contains(&(i as u32))).count() >= 14, "{dir}");
        }
    }

    #[test]
    fn owned_pixels_are_the_pixels_the_whole_raster_gives_them() {
        // The cube's front faces and the slivers counted, the rest occluding.
        let (p, t) = scene();
        let mut order: Vec<usize> = (0..t.len()).collect();
        order.rotate_left(50);
        let t: Vec<[u32; 3]> = order.iter().map(|&i| t[i]).collect();
        for dir in [DVec3::Z, DVec3::new(-1.0, 1.0, 1.0).normalize(), DVec3::X] {
            let view = OrthoView::new(dir, DVec3::ZERO, 2.0, 80);
            let counted: Vec<bool> = (0..t.len() - 30).map(|i| i % 3 != 1).collect();
            let owner = view.rasterize(&p, &t).owner;
            let want: Vec<usize> = (0..counted.len())
                .map(|i| if counted[i] { owner.iter().filter(|&&o| o == i as u32).count() } else { 0 })
                .collect();
            assert_eq!(view.owned_pixels(&p, &t, &counted), want, "{dir}");
            assert!(want.iter().sum::<usize>() > 400, "{dir}: {}", want.iter().sum::<usize>());
        }
    }

    #[test]
    fn the_outside_of_a_convex_body_is_open_and_a_point_inside_it_is_enclosed() {
        let (mut p, t) = cube(4);
        // Outer normals: the face's own axis (corners and edges take one of theirs).
        let mut n: Vec<DVec3> = p
            .iter()
            .map(|q| {
                let a = q.abs();
                let axis = if a.x >= a.y && a.x >= a.z {
                    DVec3::X
                } else if a.y >= a.z {
                    DVec3::Y
                } else {
                    DVec3::Z
                };
                axis * q.dot(axis).signum()
            })
            .collect();
        // Two points inside, facing +x and −y: every direction is blocked by the walls.
        p.extend([DVec3::new(0.2, 0.1, 0.0), DVec3::new(-0.3, 0.0, 0.4)]);
        n.extend([DVec3::X, -DVec3::Y]);
        let ao = ambient_occlusion(&p, &n, &t, 128);
        let faces = ao.len() - 2;
        let centre = p.iter().take(faces).position(|q| *q == DVec3::new(1.0, 0.0, 0.0)).unwrap();
        assert!((ao[centre] - 1.0).abs() < 1e-6, "a face's centre sees its whole hemisphere: {}", ao[centre]);
        assert!(ao[..faces].iter().all(|&a| a > 0.99), "{:?}", ao[..faces].iter().cloned().fold(1.0, f32::min));
        assert_eq!(&ao[faces..], &[0.0, 0.0]);
    }

    #[test]
    fn a_floor_beside_a_wall_is_half_open() {
        // A floor z = 0 (x, y in [−2, 2]) and a wall 1 high at x = 0.5: the floor
        // point at x = 0.45, right by the wall, sees only the directions with x ≤ 0;
        // the one at x = −1.9 sees over it in every direction.
        let p = vec![
            DVec3::new(-2.0, -2.0, 0.0),
            DVec3::new(2.0, -2.0, 0.0),
            DVec3::new(2.0, 2.0, 0.0),
            DVec3::new(-2.0, 2.0, 0.0),
            DVec3::new(0.5, -2.0, 0.0),
            DVec3::new(0.5, 2.0, 0.0),
            DVec3::new(0.5, 2.0, 1.0),
            DVec3::new(0.5, -2.0, 1.0),
            DVec3::new(0.45, 0.0, 0.0),
            DVec3::new(-1.9, 0.0, 0.0),
        ];
        let t = vec![[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]];
        let n = vec![DVec3::Z; p.len()];
        let ao = ambient_occlusion(&p, &n, &t, 128);
        // Directions with z > 0: 9 of them; weights 1 (straight up), 1/√2 (4 edges),
        // 1/√3 (4 corners). Blocked beside the wall: those with x > 0 (one edge, two
        // corners); straight up grazes the wall and stays open.
        let (edge, corner) = (1.0 / 2f64.sqrt(), 1.0 / 3f64.sqrt());
        let all = 1.0 + 4.0 * edge + 4.0 * corner;
        let beside = (all - edge - 2.0 * corner) / all;
        assert!((ao[8] as f64 - beside).abs() < 1e-6, "{} vs {beside}", ao[8]);
        assert!(ao[9] > 0.99, "{}", ao[9]);
    }
}
