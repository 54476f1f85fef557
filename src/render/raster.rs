//! Orthographic camera and z-buffered, supersampled triangle rasterizer.

use std::ops::Range;

use glam::{Mat3, Vec2, Vec3};

use crate::render::image::Image;
use crate::render::iris::Iris;
use crate::write::palette::Part;

/// A triangle mesh ready to draw; all slices index-aligned per vertex.
///
/// Missing data is tolerated: if `normals` or `colors` is shorter than
/// `positions`, flat face normals or a neutral grey albedo are used for the
/// affected vertices. Triangles with out-of-range indices, non-finite
/// positions or zero projected area are skipped.
#[derive(Clone, Copy, Debug)]
pub struct RenderMesh<'a> {
    /// Vertex positions in world space (+Y up, face towards +Z).
    pub positions: &'a [Vec3],
    /// Per-vertex smooth normals (unit length), pointing out of the surface.
    pub normals: &'a [Vec3],
    /// Per-vertex linear RGB albedo in `0..1`.
    pub colors: &'a [[f32; 3]],
    /// Triangles as vertex index triples; counter-clockwise seen from outside
    /// is preferred, but the outside is taken from the vertex normals when
    /// they disagree with the winding.
    pub triangles: &'a [[u32; 3]],
    /// Eyeballs coloured per pixel (a round iris and pupil) instead of by their
    /// vertex colours, with a sharper highlight; empty to use the vertex colours.
    pub irises: &'a [Iris],
    /// Parts painted per pixel by a texture (the teeth), tinted by their vertex
    /// colours; empty for none.
    pub painted: &'a [Painted],
}

/// A part coloured per pixel by a texture: its albedo at the texture coordinates
/// interpolated across each triangle, as an engine samples a base colour texture.
#[derive(Clone, Debug)]
pub struct Painted {
    /// The part's vertices: a triangle whose vertices are all in this range is
    /// painted.
    pub vertices: Range<u32>,
    /// Texture coordinates of each of `vertices`, in order.
    pub uv: Vec<[f32; 2]>,
    /// The albedo by texture coordinates.
    pub albedo: crate::write::palette::Albedo,
}

impl Painted {
    /// Part `part`'s vertices `vertices` with texture coordinates `uv` (one per
    /// vertex), painted as the baked file's texture paints them: the teeth (the eyes
    /// are drawn as [`Iris`]es); `None` for other parts or a count unlike the
    /// vertices'.
    pub fn new(part: Part, vertices: Range<u32>, uv: Vec<[f32; 2]>) -> Option<Painted> {
        let (albedo, ..) = part.texture().filter(|_| part == Part::Teeth && uv.len() == vertices.len())?;
        Some(Painted { vertices, uv, albedo })
    }

    /// The painted parts of `mesh`, with the coordinates the baked file gives them
    /// ([`crate::write::palette::painted_groups`]).
    pub fn of_mesh(mesh: &crate::input::mesh::Mesh) -> Vec<Painted> {
        let groups = crate::write::palette::painted_groups(mesh);
        mesh.groups
            .iter()
            .zip(groups)
            .filter_map(|(g, uv)| Painted::new(Part::of_group(&g.name), g.vertices.clone(), uv?))
            .collect()
    }

    /// Whether triangle `tri` is this part's: all its vertices in the range, each
    /// with coordinates.
    fn holds(&self, tri: [u32; 3]) -> bool {
        tri.iter().all(|v| self.vertices.contains(v) && ((v - self.vertices.start) as usize) < self.uv.len())
    }

    /// The albedo at barycentric weights `w` of triangle `tri`, which it
    /// [holds](Painted::holds).
    fn albedo_at(&self, tri: [u32; 3], w: [f32; 3]) -> Vec3 {
        let mut uv = [0.0f32; 2];
        for (v, w) in tri.iter().zip(w) {
            let t = self.uv[(v - self.vertices.start) as usize];
            uv = [uv[0] + w * t[0], uv[1] + w * t[1]];
        }
        (self.albedo)(uv)
    }
}

/// How a triangle is coloured, found once per triangle before its pixels.
#[derive(Clone, Copy, Default)]
enum Look {
    /// By its vertex colours.
    #[default]
    Plain,
    /// As the eyeball `irises[i]` (its first vertex is the eye's).
    Iris(usize),
    /// By the texture of `painted[i]`, tinted by its vertex colours.
    Painted(usize),
}

impl RenderMesh<'_> {
    /// Axis-aligned bounds of the finite vertex positions, or `None` if there
    /// are none. Convenient as input to [`Camera::framing`].
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let mut it = self.positions.iter().filter(|p| p.is_finite());
        let first = *it.next()?;
        Some(it.fold((first, first), |(lo, hi), &p| (lo.min(p), hi.max(p))))
    }
}

/// Predefined viewing directions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum View {
    /// Camera on the +Z axis looking towards -Z; +X is on the image's right.
    Front,
    /// Camera rotated 35° about +Y towards the character's left (+X side) and
    /// raised by 10°, looking slightly down at the face.
    ThreeQuarter,
}

