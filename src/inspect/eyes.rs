//! Eye figures: the eyeball sphere fitted to each eye part (`eye_L`, `eye_R`); the
//! lid gap, the height of eyeball seen between the lids at every pixel column of
//! the rest opening, in a front view (from +z) and in a three-quarter view from the
//! eye's outer side (the close-ups' camera: turned 35° about +y, raised 10°); lid vertices
//! entering the eyeball; and the motion of the eye corners (the skin vertices at the
//! ends of the rest opening).

use std::ops::Range;

use glam::{DMat3, DVec2, DVec3};
use serde::Serialize;

use crate::input::mesh::{fit_sphere, Mesh};

/// Skin vertices in front of the eyeball centre (+z) and within this many radii of
/// it are lid vertices.
const LID_REACH: f64 = 1.6;
/// Penetration deeper than at rest by more than this (metres) counts.
const PENETRATION_M: f64 = 5e-5;

/// Pixels per side of a view of one eye.
const WINDOW_PIXELS: usize = 200;
/// Half the side of that view, in eyeball radii.
const WINDOW_HALF: f64 = 1.3;
/// The three-quarter views' turn about +y and raise, degrees (`render`'s close-ups).
const THREE_QUARTER_DEG: (f64, f64) = (35.0, 10.0);

/// An orthographic view of one eye: its rotation (world to view, +z towards the
/// camera, about the front of the eyeball) and the pixel columns where the eyeball
/// shows at rest, the rest opening.
#[derive(Debug, Clone)]
struct Sight {
    rotation: DMat3,
    columns: Range<usize>,
}

/// One eye, found on the rest mesh.
#[derive(Debug, Clone)]
pub struct Eye {
    /// `L` or `R`.
    pub side: &'static str,
    /// Fitted eyeball sphere centre, mesh units.
    pub centre: DVec3,
    /// Fitted radius, mesh units.
    pub radius: f64,
    /// The eye corners: the skin vertices nearest to the ends of the rest opening.
    pub corners: Option<[u32; 2]>,
    /// The front view (None: the eyeball does not show at rest).
    front: Option<Sight>,
    /// The three-quarter view from the eye's outer side (None: the eyeball does not
    /// show at rest).
    three_quarter: Option<Sight>,
    /// Triangles drawn in the views: skin near the eye, and the eyeball.
    window: Vec<([u32; 3], bool)>,
    /// Lid vertices and their rest penetration into the sphere.
    lid: Vec<(u32, f64)>,
}

/// Figures of one eye in one shape (lengths in mm).
#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq)]
pub struct EyeFigures {
    /// Largest lid gap in the front view, over the rest opening (None: no opening
    /// found at rest).
    pub gap_max_mm: Option<f64>,
    /// Smallest lid gap in the front view.
    pub gap_min_mm: Option<f64>,
    /// Largest lid gap in the three-quarter views.
    pub gap_three_quarter_mm: Option<f64>,
    /// Lid vertices deeper inside the eyeball sphere than at rest.
    pub inside: usize,
    /// The deepest of them, beyond its rest depth.
    pub inside_depth_mm: f64,
    /// Largest motion of the two eye corners.
    pub corner_motion_mm: Option<f64>,
}

/// The eyes of `mesh` (groups `eye_L`, `eye_R`).
pub fn find(mesh: &Mesh, skin_triangles: &[[u32; 3]], skin: &[u32]) -> Vec<Eye> {
    let rest = &mesh.positions;
    let all = mesh.triangles();
    [("L", "eye_L"), ("R", "eye_R")]
        .into_iter()
        .filter_map(|(side, group)| {
            let g = mesh.group(group)?;
            let pts: Vec<DVec3> = rest[g.vertices.start as usize..g.vertices.end as usize].to_vec();
            let (centre, radius) = fit_sphere(&pts)?;
            let near = |v: u32| rest[v as usize].distance(centre) < 2.0 * radius;
            let window: Vec<([u32; 3], bool)> = skin_triangles
                .iter()
                .filter(|t| t.iter().any(|&v| near(v)))
                .map(|t| (*t, false))
                .chain(all.iter().filter(|t| g.vertices.contains(&t[0])).map(|t| (*t, true)))
                .collect();
            let lid = skin
                .iter()
                .filter(|&&v| rest[v as usize].z > centre.z && rest[v as usize].distance(centre) < LID_REACH * radius)
                .map(|&v| (v, (radius - rest[v as usize].distance(centre)).max(0.0)))
                .collect();
            let mut eye = Eye { side, centre, radius, corners: None, front: None, three_quarter: None, window, lid };
            // The camera turns towards the eye's outer side: +x for the left eye.
            let (turn, raise) = (THREE_QUARTER_DEG.0.to_radians(), THREE_QUARTER_DEG.1.to_radians());
            let outward = if centre.x >= 0.0 { -1.0 } else { 1.0 };
            let three_quarter = DMat3::from_rotation_x(raise) * DMat3::from_rotation_y(outward * turn);
            for (i, rotation) in [DMat3::IDENTITY, three_quarter].into_iter().enumerate() {
                let open = eye.view(rest, rotation, 0..WINDOW_PIXELS);
                let Some((x0, x1)) = opening_columns(&open) else { continue };
                let sight = Sight { rotation, columns: x0..x1 + 1 };
                if i > 0 {
                    eye.three_quarter = Some(sight);
                    continue;
                }
                let pixel = eye.pixel();
                let corner_at = |x: usize| {
                    let rows: Vec<usize> = (0..WINDOW_PIXELS).filter(|&y| open[x][y]).collect();
                    let y = rows[rows.len() / 2];
                    let p =
                        centre.truncate() + (DVec2::new(x as f64, y as f64) + 0.5 - WINDOW_PIXELS as f64 / 2.0) * pixel;
                    // The skin vertex nearest to the end of the opening in the front view.
                    skin.iter().copied().filter(|&v| near(v) && rest[v as usize].z > centre.z).min_by(|a, b| {
                        rest[*a as usize].truncate().distance(p).total_cmp(&rest[*b as usize].truncate().distance(p))
                    })
                };
                eye.corners = corner_at(x0).zip(corner_at(x1)).map(|(a, b)| [a, b]);
                eye.front = Some(sight);
            }
            Some(eye)
        })
        .collect()
}

