//! Colours of a face's parts, shared by the writers: glTF materials and `COLOR_0`,
//! and the PNG previews. Linear RGB albedo.

use glam::DVec3;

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
/// within acos(0.9) = 25.8° of the eye's axis (+Z at rest).
pub const IRIS_COS: f32 = 0.9;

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
