//! Face previews: colours the built-in groups (skin, eyes with irises, teeth,
//! tongue), frames the face from its rest pose, and renders posed positions.

use glam::{DVec2, DVec3, Vec3};

use crate::input::mesh::Mesh;
use crate::model::{FaceModel, Shape};
use crate::render::ortho::{occluded_colors, occlusion_pixels};
use crate::render::{draw, Camera, Eyeball, Image, Iris, Painted, RenderMesh, View};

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

/// hm08's distance between the eyes' centres over its head's height (61.5 of
/// 286 mm): the close-ups' scale on a rig that places no eyes.
const HM08_IOD_PER_HEIGHT: f64 = 0.215;
/// Half-width and half-height of the eye's close-up, in distances between the eyes
/// (on hm08 ±20 mm by ±10 mm: the lids, the brow's lower edge, the eye's corners).
const EYE_WINDOW: DVec2 = DVec2::new(0.33, 0.16);
/// Half-width and half-height of the mouth's close-up, in distances between the
/// eyes (on hm08 ±28 mm by ±17 mm: the lips, their corners, the chin's top).
const MOUTH_WINDOW: DVec2 = DVec2::new(0.46, 0.28);

/// The points a close-up about `centre` fits: the rest points `rest` within
/// `half` of it across and up, at the face's front (within half of `iod` of the
/// frontmost of them: not the back of the head), and the window's corners at
/// their mean depth, so a coarse mesh fills the same window as a fine one.
fn closeup_frame(rest: &[DVec3], centre: DVec3, half: DVec2, iod: f64) -> Vec<Vec3> {
    let window: Vec<DVec3> =
        rest.iter().filter(|p| (p.x - centre.x).abs() <= half.x && (p.y - centre.y).abs() <= half.y).copied().collect();
    let front = window.iter().map(|p| p.z).fold(f64::NEG_INFINITY, f64::max);
    let mut points: Vec<Vec3> = window.into_iter().filter(|p| p.z >= front - 0.5 * iod).map(|p| p.as_vec3()).collect();
    let depth = if points.is_empty() {
        centre.z
    } else {
        points.iter().map(|p| f64::from(p.z)).sum::<f64>() / points.len() as f64
    };
    for (sx, sy) in [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
        points.push(DVec3::new(centre.x + sx * half.x, centre.y + sy * half.y, depth).as_vec3());
    }
    points
}

/// The centre of the character's left (`side` 0) or right (1) eye: its eyeball's,
/// else that of the sphincter round it (`orbicularis_oculi_orbital`, centred on the
/// eye in the built-in rigs and carried by `facebake fit` onto heads without
/// eyeballs).
fn eye_centre(model: &FaceModel, side: usize) -> Option<DVec3> {
    let orbital = ["orbicularis_oculi_orbital_L", "orbicularis_oculi_orbital_R"][side];
    model.eyes[side].as_ref().map(|e| e.centre).or_else(|| sphincter_centre(model, orbital))
}

/// Where the lips meet: the jaw's seal centre, else the orbicularis oris' centre.
fn mouth_centre(model: &FaceModel) -> Option<DVec3> {
    model.jaw.as_ref().and_then(|j| j.seal).map(|s| s.centre).or_else(|| sphincter_centre(model, "orbicularis_oris"))
}

/// The centre of the sphincter instance `name`.
fn sphincter_centre(model: &FaceModel, name: &str) -> Option<DVec3> {
    model.muscles.iter().find(|m| m.name == name).and_then(|m| match &m.shape {
        Shape::Sphincter(s) => Some(s.centre),
        _ => None,
    })
}

/// What a camera frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Framing {
    /// The face, chin to upper forehead.
    Face,
    /// A close-up of the character's left eye and its lids.
    Eyes,
    /// A close-up of the mouth, lips and chin.
    Mouth,
}

/// A pose's vertices, normals, shaded albedo and eyeballs.
struct Posed {
    points: Vec<Vec3>,
    normals: Vec<Vec3>,
    colors: Vec<[f32; 3]>,
    irises: Vec<Iris>,
}