impl View {
    /// Rotation taking world coordinates to view coordinates (view +X right,
    /// +Y up, +Z towards the camera).
    pub fn world_to_view(self) -> Mat3 {
        match self {
            View::Front => Mat3::IDENTITY,
            // camera-to-world = Ry(35°) · Rx(-10°); world-to-view is its transpose.
            View::ThreeQuarter => {
                Mat3::from_rotation_x(10f32.to_radians()) * Mat3::from_rotation_y(-35f32.to_radians())
            }
        }
    }
}

/// Orthographic camera producing pixel coordinates for a `width` × `height`
/// image (x right, y down, origin at the top-left corner).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    world_to_view: Mat3,
    center: Vec2,
    scale: f32,
    width: u32,
    height: u32,
}

/// Fraction of the image left empty on each side by [`Camera::framing`].
const MARGIN: f32 = 0.08;

impl Camera {
    /// Builds a camera for `view` that frames the box `min..max` in a
    /// `width` × `height` image, keeping the aspect ratio and leaving an 8%
    /// margin on every side. Degenerate boxes (empty, flat, non-finite) fall
    /// back to something sensible instead of panicking.
    pub fn framing(view: View, min: Vec3, max: Vec3, width: u32, height: u32) -> Camera {
        let rot = view.world_to_view();
        let (mut lo, mut hi) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
        for i in 0..8 {
            let corner = Vec3::new(
                if i & 1 == 0 { min.x } else { max.x },
                if i & 2 == 0 { min.y } else { max.y },
                if i & 4 == 0 { min.z } else { max.z },
            );
            let v = (rot * corner).truncate();
            lo = lo.min(v);
            hi = hi.max(v);
        }
        Camera::from_view_bounds(rot, lo, hi, width, height)
    }

    /// Like [`Camera::framing`], but frames the projections of `points`
    /// themselves (non-finite points are ignored), which is tighter than the
    /// bounding box for rotated views such as [`View::ThreeQuarter`].
    pub fn framing_points(view: View, points: &[Vec3], width: u32, height: u32) -> Camera {
        let rot = view.world_to_view();
        let (mut lo, mut hi) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
        for p in points.iter().filter(|p| p.is_finite()) {
            let v = (rot * *p).truncate();
            lo = lo.min(v);
            hi = hi.max(v);
        }
        Camera::from_view_bounds(rot, lo, hi, width, height)
    }

    /// Fits the view-space rectangle `lo..hi` into the image with margins.
    fn from_view_bounds(rot: Mat3, lo: Vec2, hi: Vec2, width: u32, height: u32) -> Camera {
        let (center, extent) = if lo.is_finite() && hi.is_finite() && hi.cmpge(lo).all() {
            ((lo + hi) * 0.5, hi - lo)
        } else {
            (Vec2::ZERO, Vec2::splat(2.0))
        };
        let usable = Vec2::new(width.max(1) as f32, height.max(1) as f32) * (1.0 - 2.0 * MARGIN);
        let sx = if extent.x > 0.0 { usable.x / extent.x } else { f32::INFINITY };
        let sy = if extent.y > 0.0 { usable.y / extent.y } else { f32::INFINITY };
        let mut scale = sx.min(sy);
        if !scale.is_finite() || scale <= 0.0 {
            // A single point (or garbage): show a unit-sized neighbourhood.
            scale = usable.x.min(usable.y);
        }
        Camera { world_to_view: rot, center, scale, width, height }
    }

    /// Image width this camera was built for.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Image height this camera was built for.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Pixels per world unit.
    pub fn scale(&self) -> f32 {
        self.scale
    }

    /// Rotation from world to view space (view +Z points towards the camera).
    pub fn world_to_view(&self) -> Mat3 {
        self.world_to_view
    }

    /// Projects a world point to `(x, y, depth)`: pixel coordinates in the
    /// camera's image (continuous, pixel centres at `i + 0.5`) and a depth
    /// that grows towards the camera.
    pub fn project(&self, p: Vec3) -> Vec3 {
        let v = self.world_to_view * p;
        Vec3::new(
            self.width as f32 * 0.5 + (v.x - self.center.x) * self.scale,
            self.height as f32 * 0.5 - (v.y - self.center.y) * self.scale,
            v.z,
        )
    }
}

/// Supersampling factor per axis.
const SS: usize = 2;
/// Albedo used where a vertex has no colour.
const DEFAULT_ALBEDO: Vec3 = Vec3::new(0.6, 0.6, 0.6);
/// Brightness factor applied to back-facing fragments.
const BACK_FACE_FACTOR: f32 = 0.35;
/// Marks an empty sample.
const NO_TRI: u32 = u32::MAX;

/// One supersample of the visibility buffer: nearest depth and triangle.
#[derive(Clone, Copy)]
struct Sample {
    depth: f32,
    tri: u32,
}

