//! Eyes drawn per pixel: a round iris and pupil on a coarse eyeball.
//!
//! hm08's eyeballs are spheres of 8 segments; coloured per vertex (as `COLOR_0`
//! carries them to engines) their iris is an octagon with a blurred rim. The
//! previews instead colour each pixel by where its line of sight meets the ideal
//! sphere — the angle between that point's direction from the centre and the eye's
//! axis — so the limbus and the pupil are circles (ellipses as the eye turns)
//! whatever the tessellation.

use std::ops::Range;

use glam::Vec3;

use crate::write::palette::{IRIS, SCLERA};

/// Angular radius of the iris, radians (22°: on hm08's eyeball, 11.2 mm across
/// and 45 % of the open eye's width; the vertex colours' cap is 25.8°, the ring of
/// vertices nearest to it).
const IRIS_RADIUS: f32 = 0.384;
/// Angular radius of the pupil, radians (a 4 mm pupil in that iris).
const PUPIL: f32 = 0.135;
/// Width of the soft edges (limbus, pupil), radians.
const EDGE: f32 = 0.025;
/// Darkest part of the iris: the limbal ring at its rim.
const LIMBUS: [f32; 3] = [0.035, 0.022, 0.014];
/// Lightest part of the iris: the collarette round the pupil.
const COLLARETTE: [f32; 3] = [0.24, 0.14, 0.065];
/// The pupil.
const PUPIL_COLOR: [f32; 3] = [0.012, 0.010, 0.009];

/// One eyeball of a posed mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct Iris {
    /// The eyeball's vertices: a triangle whose first vertex is in this range is
    /// coloured here.
    pub vertices: Range<u32>,
    /// The eyeball's centre.
    pub centre: Vec3,
    /// The eyeball's radius.
    pub radius: f32,
    /// Unit direction the eye looks along.
    pub axis: Vec3,
}

impl Iris {
    /// Whether vertex `v` belongs to this eyeball.
    pub fn holds(&self, v: u32) -> bool {
        self.vertices.contains(&v)
    }

    /// Linear albedo where the eyeball's surface is drawn at `p`, seen from the
    /// unit direction `view` (towards the camera, orthographic): pupil, iris
    /// (light round the pupil, dark at the limbus) or sclera, by the angle from the
    /// axis of the point where the line of sight through `p` meets the ideal
    /// sphere (`p` itself past its outline), with soft edges.
    pub fn albedo(&self, p: Vec3, view: Vec3) -> Vec3 {
        let o = p - self.centre;
        let (b, c) = (o.dot(view), o.length_squared() - self.radius * self.radius);
        let disc = b * b - c;
        let on_sphere = if disc >= 0.0 { o + (disc.sqrt() - b) * view } else { o };
        let angle = on_sphere.normalize_or_zero().dot(self.axis).clamp(-1.0, 1.0).acos();
        if !angle.is_finite() {
            return Vec3::from(SCLERA); // a degenerate eye (a zero or non-finite axis)
        }
        // 0 at the pupil's edge, 1 at the limbus.
        let across = ((angle - PUPIL) / (IRIS_RADIUS - PUPIL)).clamp(0.0, 1.0);
        let body = Vec3::from(COLLARETTE).lerp(Vec3::from(IRIS), smooth(0.0, 0.45, across));
        let iris = body.lerp(Vec3::from(LIMBUS), smooth(0.75, 1.0, across));
        let iris = Vec3::from(PUPIL_COLOR).lerp(iris, smooth(PUPIL - EDGE, PUPIL + EDGE, angle));
        iris.lerp(Vec3::from(SCLERA), smooth(IRIS_RADIUS - EDGE, IRIS_RADIUS + EDGE, angle))
    }
}

/// Hermite step from 0 at `a` to 1 at `b`.
fn smooth(a: f32, b: f32, x: f32) -> f32 {
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pupil_iris_and_sclera_by_angle_from_the_axis() {
        let eye = Iris { vertices: 0..10, centre: Vec3::new(1.0, 2.0, 3.0), radius: 2.0, axis: Vec3::Z };
        // Seen from the side (+X), so the line of sight through a point on the
        // sphere meets it at that point.
        let at = |deg: f32| {
            let a = deg.to_radians();
            eye.albedo(eye.centre + 2.0 * Vec3::new(a.sin(), 0.0, a.cos()), Vec3::new(a.sin(), 0.0, a.cos()))
        };
        assert_eq!(at(0.0), Vec3::from(PUPIL_COLOR));
        assert_eq!(at(60.0), Vec3::from(SCLERA));
        assert_eq!(at(-60.0), Vec3::from(SCLERA));
        // Inside the iris, darker than the sclera and lighter than the pupil, and
        // the limbus darker than the iris's middle.
        let middle = at(((PUPIL + IRIS_RADIUS) / 2.0).to_degrees());
        assert!(middle.x > PUPIL_COLOR[0] && middle.x < SCLERA[0] / 4.0, "{middle}");
        assert!(at((IRIS_RADIUS - EDGE).to_degrees()).x < middle.x);
        // Round: the same colour at the same angle in any direction about the axis.
        let ring = |phi: f32, depth: f32| {
            let (a, phi) = (0.3f32, phi.to_radians());
            let p = Vec3::new(a.sin() * phi.cos(), a.sin() * phi.sin(), depth);
            eye.albedo(eye.centre + 2.0 * p, Vec3::Z)
        };
        // Round about the axis, and the same wherever the surface is drawn along
        // the line of sight (a flat facet inside the sphere, seen from the front).
        for phi in [0.0, 22.5, 45.0, 130.0, 270.0] {
            for depth in [0.3f32.cos(), 0.8, 0.5] {
                assert!((ring(phi, depth) - ring(0.0, 0.3f32.cos())).length() < 1e-5, "{phi}° at depth {depth}");
            }
        }
        assert!(eye.holds(9) && !eye.holds(10));
    }
}
