//! Colours of a face's parts, shared by the writers (glTF materials and the eyes'
//! texture) and the PNG previews. Linear RGB albedo.

use glam::{DVec3, Vec3};

use crate::input::mesh::Mesh;

/// An albedo as a function of texture coordinates.
pub type Albedo = fn([f32; 2]) -> Vec3;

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

/// The mouth's lining, in the previews: a dark red, darker than the tongue, so that
/// the inside of an open mouth reads as a cavity behind the teeth.
pub const CAVITY: [f32; 3] = [0.16, 0.045, 0.045];
/// The factor that turns the skin's base colour into [`CAVITY`] (the baked file's
/// `COLOR_0` on the mouth's lining).
pub fn cavity_tint() -> [f32; 3] {
    let skin = Part::Skin.albedo();
    [0, 1, 2].map(|k| (CAVITY[k] / skin[k]).min(1.0))
}

/// Pixels per side of the views of the mouth that tell its lining from the outer
/// skin ([`cavity_vertices`]): across the lining only, fine enough for the fan of
/// small triangles at the lips' corners.
const CAVITY_VIEW_PIXELS: usize = 1024;
/// A skin triangle is outer skin when a view it faces sees at least this share of
/// its projected area.
const OUTER_SHARE: f64 = 0.5;

/// The skin vertices painted as the mouth's dark inside ([`CAVITY`]): the mouth's
/// lining ([`crate::inspect::mouth::lining`]: skin hidden at rest in views of the
/// whole head) less every vertex of a skin triangle that one of 26 views of the
/// mouth alone (orthographic, [`CAVITY_VIEW_PIXELS`] across the lining, every part
/// an occluder) sees from its outer side, at least [`OUTER_SHARE`] of it. The whole
/// head's views miss the small triangles round the lips' corners, whose vertices
/// would otherwise carry the cavity's colour onto the skin there; the lining seen
/// only through the lips' slit stays dark.
pub fn cavity_vertices(mesh: &Mesh) -> Vec<u32> {
    use crate::render::ortho::{cube_directions, OrthoView};
    use rayon::prelude::*;
    let lining = crate::inspect::mouth::lining(mesh);
    let p = &mesh.positions;
    let mut in_lining = vec![false; p.len()];
    lining.iter().for_each(|&v| in_lining[v as usize] = true);
    let centre = lining.iter().map(|&v| p[v as usize]).sum::<DVec3>() / lining.len().max(1) as f64;
    let radius = lining.iter().map(|&v| p[v as usize].distance(centre)).fold(0.0, f64::max);
    if !(radius > 0.0 && radius.is_finite()) {
        return lining;
    }
    let skin = mesh.group("skin").map(|g| g.vertices.clone());
    let on_lining =
        |t: &[u32; 3]| skin.as_ref().is_none_or(|s| s.contains(&t[0])) && t.iter().any(|&v| in_lining[v as usize]);
    // The lining's skin triangles first (ids below `near`), then every other one.
    let all = mesh.triangles();
    let mut tris: Vec<[u32; 3]> = all.iter().copied().filter(on_lining).collect();
    let near = tris.len();
    tris.extend(all.iter().copied().filter(|t| !on_lining(t)));
    // Which way the skin winds outwards: the sign of the volume it encloses.
    let volume: f64 = all
        .iter()
        .filter(|t| skin.as_ref().is_none_or(|s| s.contains(&t[0])))
        .map(|t| {
            let [a, b, c] = t.map(|i| p[i as usize] - centre);
            a.dot(b.cross(c))
        })
        .sum();
    let outward = if volume < 0.0 { -1.0 } else { 1.0 };
    let outer: Vec<bool> = cube_directions()
        .par_iter()
        .map(|&dir| {
            let view = OrthoView::new(dir, centre, radius, CAVITY_VIEW_PIXELS);
            let px = view.pixel_size();
            // Projected areas in pixels, positive when the outer side faces the view.
            let areas: Vec<f64> = tris[..near]
                .iter()
                .map(|t| {
                    let [a, b, c] = t.map(|v| p[v as usize]);
                    0.5 * outward * (b - a).cross(c - a).dot(dir) / (px * px)
                })
                .collect();
            let facing: Vec<bool> = areas.iter().map(|&a| a > 0.0).collect();
            let count = view.owned_pixels(p, &tris, &facing);
            areas
                .iter()
                .zip(count)
                .map(|(&area, count)| area > 0.0 && count as f64 >= OUTER_SHARE * area)
                .collect::<Vec<bool>>()
        })
        .reduce(|| vec![false; near], |a, b| a.iter().zip(&b).map(|(x, y)| *x || *y).collect());
    let mut seen = vec![false; p.len()];
    for (t, _) in tris.iter().zip(&outer).filter(|(_, o)| **o) {
        t.iter().for_each(|&v| seen[v as usize] = true);
    }
    lining.into_iter().filter(|&v| !seen[v as usize]).collect()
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

    /// Base colour when not painted by its texture ([`Part::texture`]; a painted
    /// part's base colour is white). Eyes are always painted.
    pub fn albedo(self) -> [f32; 3] {
        match self {
            Part::Skin => [0.70, 0.42, 0.31],
            Part::Eye => [1.0, 1.0, 1.0],
            Part::Teeth => [0.86, 0.82, 0.70],
            Part::Tongue => [0.58, 0.24, 0.23],
        }
    }

    /// The texture a painted part carries: its albedo as a function of the texture
    /// coordinates of [`painted_uvs`], and the texture's width and height.
    pub fn texture(self) -> Option<(Albedo, u32, u32)> {
        match self {
            // The iris 48 texels in radius; a tooth 17–41 texels wide.
            Part::Eye => Some((eye_albedo_at, 256, 256)),
            // 128 rows for the outer faces ([`EDGE_V`]), 32 for the inner ones.
            Part::Teeth => Some((teeth_albedo, 512, 160)),
            _ => None,
        }
    }

    /// PBR roughness.
    pub fn roughness(self) -> f32 {
        match self {
            Part::Skin => 0.6,
            Part::Eye => 0.2,
            Part::Teeth => 0.4,
            Part::Tongue => 0.35,
        }
    }
}