/// Per-triangle data needed when shading.
#[derive(Clone, Copy, Default)]
struct TriInfo {
    /// Internal-pixel positions of the three vertices.
    a: Vec2,
    b: Vec2,
    c: Vec2,
    /// Reciprocal of the signed doubled area in internal pixels.
    inv_area: f32,
    /// Unit view-space normal of the outer side of the triangle.
    outward: Vec3,
    /// Whether the outer side faces the camera.
    front: bool,
}

impl TriInfo {
    /// Barycentric weights of vertices b and c at internal point `p`.
    fn bary(&self, p: Vec2) -> (f32, f32) {
        let e = |u: Vec2, v: Vec2| ((v.x - u.x) * (p.y - u.y) - (v.y - u.y) * (p.x - u.x)) * self.inv_area;
        (e(self.c, self.a), e(self.a, self.b))
    }
}

/// The lighting rig, in view space (+Z towards the camera).
struct Lights {
    key_dir: Vec3,
    key_col: Vec3,
    fill_dir: Vec3,
    fill_col: Vec3,
    sky: Vec3,
    ground: Vec3,
    half: Vec3,
    spec: f32,
}

impl Lights {
    fn new() -> Lights {
        let key_dir = Vec3::new(-0.45, 0.55, 0.70).normalize();
        Lights {
            key_dir,
            key_col: Vec3::new(1.0, 0.96, 0.90) * 0.92,
            fill_dir: Vec3::new(0.65, -0.05, 0.55).normalize(),
            fill_col: Vec3::new(0.80, 0.88, 1.0) * 0.28,
            sky: Vec3::new(0.17, 0.18, 0.21),
            ground: Vec3::new(0.07, 0.06, 0.06),
            half: (key_dir + Vec3::Z).normalize(),
            spec: 0.18,
        }
    }

    /// Linear radiance for unit normal `n` and albedo `albedo`.
    fn shade(&self, n: Vec3, albedo: Vec3) -> Vec3 {
        let ndl = n.dot(self.key_dir);
        // Slightly wrapped key light for a softer terminator on skin.
        let key = ((ndl + 0.1) / 1.1).max(0.0);
        let fill = n.dot(self.fill_dir).max(0.0);
        let ambient = self.ground.lerp(self.sky, n.y * 0.5 + 0.5);
        let diffuse = ambient + self.key_col * key + self.fill_col * fill;
        let mut c = albedo * diffuse;
        if ndl > 0.0 {
            let ndh = n.dot(self.half).max(0.0);
            c += self.key_col * (self.spec * ndh.powi(48));
        }
        c
    }

    /// The key light's sharp reflection on a glossy surface (the cornea).
    fn glint(&self, n: Vec3) -> Vec3 {
        self.key_col * (0.6 * n.dot(self.half).max(0.0).powi(400))
    }
}

/// sRGB byte → linear value.
fn srgb_to_linear(c: u8) -> f32 {
    let c = f32::from(c) / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Exact linear → sRGB byte conversion (builds the lookup table; the eyes' texture).
pub(crate) fn linear_to_srgb(c: f32) -> u8 {
    let s = if c <= 0.003_130_8 { c * 12.92 } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 };
    (s * 255.0 + 0.5) as u8
}

/// Resolution of the linear → sRGB lookup table.
const SRGB_LUT_SIZE: usize = 16384;

/// Linear → sRGB tables, built once per process.
struct ColorLuts {
    to_srgb: Vec<u8>,
    to_linear: [f32; 256],
}

impl ColorLuts {
    fn get() -> &'static ColorLuts {
        static LUTS: std::sync::OnceLock<ColorLuts> = std::sync::OnceLock::new();
        LUTS.get_or_init(|| ColorLuts {
            to_srgb: (0..SRGB_LUT_SIZE).map(|i| linear_to_srgb(i as f32 / (SRGB_LUT_SIZE - 1) as f32)).collect(),
            to_linear: std::array::from_fn(|i| srgb_to_linear(i as u8)),
        })
    }

    fn encode(&self, c: f32) -> u8 {
        // NaN maps to 0 via the saturating cast.
        let i = (c.clamp(0.0, 1.0) * (SRGB_LUT_SIZE - 1) as f32 + 0.5) as usize;
        self.to_srgb[i.min(SRGB_LUT_SIZE - 1)]
    }
}

