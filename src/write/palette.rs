//! Colours of a face's parts, shared by the writers (glTF materials and the eyes'
//! texture) and the PNG previews. Linear RGB albedo.

use glam::{DVec3, Vec3};

use crate::input::mesh::Mesh;

/// A part of the head, told by its group name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    /// Everything that is not another part.
    Skin,
    /// `eye_L`, `eye_R`.
    Eye,
    /// `teeth_upper`, `teeth_lower`.
    Teeth,
    /// `tongue`.
    Tongue,
}

/// White of the eye.
pub const SCLERA: [f32; 3] = [0.86, 0.85, 0.82];
/// Iris and pupil.
pub const IRIS: [f32; 3] = [0.10, 0.06, 0.035];
/// The iris covers the eyeball where its direction from the eyeball's centre is
/// within acos(0.9) = 25.8° of the eye's axis (+Z at rest) — per vertex, the ring of
/// hm08's vertices nearest to [`IRIS_RADIUS`] (heat maps, and the vertices whose
/// mean gives a posed eye its axis).
pub const IRIS_COS: f32 = 0.9;
/// Angular radius of the iris, radians (22°: on hm08's eyeball, 11.2 mm across and
/// 45 % of the open eye's width).
pub const IRIS_RADIUS: f32 = 0.384;
/// Angular radius of the pupil, radians (a 4 mm pupil in that iris).
const PUPIL: f32 = 0.135;
/// Width of the soft edges (limbus, pupil), radians.
const EDGE: f32 = 0.025;
/// Darkest part of the iris: the limbal ring at its rim.
const LIMBUS: [f32; 3] = [0.035, 0.022, 0.014];
/// Lightest part of the iris: the collarette round the pupil.
const COLLARETTE: [f32; 3] = [0.24, 0.14, 0.065];
/// The pupil.
pub const PUPIL_COLOR: [f32; 3] = [0.012, 0.010, 0.009];

impl Part {
    /// In material order.
    pub const ALL: [Part; 4] = [Part::Skin, Part::Eye, Part::Teeth, Part::Tongue];

    /// The part a mesh group belongs to.
    pub fn of_group(name: &str) -> Part {
        match name {
            n if n.starts_with("eye") => Part::Eye,
            n if n.starts_with("teeth") => Part::Teeth,
            "tongue" => Part::Tongue,
            _ => Part::Skin,
        }
    }

    /// Material name.
    pub fn name(self) -> &'static str {
        match self {
            Part::Skin => "skin",
            Part::Eye => "eye",
            Part::Teeth => "teeth",
            Part::Tongue => "tongue",
        }
    }

    /// Base colour. Eyes are white here: their sclera and iris are per vertex.
    pub fn albedo(self) -> [f32; 3] {
        match self {
            Part::Skin => [0.70, 0.42, 0.31],
            Part::Eye => [1.0, 1.0, 1.0],
            Part::Teeth => [0.86, 0.82, 0.70],
            Part::Tongue => [0.55, 0.16, 0.16],
        }
    }

    /// PBR roughness.
    pub fn roughness(self) -> f32 {
        match self {
            Part::Skin => 0.6,
            Part::Eye => 0.2,
            Part::Teeth => 0.4,
            Part::Tongue => 0.5,
        }
    }
}

/// Every vertex's albedo: its part's colour, and on eyes the iris where the eyeball
/// faces +Z (more than [`IRIS_COS`] of its radius direction), sclera elsewhere.
pub fn vertex_albedo(mesh: &Mesh) -> Vec<[f32; 3]> {
    let mut colors = vec![Part::Skin.albedo(); mesh.positions.len()];
    for g in &mesh.groups {
        let range = g.vertices.start as usize..g.vertices.end as usize;
        let part = Part::of_group(&g.name);
        let centre = mesh.positions[range.clone()].iter().sum::<DVec3>() / range.len().max(1) as f64;
        for v in range {
            colors[v] = match part {
                Part::Eye if (mesh.positions[v] - centre).normalize_or_zero().z > f64::from(IRIS_COS) => IRIS,
                Part::Eye => SCLERA,
                p => p.albedo(),
            };
        }
    }
    colors
}

/// Albedo of the eyeball's surface at `angle` (radians) from the eye's axis: pupil,
/// iris (light round the pupil, dark at the limbus) or sclera, with soft edges.
/// The previews draw it per pixel and the glTF eyes carry it as a texture
/// ([`eye_texture`]), so both show the same round iris.
pub fn eye_albedo(angle: f32) -> Vec3 {
    if !angle.is_finite() {
        return Vec3::from(SCLERA);
    }
    // 0 at the pupil's edge, 1 at the limbus.
    let across = ((angle - PUPIL) / (IRIS_RADIUS - PUPIL)).clamp(0.0, 1.0);
    let body = Vec3::from(COLLARETTE).lerp(Vec3::from(IRIS), smooth(0.0, 0.45, across));
    let iris = body.lerp(Vec3::from(LIMBUS), smooth(0.75, 1.0, across));
    let iris = Vec3::from(PUPIL_COLOR).lerp(iris, smooth(PUPIL - EDGE, PUPIL + EDGE, angle));
    iris.lerp(Vec3::from(SCLERA), smooth(IRIS_RADIUS - EDGE, IRIS_RADIUS + EDGE, angle))
}

