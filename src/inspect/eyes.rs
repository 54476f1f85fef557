//! Eye figures: the eyeball sphere fitted to each eye part (`eye_L`, `eye_R`); the
//! lid gap, the height of eyeball seen between the lids at every pixel column of
//! the rest opening, in a front view (from +z) and in a three-quarter view from the
//! eye's outer side (the close-ups' camera: turned 35° about +y, raised 10°); lid vertices
//! entering the eyeball; and the motion of the eye corners (the skin vertices at the
//! ends of the rest opening).

use std::collections::BTreeSet;
use std::ops::Range;

use glam::{DMat3, DVec2, DVec3};
use serde::Serialize;

use super::margin;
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
/// The three-quarter view is read when the front view's largest lid gap is at most
/// this many pixels (1 mm on a 15 mm eyeball).
const SIDE_VIEW_BELOW: usize = 5;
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
    /// The vertices of those triangles.
    window_vertices: Vec<u32>,
    /// The eyeball's vertices.
    eyeball: Range<u32>,
    /// The lid gaps at rest, in pixels: a shape that leaves the window's vertices
    /// where they are has these.
    rest_gaps: GapPixels,
    /// Lid vertices and their rest penetration into the sphere.
    lid: Vec<(u32, f64)>,
}

/// Lid gaps in pixels: the largest over the front view's columns and over the
/// three-quarter view's.
#[derive(Debug, Clone, Copy, Default)]
struct GapPixels {
    front_max: Option<usize>,
    three_quarter_max: Option<usize>,
}

/// Figures of one eye in one shape (lengths in mm).
#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq)]
pub struct EyeFigures {
    /// Largest lid gap in the front view, over the rest opening (None: no opening
    /// found at rest).
    pub gap_max_mm: Option<f64>,
    /// Largest lid gap in the three-quarter view from the eye's outer side, read
    /// when the front view's is at most 5 pixels (1 mm on the built-in head): a
    /// (nearly) shut eye.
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
            let mut window_vertices: Vec<u32> = window.iter().flat_map(|(t, _)| *t).collect();
            window_vertices.sort_unstable();
            window_vertices.dedup();
            let mut eye = Eye {
                side,
                centre,
                radius,
                corners: None,
                front: None,
                three_quarter: None,
                window,
                window_vertices,
                eyeball: g.vertices.clone(),
                rest_gaps: GapPixels::default(),
                lid,
            };
            // The camera turns towards the eye's outer side: +x for the left eye.
            let (turn, raise) = (THREE_QUARTER_DEG.0.to_radians(), THREE_QUARTER_DEG.1.to_radians());
            let outward = if centre.x >= 0.0 { -1.0 } else { 1.0 };
            let three_quarter = DMat3::from_rotation_x(raise) * DMat3::from_rotation_y(outward * turn);
            eye.three_quarter = eye.sight(rest, three_quarter).map(|(sight, _)| sight);
            if let Some((sight, open)) = eye.sight(rest, DMat3::IDENTITY) {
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
                eye.corners = corner_at(sight.columns.start).zip(corner_at(sight.columns.end - 1)).map(|(a, b)| [a, b]);
                eye.front = Some(sight);
            }
            eye.rest_gaps = eye.gap_pixels(rest);
            Some(eye)
        })
        .collect()
}

/// The pixel columns of the largest 4-connected region of eyeball seen in `view`
/// (per column, per row): the opening, not a speck of eyeball seen past the
/// window's skin.
fn opening_columns(view: &[Vec<bool>]) -> Option<Range<usize>> {
    let n = view.len();
    let pixel = |x: usize, y: usize| (x * n + y) as u32;
    let edges: Vec<(u32, u32)> = (0..n)
        .flat_map(|x| (0..n).map(move |y| (x, y)))
        .filter(|&(x, y)| view[x][y])
        .flat_map(|(x, y)| {
            [(x + 1, y), (x, y + 1)]
                .into_iter()
                .filter(|&(a, b)| a < n && b < n && view[a][b])
                .map(move |(a, b)| (pixel(x, y), pixel(a, b)))
        })
        .collect();
    let largest = margin::components(&edges)
        .into_iter()
        .map(|c| c.iter().flat_map(|&(a, b)| [a, b]).collect::<BTreeSet<u32>>())
        .max_by_key(|region| region.len())?;
    let columns = || largest.iter().map(|&k| k as usize / n);
    Some(columns().min()?..columns().max()? + 1)
}

impl Eye {
    /// The view through `rotation` of the rest mesh `rest`, and its rest opening.
    fn sight(&self, rest: &[DVec3], rotation: DMat3) -> Option<(Sight, Vec<Vec<bool>>)> {
        let open = self.view(rest, rotation, 0..WINDOW_PIXELS);
        Some((Sight { rotation, columns: opening_columns(&open)? }, open))
    }

    fn pixel(&self) -> f64 {
        2.0 * WINDOW_HALF * self.radius / WINDOW_PIXELS as f64
    }