/// Renders `mesh` into `image` as seen by `camera`.
///
/// Rendering uses a z-buffer private to this call, 2×2 supersampling and
/// per-pixel interpolated normals with a key light (upper left, front), a
/// cool fill light (right), hemispheric ambient and a little specular.
/// Both sides of every triangle are drawn; back-facing fragments are shaded
/// with the flipped normal and darkened (×0.35) so cavities read as dark.
/// Edges are blended onto the existing image contents; pixels not covered
/// by the mesh are left untouched. A later `draw` call paints over an
/// earlier one (there is no shared depth buffer between calls).
///
/// If the image size differs from the camera's, the projection is scaled
/// uniformly to fit and centred.
pub fn draw(image: &mut Image, mesh: &RenderMesh, camera: &Camera) {
    let (ow, oh) = (image.width as usize, image.height as usize);
    if ow == 0 || oh == 0 || image.rgb.len() != ow * oh * 3 || mesh.triangles.is_empty() {
        return;
    }
    let (w, h) = (ow * SS, oh * SS);

    // Camera pixels → internal (supersampled) pixels.
    let k = if camera.width == 0 || camera.height == 0 {
        1.0
    } else {
        (ow as f32 / camera.width as f32).min(oh as f32 / camera.height as f32)
    };
    let off = Vec2::new((ow as f32 - camera.width as f32 * k) * 0.5, (oh as f32 - camera.height as f32 * k) * 0.5);
    let ss = SS as f32;
    let rot = camera.world_to_view;

    let view_pos: Vec<Vec3> = mesh.positions.iter().map(|&p| rot * p).collect();
    let screen: Vec<Vec3> = mesh
        .positions
        .iter()
        .map(|&p| {
            let s = camera.project(p);
            Vec3::new((s.x * k + off.x) * ss, (s.y * k + off.y) * ss, s.z)
        })
        .collect();
    let view_nrm: Vec<Vec3> =
        (0..mesh.positions.len()).map(|i| mesh.normals.get(i).map_or(Vec3::ZERO, |&n| rot * n)).collect();
    let albedo: Vec<Vec3> = (0..mesh.positions.len())
        .map(|i| {
            mesh.colors
                .get(i)
                .map(|&c| Vec3::from(c))
                .filter(|c| c.is_finite())
                .map_or(DEFAULT_ALBEDO, |c| c.clamp(Vec3::ZERO, Vec3::ONE))
        })
        .collect();

    let mut samples = vec![Sample { depth: f32::NEG_INFINITY, tri: NO_TRI }; w * h];
    let mut infos = vec![TriInfo::default(); mesh.triangles.len()];
    let mut looks = vec![Look::Plain; mesh.triangles.len()];

    for (t, tri) in mesh.triangles.iter().enumerate() {
        let Some(idx) = tri_indices(tri, screen.len()) else {
            continue;
        };
        let (a, b, c) = (screen[idx[0]], screen[idx[1]], screen[idx[2]]);
        if !(a.is_finite() && b.is_finite() && c.is_finite()) {
            continue;
        }
        let area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
        let inv_area = 1.0 / area;
        if !area.is_finite() || area.abs() < 1e-8 || !inv_area.is_finite() {
            continue;
        }
        // Triangle orientation: outer side from the vertex normals if they
        // are available, otherwise counter-clockwise winding.
        let (p0, p1, p2) = (view_pos[idx[0]], view_pos[idx[1]], view_pos[idx[2]]);
        let face = (p1 - p0).cross(p2 - p0).normalize_or_zero();
        let avg_n = view_nrm[idx[0]] + view_nrm[idx[1]] + view_nrm[idx[2]];
        let outward = if face.dot(avg_n) < 0.0 { -face } else { face };
        let info =
            TriInfo { a: a.truncate(), b: b.truncate(), c: c.truncate(), inv_area, outward, front: outward.z > 0.0 };
        infos[t] = info;
        looks[t] = match mesh.irises.iter().position(|e| e.holds(tri[0])) {
            Some(i) => Look::Iris(i),
            None => mesh.painted.iter().position(|p| p.holds(*tri)).map_or(Look::Plain, Look::Painted),
        };
        rasterize(&mut samples, w, h, t as u32, &info, Vec3::new(a.z, b.z, c.z));
    }

    // Resolve: shade covered samples and box-filter 2×2 into the image,
    // blending partially covered pixels with what is already there. When all
    // four samples hit the same triangle it is shaded once at the pixel
    // centre (interpolation is linear within a triangle).
    let lights = Lights::new();
    let luts = ColorLuts::get();
    let towards_camera = rot.transpose() * Vec3::Z;
    let shade_at = |t: u32, p: Vec2| -> Vec3 {
        let info = &infos[t as usize];
        let tri = mesh.triangles[t as usize];
        let (i0, i1, i2) = (tri[0] as usize, tri[1] as usize, tri[2] as usize);
        let (b1, b2) = info.bary(p);
        let b0 = 1.0 - b1 - b2;
        let mut n = (view_nrm[i0] * b0 + view_nrm[i1] * b1 + view_nrm[i2] * b2).normalize_or_zero();
        if n == Vec3::ZERO {
            n = info.outward;
        }
        let tint = || (albedo[i0] * b0 + albedo[i1] * b1 + albedo[i2] * b2).clamp(Vec3::ZERO, Vec3::ONE);
        let look = looks[t as usize];
        let alb = match look {
            Look::Iris(e) => mesh.irises[e]
                .albedo(mesh.positions[i0] * b0 + mesh.positions[i1] * b1 + mesh.positions[i2] * b2, towards_camera),
            Look::Painted(p) => mesh.painted[p].albedo_at(tri, [b0, b1, b2]) * tint(),
            Look::Plain => tint(),
        };
        match (info.front, look) {
            (true, Look::Iris(_)) => lights.shade(n, alb) + lights.glint(n),
            (true, _) => lights.shade(n, alb),
            (false, _) => lights.shade(-n, alb) * BACK_FACE_FACTOR,
        }
    };

    for oy in 0..oh {
        let row0 = &samples[oy * SS * w..(oy * SS + 1) * w];
        let row1 = &samples[(oy * SS + 1) * w..(oy * SS + 2) * w];
        for ox in 0..ow {
            let quad = [row0[ox * 2], row0[ox * 2 + 1], row1[ox * 2], row1[ox * 2 + 1]];
            let first = quad[0].tri;
            let c = if first != NO_TRI && quad.iter().all(|s| s.tri == first) {
                shade_at(first, Vec2::new((ox * SS + 1) as f32, (oy * SS + 1) as f32))
            } else {
                let mut sum = Vec3::ZERO;
                let mut covered = 0usize;
                for (i, s) in quad.iter().enumerate() {
                    if s.tri != NO_TRI {
                        let p = Vec2::new((ox * SS + i % 2) as f32 + 0.5, (oy * SS + i / 2) as f32 + 0.5);
                        sum += shade_at(s.tri, p);
                        covered += 1;
                    }
                }
                if covered == 0 {
                    continue;
                }
                let px = &image.rgb[(oy * ow + ox) * 3..][..3];
                let bg = Vec3::new(
                    luts.to_linear[px[0] as usize],
                    luts.to_linear[px[1] as usize],
                    luts.to_linear[px[2] as usize],
                );
                (sum + bg * (4 - covered) as f32) * 0.25
            };
            let px = &mut image.rgb[(oy * ow + ox) * 3..][..3];
            px[0] = luts.encode(c.x);
            px[1] = luts.encode(c.y);
            px[2] = luts.encode(c.z);
        }
    }
}