/// Every vertex's albedo: its part's colour, white on painted teeth (their texture
/// carries their colour and shade, as a painted part's base colour is white), and
/// on eyes the iris where the eyeball faces +Z (more than [`IRIS_COS`] of its
/// radius direction), sclera elsewhere.
pub fn vertex_albedo(mesh: &Mesh) -> Vec<[f32; 3]> {
    let mut colors = vec![Part::Skin.albedo(); mesh.positions.len()];
    for (g, uv) in mesh.groups.iter().zip(painted_groups(mesh)) {
        let range = g.vertices.start as usize..g.vertices.end as usize;
        let colored = &mut colors[range.clone()];
        match Part::of_group(&g.name) {
            Part::Eye => {
                for (c, d) in colored.iter_mut().zip(eye_directions(&mesh.positions[range])) {
                    *c = if in_rest_iris(d.z) { IRIS } else { SCLERA };
                }
            }
            Part::Teeth if uv.is_some() => colored.fill([1.0; 3]),
            p => colored.fill(p.albedo()),
        }
    }
    colors
}

/// Albedo of the eyeball's surface at `angle` (radians) from the eye's axis: pupil,
/// iris (light round the pupil, dark at the limbus) or sclera, with soft edges.
/// The previews draw it per pixel and the glTF eyes carry it as a texture
/// ([`eye_albedo_at`]), so both show the same round iris.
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
/// facet point's projection, so the iris of [`eye_albedo_at`] stays a circle on any
/// tessellation.
pub fn eye_uv(dir: DVec3) -> [f32; 2] {
    [(0.5 + 0.5 * dir.x) as f32, (0.5 - 0.5 * dir.y) as f32]
}

/// The eyes' albedo at texture coordinates `uv`: [`eye_albedo`] at the angle from
/// the axis of the front-hemisphere point that [`eye_uv`] projects there (sclera
/// outside the disc).
pub fn eye_albedo_at([u, v]: [f32; 2]) -> Vec3 {
    let (x, y) = (2.0 * u - 1.0, 1.0 - 2.0 * v);
    let r = (x * x + y * y).sqrt();
    if r < 1.0 {
        eye_albedo(r.asin())
    } else {
        Vec3::from(SCLERA)
    }
}

/// A `width` × `height` linear RGB texture of `albedo` (a function of the texture
/// coordinates), sampled at the texel centres, row 0 at `v` = 0.
pub fn texture(width: u32, height: u32, albedo: impl Fn([f32; 2]) -> Vec3) -> Vec<Vec3> {
    let at = |i: u32, n: u32| (i as f32 + 0.5) / n as f32;
    (0..height).flat_map(|row| (0..width).map(move |col| [at(col, width), at(row, height)])).map(albedo).collect()
}

/// Edges of the teeth in degrees about the arch's centre from the mid-plane
/// outwards: central and lateral incisor, canine, two premolars, three molars (on
/// hm08's arches, 26 mm from the centre at the front, the central incisors are
/// 6.8 mm wide; one layout serves both arches).
const TOOTH_EDGES_DEG: [f32; 9] = [0.0, 15.0, 27.0, 40.0, 53.0, 66.0, 88.0, 112.0, 141.0];
/// Enamel, at the middle of a tooth's crown.
const ENAMEL: [f32; 3] = [0.88, 0.85, 0.76];
/// The back teeth's enamel (premolars and molars are more chromatic than the
/// incisors: in the buccal corridor's shade a grey enamel reads as a grey band).
const BACK_ENAMEL: [f32; 3] = [0.86, 0.78, 0.62];
/// Enamel by the gum (the cervical third is yellower).
const CERVICAL: [f32; 3] = [0.76, 0.68, 0.53];
/// The translucent biting edge.
const INCISAL: [f32; 3] = [0.70, 0.70, 0.68];
/// Shadow between neighbouring teeth.
const EMBRASURE: [f32; 3] = [0.42, 0.33, 0.28];
/// The gum.
const GUM: [f32; 3] = [0.50, 0.20, 0.19];
/// The crowns' shade behind the canines, in the cheeks' shadow (the buccal
/// corridor of a smile): full from the mid-plane to the canine's middle, falling to
/// this share by the first molar's.
const BUCCAL_SHADE: f32 = 0.4;

