//! The jaw rotation model, seed eq. (5).
//!
//! The lower jaw rotates about the line through the two jaw joints. A skin point of
//! the lower face rotates by
//!
//! ```text
//! α = θ · √(1 − 8d²/(9l²))          0 ≤ d ≤ l                         (5)
//! α = (d − L) · θ / (3(l − L))      l < d ≤ L
//! ```
//!
//! Reconstruction (docs/MODEL.md §3): d is the point's lateral distance from the
//! face's mid-plane, l the half-width of the mouth and L the half-width of the jaw;
//! each skin point's α is scaled by its jaw-region weight w ∈ [0, 1] (w = 1 is the
//! seed's binary region); the lower teeth and tongue rotate rigidly by θ.

use glam::{DQuat, DVec3};
use serde::Serialize;

/// A resolved jaw. Lengths in mesh units.
#[derive(Debug, Clone, Serialize)]
pub struct Jaw {
    /// A point on the rotation axis (the mid-point between the jaw joints).
    pub pivot: DVec3,
    /// Unit rotation axis, pointing to the character's left; a positive angle opens
    /// the mouth.
    pub axis: DVec3,
    /// Half-width of the mouth l, > 0.
    pub l: f64,
    /// Half-width of the jaw L, > l.
    pub big_l: f64,
    /// Skin vertices that follow the jaw, with their region weight w.
    pub region: Vec<(u32, f64)>,
    /// Vertices that rotate rigidly by θ (lower teeth, tongue).
    pub rigid: Vec<u32>,
    /// Rigid vertices that keep level as the jaw opens (the tongue), when any.
    pub level: Option<Level>,
    /// When set, d is the distance from this point (e.g. the mouth's centre) instead
    /// of the lateral distance from the mid-plane.
    pub d_origin: Option<DVec3>,
    /// Where the lips can hold together while the jaw opens (`mouthClose`).
    pub seal: Option<Seal>,
    /// The head's directions (the sideways turn is about its up).
    #[serde(skip)]
    pub frame: super::Frame,
}

/// Rigid parts that keep level as the jaw opens (extension, docs/MODEL.md §3c):
/// before the jaw turns them by θ they turn back by `share` · θ about the axis
/// through `tip`, parallel to the jaw's. With share 1 they keep their rest
/// orientation and move as their tip does; the lower teeth turn with the jaw.
#[derive(Debug, Clone, Serialize)]
pub struct Level {
    /// The vertices, ascending (a subset of [`Jaw::rigid`]).
    pub vertices: Vec<u32>,
    /// The point they turn back about (the tongue's frontmost point at rest).
    pub tip: DVec3,
    /// Share of the jaw's angle they turn back by, 0–1.
    pub share: f64,
}

/// The lips' seal: weight `h(|Δx|/lx) · h(|Δy|/ly)` about `centre` in the frontal
/// plane (x the head's left, y its up), where `h(u)` is 1 up to u = 1/2 (the whole width of the lips, the whole
/// height of the lower lip) and falls smoothly (smoothstep) to 0 at u = 1. Lengths
/// in mesh units.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Seal {
    /// The lips' meeting point.
    pub centre: DVec3,
    /// Half-width.
    pub lx: f64,
    /// Half-height.
    pub ly: f64,
    /// The head's directions.
    #[serde(skip)]
    pub frame: super::Frame,
}

impl Seal {
    /// The weight at `p`.
    pub fn weight(&self, p: DVec3) -> f64 {
        let h = |u: f64| super::smoothstep(2.0 * (1.0 - u.abs()));
        let d = p - self.centre;
        h(d.dot(self.frame.left) / self.lx) * h(d.dot(self.frame.up) / self.ly)
    }
}

/// The rotation angle α(d) of eq. (5) for jaw angle `theta` (any angular unit).
pub fn angle_at(d: f64, theta: f64, l: f64, big_l: f64) -> f64 {
    let d = d.abs();
    if d <= l {
        theta * (1.0 - 8.0 * d * d / (9.0 * l * l)).sqrt()
    } else if d <= big_l {
        (d - big_l) * theta / (3.0 * (l - big_l))
    } else {
        0.0
    }
}

impl Jaw {
    /// The d of eq. (5): the lateral distance of `p` from the mid-plane through the
    /// pivot, or its distance from `d_origin` when that is set.
    pub fn distance(&self, p: DVec3) -> f64 {
        match self.d_origin {
            Some(o) => p.distance(o),
            None => (p - self.pivot).dot(self.axis).abs(),
        }
    }

    /// `p` rotated about the jaw axis by `alpha` radians.
    pub fn rotate(&self, p: DVec3, alpha: f64) -> DVec3 {
        self.pivot + DQuat::from_axis_angle(self.axis, alpha) * (p - self.pivot)
    }

    /// Displacement of a skin point with region weight `w` at jaw angle `theta_deg`.
    pub fn skin_displacement(&self, p: DVec3, w: f64, theta_deg: f64) -> DVec3 {
        let alpha = w * angle_at(self.distance(p), theta_deg.to_radians(), self.l, self.big_l);
        self.rotate(p, alpha) - p
    }

    /// The vertical axis through the pivot: the head's up made orthogonal to the
    /// rotation axis (a sideways turn, AU30).
    pub fn up(&self) -> DVec3 {
        let up = self.frame.up;
        (up - up.dot(self.axis) * self.axis).normalize()
    }

