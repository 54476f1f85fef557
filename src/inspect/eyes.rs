//! Eye figures: the eyeball sphere fitted to each eye part (`eye_L`, `eye_R`), the
//! lid margin found as the visible/inner margin nearest to it, the gap between the
//! upper and lower margin along the lid, lid vertices entering the eyeball, and the
//! motion of the eye corners.

use glam::{DMat4, DVec3, DVec4};
use serde::Serialize;

use super::margin::{self, Margin};
use crate::input::mesh::Mesh;

/// Skin vertices within this many eyeball radii of the centre are lid vertices.
const LID_REACH: f64 = 1.6;
/// Penetration deeper than at rest by more than this (metres) counts.
const PENETRATION_M: f64 = 5e-5;

/// One eye, found on the rest mesh.
#[derive(Debug, Clone)]
pub struct Eye {
    /// `L` or `R`.
    pub side: &'static str,
    /// Fitted eyeball sphere centre, mesh units.
    pub centre: DVec3,
    /// Fitted radius, mesh units.
    pub radius: f64,
    /// The lid margin, when one was found.
    pub margin: Option<Margin>,
    /// Lid vertices and their rest penetration into the sphere.
    lid: Vec<(u32, f64)>,
}

/// Figures of one eye in one shape (lengths in mm).
#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq)]
pub struct EyeFigures {
    /// Largest gap between the upper and lower margin over the stations (None: no margin).
    pub gap_max_mm: Option<f64>,
    /// Smallest gap.
    pub gap_min_mm: Option<f64>,
    /// Lid vertices deeper inside the eyeball sphere than at rest.
    pub inside: usize,
    /// The deepest of them, beyond its rest depth.
    pub inside_depth_mm: f64,
    /// Largest motion of the two eye corners.
    pub corner_motion_mm: Option<f64>,
}

/// Least-squares sphere through `points` (algebraic fit: |p|² = 2c·p + d).
pub fn fit_sphere(points: &[DVec3]) -> Option<(DVec3, f64)> {
    let mut ata = DMat4::ZERO;
    let mut atb = DVec4::ZERO;
    for p in points {
        let row = DVec4::new(2.0 * p.x, 2.0 * p.y, 2.0 * p.z, 1.0);
        ata += DMat4::from_cols(row * row.x, row * row.y, row * row.z, row * row.w);
        atb += row * p.length_squared();
    }
    if ata.determinant().abs() < 1e-300 {
        return None;
    }
    let s = ata.inverse() * atb;
    let c = s.truncate();
    let r2 = s.w + c.length_squared();
    (r2 > 0.0 && r2.is_finite()).then(|| (c, r2.sqrt()))
}

/// The eyes of `mesh` (groups `eye_L`, `eye_R`), each with the margin component
/// nearest to its centre (within 1.5 radii).
pub fn find(mesh: &Mesh, margins: &[Vec<(u32, u32)>], skin: &[u32]) -> Vec<Eye> {
    let rest = &mesh.positions;
    [("L", "eye_L"), ("R", "eye_R")]
        .into_iter()
        .filter_map(|(side, group)| {
            let g = mesh.group(group)?;
            let pts: Vec<DVec3> = rest[g.vertices.start as usize..g.vertices.end as usize].to_vec();
            let (centre, radius) = fit_sphere(&pts)?;
            let margin = margins
                .iter()
                .map(|m| (m, margin::centroid(rest, m).distance(centre)))
                .filter(|(_, d)| *d < 1.5 * radius)
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .and_then(|(m, _)| margin::split(rest, m));
            let lid = skin
                .iter()
                .filter(|&&v| rest[v as usize].distance(centre) < LID_REACH * radius)
                .map(|&v| (v, (radius - rest[v as usize].distance(centre)).max(0.0)))
                .collect();
            Some(Eye { side, centre, radius, margin, lid })
        })
        .collect()
}

impl Eye {
    /// The figures of `positions`.
    pub fn figures(&self, rest: &[DVec3], positions: &[DVec3], unit_m: f64) -> EyeFigures {
        let mm = unit_m * 1000.0;
        let mut f = EyeFigures::default();
        if let Some(m) = &self.margin {
            let (x0, x1) = (rest[m.corners[0] as usize].x, rest[m.corners[1] as usize].x);
            let up = margin::stations(rest, positions, &m.upper, x0, x1);
            let lo = margin::stations(rest, positions, &m.lower, x0, x1);
            let gaps: Vec<f64> = up.iter().zip(&lo).filter_map(|(a, b)| Some(a.as_ref()?.distance(*b.as_ref()?))).collect();
            if !gaps.is_empty() {
                f.gap_max_mm = Some(gaps.iter().fold(0.0, |a: f64, b| a.max(*b)) * mm);
                f.gap_min_mm = Some(gaps.iter().fold(f64::MAX, |a: f64, b| a.min(*b)) * mm);
            }
            f.corner_motion_mm =
                Some(m.corners.iter().map(|&c| positions[c as usize].distance(rest[c as usize])).fold(0.0, f64::max) * mm);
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_fit_recovers_centre_and_radius() {
        let c = DVec3::new(0.3, 7.2, 1.1);
        let pts: Vec<DVec3> = (0..40)
            .map(|i| {
                let (t, p) = (i as f64 * 0.7, i as f64 * 1.3);
                c + 0.15 * DVec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos())
            })
            .collect();
        let (fc, r) = fit_sphere(&pts).unwrap();
        assert!((fc - c).length() < 1e-9 && (r - 0.15).abs() < 1e-9, "{fc:?} {r}");
    }
}