/// The texture's `v` of the biting edge: from 0 (the gum) to here the crowns'
/// outer (labial and buccal) faces, from here to 1 their inner (lingual) faces,
/// from the edge down to the gum behind it. hm08's arches are slabs whose rim
/// vertices are shared by both faces, so a colour per vertex cannot tell them
/// apart; their own rows of the texture can.
pub const EDGE_V: f32 = 0.8;
/// The inner faces' colour deep in the mouth, as a share of [`CAVITY`]: the
/// incisors' enamel there is this share of the cavity's colour (the crown's albedo
/// times `LINGUAL_SHADE` × [`CAVITY`] / [`ENAMEL`]; the back teeth's darker by
/// their [`BUCCAL_SHADE`]). They face the tongue and the cavity, lit by what its
/// lining reflects, which neither the previews' occlusion (the lips close over
/// them at rest, so the teeth are left out of it) nor an engine's lights darken;
/// on hm08's slabs they are ramps 10–14 mm wide (a crown's edge is 1–2 mm thick),
/// so lit like the incisors' front they read as a grey block through an open
/// mouth's far side. The shade starts at the edge: the edge's light is the outer
/// faces' top rows, and a lit band on the inner side, however narrow, shows as a
/// bright line where a far arch's edge is seen end-on (three-quarter views).
const LINGUAL_SHADE: f32 = 0.5;

/// A dental arch at rest, for its texture coordinates: `u` = 0.5 + the angle about
/// the arch's centre (the mean of its points in the horizontal plane) from the
/// mid-plane's forward direction over 360°, `v` by the crown's height `h` from 0 at
/// the gum to 1 at the biting edge, measured from the arch's centre line (its
/// height fitted as a line in the angle's magnitude: the molars sit higher than the
/// incisors on hm08): [`EDGE_V`] × `h` on the outer faces, from [`EDGE_V`] at the
/// edge to 1 at the gum on the inner ones ([`Side`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arch {
    centre: (f64, f64),
    /// Centre line: height = `line.0` + `line.1` × |angle|.
    line: (f64, f64),
    /// Half the band's height about the centre line.
    half: f64,
    /// Gum above the biting edge (the upper arch) or below.
    upper: bool,
}

impl Arch {
    /// The arch through `points` (at least three, spread in height); `upper` for
    /// the upper teeth.
    pub fn fit(points: &[DVec3], upper: bool) -> Option<Arch> {
        let n = points.len() as f64;
        let centre = (points.iter().map(|p| p.x).sum::<f64>() / n, points.iter().map(|p| p.z).sum::<f64>() / n);
        let angle = |p: &DVec3| (p.x - centre.0).atan2(p.z - centre.1).abs();
        let (ma, my) = (points.iter().map(angle).sum::<f64>() / n, points.iter().map(|p| p.y).sum::<f64>() / n);
        let sxx: f64 = points.iter().map(|p| (angle(p) - ma).powi(2)).sum();
        let sxy: f64 = points.iter().map(|p| (angle(p) - ma) * (p.y - my)).sum();
        let slope = if sxx > 1e-12 { sxy / sxx } else { 0.0 };
        let line = (my - slope * ma, slope);
        let half = points.iter().map(|p| (p.y - line.0 - line.1 * angle(p)).abs()).fold(0.0, f64::max);
        // A band a millionth of the arch's radius high is flat (rounding, not height).
        let radius = points.iter().map(|p| (p.x - centre.0).hypot(p.z - centre.1)).fold(0.0, f64::max);
        (points.len() >= 3 && half > 1e-6 * radius && half.is_finite()).then_some(Arch { centre, line, half, upper })
    }

    /// The texture coordinates of point `p` of the arch at rest, on side `side`.
    pub fn uv(&self, p: DVec3, side: Side) -> [f32; 2] {
        let angle = (p.x - self.centre.0).atan2(p.z - self.centre.1);
        let above = (p.y - self.line.0 - self.line.1 * angle.abs()) / (2.0 * self.half);
        let h = (if self.upper { 0.5 - above } else { 0.5 + above }).clamp(0.0, 1.0) as f32;
        let v = match side {
            Side::Outer => EDGE_V * h,
            // Where the outer faces meet the inner ones on the biting half.
            Side::Edge if h >= 0.5 => EDGE_V,
            Side::Edge => EDGE_V * h,
            Side::Inner => EDGE_V + (1.0 - EDGE_V) * (1.0 - h),
        };
        [(0.5 + angle.to_degrees() / 360.0) as f32, v]
    }

    /// Per point of the arch at rest `rest` with `triangles` (indices into `rest`;
    /// any out of range are left out), its [`Side`]: a triangle faces in when its
    /// normal (by its winding) points, horizontally, towards the arch's centre.
    pub fn sides(&self, rest: &[DVec3], triangles: &[[u32; 3]]) -> Vec<Side> {
        // Per point: round it, triangles facing out and facing in.
        let mut count = vec![(0u32, 0u32); rest.len()];
        for t in triangles {
            let at = |k: usize| rest.get(t[k] as usize).copied();
            let (Some(a), Some(b), Some(c)) = (at(0), at(1), at(2)) else { continue };
            let normal = (b - a).cross(c - a);
            let mid = (a + b + c) / 3.0;
            let facing = (mid.x - self.centre.0) * normal.x + (mid.z - self.centre.1) * normal.z;
            if !(facing.is_finite() && facing != 0.0) {
                continue;
            }
            for &i in t {
                let k = &mut count[i as usize];
                if facing > 0.0 {
                    k.0 += 1;
                } else {
                    k.1 += 1;
                }
            }
        }
        count
            .into_iter()
            .map(|(out, inward)| match (out, inward) {
                (0, 1..) => Side::Inner,
                (1.., 1..) => Side::Edge,
                _ => Side::Outer,
            })
            .collect()
    }
}

