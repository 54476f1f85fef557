//! The elliptical sphincter, seed eq. (4) (orbicularis oculi, orbicularis oris).
//!
//! An ellipse with centre O and semi-axes lx, ly lies in the plane spanned by the
//! unit axes x̂, ŷ. A point P inside it, with plane coordinates (Px, Py), moves
//! towards O:
//!
//! ```text
//! OP' = OP − 2k · s · [1 − √((Px/lx)² + (Py/ly)²)] · OP/|OP|          (4)
//! ```
//!
//! Reconstructions (docs/MODEL.md §2): the motion is taken within the ellipse's
//! plane (OP is projected onto it), points farther from the plane than the depth
//! limits do not move, a half ellipse keeps only Py ≥ 0 (upper) or Py ≤ 0 (lower),
//! and s is a per-muscle length scale (s = 1 mesh unit is the literal formula).

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Which part of the ellipse acts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Part {
    /// The whole ellipse.
    Whole,
    /// The half with Py ≥ 0 (upper eyelid).
    Upper,
    /// The half with Py ≤ 0 (lower eyelid).
    Lower,
}

/// A resolved sphincter. All lengths in mesh units.
#[derive(Debug, Clone, Serialize)]
pub struct Sphincter {
    /// Centre O.
    pub centre: DVec3,
    /// Unit in-plane axis of the semi-axis lx.
    pub x_axis: DVec3,
    /// Unit in-plane axis of the semi-axis ly, orthogonal to `x_axis`.
    pub y_axis: DVec3,
    /// Semi-axis along `x_axis`, > 0.
    pub lx: f64,
    /// Semi-axis along `y_axis`, > 0.
    pub ly: f64,
    /// Which part acts.
    pub part: Part,
    /// Signed distance range from the plane along x̂ × ŷ that the sphincter moves.
    pub depth: [f64; 2],
    /// Length scale s: a point at O's side of the ellipse moves 2·k·s at ρ = 0.
    pub scale: f64,
    /// Core radius r0 (an option beside the seed): within r0 of the centre, in the
    /// plane, the motion is scaled by |OP|/r0 so points cannot pass through O while
    /// the model stays linear in k. 0 = off, the literal eq. (4).
    pub core: f64,
    /// Direction of the motion: within the plane (the reconstruction, default) or
    /// straight towards O (OP/|OP| read in 3-D).
    pub direction: Direction,
}

/// Which way eq. (4) moves a point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    /// Towards O within the ellipse's plane (OP projected onto it).
    #[default]
    Plane,
    /// Towards O itself, OP/|OP| in three dimensions.
    Centre,
}

impl Sphincter {
    /// The plane normal x̂ × ŷ.
    pub fn normal(&self) -> DVec3 {
        self.x_axis.cross(self.y_axis)
    }

    /// The falloff `1 − ρ` of eq. (4) at `p`, 0 on or outside the ellipse, outside
    /// the depth range or the active half.
    pub fn weight(&self, p: DVec3) -> f64 {
        let op = p - self.centre;
        let depth = op.dot(self.normal());
        if depth < self.depth[0] || depth > self.depth[1] {
            return 0.0;
        }
        let (px, py) = (op.dot(self.x_axis), op.dot(self.y_axis));
        let inside_half = match self.part {
            Part::Whole => true,
            Part::Upper => py >= 0.0,
            Part::Lower => py <= 0.0,
        };
        let rho = ((px / self.lx).powi(2) + (py / self.ly).powi(2)).sqrt();
        if !inside_half || rho >= 1.0 {
            return 0.0;
        }
        1.0 - rho
    }