/// The first and last pixel column of the largest 4-connected region of eyeball
/// seen in `view` (per column, per row): the opening, not a speck of eyeball seen
/// past the window's skin.
fn opening_columns(view: &[Vec<bool>]) -> Option<(usize, usize)> {
    let n = view.len();
    let mut label = vec![usize::MAX; n * n];
    let mut best: Option<(usize, usize, usize)> = None; // (pixels, first, last)
    for start in (0..n * n).filter(|&k| view[k / n][k % n]) {
        if label[start] != usize::MAX {
            continue;
        }
        label[start] = start;
        let (mut stack, mut pixels, mut first, mut last) = (vec![start], 0, n, 0);
        while let Some(k) = stack.pop() {
            let (x, y) = (k / n, k % n);
            pixels += 1;
            (first, last) = (first.min(x), last.max(x));
            let neighbours = [(x.wrapping_sub(1), y), (x + 1, y), (x, y.wrapping_sub(1)), (x, y + 1)];
            for (a, b) in neighbours.into_iter().filter(|&(a, b)| a < n && b < n) {
                if view[a][b] && label[a * n + b] == usize::MAX {
                    label[a * n + b] = start;
                    stack.push(a * n + b);
                }
            }
        }
        if best.is_none_or(|(p, _, _)| pixels > p) {
            best = Some((pixels, first, last));
        }
    }
    best.map(|(_, first, last)| (first, last))
}

impl Eye {
    fn pixel(&self) -> f64 {
        2.0 * WINDOW_HALF * self.radius / WINDOW_PIXELS as f64
    }

    /// The view of the window at `positions` through `rotation` (about the front of
    /// the rest eyeball, so that the opening stays in the window), only pixel `columns`: per column, per row (y up), whether the
    /// eyeball is the front-most surface.
    fn view(&self, p: &[DVec3], rotation: DMat3, columns: Range<usize>) -> Vec<Vec<bool>> {
        let n = WINDOW_PIXELS;
        let pixel = self.pixel();
        let half = WINDOW_HALF * self.radius;
        let (first, count) = (columns.start, columns.len());
        let mut depth = vec![f64::NEG_INFINITY; count * n];
        let mut eyeball = vec![false; count * n];
        for (t, is_eye) in &self.window {
            let [a, b, c] = t.map(|i| {
                let q = rotation * (p[i as usize] - self.centre - DVec3::Z * self.radius);
                ((q.x + half) / pixel, (q.y + half) / pixel, q.z)
            });
            let area = (b.0 - a.0) * (c.1 - a.1) - (b.1 - a.1) * (c.0 - a.0);
            if area.abs() < 1e-12 {
                continue;
            }
            // Pixel centres x + 0.5 within the triangle's extent, among `columns`.
            let (xmin, xmax) = (a.0.min(b.0).min(c.0), a.0.max(b.0).max(c.0));
            let x0 = ((xmin - 0.5).ceil().max(0.0) as usize).max(columns.start);
            let x1 = ((xmax - 0.5).floor().max(-1.0) + 1.0) as usize;
            let y0 = a.1.min(b.1).min(c.1).floor().max(0.0) as usize;
            let y1 = (a.1.max(b.1).max(c.1).ceil().max(0.0) as usize).min(n - 1);
            for x in x0..x1.min(columns.end) {
                let px = x as f64 + 0.5;
                for y in y0..=y1 {
                    let Some(z) = crate::render::ortho::depth_at(a, b, c, area, px, y as f64 + 0.5) else {
                        continue;
                    };
                    let k = (x - first) * n + y;
                    if z > depth[k] {
                        depth[k] = z;
                        eyeball[k] = *is_eye;
                    }
                }
            }
        }
        eyeball.chunks(n).map(|r| r.to_vec()).collect()
    }

    /// The figures of `positions`.
    pub fn figures(&self, rest: &[DVec3], positions: &[DVec3], unit_m: f64) -> EyeFigures {
        let mm = unit_m * 1000.0;
        let mut f = EyeFigures::default();
        let gaps = |sight: &Sight| -> Vec<f64> {
            let columns = self.view(positions, sight.rotation, sight.columns.clone());
            columns.iter().map(|column| column.iter().filter(|e| **e).count() as f64 * self.pixel() * mm).collect()
        };
        if let Some(front) = &self.front {
            let g = gaps(front);
            f.gap_max_mm = g.iter().copied().reduce(f64::max);
            f.gap_min_mm = g.iter().copied().reduce(f64::min);
        }
        f.gap_three_quarter_mm = self.three_quarter.as_ref().and_then(|s| gaps(s).into_iter().reduce(f64::max));
        if let Some(c) = self.corners {
            f.corner_motion_mm =
                Some(c.iter().map(|&v| positions[v as usize].distance(rest[v as usize])).fold(0.0, f64::max) * mm);
        }
        for &(v, rest_depth) in &self.lid {
            let depth = self.radius - positions[v as usize].distance(self.centre);
            let excess = depth - rest_depth;
            if excess * unit_m > PENETRATION_M {
                f.inside += 1;
                f.inside_depth_mm = f.inside_depth_mm.max(excess * mm);
            }
        }
        f
    }
}
