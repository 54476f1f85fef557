//! Gaze (an extension; the paper's future work asks for it): an eyeball turns
//! rigidly about its centre (docs/MODEL.md §11b).
//!
//! Fick's convention: the eye first pitches about the horizontal axis (positive
//! up), then yaws about the vertical one (positive towards the character's left,
//! +X), so a point P goes to O + R_y(yaw) · R_x(−pitch) · (P − O).
//!
//! As a morph target the turn is the chord from P to its turned position; the
//! chord departs from the arc by at most r · (1 − cos(φ/2)) ≈ r·φ²/8 halfway, for a
//! point at distance r from O turned by φ (0.29 mm for r = 12 mm and φ = 25°).

use glam::{DQuat, DVec3};
use serde::Serialize;

/// A resolved eyeball. Lengths in mesh units.
#[derive(Debug, Clone, Serialize)]
pub struct Eye {
    /// Centre of rotation O (the eye joint).
    pub centre: DVec3,
    /// The vertices that turn with it (the eyeball, cornea, iris).
    pub vertices: Vec<u32>,
    /// The head's directions: yaw is about its up, pitch about its left.
    #[serde(skip)]
    pub frame: super::Frame,
}

impl Eye {
    /// The rotation for `yaw_deg` and `pitch_deg`.
    pub fn rotation(&self, yaw_deg: f64, pitch_deg: f64) -> DQuat {
        DQuat::from_axis_angle(self.frame.up, yaw_deg.to_radians())
            * DQuat::from_axis_angle(self.frame.left, -pitch_deg.to_radians())
    }

    /// Displacement of `p` turned by `rotation` about the centre.
    pub fn turned(&self, p: DVec3, rotation: DQuat) -> DVec3 {
        self.centre + rotation * (p - self.centre) - p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn looking_up_and_left_moves_the_front_of_the_eye_up_and_left() {
        let eye = Eye { centre: DVec3::new(0.3, 7.3, 1.2), vertices: vec![], frame: Default::default() };
        let front = eye.centre + DVec3::Z * 0.12;
        let up = front + eye.turned(front, eye.rotation(0.0, 20.0));
        let left = front + eye.turned(front, eye.rotation(20.0, 0.0));
        // Hand-computed: the pupil on a 0.12 radius circle turned by 20°.
        let (s, c) = 20f64.to_radians().sin_cos();
        assert!((up - (eye.centre + DVec3::new(0.0, 0.12 * s, 0.12 * c))).length() < 1e-12);
        assert!((left - (eye.centre + DVec3::new(0.12 * s, 0.0, 0.12 * c))).length() < 1e-12);
        // Rigid: distances to the centre kept.
        let p = eye.centre + DVec3::new(0.05, -0.07, 0.09);
        let q = p + eye.turned(p, eye.rotation(-13.0, 31.0));
        assert!(((q - eye.centre).length() - (p - eye.centre).length()).abs() < 1e-12);
    }

    #[test]
    fn the_chord_error_bound_holds() {
        let eye = Eye { centre: DVec3::ZERO, vertices: vec![], frame: Default::default() };
        let (r, phi) = (1.2f64, 25f64);
        let p = DVec3::Z * r;
        let mid_chord = p + 0.5 * eye.turned(p, eye.rotation(phi, 0.0));
        let mid_arc = eye.rotation(phi / 2.0, 0.0) * p;
        let bound = r * (1.0 - (phi.to_radians() / 2.0).cos());
        assert!(((mid_chord - mid_arc).length() - bound).abs() < 1e-12);
    }
}
