//! Previews posed by blending morph targets, as an engine does (glTF 2.0
//! §3.7.2.2: position = base + Σ wᵢ·Δpᵢ, normal = normalise(base + Σ wᵢ·Δnᵢ)).
//!
//! A [`BlendFace`] comes either from a baked file read back through
//! [`crate::validate::read`] (what engines receive) or from targets evaluated by the
//! model in memory (what `bake` would write), so sheets and clip previews can show
//! either.

use glam::{DVec3, Vec3};

use crate::bake::targets::Target;
use crate::input::mesh::Mesh;
use crate::render::face::{face_frame, BACKGROUND};
use crate::render::ortho::{occluded_colors, occlusion_pixels};
use crate::render::{draw, Camera, Eyeball, Image, Painted, RenderMesh, View};
use crate::validate::read::Imported;
use crate::write::palette::Part;

/// A mesh with its morph targets, all primitives in one vertex list.
pub struct BlendFace {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    colors: Vec<[f32; 3]>,
    /// The eyeballs' and teeth's vertices (no ambient occlusion,
    /// [`crate::write::palette::unoccluded_vertices`]).
    unoccluded: Vec<bool>,
    /// The eyeballs, drawn with the round iris their texture carries.
    eyeballs: Vec<Eyeball>,
    /// The teeth, painted per pixel as their texture paints them.
    painted: Vec<Painted>,
    triangles: Vec<[u32; 3]>,
    /// Per target: (vertex, position delta, normal delta) where either is not zero
    /// (sparse: a `--subdivide 4` bake's 147 targets over 1.2 M vertices would take
    /// 4 GB dense).
    deltas: Vec<Vec<(u32, Vec3, Vec3)>>,
    frame: Vec<Vec3>,
    /// Target names, in order.
    pub names: Vec<String>,
}

impl BlendFace {
    /// A baked file as read back. Colours: each primitive's part albedo
    /// (`extras.facebake.group`; white where its material is textured) times its
    /// `COLOR_0` if any, as glTF multiplies base colour and vertex colour; the teeth
    /// painted on the file's `TEXCOORD_0`; the eyes' iris per pixel by the angle
    /// from their axis, as their texture draws it.
    pub fn from_imported(imported: &Imported) -> BlendFace {
        let width = imported.primitives.first().map_or(0, |p| p.targets.len());
        let mut f = BlendFace::empty(imported.target_names.clone(), width);
        let v3 = |a: &[f32; 3]| Vec3::from_array(*a);
        let mut skin = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for p in &imported.primitives {
            let offset = f.positions.len() as u32;
            let vertices = offset..offset + p.base.len() as u32;
            // Painted where the file's material samples a texture, on the file's
            // own coordinates; a painted part's base colour is white.
            let part = Part::of_group(&p.group);
            let painted = p.textured.then(|| Painted::new(part, vertices.clone(), p.uvs.clone())).flatten();
            let albedo = if p.textured { [1.0; 3] } else { part.albedo() };
            f.painted.extend(painted);
            f.positions.extend(p.base.iter().map(v3));
            f.normals.extend((0..p.base.len()).map(|i| p.normals.get(i).map_or(Vec3::Z, v3)));
            if p.colors.len() == p.base.len() {
                f.colors.extend(p.colors.iter().map(|c| [0, 1, 2].map(|k| c[k] * albedo[k])));
            } else {
                f.colors.extend(std::iter::repeat_n(albedo, p.base.len()));
            }
            f.unoccluded.extend(std::iter::repeat_n(matches!(part, Part::Eye | Part::Teeth), p.base.len()));
            if part == Part::Eye {
                f.eyeballs.extend(Eyeball::at_rest(vertices, &f.positions));
            }
            f.triangles.extend(p.triangles.iter().map(|t| t.map(|i| i + offset)));
            for (d, t) in f.deltas.iter_mut().zip(&p.targets) {
                let each = t.vertices.iter().zip(&t.positions).zip(&t.normals);
                d.extend(each.map(|((&v, dp), dn)| (v + offset, v3(dp), v3(dn))));
            }
            if part == Part::Skin {
                for q in p.base.iter().map(v3) {
                    skin = (skin.0.min(q), skin.1.max(q));
                }
            }
        }
        if !skin.0.is_finite() {
            skin = f.positions.iter().fold(skin, |(lo, hi), q| (lo.min(*q), hi.max(*q)));
        }
        f.frame = face_frame(skin.0, skin.1, f.positions.iter().copied());
        f
    }

