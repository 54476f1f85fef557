//! Waters' linear muscle, seed eqs. (1)–(3) (Waters 1987, "A muscle model for
//! animating three-dimensional facial expression").
//!
//! A muscle runs from V1 (fixed to bone) to V2 (inserted in the skin). A skin point
//! P with d = |V1P| and A = ∠(V1P, V1V2) inside the zone (A ≤ B, d ≤ rf) moves
//! towards V1:
//!
//! ```text
//! V1P' = V1P − k · s · r · cos(A/B · π/2) · V1P/|V1P|            (1)
//! r = cos[(1 − d/rs) · π/2]             d ≤ rs                     (2)
//! r = cos[(d − rs)/(rf − rs) · π/2]     rs < d ≤ rf
//! ```
//!
//! k is the contraction rate of eq. (3) as Table 3 uses it (0 = relaxed). The length
//! scale s is a reconstruction (docs/MODEL.md §1): s = 1 mesh unit is the literal
//! formula.

use std::f64::consts::FRAC_PI_2;

use glam::DVec3;
use serde::Serialize;

use super::Falloff;

/// A resolved linear muscle. All lengths in mesh units.
#[derive(Debug, Clone, Serialize)]
pub struct LinearMuscle {
    /// Bone attachment V1.
    pub v1: DVec3,
    /// Skin attachment V2.
    pub v2: DVec3,
    /// Zone half angle B, radians, in (0, π).
    pub half_angle: f64,
    /// Radius rs where the radial factor r peaks, 0 < rs < rf.
    pub rs: f64,
    /// Radius rf where the zone ends.
    pub rf: f64,
    /// Length scale s: the distance a point at d = rs on the axis moves at k = 1.
    pub scale: f64,
    /// Profile of the falloffs: eq. (1)–(2)'s cosines, or feathered (their squares).
    pub falloff: Falloff,
}

impl LinearMuscle {
    /// The unit vector from V1 towards V2.
    pub fn axis(&self) -> DVec3 {
        (self.v2 - self.v1).normalize()
    }

    /// The angular and radial weight `r · cos(A/B · π/2)` of eq. (1) at `p`, 0 outside
    /// the zone (A ≥ B or d ≥ rf) and at V1 itself.
    pub fn weight(&self, p: DVec3) -> f64 {
        let v1p = p - self.v1;
        self.weight_along(self.axis(), v1p, v1p.length())
    }

    /// [`LinearMuscle::weight`] for V1P = `v1p` of length `d`, given the unit axis.
    fn weight_along(&self, axis: DVec3, v1p: DVec3, d: f64) -> f64 {
        if d == 0.0 || d >= self.rf {
            return 0.0;
        }
        let cos_a = (v1p.dot(axis) / d).clamp(-1.0, 1.0);
        let a = cos_a.acos();
        if a >= self.half_angle {
            return 0.0;
        }
        let w = radial_falloff(d, self.rs, self.rf) * (a / self.half_angle * FRAC_PI_2).cos();
        match self.falloff {
            Falloff::Seed => w,
            Falloff::Feathered => w * w,
        }
    }

    /// Displacement P' − P of eq. (1) at contraction `k`.
    pub fn displacement(&self, p: DVec3, k: f64) -> DVec3 {
        self.displacement_along(self.axis(), p, k)
    }

    /// [`LinearMuscle::displacement`] given the unit axis ([`LinearMuscle::axis`]),
    /// for callers that evaluate many points and compute it once.
    pub fn displacement_along(&self, axis: DVec3, p: DVec3, k: f64) -> DVec3 {
        let v1p = p - self.v1;
        let d = v1p.length();
        let w = self.weight_along(axis, v1p, d);
        if w == 0.0 {
            return DVec3::ZERO;
        }
        // V1P/|V1P|, as `normalize` computes it.
        -(k * self.scale * w) * (v1p * d.recip())
    }
}