    /// Displacement of a point that takes `share` of the jaw's motion (eq. (5)'s
    /// α/θ times the region weight; 1 for the rigid parts): the opening by
    /// `share · theta_deg`, then the sideways turn by `share · sideways` about
    /// [`Jaw::up`] through the pivot, then the thrust by `share · thrust · L`
    /// forward (axis × up). With no sideways turn or thrust it is
    /// [`Jaw::skin_displacement`].
    pub fn moved(&self, p: DVec3, share: f64, theta_deg: f64, m: &super::Motion) -> DVec3 {
        let up = self.up();
        let opened = self.rotate(p, share * theta_deg.to_radians());
        let turned =
            self.pivot + DQuat::from_axis_angle(up, share * m.jaw_sideways_deg.to_radians()) * (opened - self.pivot);
        turned + share * m.jaw_thrust * self.big_l * self.axis.cross(up) - p
    }

    /// The lips' seal of a skin point with region weight `w` (`mouthClose`): the
    /// jaw's motion at `seal_deg` with the point's share reduced by its seal
    /// weight, minus the motion without: added to the jaw opened by `seal_deg`, the
    /// sealed lips stay where they rest.
    pub fn sealed_displacement(&self, p: DVec3, w: f64, seal_deg: f64) -> DVec3 {
        let s = self.seal.map_or(0.0, |s| s.weight(p));
        if s == 0.0 {
            return DVec3::ZERO;
        }
        self.skin_displacement(p, w * (1.0 - s), seal_deg) - self.skin_displacement(p, w, seal_deg)
    }

    /// Displacement of a rigid point (teeth, tongue) at jaw angle `theta_deg`.
    pub fn rigid_displacement(&self, p: DVec3, theta_deg: f64) -> DVec3 {
        self.rotate(p, theta_deg.to_radians()) - p
    }

    /// Where rigid vertex `v` at `p` lies, before the jaw turns it by `theta_deg`:
    /// `p` itself, or for a [`Level`] vertex `p` turned back by its share of the
    /// angle about the level's tip.
    pub fn levelled(&self, v: u32, p: DVec3, theta_deg: f64) -> DVec3 {
        match &self.level {
            Some(l) if theta_deg != 0.0 && l.vertices.binary_search(&v).is_ok() => {
                l.tip + DQuat::from_axis_angle(self.axis, -l.share * theta_deg.to_radians()) * (p - l.tip)
            }
            _ => p,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq5_at_its_landmarks() {
        let (l, big_l, theta) = (0.3, 0.8, 14.4);
        assert_eq!(angle_at(0.0, theta, l, big_l), theta);
        let lower = theta * (1.0f64 - 8.0 / 9.0).sqrt();
        let upper = (l - big_l) * theta / (3.0 * (l - big_l));
        assert!((lower - theta / 3.0).abs() < 1e-12 && (upper - theta / 3.0).abs() < 1e-12);
        assert!((angle_at(l, theta, l, big_l) - theta / 3.0).abs() < 1e-12);
        assert!((angle_at(l + 1e-12, theta, l, big_l) - theta / 3.0).abs() < 1e-9);
        assert!(angle_at(big_l, theta, l, big_l).abs() < 1e-12);
        assert_eq!(angle_at(1.0, theta, l, big_l), 0.0);
        assert_eq!(angle_at(-0.2, theta, l, big_l), angle_at(0.2, theta, l, big_l));
    }

    /// A jaw with no vertices, for its motions alone.
    fn bare_jaw() -> Jaw {
        Jaw {
            pivot: DVec3::new(0.0, 7.0, 0.6),
            axis: DVec3::X,
            l: 0.3,
            big_l: 0.8,
            region: vec![],
            rigid: vec![],
            level: None,
            d_origin: None,
            seal: None,
            frame: Default::default(),
        }
    }

    #[test]
    fn rigid_points_keep_their_distances_and_open_downwards() {
        let jaw = bare_jaw();
        let a = DVec3::new(0.0, 6.6, 1.2);
        let b = DVec3::new(-0.2, 6.5, 1.1);
        let (a2, b2) = (a + jaw.rigid_displacement(a, 10.0), b + jaw.rigid_displacement(b, 10.0));
        assert!(((a2 - b2).length() - (a - b).length()).abs() < 1e-12);
        assert!(((a2 - jaw.pivot).length() - (a - jaw.pivot).length()).abs() < 1e-12);
        assert!(a2.y < a.y, "the chin goes down when the jaw opens");
        let angle = (a - jaw.pivot).angle_between(a2 - jaw.pivot);
        assert!((angle - 10f64.to_radians()).abs() < 1e-12);
    }

    #[test]
    fn sideways_and_thrust_move_the_chin_left_and_forward() {
        let jaw = bare_jaw();
        let chin = DVec3::new(0.0, 6.2, 1.4);
        let side = super::super::Motion { jaw_sideways_deg: 10.0, ..Default::default() };
        let d = jaw.moved(chin, 1.0, 0.0, &side);
        // Hand-computed: the chin 0.8 in front of the pivot turned 10° about +Y.
        let (s, c) = 10f64.to_radians().sin_cos();
        assert!((d - DVec3::new(0.8 * s, 0.0, 0.8 * c - 0.8)).length() < 1e-12, "{d}");
        let thrust = super::super::Motion { jaw_thrust: 0.1, ..Default::default() };
        assert!((jaw.moved(chin, 0.5, 0.0, &thrust) - DVec3::new(0.0, 0.0, 0.04)).length() < 1e-12);
        // Opening alone agrees with eq. (5)'s rigid rotation.
        let open = jaw.moved(chin, 1.0, 12.0, &Default::default());
        assert!((open - jaw.rigid_displacement(chin, 12.0)).length() < 1e-12);
    }
}
