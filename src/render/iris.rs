//! Eyes drawn per pixel: a round iris and pupil on a coarse eyeball.
//!
//! hm08's eyeballs are spheres of 8 segments; coloured per vertex their iris is an
//! octagon with a blurred rim. The previews instead colour each pixel by where its
//! line of sight meets the ideal sphere — the angle between that point's direction
//! from the centre and the eye's axis ([`eye_albedo`], which the glTF eyes carry as
//! a texture) — so the limbus and the pupil are circles (ellipses as the eye turns)
//! whatever the tessellation.

use std::ops::Range;

use glam::{DVec3, Vec3};

use crate::input::mesh::Mesh;
use crate::write::palette::{eye_albedo, eye_directions, in_rest_iris, Part};

/// An eyeball at rest: its vertices and those round the middle of its iris (the
/// eye's axis at rest is +Z, the face's forward direction).
#[derive(Clone, Debug, PartialEq)]
pub struct Eyeball {
    vertices: Range<u32>,
    front: Vec<u32>,
}

impl Eyeball {
    /// The eyeball of `vertices` of the rest positions `rest`: the front ones are
    /// those in the iris's cap by vertex ([`in_rest_iris`]).
    pub fn at_rest(vertices: Range<u32>, rest: &[Vec3]) -> Option<Eyeball> {
        let points: Vec<DVec3> =
            rest.get(vertices.start as usize..vertices.end as usize)?.iter().map(|p| p.as_dvec3()).collect();
        let front: Vec<u32> =
            vertices.clone().zip(eye_directions(&points)).filter(|(_, d)| in_rest_iris(d.z)).map(|(v, _)| v).collect();
        (!front.is_empty()).then_some(Eyeball { vertices, front })
    }

    /// The eyeballs of `mesh` (its eye groups) at rest.
    pub fn of_mesh(mesh: &Mesh) -> Vec<Eyeball> {
        let rest: Vec<Vec3> = mesh.positions.iter().map(|p| p.as_vec3()).collect();
        mesh.groups
            .iter()
            .filter(|g| Part::of_group(&g.name) == Part::Eye)
            .filter_map(|g| Eyeball::at_rest(g.vertices.clone(), &rest))
            .collect()
    }

    /// The eyeball in a pose: its centre, its mean radius, and its axis through the
    /// middle of the rest iris (so the iris turns with the gaze).
    pub fn posed(&self, points: &[Vec3]) -> Option<Iris> {
        let mean = |vs: &mut dyn Iterator<Item = u32>| {
            let (sum, n) = vs.fold((Vec3::ZERO, 0usize), |(s, n), v| (s + points[v as usize], n + 1));
            (n > 0).then(|| sum / n as f32)
        };
        let centre = mean(&mut self.vertices.clone())?;
        let axis = (mean(&mut self.front.iter().copied())? - centre).try_normalize()?;
        let n = self.vertices.len() as f32;
        let radius = self.vertices.clone().map(|v| points[v as usize].distance(centre)).sum::<f32>() / n;
        Some(Iris { vertices: self.vertices.clone(), centre, radius, axis })
    }
}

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
        // A zero axis gives the sclera (90°), a non-finite one NaN, the sclera too.
        eye_albedo(on_sphere.normalize_or_zero().dot(self.axis).clamp(-1.0, 1.0).acos())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::write::palette::SCLERA;

    #[test]
    fn pupil_iris_and_sclera_by_angle_from_the_axis() {
        let eye = Iris { vertices: 0..10, centre: Vec3::new(1.0, 2.0, 3.0), radius: 2.0, axis: Vec3::Z };
        // Seen from the side (+X), so the line of sight through a point on the
        // sphere meets it at that point.
        let at = |deg: f32| {
            let a = deg.to_radians();
            eye.albedo(eye.centre + 2.0 * Vec3::new(a.sin(), 0.0, a.cos()), Vec3::new(a.sin(), 0.0, a.cos()))
        };
        // The albedo of the angle at which the line of sight meets the sphere.
        for deg in [0.0, 8.0, 15.0, 21.0, 23.0, 60.0, -60.0, 120.0] {
            assert!((at(deg) - eye_albedo(f32::to_radians(deg).abs())).length() < 1e-4, "{deg}°");
        }
        // A degenerate axis: sclera.
        for axis in [Vec3::ZERO, Vec3::NAN] {
            assert_eq!(Iris { axis, ..eye.clone() }.albedo(eye.centre + Vec3::Z * 2.0, Vec3::Z), Vec3::from(SCLERA));
        }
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