/// The radial factor r of eq. (2): rises from 0 at d = 0 to 1 at d = rs, falls back
/// to 0 at d = rf.
pub fn radial_falloff(d: f64, rs: f64, rf: f64) -> f64 {
    if d <= rs {
        ((1.0 - d / rs) * FRAC_PI_2).cos()
    } else if d <= rf {
        ((d - rs) / (rf - rs) * FRAC_PI_2).cos()
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn muscle() -> LinearMuscle {
        LinearMuscle {
            v1: DVec3::ZERO,
            v2: DVec3::new(0.0, 2.0, 0.0),
            half_angle: 0.5,
            rs: 1.5,
            rf: 3.0,
            scale: 0.25,
            falloff: Falloff::Seed,
        }
    }

    #[test]
    fn on_axis_at_rs_moves_k_times_s_towards_v1() {
        let m = muscle();
        let p = DVec3::new(0.0, 1.5, 0.0);
        let d = m.displacement(p, 0.4);
        assert!((d - DVec3::new(0.0, -0.4 * 0.25, 0.0)).length() < 1e-15, "{d}");
    }

    #[test]
    fn nothing_moves_at_the_zone_edges() {
        let m = muscle();
        let at_angle = DVec3::new(0.5f64.sin(), 0.5f64.cos(), 0.0) * 1.5;
        assert!(m.displacement(at_angle, 1.0).length() < 1e-15);
        assert_eq!(m.displacement(DVec3::new(0.0, 3.0, 0.0), 1.0), DVec3::ZERO);
        assert_eq!(m.displacement(DVec3::new(0.0, 3.5, 0.0), 1.0), DVec3::ZERO);
        assert_eq!(m.displacement(DVec3::new(0.0, -1.0, 0.0), 1.0), DVec3::ZERO);
        assert_eq!(m.displacement(DVec3::ZERO, 1.0), DVec3::ZERO);
    }

    #[test]
    fn radial_factor_is_continuous_at_rs_and_hand_computed_inside() {
        let (rs, rf) = (1.5, 3.0);
        assert!((radial_falloff(rs - 1e-9, rs, rf) - radial_falloff(rs + 1e-9, rs, rf)).abs() < 1e-8);
        // d = rs/2: cos(π/4); d = (rs+rf)/2: cos(π/4).
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert!((radial_falloff(0.75, rs, rf) - h).abs() < 1e-15);
        assert!((radial_falloff(2.25, rs, rf) - h).abs() < 1e-15);
        assert_eq!(radial_falloff(0.0, rs, rf), (FRAC_PI_2).cos());
    }

    #[test]
    fn off_axis_point_by_hand() {
        // A = B/2 → cos(π/4); d = rs → r = 1.
        let m = muscle();
        let a: f64 = 0.25;
        let p = DVec3::new(a.sin(), a.cos(), 0.0) * 1.5;
        let expected = -0.2 * 0.25 * std::f64::consts::FRAC_1_SQRT_2 * p.normalize();
        assert!((m.displacement(p, 0.2) - expected).length() < 1e-15);
    }

    #[test]
    fn displacement_is_linear_in_k() {
        let m = muscle();
        let p = DVec3::new(0.1, 1.9, 0.2);
        let one = m.displacement(p, 1.0);
        for k in [-0.48, 0.13, 0.65, 2.0] {
            assert!((m.displacement(p, k) - k * one).length() < 1e-15);
        }
    }

    #[test]
    fn feathered_zone_squares_both_cosines_and_keeps_the_peak() {
        let seed = muscle();
        let feathered = LinearMuscle { falloff: Falloff::Feathered, ..muscle() };
        let a: f64 = 0.25;
        let p = DVec3::new(a.sin(), a.cos(), 0.0) * 2.25; // A = B/2, d = (rs + rf)/2
        assert!((feathered.weight(p) - 0.25).abs() < 1e-15, "(cos π/4 · cos π/4)² = 1/4");
        assert!((seed.weight(p) - 0.5).abs() < 1e-15);
        let peak = DVec3::new(0.0, 1.5, 0.0);
        assert_eq!(feathered.displacement(peak, 0.4), seed.displacement(peak, 0.4));
    }
}