/// Which of a dental arch's faces a point lies on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// Every face round it looks out of the arch (labial, buccal), or none is known.
    Outer,
    /// Faces round it look out and in: where the outer and inner faces meet.
    Edge,
    /// Every face round it looks into the arch (lingual, palatal).
    Inner,
}

/// The teeth's albedo at texture coordinates `uv` ([`Arch::uv`]): on the outer
/// faces ([`EDGE_V`] and below) the [`crown`] at its height; on the inner faces,
/// from the edge on, the crown at the same depth below the edge in the cavity's
/// shade ([`lingual_tint`]).
pub fn teeth_albedo([u, v]: [f32; 2]) -> Vec3 {
    if v <= EDGE_V {
        return crown(u, v / EDGE_V);
    }
    let depth = (v - EDGE_V) / (1.0 - EDGE_V);
    crown(u, 1.0 - depth) * lingual_tint()
}

/// The factor that turns the incisors' [`ENAMEL`] into [`LINGUAL_SHADE`] of
/// [`CAVITY`]: the inner faces' tint deep in the mouth.
fn lingual_tint() -> Vec3 {
    LINGUAL_SHADE * Vec3::from(CAVITY) / Vec3::from(ENAMEL)
}

/// A crown's albedo at `u` of the teeth's texture and height `v` (0 at the gum, 1
/// at the biting edge): per tooth (central and lateral incisor, canine, two
/// premolars, three molars) a crown, yellower by the gum; on the incisors (fading over the canine)
/// translucent at the biting edge, with a shadow between neighbours that widens
/// towards the edge (rounded corners), the back teeth enamel up to their biting
/// surface; and the gum's scalloped line, lower between the teeth; the crowns
/// behind the canines darken towards the molars ([`BUCCAL_SHADE`]: the lit
/// previews and engines have no cheek to shade them, so at the corners of an open
/// mouth the back teeth would shine as brightly as the incisors).
fn crown(u: f32, v: f32) -> Vec3 {
    let deg = ((u - 0.5) * 360.0).abs();
    let Some(k) = TOOTH_EDGES_DEG.windows(2).position(|e| deg < e[1]) else {
        return Vec3::from(GUM);
    };
    let (a, b) = (TOOTH_EDGES_DEG[k], TOOTH_EDGES_DEG[k + 1]);
    // 0 at the tooth's edges, 1 in its middle.
    let across = 1.0 - (2.0 * (deg - a) / (b - a) - 1.0).abs();
    let gum_line = 0.14 + 0.12 * (1.0 - across).powi(2);
    if v < gum_line {
        return Vec3::from(GUM);
    }
    // The translucent edge and the rounded corners are the front teeth's: the
    // incisors fully, fading over the canine. Behind it the top of the band is the
    // premolars' and molars' biting surface: enamel, yellower than the incisors'
    // (thicker, less translucent: [`BACK_ENAMEL`]).
    let front = 1.0 - smooth(TOOTH_EDGES_DEG[2], TOOTH_EDGES_DEG[3], deg);
    let enamel = Vec3::from(BACK_ENAMEL).lerp(Vec3::from(ENAMEL), front);
    let crown = Vec3::from(CERVICAL).lerp(enamel, smooth(gum_line, gum_line + 0.3, v));
    let crown = crown.lerp(Vec3::from(INCISAL), front * smooth(0.94, 1.0, v));
    // The shadow between teeth: a narrow line, widening over the last tenth.
    let gap = 0.045 + 0.25 * front * smooth(0.9, 1.0, v).powi(2);
    let shade = 1.0 - (1.0 - BUCCAL_SHADE) * smooth(33.5, 77.0, deg);
    shade * crown.lerp(Vec3::from(EMBRASURE), 1.0 - smooth(0.0, gap, across))
}

/// The texture coordinates of a painted part's vertices from their rest positions
/// `rest` and its `triangles` (indices into `rest`) (group `group`: `eye_*` by
/// [`eye_uv`] about the eyeball's centre, the mean of `rest`; `teeth*` by the
/// [`Arch`] through them, the lower one when the name says `lower` in any case,
/// else the upper, on the [`Side`] its triangles give each), or `None` for other
/// parts and for points that fit no arch.
pub fn painted_uvs(group: &str, rest: &[DVec3], triangles: &[[u32; 3]]) -> Option<Vec<[f32; 2]>> {
    match Part::of_group(group) {
        Part::Eye => Some(eye_directions(rest).into_iter().map(eye_uv).collect()),
        Part::Teeth => {
            let arch = Arch::fit(rest, !group.to_ascii_lowercase().contains("lower"))?;
            Some(rest.iter().zip(arch.sides(rest, triangles)).map(|(p, side)| arch.uv(*p, side)).collect())
        }
        _ => None,
    }
}