/// Validated vertex indices of a triangle.
fn tri_indices(tri: &[u32; 3], n: usize) -> Option<[usize; 3]> {
    let idx = tri.map(|i| i as usize);
    idx.iter().all(|&i| i < n).then_some(idx)
}

/// Scan-converts one triangle (internal pixel coordinates, vertex depths
/// `z`) into the visibility buffer, keeping the nearest sample (largest
/// depth).
fn rasterize(samples: &mut [Sample], w: usize, h: usize, t: u32, tri: &TriInfo, z: Vec3) {
    let (a, b, c) = (tri.a, tri.b, tri.c);
    let min_x = a.x.min(b.x).min(c.x).floor().max(0.0);
    let min_y = a.y.min(b.y).min(c.y).floor().max(0.0);
    let max_x = a.x.max(b.x).max(c.x).ceil().min(w as f32 - 1.0);
    let max_y = a.y.max(b.y).max(c.y).ceil().min(h as f32 - 1.0);
    if min_x > max_x || min_y > max_y {
        return; // entirely off screen
    }
    let (x0, x1, y0, y1) = (min_x as usize, max_x as usize, min_y as usize, max_y as usize);

    let inv = tri.inv_area;
    // Normalised edge functions e(p; u, v) = ((v-u) × (p-u)) / area give the
    // barycentric weight of the vertex opposite edge u→v.
    let at = |u: Vec2, v: Vec2, px: f32, py: f32| ((v.x - u.x) * (py - u.y) - (v.y - u.y) * (px - u.x)) * inv;
    let (d0, d1, d2) = (-(c.y - b.y) * inv, -(a.y - c.y) * inv, -(b.y - a.y) * inv);
    // Depth is linear in x as well.
    let dz = d0 * z.x + d1 * z.y + d2 * z.z;
    const EPS: f32 = -1e-6;

    for y in y0..=y1 {
        let py = y as f32 + 0.5;
        let px = x0 as f32 + 0.5;
        let w_start = [at(b, c, px, py), at(c, a, px, py), at(a, b, px, py)];
        // Narrow the row to the span where all three weights are >= EPS
        // (plus one pixel of slack; the per-pixel test below is exact).
        let (mut lo, mut hi) = (0.0f32, (x1 - x0) as f32);
        for (wi, di) in w_start.into_iter().zip([d0, d1, d2]) {
            if di > 0.0 {
                lo = lo.max((EPS - wi) / di);
            } else if di < 0.0 {
                hi = hi.min((EPS - wi) / di);
            } else if wi < EPS {
                lo = f32::INFINITY;
            }
        }
        if lo.is_nan() || hi.is_nan() || lo > hi {
            continue;
        }
        let xs = x0 + (lo.floor() - 1.0).max(0.0) as usize;
        let xe = x1.min(x0 + (hi.ceil() + 1.0) as usize);
        if xs > xe {
            continue;
        }
        let skip = (xs - x0) as f32;
        let (mut w0, mut w1, mut w2) = (w_start[0] + d0 * skip, w_start[1] + d1 * skip, w_start[2] + d2 * skip);
        let mut depth = w0 * z.x + w1 * z.y + w2 * z.z;
        let row = &mut samples[y * w + xs..=y * w + xe];
        for s in row {
            if w0 >= EPS && w1 >= EPS && w2 >= EPS && depth > s.depth {
                *s = Sample { depth, tri: t };
            }
            w0 += d0;
            w1 += d1;
            w2 += d2;
            depth += dz;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BG: [u8; 3] = [0, 0, 0];

    fn tri_mesh_draw(
        positions: &[Vec3],
        normals: &[Vec3],
        colors: &[[f32; 3]],
        triangles: &[[u32; 3]],
        size: u32,
    ) -> Image {
        let mesh = RenderMesh { positions, normals, colors, triangles, irises: &[], painted: &[] };
        let cam = Camera::framing(View::Front, Vec3::splat(-1.0), Vec3::splat(1.0), size, size);
        let mut img = Image::new(size, size, BG);
        draw(&mut img, &mesh, &cam);
        img
    }

    #[test]
    fn single_triangle_covers_centre_not_corners() {
        let p = [Vec3::new(-1.0, -1.0, 0.0), Vec3::new(1.0, -1.0, 0.0), Vec3::new(0.0, 1.0, 0.0)];
        let n = [Vec3::Z; 3];
        let c = [[0.8, 0.8, 0.8]; 3];
        let img = tri_mesh_draw(&p, &n, &c, &[[0, 1, 2]], 64);
        let centre = img.pixel(32, 32).unwrap();
        assert!(centre.iter().all(|&v| v > 60), "centre not lit: {centre:?}");
        for (x, y) in [(0, 0), (63, 0), (0, 63), (63, 63)] {
            assert_eq!(img.pixel(x, y).unwrap(), BG, "corner ({x},{y}) touched");
        }
        // Seen from behind (reversed winding, outward normal -Z) it is darker.
        let back = tri_mesh_draw(&p, &[-Vec3::Z; 3], &c, &[[0, 2, 1]], 64);
        let bc = back.pixel(32, 32).unwrap();
        assert!(bc[0] > 0 && bc[0] < centre[0], "back {bc:?} vs front {centre:?}");
    }

    #[test]
    fn a_painted_quad_shows_its_texture_tinted_by_its_vertex_colours() {
        // A square with u across it: black left of u = 0.5, white right of it, as a
        // texture would be sampled; the vertex colours (half grey on the right-hand
        // vertices) tint it.
        let p = [
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(-1.0, 1.0, 0.0),
        ];
        let n = [Vec3::Z; 4];
        let colors = [[1.0; 3], [0.5; 3], [0.5; 3], [1.0; 3]];
        let triangles = [[0, 1, 2], [0, 2, 3]];
        let stripes: crate::write::palette::Albedo = |[u, _]| if u < 0.5 { Vec3::ZERO } else { Vec3::ONE };
        let uv = vec![[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
        let draw_with = |painted: &[Painted]| {
            let mesh =
                RenderMesh { positions: &p, normals: &n, colors: &colors, triangles: &triangles, irises: &[], painted };
            let cam = Camera::framing(View::Front, Vec3::splat(-1.0), Vec3::splat(1.0), 64, 64);
            let mut img = Image::new(64, 64, BG);
            draw(&mut img, &mesh, &cam);
            img
        };
        let painted = draw_with(&[Painted { vertices: 0..4, uv: uv.clone(), albedo: stripes }]);
        let plain = draw_with(&[]);
        let (left, right) = (painted.pixel(20, 32).unwrap(), painted.pixel(44, 32).unwrap());
        // Black there (only the specular highlight, which does not depend on albedo).
        assert!(left.iter().all(|&c| c < 16), "left of u = 0.5 is black: {left:?}");
        // White tinted by the vertex colours: what the plain render shows there.
        assert_eq!(right, plain.pixel(44, 32).unwrap());
        assert!(plain.pixel(20, 32).unwrap()[0] > 60);
        // Coordinates for fewer vertices than the range, or a range past the
        // triangles: the vertex colours alone.
        // (Both triangles use vertex 2.)
        for bad in [
            Painted { vertices: 0..4, uv: uv[..2].to_vec(), albedo: stripes },
            Painted { vertices: 4..8, uv, albedo: stripes },
        ] {
            assert!(draw_with(&[bad]) == plain, "painted without coordinates");
        }
    }

    #[test]
    fn nearer_triangle_wins_regardless_of_order() {
        // Red triangle at z = +0.5 (towards the camera), green at z = -0.5.
        let mut p = Vec::new();
        for z in [0.5, -0.5] {
            p.extend([Vec3::new(-1.0, -1.0, z), Vec3::new(1.0, -1.0, z), Vec3::new(0.0, 1.0, z)]);
        }
        let n = [Vec3::Z; 6];
        let c = [[1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
        for order in [[[0, 1, 2], [3, 4, 5]], [[3, 4, 5], [0, 1, 2]]] {
            let img = tri_mesh_draw(&p, &n, &c, &order, 32);
            let px = img.pixel(16, 16).unwrap();
            assert!(px[0] > 100 && px[1] < 40, "order {order:?}: centre {px:?} not red");
        }
    }

    #[test]
    fn framing_keeps_unit_cube_inside_with_margin() {
        let (lo, hi) = (Vec3::splat(-0.5), Vec3::splat(0.5));
        for view in [View::Front, View::ThreeQuarter] {
            for (w, h) in [(200u32, 100u32), (100, 200), (128, 128)] {
                let cam = Camera::framing(view, lo, hi, w, h);
                let (mut mn, mut mx) = (Vec2::splat(f32::MAX), Vec2::splat(f32::MIN));
                for i in 0..8 {
                    let corner = Vec3::new(
                        if i & 1 == 0 { -0.5 } else { 0.5 },
                        if i & 2 == 0 { -0.5 } else { 0.5 },
                        if i & 4 == 0 { -0.5 } else { 0.5 },
                    );
                    let s = cam.project(corner).truncate();
                    mn = mn.min(s);
                    mx = mx.max(s);
                }
                let (wf, hf) = (w as f32, h as f32);
                // At least 5% margin on every side...
                assert!(mn.x >= 0.05 * wf && mx.x <= 0.95 * wf, "{view:?} {w}x{h}: x {mn} {mx}");
                assert!(mn.y >= 0.05 * hf && mx.y <= 0.95 * hf, "{view:?} {w}x{h}: y {mn} {mx}");
                // ...but the limiting axis is still mostly filled (≥ 80%).
                let fill = ((mx.x - mn.x) / wf).max((mx.y - mn.y) / hf);
                assert!(fill >= 0.8, "{view:?} {w}x{h}: fill {fill}");
                // Centred.
                assert!(((mn.x + mx.x) * 0.5 - wf * 0.5).abs() < 0.5);
                assert!(((mn.y + mx.y) * 0.5 - hf * 0.5).abs() < 0.5);
                // Square cube face in the front view keeps its aspect ratio.
                if view == View::Front {
                    assert!(((mx.x - mn.x) - (mx.y - mn.y)).abs() < 1e-3);
                }
            }
        }
    }

    #[test]
    fn framing_points_is_tight_for_a_sphere() {
        // Points on a unit sphere project to a disc of radius 1 in any view.
        let pts: Vec<Vec3> = (0..2000)
            .map(|i| {
                let (a, b) = (i as f32 * 0.7, i as f32 * 1.3);
                Vec3::new(a.sin() * b.cos(), a.sin() * b.sin(), a.cos())
            })
            .chain([Vec3::splat(f32::NAN)])
            .collect();
        let cam = Camera::framing_points(View::ThreeQuarter, &pts, 100, 100);
        let proj: Vec<Vec3> = pts[..2000].iter().map(|&p| cam.project(p)).collect();
        let min_x = proj.iter().map(|p| p.x).fold(f32::MAX, f32::min);
        let max_x = proj.iter().map(|p| p.x).fold(f32::MIN, f32::max);
        assert!(min_x >= 7.0 && max_x <= 93.0 && max_x - min_x >= 80.0, "{min_x}..{max_x}");
        // The centre of the sphere maps to the image centre.
        let c = cam.project(Vec3::ZERO);
        assert!((c.x - 50.0).abs() < 1.0 && (c.y - 50.0).abs() < 1.0, "{c}");
    }

    #[test]
    fn view_orientation() {
        let (lo, hi) = (Vec3::splat(-1.0), Vec3::splat(1.0));
        let front = Camera::framing(View::Front, lo, hi, 100, 100);
        let o = front.project(Vec3::ZERO);
        assert!(front.project(Vec3::X).x > o.x, "+X must be on the right");
        assert!(front.project(Vec3::Y).y < o.y, "+Y must be up");
        assert!(front.project(Vec3::Z).z > o.z, "+Z must be nearer");
        // Three-quarter: the character's left (+X) turns towards the camera,
        // and the camera looks down a little (the top is nearer than the bottom).
        let tq = Camera::framing(View::ThreeQuarter, lo, hi, 100, 100);
        let o = tq.project(Vec3::ZERO);
        assert!(tq.project(Vec3::X).z > o.z && tq.project(-Vec3::X).z < o.z);
        assert!(tq.project(Vec3::X).x > o.x);
        assert!(tq.project(Vec3::Y).z > o.z);
        // A point in front of the face (+Z) shifts to the image's left.
        assert!(tq.project(Vec3::Z).x < o.x);
    }

    /// The iris's radius in pixels along `dirs` directions from the image centre:
    /// where `img` first comes within 0.7 of `plain` (the same eyeball, all sclera)
    /// in red — the pupil and the iris are darker.
    fn iris_radii(img: &Image, plain: &Image, dirs: usize) -> Vec<f32> {
        let c = img.width as f32 / 2.0;
        (0..dirs)
            .map(|i| {
                let phi = std::f32::consts::TAU * (i as f32 + 0.5) / dirs as f32;
                (0..img.width / 2)
                    .map(|r| r as f32)
                    .find(|&r| {
                        let (x, y) = ((c + r * phi.cos()) as u32, (c + r * phi.sin()) as u32);
                        img.pixel(x, y).unwrap()[0] as f32 >= 0.7 * plain.pixel(x, y).unwrap()[0] as f32
                    })
                    .unwrap()
            })
            .collect()
    }

    #[test]
    fn an_iris_is_round_on_a_coarse_eyeball() {
        // A sphere of 8 segments and 8 rings, its pole towards the camera: coloured
        // per vertex (the cap within acos 0.9 dark) the iris is an octagon; coloured
        // per pixel by its angle from the axis it is a circle.
        let (rings, segments) = (8u32, 8u32);
        let positions: Vec<Vec3> = (0..=rings)
            .flat_map(|i| {
                let theta = std::f32::consts::PI * i as f32 / rings as f32;
                (0..segments).map(move |j| {
                    let phi = std::f32::consts::TAU * j as f32 / segments as f32;
                    Vec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos())
                })
            })
            .collect();
        let triangles: Vec<[u32; 3]> = (0..rings)
            .flat_map(|i| {
                (0..segments).flat_map(move |j| {
                    let at = |i: u32, j: u32| i * segments + j % segments;
                    [[at(i, j), at(i + 1, j), at(i + 1, j + 1)], [at(i, j), at(i + 1, j + 1), at(i, j + 1)]]
                })
            })
            .collect();
        let colors: Vec<[f32; 3]> = positions
            .iter()
            .map(|p| if p.z > crate::write::palette::IRIS_COS { crate::write::palette::IRIS } else { [0.86; 3] })
            .collect();
        let iris = [Iris { vertices: 0..positions.len() as u32, centre: Vec3::ZERO, radius: 1.0, axis: Vec3::Z }];
        // Every normal towards the camera: the light is the same everywhere, so only
        // the colours shape what is seen.
        let normals = vec![Vec3::Z; positions.len()];
        let render = |colors: &[[f32; 3]], irises: &[Iris]| {
            let mesh = RenderMesh {
                positions: &positions,
                normals: &normals,
                colors,
                triangles: &triangles,
                irises,
                painted: &[],
            };
            let cam = Camera::framing(View::Front, Vec3::splat(-1.0), Vec3::splat(1.0), 512, 512);
            let mut img = Image::new(512, 512, BG);
            draw(&mut img, &mesh, &cam);
            img
        };
        let plain = render(&vec![[0.86; 3]; positions.len()], &[]);
        let spread = |irises: &[Iris]| {
            let r = iris_radii(&render(&colors, irises), &plain, 32);
            r.iter().copied().fold(0.0, f32::max) / r.iter().copied().fold(f32::INFINITY, f32::min)
        };
        let (per_vertex, per_pixel) = (spread(&[]), spread(&iris));
        assert!(per_vertex > 1.03, "the vertex-coloured iris is an octagon: {per_vertex}");
        assert!(per_pixel < 1.015, "the per-pixel iris is round: {per_pixel}");
    }

    #[test]
    fn degenerate_input_does_not_panic() {
        let nan = Vec3::splat(f32::NAN);
        let p = [
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            nan,
            Vec3::new(1e30, 1e30, 0.0),
            Vec3::new(-1e30, 1e30, 0.0),
            Vec3::new(50.0, 50.0, 0.0),
            Vec3::new(51.0, 50.0, 0.0),
            Vec3::new(50.0, 51.0, 0.0),
        ];
        let tris = [[0, 1, 3], [0, 0, 1], [0, 1, 1], [4, 5, 0], [6, 7, 8], [0, 1, 99], [2, 2, 2]];
        // No normals, no colours, junk triangles: nothing valid to draw
        // except the huge [4,5,0] one, which must not panic either.
        let img = tri_mesh_draw(&p, &[], &[], &tris, 16);
        assert_eq!(img.rgb.len(), 16 * 16 * 3);
        // Only degenerate/off-screen triangles: image untouched.
        let img = tri_mesh_draw(&p, &[], &[], &[[0, 1, 3], [0, 0, 1], [6, 7, 8], [0, 1, 99]], 16);
        assert!(img.rgb.iter().all(|&v| v == 0));
        // Empty mesh and empty image.
        let empty = RenderMesh { positions: &[], normals: &[], colors: &[], triangles: &[], irises: &[], painted: &[] };
        let cam = Camera::framing(View::Front, Vec3::ZERO, Vec3::ZERO, 0, 0);
        let mut zero = Image::new(0, 0, BG);
        draw(&mut zero, &empty, &cam);
        let mut img = Image::new(8, 8, BG);
        draw(&mut img, &empty, &cam);
        assert!(empty.bounds().is_none());
        // NaN framing box still yields a usable camera.
        let cam = Camera::framing(View::ThreeQuarter, nan, nan, 10, 10);
        assert!(cam.project(Vec3::ZERO).is_finite());
        // Flat normals fallback still lights a valid triangle.
        let img = tri_mesh_draw(&p, &[], &[], &[[0, 1, 2]], 16);
        assert_ne!(img.pixel(8, 8).unwrap(), BG);
    }
}