    /// The view of the window at `positions` through `rotation` (about the front of
    /// the rest eyeball, so that the opening stays in the window), only pixel
    /// `columns`: per column, per row (y up), whether the eyeball is the front-most
    /// surface.
    fn view(&self, p: &[DVec3], rotation: DMat3, columns: Range<usize>) -> Vec<Vec<bool>> {
        let n = WINDOW_PIXELS;
        let pixel = self.pixel();
        let half = WINDOW_HALF * self.radius;
        let (first, count) = (columns.start, columns.len());
        let mut depth = vec![f64::NEG_INFINITY; count * n];
        let mut eyeball = vec![false; count * n];
        let project = |q: DVec3| rotation * (q - self.centre - DVec3::Z * self.radius);
        // Eyeball shows only within the disk its bounding sphere projects to: per
        // column, the rows that disk covers (a pixel wider each way).
        let ball = &p[self.eyeball.start as usize..self.eyeball.end as usize];
        let mid = ball.iter().sum::<DVec3>() / ball.len().max(1) as f64;
        let reach = ball.iter().map(|q| q.distance(mid)).fold(0.0, f64::max) / pixel + 1.0;
        let disk = project(mid);
        let (dx, dy) = ((disk.x + half) / pixel, (disk.y + half) / pixel);
        let rows: Vec<(f64, f64)> = columns
            .clone()
            .map(|x| {
                let h = (reach * reach - (x as f64 + 0.5 - dx).powi(2)).max(0.0).sqrt();
                if h > 0.0 {
                    (dy - h, dy + h)
                } else {
                    (f64::INFINITY, f64::NEG_INFINITY)
                }
            })
            .collect();
        for (t, is_eye) in &self.window {
            let [a, b, c] = t.map(|i| {
                let q = project(p[i as usize]);
                ((q.x + half) / pixel, (q.y + half) / pixel, q.z)
            });
            let area = (b.0 - a.0) * (c.1 - a.1) - (b.1 - a.1) * (c.0 - a.0);
            // The eyeball's far side is hidden by its near side (a closed sphere,
            // whichever way it is wound); its rim is kept.
            let far_side = *is_eye && (a.2 + b.2 + c.2) / 3.0 - disk.z < -0.3 * self.radius;
            if area.abs() < 1e-12 || far_side {
                continue;
            }
            // Pixel centres x + 0.5 within the triangle's extent, among `columns`.
            let (xmin, xmax) = (a.0.min(b.0).min(c.0), a.0.max(b.0).max(c.0));
            let x0 = ((xmin - 0.5).ceil().max(0.0) as usize).max(columns.start);
            let x1 = ((xmax - 0.5).floor().max(-1.0) + 1.0) as usize;
            for x in x0..x1.min(columns.end) {
                let px = x as f64 + 0.5;
                // The rows the triangle spans at px (where its edges cross the column),
                // a row wider each way; the barycentric test decides.
                let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
                for (p, q) in [(a, b), (b, c), (c, a)] {
                    if (p.0 - px) * (q.0 - px) <= 0.0 && p.0 != q.0 {
                        let y = p.1 + (q.1 - p.1) * (px - p.0) / (q.0 - p.0);
                        (lo, hi) = (lo.min(y), hi.max(y));
                    }
                }
                let (disk_lo, disk_hi) = rows[x - first];
                let (lo, hi) = (lo.max(disk_lo), hi.min(disk_hi));
                if lo > hi || hi < 0.0 {
                    continue;
                }
                let y0 = (lo - 0.5 - 1e-9).ceil().max(0.0) as usize;
                let y1 = ((hi - 0.5 + 1e-9).floor().max(0.0) as usize).min(n - 1);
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

    /// The lid gaps of `positions`, in pixels.
    fn gap_pixels(&self, positions: &[DVec3]) -> GapPixels {
        let heights = |sight: &Sight| -> Vec<usize> {
            let columns = self.view(positions, sight.rotation, sight.columns.clone());
            columns.iter().map(|column| column.iter().filter(|e| **e).count()).collect()
        };
        let front = self.front.as_ref().map(heights).unwrap_or_default();
        let front_max = front.iter().copied().max();
        // From the side only what the front view sees (nearly) shut: an open eye's
        // opening seen obliquely adds nothing.
        let nearly_shut = front_max.is_none_or(|g| g <= SIDE_VIEW_BELOW);
        GapPixels {
            front_max,
            three_quarter_max: self
                .three_quarter
                .as_ref()
                .filter(|_| nearly_shut)
                .and_then(|s| heights(s).into_iter().max()),
        }
    }

    /// The figures of `positions`.
    pub fn figures(&self, rest: &[DVec3], positions: &[DVec3], unit_m: f64) -> EyeFigures {
        let mm = unit_m * 1000.0;
        let mut f = EyeFigures::default();
        let at_rest = self.window_vertices.iter().all(|&v| positions[v as usize] == rest[v as usize]);
        let g = if at_rest { self.rest_gaps } else { self.gap_pixels(positions) };
        let length = |pixels: Option<usize>| pixels.map(|n| n as f64 * self.pixel() * mm);
        f.gap_max_mm = length(g.front_max);
        f.gap_three_quarter_mm = length(g.three_quarter_max);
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