/// Per group of `mesh`, in order, the texture coordinates of its vertices
/// ([`painted_uvs`] of its rest positions) where its part is painted: a part is
/// painted only when every one of its groups gets coordinates and its faces use
/// only its own vertices, since its groups share its material.
pub fn painted_groups(mesh: &Mesh) -> Vec<Option<Vec<[f32; 2]>>> {
    let own_faces = |g: &crate::input::mesh::Group| {
        (g.faces.start as usize..g.faces.end as usize).all(|f| {
            let corners = mesh.face_start.get(f).zip(mesh.face_start.get(f + 1));
            corners.is_some_and(|(&a, &b)| {
                (a..b).all(|c| mesh.corner_vertex.get(c as usize).is_some_and(|v| g.vertices.contains(v)))
            })
        })
    };
    let uvs: Vec<Option<Vec<[f32; 2]>>> = mesh
        .groups
        .iter()
        .map(|g| {
            let rest = mesh.positions.get(g.vertices.start as usize..g.vertices.end as usize)?;
            if !own_faces(g) {
                return None;
            }
            // The group's triangles (fans of its faces), by index into `rest`.
            let triangles: Vec<[u32; 3]> = (g.faces.start as usize..g.faces.end as usize)
                .flat_map(|f| {
                    let c = mesh.face(f);
                    (1..c.len().saturating_sub(1)).map(move |i| [c[0], c[i], c[i + 1]].map(|v| v - g.vertices.start))
                })
                .collect();
            painted_uvs(&g.name, rest, &triangles)
        })
        .collect();
    let part = |g: &crate::input::mesh::Group| Part::of_group(&g.name);
    let unpainted: Vec<Part> = mesh
        .groups
        .iter()
        .zip(&uvs)
        .filter(|(g, uv)| part(g).texture().is_some() && uv.is_none())
        .map(|(g, _)| part(g))
        .collect();
    mesh.groups.iter().zip(uvs).map(|(g, uv)| uv.filter(|_| !unpainted.contains(&part(g)))).collect()
}

/// The unit direction of each point of an eyeball at rest `rest` from its centre
/// (their mean); zero for a point at the centre.
pub fn eye_directions(rest: &[DVec3]) -> Vec<DVec3> {
    let centre = rest.iter().sum::<DVec3>() / rest.len().max(1) as f64;
    rest.iter().map(|p| (*p - centre).normalize_or_zero()).collect()
}

/// Whether a point of an eyeball at rest, in the unit direction whose forward (+Z)
/// component is `z` from its centre, lies in the iris's cap by vertex
/// ([`IRIS_COS`]).
pub fn in_rest_iris(z: f64) -> bool {
    z > f64::from(IRIS_COS)
}