    /// Displacement P' − P of eq. (4) at contraction `k`, within the plane; zero at
    /// the centre's own axis, where the direction is undefined.
    pub fn displacement(&self, p: DVec3, k: f64) -> DVec3 {
        let w = self.weight(p);
        let op = p - self.centre;
        let towards = match self.direction {
            Direction::Plane => op - op.dot(self.normal()) * self.normal(),
            Direction::Centre => op,
        };
        let r = towards.length();
        let core = if r < self.core { r / self.core } else { 1.0 };
        match towards.try_normalize() {
            Some(dir) if w > 0.0 => -(2.0 * k * self.scale * w * core) * dir,
            _ => DVec3::ZERO,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eye(part: Part) -> Sphincter {
        Sphincter {
            centre: DVec3::ZERO,
            x_axis: DVec3::X,
            y_axis: DVec3::Y,
            lx: 2.0,
            ly: 1.0,
            part,
            depth: [-0.5, 1.0],
            scale: 0.1,
            core: 0.0,
            direction: Direction::Plane,
        }
    }

    #[test]
    fn inner_point_by_hand() {
        // P = (1, 0.5, 0.2): ρ = √(0.25 + 0.25) = 1/√2; motion 2·k·s·(1 − ρ) towards O
        // within the plane, i.e. along −(1, 0.5, 0)/|(1, 0.5, 0)|.
        let s = eye(Part::Whole);
        let p = DVec3::new(1.0, 0.5, 0.2);
        let k = 0.3;
        let mag = 2.0 * k * 0.1 * (1.0 - std::f64::consts::FRAC_1_SQRT_2);
        let dir = DVec3::new(1.0, 0.5, 0.0) / 1.25f64.sqrt();
        assert!((s.displacement(p, k) + mag * dir).length() < 1e-15);
    }

    #[test]
    fn no_motion_on_or_outside_the_ellipse_or_beyond_depth() {
        let s = eye(Part::Whole);
        assert!(s.displacement(DVec3::new(2.0, 0.0, 0.0), 1.0).length() < 1e-15);
        assert!(s.displacement(DVec3::new(0.0, 1.0, 0.0), 1.0).length() < 1e-15);
        assert_eq!(s.displacement(DVec3::new(1.9, 0.9, 0.0), 1.0), DVec3::ZERO);
        assert_eq!(s.displacement(DVec3::new(0.5, 0.2, 1.1), 1.0), DVec3::ZERO);
        assert_eq!(s.displacement(DVec3::new(0.5, 0.2, -0.6), 1.0), DVec3::ZERO);
        assert_eq!(s.displacement(DVec3::new(0.0, 0.0, 0.3), 1.0), DVec3::ZERO);
    }

    #[test]
    fn half_ellipses_split_at_the_x_axis() {
        let up = eye(Part::Upper);
        let low = eye(Part::Lower);
        let above = DVec3::new(0.3, 0.4, 0.0);
        let below = DVec3::new(0.3, -0.4, 0.0);
        assert!(up.displacement(above, 1.0).y < 0.0);
        assert_eq!(up.displacement(below, 1.0), DVec3::ZERO);
        assert!(low.displacement(below, 1.0).y > 0.0);
        assert_eq!(low.displacement(above, 1.0), DVec3::ZERO);
    }

    #[test]
    fn core_radius_scales_motion_near_the_centre() {
        let literal = eye(Part::Whole);
        let cored = Sphincter { core: 0.4, ..eye(Part::Whole) };
        let inside = DVec3::new(0.1, 0.1, 0.0); // |OP| = 0.1414 < r0
        let ratio = cored.displacement(inside, 1.0).length() / literal.displacement(inside, 1.0).length();
        assert!((ratio - 0.02f64.sqrt() / 0.4).abs() < 1e-12);
        let outside = DVec3::new(0.8, 0.3, 0.0);
        assert_eq!(cored.displacement(outside, 1.0), literal.displacement(outside, 1.0));
        let one = cored.displacement(inside, 1.0);
        assert!((cored.displacement(inside, 0.46) - 0.46 * one).length() < 1e-15);
    }

    #[test]
    fn centre_direction_moves_straight_towards_o() {
        let s = Sphincter { direction: Direction::Centre, ..eye(Part::Whole) };
        let p = DVec3::new(1.0, 0.5, 0.2);
        let mag = 2.0 * 0.3 * 0.1 * (1.0 - std::f64::consts::FRAC_1_SQRT_2);
        assert!((s.displacement(p, 0.3) + mag * p.normalize()).length() < 1e-15);
    }

    #[test]
    fn displacement_is_linear_in_k() {
        let s = eye(Part::Whole);
        let p = DVec3::new(-0.7, 0.3, 0.1);
        let one = s.displacement(p, 1.0);
        for k in [-0.48, 0.26, 0.65] {
            assert!((s.displacement(p, k) - k * one).length() < 1e-15);
        }
    }
}