/// Renders one mesh in several poses with a fixed camera.
pub struct FacePreview<'a> {
    mesh: &'a Mesh,
    colors: Vec<[f32; 3]>,
    /// The vertices without ambient occlusion
    /// ([`crate::write::palette::unoccluded_vertices`]): the eyeballs, and the teeth,
    /// shaded as the baked file shades them (the crowns behind the canines and the
    /// inner faces darkened by its texture).
    unoccluded: Vec<bool>,
    /// The eyeballs, drawn with a round iris.
    eyeballs: Vec<Eyeball>,
    /// The teeth, painted per pixel.
    painted: Vec<Painted>,
    triangles: Vec<[u32; 3]>,
    /// Rest points each [`Framing`] fits, in the order Face, Eyes, Mouth.
    frames: [Vec<Vec3>; 3],
}

impl<'a> FacePreview<'a> {
    /// Prepares colours and framing from the rest pose of `mesh`, with `model` the
    /// rig resolved on it (the close-ups' centres).
    pub fn new(mesh: &'a Mesh, model: &FaceModel) -> FacePreview<'a> {
        let mut colors = crate::write::palette::vertex_albedo(mesh);
        for v in crate::write::palette::cavity_vertices(mesh) {
            colors[v as usize] = crate::write::palette::CAVITY;
        }
        let (lo, hi) = mesh.bounds(mesh.group("skin").map(|g| g.vertices.clone()));
        let h = hi.y - lo.y;
        // Close-ups from what any rig has: the character's left eye (on the image's
        // right in a front view) around its centre, the mouth around where the lips
        // meet, each a window sized by the distance between the eyes (a fitted
        // face-only mesh is shorter than a whole head); from the face's proportions
        // without them.
        let [left, right] = [0, 1].map(|i| eye_centre(model, i));
        let iod = match (left, right) {
            (Some(l), Some(r)) if l.distance(r) > 0.0 => l.distance(r),
            _ => HM08_IOD_PER_HEIGHT * h,
        };
        let eye = left.unwrap_or(DVec3::new(lo.x + 0.68 * (hi.x - lo.x), lo.y + 0.70 * h, hi.z));
        let mouth = mouth_centre(model).unwrap_or(DVec3::new(0.0, lo.y + 0.32 * h, hi.z));
        let frames = [
            face_frame(lo.as_vec3(), hi.as_vec3(), mesh.positions.iter().map(|p| p.as_vec3())),
            closeup_frame(&mesh.positions, eye, EYE_WINDOW * iod, iod),
            closeup_frame(&mesh.positions, mouth, MOUTH_WINDOW * iod, iod),
        ];
        let unoccluded = crate::write::palette::unoccluded_vertices(mesh);
        let (eyeballs, painted) = (Eyeball::of_mesh(mesh), Painted::of_mesh(mesh));
        FacePreview { mesh, colors, unoccluded, eyeballs, painted, triangles: mesh.triangles(), frames }
    }

    /// Renders `positions` from `view` into a `size` × `size` image. With `heat`,
    /// skin is tinted by each vertex's distance from its rest position relative to
    /// the largest one.
    pub fn render(&self, positions: &[DVec3], view: View, size: u32, heat: bool) -> Image {
        self.render_framed(positions, view, Framing::Face, size, size, heat)
    }

    /// Renders `positions` from `view`, framing `framing` in a `width` × `height` image.
    pub fn render_framed(
        &self,
        positions: &[DVec3],
        view: View,
        framing: Framing,
        width: u32,
        height: u32,
        heat: bool,
    ) -> Image {
        self.shoot(&self.posed(positions, heat, width.max(height)), view, framing, width, height)
    }

    /// `positions` ready to draw from any view: normals, and colours (the heat tint
    /// with `heat`) darkened by ambient occlusion but on the eyes and teeth.
    fn posed(&self, positions: &[DVec3], heat: bool, size: u32) -> Posed {
        let normals: Vec<Vec3> = self.mesh.vertex_normals(positions).iter().map(|n| n.as_vec3()).collect();
        let points: Vec<Vec3> = positions.iter().map(|p| p.as_vec3()).collect();
        let albedo = if heat { self.heat_colors(positions) } else { self.colors.clone() };
        let colors =
            occluded_colors(&points, &normals, &self.triangles, &albedo, &self.unoccluded, occlusion_pixels(size));
        let irises = if heat { Vec::new() } else { self.eyeballs.iter().filter_map(|e| e.posed(&points)).collect() };
        Posed { points, normals, colors, irises }
    }

    fn shoot(&self, posed: &Posed, view: View, framing: Framing, width: u32, height: u32) -> Image {
        let mesh = RenderMesh {
            positions: &posed.points,
            normals: &posed.normals,
            colors: &posed.colors,
            triangles: &self.triangles,
            irises: &posed.irises,
            painted: &self.painted,
        };
        let camera = Camera::framing_points(view, &self.frames[framing as usize], width, height);
        let mut image = Image::new(width, height, BACKGROUND);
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
        self.strip(positions, &[(View::Front, Framing::Face), (View::ThreeQuarter, Framing::Face)], size, size, heat)
    }

    /// Close-ups side by side: the left eye front and three-quarter, then the mouth
    /// front and three-quarter, each `width` × `height`.
    pub fn closeups(&self, positions: &[DVec3], width: u32, height: u32, heat: bool) -> Image {
        let shots = [
            (View::Front, Framing::Eyes),
            (View::ThreeQuarter, Framing::Eyes),
            (View::Front, Framing::Mouth),
            (View::ThreeQuarter, Framing::Mouth),
        ];
        self.strip(positions, &shots, width, height, heat)
    }

    fn strip(&self, positions: &[DVec3], shots: &[(View, Framing)], width: u32, height: u32, heat: bool) -> Image {
        let posed = self.posed(positions, heat, width.max(height));
        let mut all = Image::new(width * shots.len() as u32, height, BACKGROUND);
        for (i, &(view, framing)) in shots.iter().enumerate() {
            all.blit(&self.shoot(&posed, view, framing, width, height), i as u32 * width, 0);
        }
        all
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::Inputs;
    use crate::model::pose::PoseBuilder;

    #[test]
    fn the_teeth_are_shaded_as_the_baked_file_shades_them() {
        // In an open smile the back teeth sit deep in the mouth, where ambient
        // occlusion darkens the lining; the teeth keep the baked file's colour (white
        // on painted teeth: their texture is their colour and shade, as in an engine).
        let l = Inputs::default().load().unwrap();
        let preview = FacePreview::new(&l.mesh, &l.model);
        let pose = PoseBuilder::new(&l.model, &l.facs).expression("happiness", 1.0).unwrap().build();
        let posed = preview.posed(&l.model.positions(&pose), false, 256);
        let baked = crate::write::palette::vertex_albedo(&l.mesh);
        let teeth: Vec<usize> = l
            .mesh
            .groups
            .iter()
            .filter(|g| g.name.starts_with("teeth"))
            .flat_map(|g| g.vertices.start as usize..g.vertices.end as usize)
            .collect();
        assert!(teeth.len() > 100);
        for &v in &teeth {
            assert_eq!(posed.colors[v], baked[v], "tooth vertex {v}");
        }
        assert!(teeth.iter().all(|&v| baked[v] == [1.0; 3]), "the texture carries the teeth's shade");
        let lining = crate::inspect::mouth::lining(&l.mesh);
        let darkened = lining.iter().filter(|&&v| posed.colors[v as usize][0] < preview.colors[v as usize][0]).count();
        assert!(darkened > 0, "the mouth's lining is occluded");
    }

    #[test]
    fn an_eyeball_follows_the_gaze() {
        // At rest each eye looks along +Z from its centre with hm08's 15 mm radius;
        // turned 20° (eye_yaw, towards the character's left), its axis turns 20°
        // about +Y and its centre stays.
        let l = Inputs::default().load().unwrap();
        let preview = FacePreview::new(&l.mesh, &l.model);
        assert_eq!(preview.eyeballs.len(), 2);
        let points = |p: &[DVec3]| p.iter().map(|p| p.as_vec3()).collect::<Vec<_>>();
        let rest: Vec<Iris> = preview.eyeballs.iter().map(|e| e.posed(&points(&l.model.rest)).unwrap()).collect();
        let pose = PoseBuilder::new(&l.model, &l.facs).muscle("eye_yaw", 20.0).unwrap().build();
        let posed = l.model.positions(&pose);
        for (eye, at_rest) in preview.eyeballs.iter().zip(&rest) {
            assert!(at_rest.axis.z > 0.999, "{}", at_rest.axis);
            assert!((at_rest.radius * l.mesh.unit_m as f32 - 0.01495).abs() < 2e-4, "{}", at_rest.radius);
            let turned = eye.posed(&points(&posed)).unwrap();
            let angle = turned.axis.angle_between(at_rest.axis).to_degrees();
            assert!((angle - 20.0).abs() < 0.5 && turned.axis.x > 0.0, "{angle}° {}", turned.axis);
            assert!((turned.centre - at_rest.centre).length() < 1e-3 * at_rest.radius);
        }
        // No vertex in front (the eyeball flattened onto a plane facing +X), or
        // vertices past the mesh: no eyeball.
        let eye = l.mesh.group("eye_L").unwrap().vertices.clone();
        let mut flat = points(&l.model.rest);
        flat.iter_mut().for_each(|p| p.z = 0.0);
        assert!(Eyeball::at_rest(eye.clone(), &flat).is_none());
        assert!(Eyeball::at_rest(eye.start..flat.len() as u32 + 1, &flat).is_none());
    }

    #[test]
    fn a_fitted_rig_frames_the_close_ups_as_the_built_in_rig_does() {
        // The built-in head read as a plain OBJ (no hm08 table, no joints) and
        // rigged by `facebake fit` from its own landmarks; then without its eyeballs
        // and its lips' seal, as a face-only head's fitted rig presents itself (the
        // centres then from the sphincters round the eye and the mouth). Each
        // close-up frames the built-in rig's region, front and three-quarter: the
        // view-space window within 1 mm at its centre and 5 % in size.
        use crate::fit::landmarks::{LandmarkFile, Point, SET};
        use crate::input::rig::{resolve, RigFile};
        let facs = crate::input::facs::Facs::builtin();
        let head = Mesh::builtin_head();
        let builtin = resolve(&RigFile::builtin(), "built-in", &head, &facs).unwrap();
        let ids = head.hm08_index.clone().unwrap();
        let points = SET
            .iter()
            .map(|l| (l.name.to_string(), Point::Vertex(ids.iter().position(|&i| i == l.hm08).unwrap() as u32)))
            .collect();
        let landmarks = LandmarkFile { format: "facebake-landmarks-1".into(), points, parts: Default::default() };
        let mut plain = Mesh::from_obj_text(crate::input::mesh::BUILTIN_OBJ, "head.obj", 0.1).unwrap();
        assert!(plain.hm08_index.is_none() && plain.joints.is_empty());
        let fit = crate::fit::fit(&plain, &landmarks, "landmarks", &facs).unwrap();
        let file = RigFile::from_toml(&fit.rig, "fitted").unwrap();
        file.name_groups(&mut plain, "fitted").unwrap();
        let fitted = resolve(&file, "fitted", &plain, &facs).unwrap();
        let mut bare = fitted.clone();
        bare.eyes = [None, None];
        bare.jaw.iter_mut().for_each(|j| j.seal = None);
        let window = |preview: &FacePreview, framing: Framing, view: View| {
            let rot = view.world_to_view();
            let projected = preview.frames[framing as usize].iter().map(|p| (rot * *p).truncate());
            let (lo, hi) =
                projected.fold((glam::Vec2::INFINITY, glam::Vec2::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
            ((lo + hi) / 2.0, hi - lo)
        };
        let reference = FacePreview::new(&head, &builtin);
        let mm = (1e-3 / head.unit_m) as f32;
        for (name, model) in [("fitted", &fitted), ("fitted, no eyeballs or seal", &bare)] {
            let preview = FacePreview::new(&plain, model);
            for framing in [Framing::Eyes, Framing::Mouth] {
                for view in [View::Front, View::ThreeQuarter] {
                    let (c0, e0) = window(&reference, framing, view);
                    let (c, e) = window(&preview, framing, view);
                    assert!(c.distance(c0) <= mm, "{name} {framing:?} {view:?}: centre {c} vs {c0}");
                    assert!((e - e0).abs().max_element() <= 0.05 * e0.min_element(), "{name} {framing:?}: {e} vs {e0}");
                }
            }
        }
        // The eye's window holds the left eye's centre, the mouth's the lips' meeting.
        let (c, e) = window(&reference, Framing::Eyes, View::Front);
        let eye = builtin.eyes[0].as_ref().unwrap().centre.as_vec3();
        assert!((eye.truncate() - c).abs().cmple(e / 4.0).all(), "{eye} in {c} ± {e}");
        let (c, _) = window(&reference, Framing::Mouth, View::Front);
        let lips = (head.positions[ids.iter().position(|&i| i == 523).unwrap()]
            + head.positions[ids.iter().position(|&i| i == 474).unwrap()])
            / 2.0;
        assert!(lips.as_vec3().truncate().distance(c) <= 5.0 * mm, "{lips} vs {c}");
    }
}
