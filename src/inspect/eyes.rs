//! Eye figures: the eyeball sphere fitted to each eye part (`eye_L`, `eye_R`); the
//! lid gap, the height of eyeball seen between the lids in a front view (from +z)
//! at stations across the rest opening; lid vertices entering the eyeball; and the
//! motion of the eye corners (the skin vertices at the ends of the rest opening).

use glam::{DVec2, DVec3};
use serde::Serialize;

use crate::input::mesh::{fit_sphere, Mesh};

/// Skin vertices in front of the eyeball centre (+z) and within this many radii of
/// it are lid vertices.
const LID_REACH: f64 = 1.6;
/// Penetration deeper than at rest by more than this (metres) counts.
const PENETRATION_M: f64 = 5e-5;

/// Pixels per side of the front view of one eye.
const WINDOW_PIXELS: usize = 200;
/// Half the side of that view, in eyeball radii.
const WINDOW_HALF: f64 = 1.3;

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
    /// Pixel columns of the lid stations (between the corners).
    stations: Vec<usize>,
    /// Triangles drawn in the front view: skin near the eye, and the eyeball.
    window: Vec<([u32; 3], bool)>,
    /// Lid vertices and their rest penetration into the sphere.
    lid: Vec<(u32, f64)>,
}

/// Figures of one eye in one shape (lengths in mm).
#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq)]
pub struct EyeFigures {
    /// Largest lid gap over the stations (None: no opening found at rest).
    pub gap_max_mm: Option<f64>,
    /// Smallest lid gap.
    pub gap_min_mm: Option<f64>,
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
            let mut eye = Eye { side, centre, radius, corners: None, stations: Vec::new(), window, lid };
            let open = eye.view(rest, &(0..WINDOW_PIXELS).collect::<Vec<_>>());
            let columns: Vec<usize> = (0..WINDOW_PIXELS).filter(|&x| open[x].iter().any(|e| *e)).collect();
            if let (Some(&x0), Some(&x1)) = (columns.first(), columns.last()) {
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
                eye.stations = (1..=STATIONS).map(|i| x0 + (x1 - x0) * i / (STATIONS + 1)).collect();
            }
            Some(eye)
        })
        .collect()
}

/// Number of lid stations, evenly spaced between the corners.
pub const STATIONS: usize = 21;

impl Eye {
    fn pixel(&self) -> f64 {
        2.0 * WINDOW_HALF * self.radius / WINDOW_PIXELS as f64
    }

    /// The front view (from +z) of the window at `positions`, only pixel `columns`:
    /// per column, per row (y up), whether the eyeball is the front-most surface.
    fn view(&self, p: &[DVec3], columns: &[usize]) -> Vec<Vec<bool>> {
        let n = WINDOW_PIXELS;
        let pixel = self.pixel();
        let origin = self.centre.truncate() - WINDOW_HALF * self.radius;
        let mut depth = vec![f64::NEG_INFINITY; columns.len() * n];
        let mut eyeball = vec![false; columns.len() * n];
        for (t, is_eye) in &self.window {
            let [a, b, c] = t.map(|i| {
                let q = p[i as usize];
                ((q.x - origin.x) / pixel, (q.y - origin.y) / pixel, q.z)
            });
            let area = (b.0 - a.0) * (c.1 - a.1) - (b.1 - a.1) * (c.0 - a.0);
            if area.abs() < 1e-12 {
                continue;
            }
            let (xmin, xmax) = (a.0.min(b.0).min(c.0), a.0.max(b.0).max(c.0));
            let y0 = a.1.min(b.1).min(c.1).floor().max(0.0) as usize;
            let y1 = (a.1.max(b.1).max(c.1).ceil().max(0.0) as usize).min(n - 1);
            for (i, &x) in columns.iter().enumerate() {
                let px = x as f64 + 0.5;
                if px < xmin || px > xmax {
                    continue;
                }
                for y in y0..=y1 {
                    let Some(z) = crate::render::ortho::depth_at(a, b, c, area, px, y as f64 + 0.5) else {
                        continue;
                    };
                    let k = i * n + y;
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
        if !self.stations.is_empty() {
            let open = self.view(positions, &self.stations);
            let gaps: Vec<f64> =
                open.iter().map(|column| column.iter().filter(|e| **e).count() as f64 * self.pixel() * mm).collect();
            f.gap_max_mm = gaps.iter().copied().reduce(f64::max);
            f.gap_min_mm = gaps.iter().copied().reduce(f64::min);
        }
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