/// Hermite step from 0 at `a` to 1 at `b`.
fn smooth(a: f32, b: f32, x: f32) -> f32 {
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// The eyes' texture coordinates of a point on an eyeball in the direction `dir`
/// (unit) from its centre, at rest: the orthographic projection along the eye's axis
/// (+Z) onto the square circumscribing the eyeball, `u` to +X and `v` down (glTF's
/// convention). Across a flat facet the interpolated coordinates are those of the
/// facet point's projection, so the iris of [`eye_texture`] stays a circle on any
/// tessellation.
pub fn eye_uv(dir: DVec3) -> [f32; 2] {
    [(0.5 + 0.5 * dir.x) as f32, (0.5 - 0.5 * dir.y) as f32]
}

/// The eyes' albedo texture, `size` × `size` linear RGB, row 0 at `v` = 0: each
/// texel's [`eye_albedo`] at the angle from the axis of the front-hemisphere point
/// that [`eye_uv`] projects to it (sclera outside the disc).
pub fn eye_texture(size: u32) -> Vec<Vec3> {
    let at = |i: u32| (f64::from(i) + 0.5) / f64::from(size) * 2.0 - 1.0;
    (0..size)
        .flat_map(|row| (0..size).map(move |col| (at(col), -at(row))))
        .map(|(x, y)| {
            let r = (x * x + y * y).sqrt();
            if r < 1.0 {
                eye_albedo(r.asin() as f32)
            } else {
                Vec3::from(SCLERA)
            }
        })
        .collect()
}

/// Per vertex of `mesh`, whether it is an eyeball's (`eye_L`, `eye_R`): the
/// previews leave the eyes out of ambient occlusion.
pub fn eye_vertices(mesh: &Mesh) -> Vec<bool> {
    let mut eyes = vec![false; mesh.positions.len()];
    for g in mesh.groups.iter().filter(|g| Part::of_group(&g.name) == Part::Eye) {
        eyes[g.vertices.start as usize..g.vertices.end as usize].fill(true);
    }
    eyes
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_eye_texture_is_the_albedo_of_the_projected_eyeball() {
        let size = 64;
        let tex = eye_texture(size);
        assert_eq!(tex.len(), (size * size) as usize);
        // The texel a direction projects to holds that direction's albedo: sample
        // directions at known angles and azimuths, find their texel through eye_uv.
        for (deg, phi) in [(0.0f64, 0.0f64), (10.0, 30.0), (18.0, 200.0), (40.0, 95.0), (70.0, 300.0)] {
            let (a, p) = (deg.to_radians(), phi.to_radians());
            let dir = DVec3::new(a.sin() * p.cos(), a.sin() * p.sin(), a.cos());
            let [u, v] = eye_uv(dir);
            let (col, row) = ((u * size as f32) as u32, (v * size as f32) as u32);
            let texel = tex[(row * size + col) as usize];
            // Within a texel of the exact angle.
            let slack = (eye_albedo(a as f32) - eye_albedo(a as f32 + 0.04)).abs().max_element() + 1e-6;
            assert!((texel - eye_albedo(a as f32)).abs().max_element() <= slack, "{deg}° at {phi}°: {texel}");
        }
        // Pupil in the middle, sclera in the corners; round: equal at equal radius.
        assert_eq!(tex[(size / 2 * size + size / 2) as usize], Vec3::from(PUPIL_COLOR));
        assert_eq!(tex[0], Vec3::from(SCLERA));
        let ring = |col: u32, row: u32| tex[(row * size + col) as usize];
        assert_eq!(ring(size / 2 + 10, size / 2), ring(size / 2 - 11, size / 2 - 1));
        assert_eq!(ring(size / 2, size / 2 + 10), ring(size / 2 - 1, size / 2 - 11));
    }

    #[test]
    fn eye_albedo_by_angle() {
        assert_eq!(eye_albedo(0.0), Vec3::from(PUPIL_COLOR));
        assert_eq!(eye_albedo(1.0), Vec3::from(SCLERA));
        let middle = eye_albedo((PUPIL + IRIS_RADIUS) / 2.0);
        assert!(middle.x > PUPIL_COLOR[0] && middle.x < SCLERA[0] / 4.0, "{middle}");
        assert!(eye_albedo(IRIS_RADIUS - EDGE).x < middle.x, "the limbus is darker than the iris's middle");
        assert_eq!(eye_albedo(f32::NAN), Vec3::from(SCLERA));
    }

    #[test]
    fn eyes_get_irises_facing_forward() {
        let mesh = Mesh::builtin_head();
        let c = vertex_albedo(&mesh);
        let eye = mesh.group("eye_L").unwrap().vertices.clone();
        let iris = eye.clone().filter(|&v| c[v as usize] == IRIS).count();
        assert!(iris > 0 && iris < eye.len() / 2, "{iris} of {}", eye.len());
        assert_eq!(c[0], Part::Skin.albedo());
        assert_eq!(Part::of_group("teeth_lower"), Part::Teeth);
    }
}
