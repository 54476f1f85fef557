//! Mouth figures: the lip margin (the visible/inner margin nearest to the teeth and
//! tongue), lips crossing each other along it, and teeth or tongue vertices that
//! come out in front of the lip surface.

use glam::DVec3;
use serde::Serialize;

use super::margin::{self, Margin};
use super::surface::Surface;
use crate::input::mesh::Mesh;

/// Lips overlapping by more than this (metres) cross.
const CROSSING_M: f64 = 1e-4;
/// A tooth this far (metres) in front of the lip surface has come through it.
const IN_FRONT_M: f64 = 5e-5;

/// The mouth, found on the rest mesh.
#[derive(Debug, Clone)]
pub struct Mouth {
    /// The lip margin.
    pub margin: Margin,
    /// Visible skin triangles around the mouth (within one mouth width of the
    /// margin's centre).
    lips: Vec<[u32; 3]>,
    /// Teeth and tongue vertices, and whether each is in front of the lips at rest.
    inside: Vec<(u32, bool)>,
}

/// Figures of the mouth in one shape.
#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq)]
pub struct MouthFigures {
    /// Largest overlap of the lower lip margin above the upper one, mm (0 = none).
    pub lip_overlap_mm: f64,
    /// Stations where the lips cross (overlap > 0.1 mm).
    pub lip_crossings: usize,
    /// Teeth or tongue vertices in front of the lip surface (not so at rest).
    pub teeth_in_front: usize,
}

/// The mouth of `mesh`: needs a `teeth_upper`, `teeth_lower` or `tongue` group.
pub fn find(mesh: &Mesh, surface: &Surface, margins: &[Vec<(u32, u32)>]) -> Option<Mouth> {
    let rest = &mesh.positions;
    let inner_parts: Vec<u32> = ["teeth_upper", "teeth_lower", "tongue"]
        .iter()
        .filter_map(|g| mesh.group(g))
        .flat_map(|g| g.vertices.clone())
        .collect();
    if inner_parts.is_empty() {
        return None;
    }
    let mid = inner_parts.iter().map(|&v| rest[v as usize]).sum::<DVec3>() / inner_parts.len() as f64;
    let comp = margins
        .iter()
        .min_by(|a, b| margin::centroid(rest, a).distance(mid).total_cmp(&margin::centroid(rest, b).distance(mid)))?;
    let margin = margin::split(rest, comp)?;
    let centre = margin::centroid(rest, comp);
    let width = rest[margin.corners[0] as usize].distance(rest[margin.corners[1] as usize]);
    // Lip triangles that can cover a tooth: visible, within one mouth width of the
    // margin's centre, overlapping (in x, y) the teeth and tongue grown by half a width.
    let (lo, hi) = inner_parts
        .iter()
        .fold((DVec3::MAX, DVec3::MIN), |(lo, hi), &v| (lo.min(rest[v as usize]), hi.max(rest[v as usize])));
    let (lo, hi) = (lo - 0.5 * width, hi + 0.5 * width);
    let lips: Vec<[u32; 3]> = surface
        .triangles
        .iter()
        .zip(&surface.hidden)
        .filter(|(t, hidden)| {
            !**hidden
                && t.iter().all(|&v| rest[v as usize].distance(centre) < width)
                && t.iter().any(|&v| {
                    let p = rest[v as usize];
                    (lo.x..=hi.x).contains(&p.x) && (lo.y..=hi.y).contains(&p.y)
                })
        })
        .map(|(t, _)| *t)
        .collect();
    let mut mouth = Mouth { margin, lips, inside: inner_parts.iter().map(|&v| (v, false)).collect() };
    let at_rest = mouth.in_front(rest, IN_FRONT_M / mesh.unit_m);
    mouth.inside.iter_mut().zip(at_rest).for_each(|(entry, r)| entry.1 = r);
    Some(mouth)
}

impl Mouth {
    /// Which of the teeth and tongue vertices lie more than `eps` in front (+z) of a
    /// front-facing lip triangle covering them in the view from the front.
    fn in_front(&self, p: &[DVec3], eps: f64) -> Vec<bool> {
        // Front-facing lip triangles with their (x, y) bounds, once per shape.
        let lips: Vec<([DVec3; 3], f64, DVec3, DVec3)> = self
            .lips
            .iter()
            .filter_map(|t| {
                let [a, b, c] = t.map(|i| p[i as usize]);
                let area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
                // Triangles facing away from the front view (or edge-on) cannot hide a tooth.
                (area > 0.0).then(|| ([a, b, c], area, a.min(b).min(c), a.max(b).max(c)))
            })
            .collect();
        self.inside
            .iter()
            .map(|&(v, _)| {
                let q = p[v as usize];
                lips.iter().any(|([a, b, c], area, lo, hi)| {
                    if q.x < lo.x || q.x > hi.x || q.y < lo.y || q.y > hi.y || q.z < lo.z + eps {
                        return false;
                    }
                    let w0 = ((b.x - q.x) * (c.y - q.y) - (b.y - q.y) * (c.x - q.x)) / area;
                    let w1 = ((c.x - q.x) * (a.y - q.y) - (c.y - q.y) * (a.x - q.x)) / area;
                    let w2 = 1.0 - w0 - w1;
                    w0 >= 0.0 && w1 >= 0.0 && w2 >= 0.0 && q.z > w0 * a.z + w1 * b.z + w2 * c.z + eps
                })
            })
            .collect()
    }

    /// The figures of `positions`.
    pub fn figures(&self, rest: &[DVec3], positions: &[DVec3], unit_m: f64) -> MouthFigures {
        let m = &self.margin;
        let (x0, x1) = (rest[m.corners[0] as usize].x, rest[m.corners[1] as usize].x);
        let up = margin::stations(rest, positions, &m.upper, x0, x1);
        let lo = margin::stations(rest, positions, &m.lower, x0, x1);
        let mut f = MouthFigures::default();
        for (a, b) in up.iter().zip(&lo) {
            if let (Some(a), Some(b)) = (a, b) {
                let overlap = (b.y - a.y) * unit_m;
                if overlap > 0.0 {
                    f.lip_overlap_mm = f.lip_overlap_mm.max(overlap * 1000.0);
                }
                if overlap > CROSSING_M {
                    f.lip_crossings += 1;
                }
            }
        }
        f.teeth_in_front = self
            .in_front(positions, IN_FRONT_M / unit_m)
            .iter()
            .zip(&self.inside)
            .filter(|(now, (_, at_rest))| **now && !at_rest)
            .count();
        f
    }
}