    /// Targets evaluated by the model for `mesh` (mesh units), with normal deltas
    /// recomputed on each deformed mesh as `bake` writes them.
    pub fn from_targets(mesh: &Mesh, targets: &[Target]) -> BlendFace {
        let mut f = BlendFace::empty(targets.iter().map(|t| t.name.clone()).collect(), 0);
        let rest_normals = mesh.vertex_normals(&mesh.positions);
        f.positions = mesh.positions.iter().map(|p| p.as_vec3()).collect();
        f.normals = rest_normals.iter().map(|n| n.as_vec3()).collect();
        f.colors = crate::write::palette::vertex_albedo(mesh);
        f.unoccluded = crate::write::palette::unoccluded_vertices(mesh);
        f.eyeballs = Eyeball::of_mesh(mesh);
        f.painted = Painted::of_mesh(mesh);
        f.triangles = mesh.triangles();
        f.deltas = targets
            .iter()
            .map(|t| {
                let displacement = t.field.dense(mesh.positions.len());
                let posed: Vec<DVec3> = mesh.positions.iter().zip(&displacement).map(|(p, d)| *p + *d).collect();
                let normals = mesh.vertex_normals(&posed);
                let each = displacement.iter().zip(normals.iter().zip(&rest_normals)).enumerate();
                each.map(|(v, (d, (n, r)))| (v as u32, d.as_vec3(), (*n - *r).as_vec3()))
                    .filter(|(_, dp, dn)| *dp != Vec3::ZERO || *dn != Vec3::ZERO)
                    .collect()
            })
            .collect();
        let (lo, hi) = mesh.bounds(mesh.group("skin").map(|g| g.vertices.clone()));
        f.frame = face_frame(lo.as_vec3(), hi.as_vec3(), f.positions.iter().copied());
        f
    }

    fn empty(names: Vec<String>, width: usize) -> BlendFace {
        BlendFace {
            positions: Vec::new(),
            normals: Vec::new(),
            colors: Vec::new(),
            unoccluded: Vec::new(),
            eyeballs: Vec::new(),
            painted: Vec::new(),
            triangles: Vec::new(),
            deltas: vec![Vec::new(); width],
            frame: Vec::new(),
            names,
        }
    }

    /// The index of target `name`.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// Positions and normals for `weights` (one per target; missing ones are 0).
    pub fn blend(&self, weights: &[f64]) -> (Vec<Vec3>, Vec<Vec3>) {
        let mut p = self.positions.clone();
        let mut n = self.normals.clone();
        for (w, deltas) in weights.iter().zip(&self.deltas) {
            if *w == 0.0 {
                continue;
            }
            let w = *w as f32;
            for &(v, dp, dn) in deltas {
                p[v as usize] += w * dp;
                n[v as usize] += w * dn;
            }
        }
        for x in &mut n {
            *x = x.normalize_or_zero();
        }
        (p, n)
    }

    /// Renders `weights` from `view` into a `size` × `size` image framed on the face at rest.
    pub fn render(&self, weights: &[f64], view: View, size: u32) -> Image {
        let (positions, normals) = self.blend(weights);
        let pixels = occlusion_pixels(size);
        let colors = occluded_colors(&positions, &normals, &self.triangles, &self.colors, &self.unoccluded, pixels);
        let irises: Vec<_> = self.eyeballs.iter().filter_map(|e| e.posed(&positions)).collect();
        let mesh = RenderMesh {
            positions: &positions,
            normals: &normals,
            colors: &colors,
            triangles: &self.triangles,
            irises: &irises,
            painted: &self.painted,
        };
        let camera = Camera::framing_points(view, &self.frame, size, size);
        let mut image = Image::new(size, size, BACKGROUND);
        draw(&mut image, &mesh, &camera);
        image
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::facs::Facs;
    use crate::input::rig;

    /// Blending one target at weight 1 gives the model's displaced positions
    /// exactly, and weight 0.5 half the displacement (the blend is linear).
    #[test]
    fn blend_is_base_plus_weighted_deltas() {
        let mesh = Mesh::builtin_head();
        let facs = Facs::builtin();
        let model = rig::resolve(&rig::RigFile::builtin(), "built-in rig", &mesh, &facs).unwrap();
        let pose = crate::model::pose::PoseBuilder::new(&model, &facs).expression("happiness", 1.0).unwrap().build();
        let planned = vec![("EXPR_happiness".to_string(), crate::bake::targets::TargetSet::Expressions, pose.clone())];
        let targets = crate::bake::targets::evaluate(&model, &planned);
        let face = BlendFace::from_targets(&mesh, &targets);
        let direct = model.positions(&pose);
        let (full, _) = face.blend(&[1.0]);
        let (half, _) = face.blend(&[0.5]);
        for ((f, h), (d, r)) in full.iter().zip(&half).zip(direct.iter().zip(&mesh.positions)) {
            assert!((*f - d.as_vec3()).length() < 1e-5);
            assert!((*h - (r.as_vec3() + 0.5 * (d - r).as_vec3())).length() < 1e-5);
        }
        assert_eq!(face.index("EXPR_happiness"), Some(0));
        let moved = face.render(&[1.0], View::Front, 64);
        let rest = face.render(&[0.0], View::Front, 64);
        assert_ne!(moved.rgb, rest.rgb, "a smile changes the picture");
    }
}
