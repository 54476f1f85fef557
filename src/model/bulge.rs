//! Geometric shapes that are not muscles (an extension, docs/MODEL.md §11c): the
//! cheeks puffed by air (AU33–35, ARKit `cheekPuff`) and the tongue shown (AU19,
//! `tongueOut`). The face sets need them and no muscle of the paper makes them, so
//! they are marked `geometric` wherever they are listed.
//!
//! A point P within `radius` of the centre C moves by
//!
//! ```text
//! d = k · s · smoothstep(1 − |CP| / radius) · û,   û = CP/|CP| (radial) or the axis
//! ```
//!
//! linear in k, like eqs. (1)–(4), with a falloff that is flat at the edge (no
//! crease).

use glam::DVec3;
use serde::Serialize;

/// A resolved bulge. Lengths in mesh units.
#[derive(Debug, Clone, Serialize)]
pub struct Bulge {
    /// Centre C, where the motion is largest.
    pub centre: DVec3,
    /// Radius of the zone, > 0.
    pub radius: f64,
    /// Length s: the motion at C for k = 1.
    pub scale: f64,
    /// Direction of the motion: away from C (`None`, a puff) or along this unit axis
    /// (a translation that fades with the distance from C).
    pub axis: Option<DVec3>,
}

impl Bulge {
    /// The falloff at `p`: smoothstep(1 − |CP|/radius), 0 outside.
    pub fn weight(&self, p: DVec3) -> f64 {
        super::smoothstep(1.0 - p.distance(self.centre) / self.radius)
    }

    /// Displacement of `p` at `k`.
    pub fn displacement(&self, p: DVec3, k: f64) -> DVec3 {
        let w = self.weight(p);
        if w == 0.0 {
            return DVec3::ZERO;
        }
        let dir = self.axis.unwrap_or_else(|| (p - self.centre).normalize_or_zero());
        k * self.scale * w * dir
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn puff_by_hand() {
        let b = Bulge { centre: DVec3::ZERO, radius: 2.0, scale: 0.1, axis: None };
        // |CP| = 1: t = 1/2, smoothstep = 1/2; radial direction (0.6, 0.8, 0).
        let p = DVec3::new(0.6, 0.8, 0.0);
        assert!((b.displacement(p, 0.5) - 0.5 * 0.1 * 0.5 * p).length() < 1e-15);
        assert_eq!(b.displacement(DVec3::new(2.0, 0.0, 0.0), 1.0), DVec3::ZERO);
        let t = Bulge { axis: Some(DVec3::Z), ..b };
        assert!((t.displacement(p, 1.0) - DVec3::new(0.0, 0.0, 0.05)).length() < 1e-15);
    }
}
