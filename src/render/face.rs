//! Face previews: colours the built-in groups (skin, eyes with irises, teeth,
//! tongue), frames the face from its rest pose, and renders posed positions.

use glam::{DVec3, Vec3};

use crate::input::mesh::Mesh;
use crate::render::{draw, Camera, Image, RenderMesh, View};

const HEAT: [f32; 3] = [0.95, 0.05, 0.02];
/// Background of face previews.
pub const BACKGROUND: [u8; 3] = [58, 62, 70];

/// The points that frame a face: those at the front of the head, from the chin to
/// the upper forehead, given the skin's bounds `lo`, `hi`.
pub fn face_frame(lo: Vec3, hi: Vec3, points: impl Iterator<Item = Vec3>) -> Vec<Vec3> {
    let depth_cut = lo.z + 0.62 * (hi.z - lo.z);
    let (bottom, top) = (lo.y + 0.06 * (hi.y - lo.y), lo.y + 0.74 * (hi.y - lo.y));
    points.filter(|p| p.z >= depth_cut && p.y >= bottom && p.y <= top).collect()
}

/// Renders one mesh in several poses with a fixed camera.
pub struct FacePreview<'a> {
    mesh: &'a Mesh,
    colors: Vec<[f32; 3]>,
    triangles: Vec<[u32; 3]>,
    frame: Vec<Vec3>,
}

impl<'a> FacePreview<'a> {
    /// Prepares colours and framing from the rest pose.
    pub fn new(mesh: &'a Mesh) -> FacePreview<'a> {
        let colors = crate::write::palette::vertex_albedo(mesh);
        let (lo, hi) = mesh.bounds(mesh.group("skin").map(|g| g.vertices.clone()));
        let frame = face_frame(lo.as_vec3(), hi.as_vec3(), mesh.positions.iter().map(|p| p.as_vec3()));
        FacePreview { mesh, colors, triangles: mesh.triangles(), frame }
    }

    /// Renders `positions` from `view` into a `size` × `size` image. With `heat`,
    /// skin is tinted by each vertex's distance from its rest position relative to
    /// the largest one.
    pub fn render(&self, positions: &[DVec3], view: View, size: u32, heat: bool) -> Image {
        let normals: Vec<Vec3> = self.mesh.vertex_normals(positions).iter().map(|n| n.as_vec3()).collect();
        let points: Vec<Vec3> = positions.iter().map(|p| p.as_vec3()).collect();
        let colors = if heat { self.heat_colors(positions) } else { self.colors.clone() };
        let mesh = RenderMesh { positions: &points, normals: &normals, colors: &colors, triangles: &self.triangles };
        let camera = Camera::framing_points(view, &self.frame, size, size);
        let mut image = Image::new(size, size, BACKGROUND);
        draw(&mut image, &mesh, &camera);
        image
    }

    fn heat_colors(&self, positions: &[DVec3]) -> Vec<[f32; 3]> {
        let dist: Vec<f64> = positions.iter().zip(&self.mesh.positions).map(|(p, r)| p.distance(*r)).collect();
        let max = dist.iter().cloned().fold(0.0, f64::max).max(1e-12);
        self.colors
            .iter()
            .zip(&dist)
            .map(|(c, d)| {
                let t = (d / max) as f32;
                [0, 1, 2].map(|i| c[i] + (HEAT[i] - c[i]) * t)
            })
            .collect()
    }

    /// Front and three-quarter views side by side, `size` pixels each.
    pub fn pair(&self, positions: &[DVec3], size: u32, heat: bool) -> Image {
        let front = self.render(positions, View::Front, size, heat);
        let side = self.render(positions, View::ThreeQuarter, size, heat);
        let mut both = Image::new(2 * size, size, BACKGROUND);
        both.blit(&front, 0, 0);
        both.blit(&side, size, 0);
        both
    }
}