/// Per vertex of `mesh`, whether it is an eyeball's (`eye_L`, `eye_R`) or a
/// tooth's: the previews leave them out of ambient occlusion, as engines shade the
/// eyes with their own materials and the teeth by what the baked file carries (their
/// texture, [`teeth_albedo`], which shades their inner faces).
pub fn unoccluded_vertices(mesh: &Mesh) -> Vec<bool> {
    let mut out = vec![false; mesh.positions.len()];
    for g in mesh.groups.iter().filter(|g| matches!(Part::of_group(&g.name), Part::Eye | Part::Teeth)) {
        out[g.vertices.start as usize..g.vertices.end as usize].fill(true);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_eye_texture_is_the_albedo_of_the_projected_eyeball() {
        let size = 64;
        let tex = texture(size, size, eye_albedo_at);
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

    /// A lower arch like hm08's, all round a circle about (1, 5): 24 cross-sections
    /// of four points (outer face's bottom at radius 2, height 0; its top at 2,
    /// 0.5; the biting edge at 1.9, 1; the inner face's bottom at 1.4, 0.4), and
    /// three strips of quads between them wound outwards (a quad's normal by its
    /// winding points out of the slab), as triangle fans.
    fn slab() -> (Vec<DVec3>, Vec<[u32; 3]>) {
        let ring = [(2.0, 0.0), (2.0, 0.5), (1.9, 1.0), (1.4, 0.4)];
        let rest: Vec<DVec3> = (0..24)
            .flat_map(|i| {
                let a = f64::from(i) * std::f64::consts::TAU / 24.0;
                ring.map(|(r, y)| DVec3::new(1.0 + r * a.sin(), y, 5.0 + r * a.cos()))
            })
            .collect();
        let at = |i: u32, k: u32| (i % 24) * 4 + k;
        let triangles = (0..24u32)
            .flat_map(|i| {
                (0..3).flat_map(move |k| {
                    let q = [at(i, k), at(i + 1, k), at(i + 1, k + 1), at(i, k + 1)];
                    [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]
                })
            })
            .collect();
        (rest, triangles)
    }

    #[test]
    fn an_arch_tells_its_inner_faces_from_its_outer_ones() {
        let (rest, triangles) = slab();
        let arch = Arch::fit(&rest, false).unwrap();
        let sides = arch.sides(&rest, &triangles);
        let expect = [Side::Outer, Side::Outer, Side::Edge, Side::Inner];
        assert!(sides.iter().enumerate().all(|(v, s)| *s == expect[v % 4]), "{sides:?}");
        // Wound the other way, the outer faces look in and the inner ones out.
        let flipped: Vec<[u32; 3]> = triangles.iter().map(|&[a, b, c]| [a, c, b]).collect();
        let expect = [Side::Inner, Side::Inner, Side::Edge, Side::Outer];
        assert!(arch.sides(&rest, &flipped).iter().enumerate().all(|(v, s)| *s == expect[v % 4]));
        // Indices past the points are left out; with no triangles every point is outer.
        assert_eq!(arch.sides(&rest, &[[0, 1, 999]]), vec![Side::Outer; rest.len()]);
        // The band: centre line at the mean height 0.475, half its height 0.525 (the
        // edge's distance from it), so the crown's height is h = 0.5 + (y − 0.475) /
        // 1.05: 1 / 21 at the outer face's bottom (y = 0), 11 / 21 at its top (0.5),
        // 3 / 7 at the inner face's bottom (0.4). The outer face from the gum to
        // EDGE_V × h, the edge at EDGE_V, the inner face's bottom at EDGE_V + (1 −
        // EDGE_V) × (1 − 3 / 7).
        let want = [EDGE_V / 21.0, EDGE_V * 11.0 / 21.0, EDGE_V, EDGE_V + (1.0 - EDGE_V) * 4.0 / 7.0];
        for (v, (p, s)) in rest.iter().zip(&sides).enumerate() {
            let [_, tv] = arch.uv(*p, *s);
            assert!((tv - want[v % 4]).abs() < 1e-5, "point {v}: v {tv}, not {}", want[v % 4]);
        }
    }

    #[test]
    fn the_inner_faces_are_the_crowns_in_the_cavitys_shade() {
        for deg in [3.0f32, 7.5, 20.0, 33.0, 60.0, 100.0, 130.0] {
            let u = 0.5 + deg / 360.0;
            // The outer faces: the crown from the gum to the edge.
            for h in [0.0, 0.3, 0.6, 0.95, 1.0] {
                assert_eq!(teeth_albedo([u, EDGE_V * h]), crown(u, h), "{deg}° h {h}");
            }
            // From just past the edge, the crown at that depth in the shade: the
            // first inner row under a tenth of the edge's colour in each channel.
            let past = teeth_albedo([u, EDGE_V + 1e-4]);
            assert!(past.cmplt(crown(u, 1.0) / 10.0).all(), "{deg}°: {past} against {}", crown(u, 1.0));
            for depth in [1e-3, 0.05, 0.3, 0.6, 1.0] {
                let inner = teeth_albedo([u, EDGE_V + (1.0 - EDGE_V) * depth]);
                let want = LINGUAL_SHADE * Vec3::from(CAVITY) / Vec3::from(ENAMEL) * crown(u, 1.0 - depth);
                assert!((inner - want).length() < 1e-5, "{deg}° depth {depth}: {inner} {want}");
            }
        }
        // The central incisor's inner face at mid height: the enamel turned into
        // LINGUAL_SHADE of the cavity's colour; darker than the outer face in each
        // channel.
        let inner = teeth_albedo([0.5 + 7.5 / 360.0, EDGE_V + (1.0 - EDGE_V) * 0.4]);
        assert!((inner - LINGUAL_SHADE * Vec3::from(CAVITY)).length() < 1e-6, "{inner}");
        assert!(inner.cmplt(crown(0.5 + 7.5 / 360.0, 0.6) / 4.0).all());
    }

    #[test]
    fn the_built_in_teeth_face_into_the_arch_in_the_dark() {
        // Every triangle of hm08's arches whose own normal (by its winding)
        // points into the arch, horizontally from its centre: the ramp behind the
        // biting edge, seen through an open mouth's far side. At its centroid's
        // coordinates the texture is under a third of the same tooth's outer face
        // at mid height; the triangles facing out sample the crown unshaded.
        let mesh = Mesh::builtin_head();
        let (mut inward, mut outward) = (0, 0);
        for (g, uv) in mesh.groups.iter().zip(painted_groups(&mesh)) {
            if Part::of_group(&g.name) != Part::Teeth {
                continue;
            }
            let uv = uv.expect("the built-in teeth are painted");
            let rest = &mesh.positions[g.vertices.start as usize..g.vertices.end as usize];
            let n = rest.len() as f64;
            let centre = rest.iter().sum::<DVec3>() / n;
            for f in g.faces.start as usize..g.faces.end as usize {
                let c = mesh.face(f);
                for i in 1..c.len() - 1 {
                    let t = [c[0], c[i], c[i + 1]].map(|v| (v - g.vertices.start) as usize);
                    let [a, b, d] = t.map(|k| rest[k]);
                    let normal = (b - a).cross(d - a);
                    let mid = (a + b + d) / 3.0;
                    let facing = (mid.x - centre.x) * normal.x + (mid.z - centre.z) * normal.z;
                    let at = t.iter().fold([0.0f32; 2], |s, &k| [s[0] + uv[k][0] / 3.0, s[1] + uv[k][1] / 3.0]);
                    let albedo = teeth_albedo(at).length();
                    let face = crown(at[0], 0.6).length();
                    if facing < 0.0 {
                        inward += 1;
                        assert!(albedo < face / 3.0, "{} face {f}: {albedo} against {face}", g.name);
                        // Dark right up to its corners (0.5 % of the way in from
                        // each): at the biting edge too, where it meets the outer face.
                        for corner in 0..3 {
                            let w = |k: usize| if k == corner { 0.995f32 } else { 0.0025 };
                            let at =
                                (0..3).fold([0.0f32; 2], |s, k| [s[0] + w(k) * uv[t[k]][0], s[1] + w(k) * uv[t[k]][1]]);
                            let (albedo, face) = (teeth_albedo(at).length(), crown(at[0], 0.6).length());
                            assert!(
                                albedo < face / 3.0,
                                "{} face {f} by corner {corner}: {albedo} against {face}",
                                g.name
                            );
                        }
                    } else {
                        outward += 1;
                        assert!(at[1] <= EDGE_V && albedo > 0.0, "{} face {f} at {at:?}", g.name);
                    }
                }
            }
        }
        assert!(inward >= 32 && outward >= 64, "{inward} in, {outward} out");
    }

    #[test]
    fn teeth_by_arch_coordinates() {
        // Mirror images across the mid-plane (u ↔ 1 - u) look alike.
        for (u, v) in [(0.52, 0.5), (0.57, 0.3), (0.63, 0.95), (0.8, 0.6)] {
            assert_eq!(crown(u, v), crown(1.0 - u, v), "{u} {v}");
        }
        // The gum at the root, the crown below it, the shadow at the tooth's edge
        // (the mid-plane, between the central incisors), the edge's translucence.
        let middle = |v: f32| crown(0.5 + 7.5 / 360.0, v);
        assert_eq!(middle(0.05), Vec3::from(GUM));
        assert!(middle(0.6).x > 0.75 && middle(0.6).z > 0.6, "{}", middle(0.6));
        let between = crown(0.5001, 0.6);
        assert!(between.x < middle(0.6).x - 0.3, "{between}");
        assert!((middle(0.999) - Vec3::from(INCISAL)).length() < 0.02);
        // The gum line is lower between the teeth than over their middle.
        let gum = |u: f32| (0..100).map(|i| i as f32 / 100.0).find(|&v| crown(u, v) != Vec3::from(GUM));
        assert!(gum(0.5 + 15.0 / 360.0).unwrap() > gum(0.5 + 7.5 / 360.0).unwrap());
        // Past the last molar: gum.
        assert_eq!(crown(0.5 + 150.0 / 360.0, 0.5), Vec3::from(GUM));
        // The same place on a crown (its middle, mid-height): the incisors'
        // enamel, the canine's halfway to the back teeth's and as bright, and on
        // the first molar the back teeth's in the shade's share (the buccal corridor).
        let middle_of = |a: f32, b: f32| crown(0.5 + 0.5 * (a + b) / 360.0, 0.6);
        let (incisor, canine, molar) = (middle_of(0.0, 15.0), middle_of(27.0, 40.0), middle_of(66.0, 88.0));
        assert!((incisor - Vec3::from(ENAMEL)).length() < 1e-6, "{incisor}");
        let half = Vec3::from(BACK_ENAMEL).lerp(Vec3::from(ENAMEL), 0.5);
        assert!((canine - half).length() < 1e-6, "{canine} {half}");
        assert!((molar - BUCCAL_SHADE * Vec3::from(BACK_ENAMEL)).length() < 1e-6, "{molar}");
    }

    #[test]
    fn the_back_teeth_are_enamel_up_to_their_biting_surface() {
        // Over each back tooth's middle, up to the band's top: the back teeth's
        // enamel in the buccal corridor's shade, not the incisors' grey edge.
        for (a, b) in [(40.0f32, 53.0f32), (53.0, 66.0), (66.0, 88.0), (88.0, 112.0), (112.0, 141.0)] {
            let mid = 0.5 * (a + b);
            let shade = 1.0 - (1.0 - BUCCAL_SHADE) * smooth(33.5, 77.0, mid);
            for v in [0.6, 0.95, 1.0] {
                let top = crown(0.5 + mid / 360.0, v);
                assert!((top - shade * Vec3::from(BACK_ENAMEL)).length() < 1e-6, "{mid}° v {v}: {top}");
            }
        }
        // The central incisor's edge keeps its translucence, its crown the enamel.
        assert!((crown(0.5 + 7.5 / 360.0, 1.0) - Vec3::from(INCISAL)).length() < 1e-6);
        assert!((crown(0.5 + 7.5 / 360.0, 0.6) - Vec3::from(ENAMEL)).length() < 1e-6);
    }

    #[test]
    fn an_arch_maps_front_to_middle_and_gum_to_zero() {
        // A band round a circle of radius 2 about (1, 5) (evenly sampled: the mean
        // is the centre), its centre line rising 1 per radian of angle from height
        // 0, 0.5 high on each side.
        let band: Vec<DVec3> = (0..42)
            .flat_map(|i| {
                let a = f64::from(i) * std::f64::consts::PI / 21.0 - std::f64::consts::PI;
                [-0.5, 0.5].map(|dy| DVec3::new(1.0 + 2.0 * a.sin(), a.abs() + dy, 5.0 + 2.0 * a.cos()))
            })
            .collect();
        let upper = Arch::fit(&band, true).unwrap();
        let lower = Arch::fit(&band, false).unwrap();
        let close = |a: [f32; 2], b: [f32; 2]| (a[0] - b[0]).abs() < 1e-4 && (a[1] - b[1]).abs() < 1e-4;
        // The front, at the top and the bottom of the band (its outer face: the
        // biting edge at EDGE_V).
        assert!(close(upper.uv(DVec3::new(1.0, 0.5, 7.0), Side::Outer), [0.5, 0.0]));
        assert!(close(upper.uv(DVec3::new(1.0, -0.5, 7.0), Side::Outer), [0.5, EDGE_V]));
        assert!(close(lower.uv(DVec3::new(1.0, -0.5, 7.0), Side::Outer), [0.5, 0.0]));
        // 0.9 rad to the character's left (+X), on the centre line.
        let p = DVec3::new(1.0 + 2.0 * 0.9f64.sin(), 0.9, 5.0 + 2.0 * 0.9f64.cos());
        assert!(close(upper.uv(p, Side::Outer), [0.5 + 0.9f32.to_degrees() / 360.0, 0.5 * EDGE_V]));
        // Too few points, or no height: none.
        assert!(Arch::fit(&band[..2], true).is_none());
        assert!(Arch::fit(&band.iter().map(|p| DVec3::new(p.x, 0.0, p.z)).collect::<Vec<_>>(), true).is_none());
    }

    #[test]
    fn a_part_is_painted_only_when_all_its_groups_are() {
        let mut mesh = Mesh::builtin_head();
        let painted = |mesh: &Mesh| -> Vec<(String, bool)> {
            mesh.groups.iter().zip(painted_groups(mesh)).map(|(g, uv)| (g.name.clone(), uv.is_some())).collect()
        };
        let expect = |names: &[&str]| -> Vec<(String, bool)> {
            ["skin", "eye_L", "eye_R", "teeth_upper", "teeth_lower", "tongue"]
                .iter()
                .map(|n| (n.to_string(), names.contains(n)))
                .collect()
        };
        assert_eq!(painted(&mesh), expect(&["eye_L", "eye_R", "teeth_upper", "teeth_lower"]));
        // The lower teeth flattened: no arch fits them, so neither arch is painted
        // (they share the teeth's material); the eyes still are.
        let lower = mesh.group("teeth_lower").unwrap().vertices.clone();
        for v in lower {
            mesh.positions[v as usize].y = 6.5;
        }
        assert_eq!(painted(&mesh), expect(&["eye_L", "eye_R"]));
        // Coordinates one per vertex, on the texture.
        let fresh = Mesh::builtin_head();
        for (g, uv) in fresh.groups.iter().zip(painted_groups(&fresh)) {
            if let Some(uv) = uv {
                assert_eq!(uv.len(), g.vertices.len());
                assert!(uv.iter().flatten().all(|t| (0.0..=1.0).contains(t)), "{}", g.name);
            }
        }
    }

    /// Whether the ray from `origin` along `dir` meets triangle `abc` (Möller–Trumbore).
    fn ray_meets(origin: DVec3, dir: DVec3, [a, b, c]: [DVec3; 3]) -> bool {
        let (e1, e2) = (b - a, c - a);
        let h = dir.cross(e2);
        let det = e1.dot(h);
        if det.abs() < 1e-15 {
            return false;
        }
        let s = origin - a;
        let (u, q) = (s.dot(h) / det, s.cross(e1));
        let v = dir.dot(q) / det;
        u >= 0.0 && v >= 0.0 && u + v <= 1.0 && e2.dot(q) / det > 0.0
    }

    #[test]
    fn the_cavity_colour_stays_off_the_outer_skin() {
        // A vertex is on the outer skin when a ray from it along its normal, or
        // straight forward (+Z), leaves the head without meeting any triangle of
        // the mesh (teeth, tongue and eyes included). No vertex painted as the
        // cavity is; the whole head's lining has such vertices within 6 mm of the
        // lips' corners (the small triangles there), so the check can tell.
        let mesh = Mesh::builtin_head();
        let p = &mesh.positions;
        let triangles = mesh.triangles();
        let normals = mesh.vertex_normals(p);
        let mm = 1e-3 / mesh.unit_m;
        let outer = |v: u32| {
            let q = p[v as usize];
            [normals[v as usize], DVec3::Z].into_iter().any(|d| {
                let origin = q + 1e-3 * mm * d;
                !triangles.iter().any(|t| !t.contains(&v) && ray_meets(origin, d, t.map(|i| p[i as usize])))
            })
        };
        let surface = crate::inspect::surface::Surface::of_skin(&mesh);
        let margins = crate::inspect::margin::components(&surface.margin_edges());
        let corners = crate::inspect::mouth::find(&mesh, &surface, &margins).expect("a mouth").margin.corners;
        let by_corner = |v: u32| corners.iter().any(|&c| p[c as usize].distance(p[v as usize]) < 6.0 * mm);
        let lining = crate::inspect::mouth::lining(&mesh);
        let cavity = cavity_vertices(&mesh);
        let outer_lining = lining.iter().filter(|&&v| by_corner(v) && outer(v)).count();
        assert!(outer_lining >= 4, "{outer_lining} outer vertices of the lining by the corners");
        let painted_outer: Vec<u32> = cavity.iter().copied().filter(|&v| outer(v)).collect();
        assert!(painted_outer.is_empty(), "painted as the cavity on the outer skin: {painted_outer:?}");
        // The lining behind the lips keeps the cavity's colour: nearly all of its
        // vertices further than 6 mm from the corners that neither ray leaves the
        // head from (272 of 276 on hm08; a view of the mouth sees the others from
        // outside).
        let deep: Vec<u32> = lining.iter().copied().filter(|&v| !by_corner(v) && !outer(v)).collect();
        let kept = deep.iter().filter(|v| cavity.contains(v)).count();
        assert!(deep.len() >= 200 && kept * 100 >= deep.len() * 97, "{kept} of {} deep vertices", deep.len());
        assert!(cavity.len() * 4 > lining.len() * 3, "{} of {}", cavity.len(), lining.len());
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
