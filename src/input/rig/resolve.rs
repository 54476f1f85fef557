//! Rig file + mesh → checked [`FaceModel`].

use std::collections::{BTreeMap, HashMap};

use glam::DVec3;

use super::{
    ActionUnitSpec, BulgeSpec, EyeSpec, JawSpec, LidPoint, LinearSpec, MaskSpec, PointSpec, RecruitSpec, RigFile, Side,
    SphincterSpec, VertexIds,
};
use crate::error::{Error, Result};
use crate::input::facs::{Facs, MuscleModel};
use crate::input::mesh::{fit_sphere, vertex_neighbours, Mesh};
use crate::model::jaw::{Level, Seal};
use crate::model::{
    Bulge, Direction, Eye, FaceModel, Frame, Jaw, LinearMuscle, Muscle, Pose, Recruit, Shape, Sphincter,
};

/// The point `p` of `rig` (read from `origin`, the field `at`) on `mesh`, and the
/// factor on the rig's absolute lengths ([`RigFile::size_by`]).
pub(crate) fn sized_point(
    rig: &RigFile,
    origin: &str,
    mesh: &Mesh,
    facs: &Facs,
    at: &str,
    p: &PointSpec,
) -> Result<(DVec3, f64)> {
    let ctx = Context::new(rig, origin, mesh, facs)?;
    Ok((ctx.point(at, p, false)?, ctx.size))
}

/// Resolves `rig` (read from `origin`) on `mesh`, checking every reference and
/// parameter; muscle kinds come from `facs`.
pub fn resolve(rig: &RigFile, origin: &str, mesh: &Mesh, facs: &Facs) -> Result<FaceModel> {
    use rayon::prelude::*;
    let ctx = Context::new(rig, origin, mesh, facs)?;
    // Every muscle instance in rig order, resolved in parallel (each selects its
    // zone over the whole mesh); the first error in that order is the one reported,
    // as if they were resolved one by one.
    let specs =
        (rig.linear.iter().enumerate().map(|(i, s)| (format!("linear[{i}]"), &s.muscle, s.side, Spec::Linear(s))))
            .chain(
                rig.sphincters
                    .iter()
                    .enumerate()
                    .map(|(i, s)| (format!("sphincter[{i}]"), &s.muscle, s.side, Spec::Sphincter(s))),
            )
            .chain(
                rig.bulges.iter().enumerate().map(|(i, s)| (format!("bulge[{i}]"), &s.muscle, s.side, Spec::Bulge(s))),
            );
    let mut instances = Vec::new();
    let mut failed = None;
    for (at, kind, side, spec) in specs {
        match ctx.instances(&at, kind, side, spec.model()) {
            Ok(names) => instances
                .extend(names.into_iter().map(|(name, mirrored)| (format!("{at} ({name})"), name, mirrored, spec))),
            Err(e) => {
                failed = Some(e);
                break;
            }
        }
    }
    let resolved: Vec<Result<Muscle>> = instances
        .into_par_iter()
        .map(|(at, name, mirrored, spec)| match spec {
            Spec::Linear(s) => ctx.linear(&at, name, s, mirrored),
            Spec::Sphincter(s) => ctx.sphincter(&at, name, s, mirrored),
            Spec::Bulge(s) => ctx.bulge(&at, name, s, mirrored),
        })
        .collect();
    let mut muscles = resolved.into_iter().collect::<Result<Vec<Muscle>>>()?;
    if let Some(e) = failed {
        return Err(e);
    }
    let kind_order = |m: &Muscle| facs.muscles.iter().position(|k| k.id == m.kind);
    muscles.sort_by_key(|m| (kind_order(m), m.name.clone()));
    if let Some(w) = muscles.windows(2).find(|w| w[0].name == w[1].name) {
        return Err(ctx.err("", format!("muscle `{}` is defined twice", w[0].name)));
    }
    let jaw = rig.jaw.as_ref().map(|j| ctx.jaw(j)).transpose()?;
    let mut eyes = [None, None];
    for (i, spec) in rig.eyes.iter().enumerate() {
        for (side, eye) in ctx.eyes(&format!("eye[{i}]"), spec)? {
            if eyes[side].replace(eye).is_some() {
                return Err(ctx.err(&format!("eye[{i}]"), "the eye on this side is defined twice"));
            }
        }
    }
    let action_unit_additions = ctx.action_unit_additions(&rig.action_units, &muscles)?;
    let recruits = ctx.recruits(&rig.recruits, &muscles)?;
    Ok(FaceModel {
        name: rig.name.clone(),
        muscles,
        jaw,
        eyes,
        action_unit_additions,
        frame: ctx.frame,
        recruits,
        rest: mesh.positions.clone(),
    })
}

/// Points and vertex ids of a rig read on a mesh as its muscles read them, for
/// carrying the rig to another mesh (`facebake fit`, src/fit/).
pub struct Points<'a>(Context<'a>);

impl<'a> Points<'a> {
    /// `rig` (read from `origin`) on `mesh`.
    pub fn new(rig: &'a RigFile, origin: &'a str, mesh: &'a Mesh, facs: &'a Facs) -> Result<Points<'a>> {
        Context::new(rig, origin, mesh, facs).map(Points)
    }

    /// A point of the rig, on the side it is written for or mirrored.
    pub fn point(&self, at: &str, p: &PointSpec, mirrored: bool) -> Result<DVec3> {
        self.0.point(at, p, mirrored)
    }

    /// A vertex id of the rig as an index of the mesh, on its side or mirrored.
    pub fn vertex(&self, at: &str, v: u32, mirrored: bool) -> Result<u32> {
        self.0.vertex(at, v, mirrored)
    }

    /// The factor on the rig's absolute lengths ([`RigFile::size_by`]).
    pub fn size(&self) -> f64 {
        self.0.size
    }
}

/// One muscle spec of the rig file.
#[derive(Clone, Copy)]
enum Spec<'a> {
    Linear(&'a LinearSpec),
    Sphincter(&'a SphincterSpec),
    Bulge(&'a BulgeSpec),
}

impl Spec<'_> {
    fn model(self) -> MuscleModel {
        match self {
            Spec::Linear(_) => MuscleModel::Linear,
            Spec::Sphincter(_) => MuscleModel::Sphincter,
            Spec::Bulge(_) => MuscleModel::Bulge,
        }
    }
}

struct Context<'a> {
    origin: &'a str,
    mesh: &'a Mesh,
    facs: &'a Facs,
    ids: VertexIds,
    hm08: HashMap<u32, u32>,
    normals: Vec<DVec3>,
    mirror: Option<Vec<u32>>,
    masks: &'a [MaskSpec],
    /// Weight maps given in the rig, dense.
    rig_maps: HashMap<String, Vec<f64>>,
    /// Whether `L` / `R` entries make their mirror image too ([`RigFile::mirror`]).
    mirrors: bool,
    mask_cache: std::sync::Mutex<HashMap<String, Vec<bool>>>,
    /// The factor on the rig's absolute lengths ([`RigFile::size_by`]; 1 without).
    size: f64,
    /// The head's directions ([`RigFile::frame`]).
    frame: Frame,
}

impl<'a> Context<'a> {
    fn new(rig: &'a RigFile, origin: &'a str, mesh: &'a Mesh, facs: &'a Facs) -> Result<Context<'a>> {
        let hm08 = match (&mesh.hm08_index, rig.vertex_ids) {
            (Some(table), VertexIds::Hm08) => table.iter().enumerate().map(|(i, &h)| (h, i as u32)).collect(),
            _ => HashMap::new(),
        };
        let needs_mirror = rig
            .linear
            .iter()
            .map(|s| s.side)
            .chain(rig.sphincters.iter().map(|s| s.side))
            .chain(rig.bulges.iter().map(|s| s.side))
            .chain(rig.eyes.iter().map(|s| s.side))
            .any(|s| s != Side::Mid)
            && rig.mirror;
        let mut rig_maps = HashMap::new();
        for (i, m) in rig.weight_maps.iter().enumerate() {
            let mut dense = vec![0.0; mesh.positions.len()];
            for &(v, w) in m.values.iter().flatten() {
                let n = dense.len();
                *dense.get_mut(v as usize).ok_or_else(|| {
                    Error::input(
                        origin,
                        format!("weight_map[{i}] ({}): vertex {v} out of range (mesh has {n} vertices)", m.name),
                    )
                })? = w;
            }
            rig_maps.insert(m.name.clone(), dense);
        }
        let mirror = if needs_mirror { Some(mesh.mirror_table(1e-4 * mesh.head_height())?) } else { None };
        let size = match &rig.size_by {
            None => 1.0,
            Some(by) => {
                let joint = |name: &str| {
                    mesh.joints.get(name).copied().ok_or_else(|| {
                        Error::input(
                            origin,
                            format!("size_by: the mesh has no joint `{name}`; remove size_by or add the joint"),
                        )
                    })
                };
                let d = joint(&by.joints[0])?.distance(joint(&by.joints[1])?);
                let size = d / by.reference;
                if !(size.is_finite() && (0.25..=4.0).contains(&size)) {
                    return Err(Error::input(
                        origin,
                        format!(
                            "size_by: joints {} and {} are {d} apart, {size:.3} × the reference {}; expected 0.25-4 ×",
                            by.joints[0], by.joints[1], by.reference
                        ),
                    ));
                }
                size
            }
        };
        let frame = match &rig.frame {
            None => Frame::default(),
            Some(f) => {
                let bad = |m: &str| Error::input(origin, format!("frame: {m}"));
                let up = DVec3::from(f.up).try_normalize().ok_or_else(|| bad("up is a zero vector"))?;
                let front = DVec3::from(f.front).try_normalize().ok_or_else(|| bad("front is a zero vector"))?;
                if up.dot(front).abs() > 1e-6 {
                    return Err(bad("up and front must be orthogonal"));
                }
                Frame { left: up.cross(front), up, front }
            }
        };
        Ok(Context {
            frame,
            origin,
            mesh,
            facs,
            ids: rig.vertex_ids,
            hm08,
            normals: mesh.vertex_normals(&mesh.positions),
            mirror,
            masks: &rig.masks,
            rig_maps,
            mirrors: rig.mirror,
            mask_cache: Default::default(),
            size,
        })
    }

    fn err(&self, at: &str, message: impl std::fmt::Display) -> Error {
        let sep = if at.is_empty() { "" } else { ": " };
        Error::input(self.origin, format!("{at}{sep}{message}"))
    }

    /// The instance names an entry creates, each with whether it is the mirror image.
    fn instances(&self, at: &str, kind: &str, side: Side, model: MuscleModel) -> Result<Vec<(String, bool)>> {
        let k = self.facs.muscle(kind).ok_or_else(|| {
            let known: Vec<_> = self.facs.muscles.iter().filter(|m| m.model == model).map(|m| m.id.as_str()).collect();
            // Tables written before the built-in ones gained a kind (`--facs`).
            let hint = if Facs::builtin().muscle(kind).is_some() {
                " (the built-in tables have it: copy its [[muscle]] entry from assets/facs.toml into your --facs file)"
            } else {
                ""
            };
            self.err(at, format!("unknown muscle `{kind}`{hint}; expected one of: {}", known.join(", ")))
        })?;
        if k.model != model {
            return Err(self.err(at, format!("muscle `{kind}` uses the {:?} model, not this one", k.model)));
        }
        match (k.paired, side) {
            (false, Side::Mid) => Ok(vec![(kind.to_string(), false)]),
            (true, Side::L) if !self.mirrors => Ok(vec![(format!("{kind}_L"), false)]),
            (true, Side::R) if !self.mirrors => Ok(vec![(format!("{kind}_R"), false)]),
            (true, Side::L) => Ok(vec![(format!("{kind}_L"), false), (format!("{kind}_R"), true)]),
            (true, Side::R) => Ok(vec![(format!("{kind}_R"), false), (format!("{kind}_L"), true)]),
            (true, Side::Mid) => {
                Err(self.err(at, format!("`{kind}` is paired: give side = \"L\" or \"R\" and it is mirrored")))
            }
            (false, _) => Err(self.err(at, format!("`{kind}` is a single mid-plane muscle: give side = \"mid\""))),
        }
    }

    /// The rig's recruited muscles, checked: each recruiting kind given once, a
    /// muscle the rig places; each recruited kind another placed muscle that
    /// recruits none itself, its share within 0–1. A paired kind recruits the same
    /// side's instance, or the one mid-plane instance of an unpaired kind.
    fn recruits(&self, specs: &[RecruitSpec], muscles: &[Muscle]) -> Result<Vec<Recruit>> {
        let mut out = Vec::new();
        for (i, spec) in specs.iter().enumerate() {
            let at = format!("recruit[{i}] ({})", spec.muscle);
            if specs[..i].iter().any(|s| s.muscle == spec.muscle) {
                return Err(self.err(&at, "the muscle is given twice"));
            }
            let by: Vec<usize> = (0..muscles.len()).filter(|&m| muscles[m].kind == spec.muscle).collect();
            if by.is_empty() {
                return Err(self.err(&at, format!("`{}`: not a muscle this rig places", spec.muscle)));
            }
            for (kind, &share) in &spec.add {
                let field = format!("{at}.add.{kind}");
                if !(0.0..=1.0).contains(&share) {
                    return Err(self.err(&field, format!("share {share}: expected 0 to 1")));
                }
                if kind == &spec.muscle || specs.iter().any(|s| &s.muscle == kind) {
                    return Err(self.err(&field, format!("`{kind}` recruits muscles itself: recruits do not chain")));
                }
                for &b in &by {
                    let suffix = muscles[b].name.strip_prefix(spec.muscle.as_str()).unwrap_or("");
                    let found = muscles
                        .iter()
                        .position(|m| &m.kind == kind && (m.name == format!("{kind}{suffix}") || m.name == *kind));
                    let Some(m) = found else {
                        return Err(self.err(
                            &field,
                            format!("`{kind}`: the rig places no instance of it beside `{}`", muscles[b].name),
                        ));
                    };
                    out.push(Recruit {
                        by: muscles[b].name.clone(),
                        muscle: muscles[m].name.clone(),
                        share,
                        indices: (b, m),
                    });
                }
            }
        }
        Ok(out)
    }

    /// The rig's additions to Action Units' recipes, checked: each AU given once;
    /// each kind a muscle the rig places, its summed rate within the model's range
    /// (a mid-plane kind added to a paired AU is shared by the sides,
    /// [`Facs::shared_by_sides`]). An AU the tables lack is skipped, so the rig
    /// works with tables of other AUs (`--facs`).
    fn action_unit_additions(
        &self,
        specs: &[ActionUnitSpec],
        muscles: &[Muscle],
    ) -> Result<BTreeMap<u32, BTreeMap<String, f64>>> {
        let mut out = BTreeMap::new();
        for (i, spec) in specs.iter().enumerate() {
            let at = format!("action_unit[{i}] (AU{})", spec.au);
            if specs[..i].iter().any(|s| s.au == spec.au) {
                return Err(self.err(&at, "the AU is given twice"));
            }
            let Ok(au) = self.facs.action_unit(spec.au) else { continue };
            for (kind, add) in &spec.add {
                let field = format!("{at}.add.{kind}");
                if !muscles.iter().any(|m| &m.kind == kind) {
                    let what = if kind == "jaw" || crate::model::pose::MOTION_KINDS.contains(&kind.as_str()) {
                        "the jaw's and the eyes' motions cannot be added to an AU, only muscles"
                    } else {
                        "not a muscle this rig places"
                    };
                    return Err(self.err(&field, format!("`{kind}`: {what}")));
                }
                let sum = au.rates.get(kind).copied().unwrap_or(0.0) + add;
                if sum.abs() > Pose::MAX_CONTRACTION {
                    return Err(self.err(
                        &field,
                        format!(
                            "with the tables' rate the AU contracts `{kind}` at {sum}: expected -{m} to {m}",
                            m = Pose::MAX_CONTRACTION
                        ),
                    ));
                }
            }
            out.insert(spec.au, spec.add.clone());
        }
        Ok(out)
    }

    fn vertex(&self, at: &str, v: u32, mirrored: bool) -> Result<u32> {
        let n = self.mesh.positions.len();
        let idx = match (self.ids, self.hm08.is_empty()) {
            (VertexIds::Hm08, false) => *self.hm08.get(&v).ok_or_else(|| {
                self.err(
                    at,
                    format!(
                        "hm08 vertex {v} is not part of the mesh ({n} vertices kept from hm08)"
                    ),
                )
            })?,
            _ if (v as usize) < n => v,
            _ => {
                return Err(self.err(
                    at,
                    format!(
                        "vertex {v} out of range (mesh has {n} vertices){}",
                        if self.ids == VertexIds::Hm08 {
                            "; the rig uses hm08 ids and this mesh has no hm08 table, so it must be a whole MakeHuman body in hm08 order (else write vertex_ids = \"mesh\")"
                        } else {
                            ""
                        }
                    ),
                ))
            }
        };
        Ok(match (mirrored, &self.mirror) {
            (true, Some(m)) => m[idx as usize],
            _ => idx,
        })
    }

    fn point(&self, at: &str, p: &PointSpec, mirrored: bool) -> Result<DVec3> {
        let flip = |v: DVec3| {
            if mirrored {
                DVec3::new(-v.x, v.y, v.z)
            } else {
                v
            }
        };
        let given = [p.vertex.is_some(), p.vertices.is_some(), p.joint.is_some(), p.sphere.is_some(), p.xyz.is_some()];
        if given.iter().filter(|g| **g).count() != 1 {
            return Err(self.err(at, "give exactly one of vertex, vertices, joint, sphere, xyz"));
        }
        let blend: Vec<(u32, f64)> = match (&p.vertex, &p.vertices) {
            (Some(v), _) => vec![(self.vertex(at, *v, mirrored)?, 1.0)],
            (_, Some(list)) => {
                list.iter().map(|&(v, w)| Ok((self.vertex(at, v, mirrored)?, w))).collect::<Result<_>>()?
            }
            _ => Vec::new(),
        };
        let base = if let Some(name) = &p.joint {
            let name = if mirrored { mirror_name(name) } else { name.clone() };
            *self.mesh.joints.get(&name).ok_or_else(|| {
                self.err(
                    at,
                    format!(
                        "the mesh has no joint `{name}`; it has: {}. Give the point with vertex, vertices or xyz instead",
                        few(&self.mesh.joints.keys().map(String::as_str).collect::<Vec<_>>())
                    ),
                )
            })?
        } else if let Some(name) = &p.sphere {
            let name = if mirrored { mirror_name(name) } else { name.clone() };
            let group = self.mesh.group(&name).ok_or_else(|| {
                self.err(
                    at,
                    format!("sphere: the mesh has no group `{name}`; give the point with joint or vertices instead"),
                )
            })?;
            let points = &self.mesh.positions[group.vertices.start as usize..group.vertices.end as usize];
            fit_sphere(points)
                .ok_or_else(|| self.err(at, format!("sphere: the vertices of `{name}` do not fit a sphere")))?
                .0
        } else if let Some(xyz) = p.xyz {
            flip(DVec3::from(xyz))
        } else {
            let total: f64 = blend.iter().map(|b| b.1).sum();
            if total.is_nan() || total <= 0.0 {
                return Err(self.err(at, "vertex weights must sum to a positive number"));
            }
            let pos = blend.iter().map(|&(v, w)| self.mesh.positions[v as usize] * w).sum::<DVec3>() / total;
            let normal = blend.iter().map(|&(v, w)| self.normals[v as usize] * w).sum::<DVec3>().normalize_or_zero();
            pos + normal * (p.normal_offset * self.size)
        };
        let out = base + flip(DVec3::from(p.offset) * self.size);
        if !out.is_finite() {
            return Err(self.err(at, "point is not finite"));
        }
        Ok(out)
    }

    /// Per-vertex membership of `groups` (group names or mask names).
    fn selection(&self, at: &str, groups: &[String]) -> Result<Vec<bool>> {
        let mut sel = vec![false; self.mesh.positions.len()];
        for name in groups {
            if let Some(g) = self.mesh.group(name) {
                sel[g.vertices.start as usize..g.vertices.end as usize].fill(true);
            } else if let Some(mask) = self.masks.iter().find(|m| &m.name == name) {
                if at.matches("mask `").count() > self.masks.len() {
                    return Err(self.err(at, format!("mask `{name}` refers to itself through its groups")));
                }
                // Each mask is resolved once: masks naming masks (many times each)
                // would otherwise take exponential time.
                let cached = self.mask_cache.lock().unwrap_or_else(|p| p.into_inner()).get(name).cloned();
                let inner = match cached {
                    Some(inner) => inner,
                    None => {
                        let weights = self.weight_map(at, &mask.weight_map)?;
                        let groups = self.selection(&format!("{at}: mask `{name}`"), &mask.groups)?;
                        let inner: Vec<bool> = (0..groups.len())
                            .map(|i| groups[i] && weights[i] >= mask.min && weights[i] < mask.max)
                            .collect();
                        self.mask_cache.lock().unwrap_or_else(|p| p.into_inner()).insert(name.clone(), inner.clone());
                        inner
                    }
                };
                for (s, m) in sel.iter_mut().zip(&inner) {
                    *s |= *m;
                }
            } else {
                let groups: Vec<_> = self
                    .mesh
                    .groups
                    .iter()
                    .map(|g| g.name.as_str())
                    .chain(self.masks.iter().map(|m| m.name.as_str()))
                    .collect();
                return Err(self.err(
                    at,
                    format!(
                        "unknown group `{name}`; the mesh and rig have: {}. An hm08 rig needs a MakeHuman character (recognised by topology); for another mesh use the group names it has",
                        few(&groups)
                    ),
                ));
            }
        }
        Ok(sel)
    }

    fn weight_map(&self, at: &str, name: &str) -> Result<&Vec<f64>> {
        self.rig_maps
            .get(name)
            .or_else(|| self.mesh.weight_maps.get(name))
            .ok_or_else(|| self.err(at, format!("the mesh has no weight map `{name}`")))
    }

    fn zone(&self, at: &str, groups: &[String], reaches: impl Fn(DVec3) -> bool) -> Result<Vec<u32>> {
        let sel = self.selection(at, groups)?;
        Ok((0..self.mesh.positions.len() as u32)
            .filter(|&v| sel[v as usize] && reaches(self.mesh.positions[v as usize]))
            .collect())
    }

    fn linear(&self, at: &str, name: String, s: &LinearSpec, mirrored: bool) -> Result<Muscle> {
        let v1 = self.point(&format!("{at}.v1"), &s.v1, mirrored)?;
        let v2 = self.point(&format!("{at}.v2"), &s.v2, mirrored)?;
        let len = v1.distance(v2);
        if len <= 1e-9 * self.mesh.head_height() {
            return Err(self.err(at, "zero-length muscle: v1 and v2 coincide"));
        }
        if !(s.half_angle_deg > 0.0 && s.half_angle_deg < 180.0) {
            return Err(self.err(at, format!("half_angle_deg {} must lie in (0, 180)", s.half_angle_deg)));
        }
        if !(s.rs > 0.0 && s.rf > s.rs && s.rf.is_finite()) {
            return Err(self.err(at, format!("need 0 < rs < rf, got rs = {}, rf = {}", s.rs, s.rf)));
        }
        positive(s.scale).map_err(|_| self.err(at, format!("scale {} must be positive", s.scale)))?;
        let m = LinearMuscle {
            v1,
            v2,
            half_angle: s.half_angle_deg.to_radians(),
            rs: s.rs * len,
            rf: s.rf * len,
            scale: s.scale * len,
            falloff: s.falloff,
        };
        let vertices = self.zone(at, &s.groups, |p| m.weight(p) > 0.0)?;
        Ok(self.muscle(name, &s.muscle, Shape::Linear(m), vertices))
    }

    fn sphincter(&self, at: &str, name: String, s: &SphincterSpec, mirrored: bool) -> Result<Muscle> {
        let centre = self.point(&format!("{at}.centre"), &s.centre, mirrored)?;
        let axis = |a: [f64; 3], what: &str| {
            DVec3::from(a).try_normalize().ok_or_else(|| self.err(at, format!("{what} is a zero vector")))
        };
        let (mut x, mut y) = (axis(s.x_axis, "x_axis")?, axis(s.y_axis, "y_axis")?);
        if x.dot(y).abs() > 1e-6 {
            return Err(self.err(at, "x_axis and y_axis must be orthogonal"));
        }
        if mirrored {
            // Reflect through x = 0 and flip x̂ so that x̂ × ŷ still points out of the face.
            x = DVec3::new(x.x, -x.y, -x.z);
            y = DVec3::new(-y.x, y.y, y.z);
        }
        if !(s.lx > 0.0 && s.ly > 0.0 && s.lx.is_finite() && s.ly.is_finite()) {
            return Err(self.err(at, format!("zero or negative semi-axis: lx = {}, ly = {}", s.lx, s.ly)));
        }
        if s.depth.iter().any(|d| d.is_nan()) || s.depth[0] >= s.depth[1] {
            return Err(self.err(at, format!("depth {:?} must be [min, max] with min < max", s.depth)));
        }
        positive(s.scale).map_err(|_| self.err(at, format!("scale {} must be positive", s.scale)))?;
        if !(s.core >= 0.0 && s.core.is_finite()) {
            return Err(self.err(at, format!("core {} must be 0 or positive", s.core)));
        }
        for (field, v) in
            [("lid_line", s.lid_line), ("lid_sag", s.lid_sag), ("press", s.press), ("press_fade", s.press_fade)]
        {
            if !v.is_finite() || (v != 0.0 && s.direction != Direction::Lid) {
                return Err(self.err(at, format!("{field} {v} needs direction = \"lid\" and a finite value")));
            }
        }
        if s.press_power != 1.0 && (s.direction != Direction::Lid || s.press_fade == 0.0) {
            return Err(
                self.err(at, format!("press_power {} needs direction = \"lid\" and a press_fade", s.press_power))
            );
        }
        // A lid's vertex pair (`corners`, `opening`): rest positions from O, and how
        // far apart they are along `axis` (which must be more than nothing, else
        // the error says `fails`).
        let lid_points = |field: &str, pair: [LidPoint; 2]| -> Result<[DVec3; 2]> {
            let [a, b] = pair.map(|p| {
                let spec = match p {
                    LidPoint::Vertex(v) => PointSpec { vertex: Some(v), ..Default::default() },
                    LidPoint::Xyz(xyz) => PointSpec { xyz: Some(xyz), ..Default::default() },
                };
                self.point(&format!("{at}.{field}"), &spec, mirrored)
            });
            Ok([a?, b?])
        };
        let lid_pair = |field: &str, pair: [LidPoint; 2], axis: DVec3, fails: &str| -> Result<([DVec3; 2], f64)> {
            if s.direction != Direction::Lid {
                return Err(self.err(at, format!("{field} needs direction = \"lid\"")));
            }
            let [a, b] = lid_points(field, pair)?.map(|p| p - centre);
            let apart = (b - a).dot(axis).abs();
            if !(apart > 0.0 && apart.is_finite()) {
                return Err(self.err(at, format!("{field} {pair:?} {fails}")));
            }
            Ok(([a, b], apart))
        };
        if s.corner_tilt {
            let Some(pair) = s.corners else { return Err(self.err(at, "corner_tilt needs corners")) };
            // The corners' tilt in the plane: x̂ turns by it (its `tilt_share`) about
            // n̂, so both corners have the same height along the turned ŷ.
            let [a, b] = lid_points("corners", pair)?;
            let along = b - a;
            if along.dot(x) != 0.0 {
                let (sin, cos) = (s.tilt_share * (along.dot(y) / along.dot(x)).atan()).sin_cos();
                (x, y) = (x * cos + y * sin, y * cos - x * sin);
            }
        }
        let n = x.cross(y);
        if s.edge_rings > MAX_SPREAD {
            return Err(self.err(at, format!("edge_rings {} is more than {MAX_SPREAD}", s.edge_rings)));
        }
        if !(0.0..=4.0).contains(&s.margin_reach) {
            return Err(self.err(at, format!("margin_reach {} is not from 0 to 4", s.margin_reach)));
        }
        let (centre, lx, lid_line, wrap, outer) = match s.corners {
            None if s.wrap != [0.0; 2] => return Err(self.err(at, "wrap needs corners")),
            None if s.edge_rings > 0 => return Err(self.err(at, "edge_rings needs corners")),
            None if s.margin_reach > 0.0 => return Err(self.err(at, "margin_reach needs corners")),
            None => (centre, s.lx * self.size, s.lid_line * self.size, None, 0.0),
            Some(pair) => {
                let ([a, b], width) = lid_pair("corners", pair, x, "are not apart along x_axis")?;
                let shift = (a + b).dot(x) / 2.0;
                // Each corner's radius about the y axis through the shifted centre (at
                // least half the corners' distance, so never 0) and its side's wrap,
                // ordered by the side of the centre it lies on.
                let side = |c: DVec3, wrap: f64| ((c.dot(x) - shift).hypot(c.dot(n)), wrap);
                let (sa, sb) = (side(a, s.wrap[0]), side(b, s.wrap[1]));
                let wrap = (s.wrap != [0.0; 2]).then_some(if a.dot(x) < b.dot(x) { [sa, sb] } else { [sb, sa] });
                let centre = centre + shift * x;
                // The outer corner's side of the shifted centre along x̂ (its sign).
                let outer = (b.dot(x) - shift).signum();
                (centre, s.lx * width / 2.0, (a + b).dot(y) / 2.0 + s.lid_line * self.size, wrap, outer)
            }
        };
        let (scale, ly) = match s.opening {
            None => (s.scale * s.ly * self.size, s.ly * self.size),
            Some(pair) => {
                let (_, height) = lid_pair("opening", pair, y, "is not open along y_axis")?;
                (s.scale * height, s.ly * height)
            }
        };
        let sp = Sphincter {
            centre,
            x_axis: x,
            y_axis: y,
            lx,
            ly,
            part: s.part,
            depth: s.depth.map(|d| d * self.size),
            scale,
            core: s.core * self.size,
            direction: s.direction,
            falloff: s.falloff,
            lid_line,
            lid_sag: s.lid_sag * self.size,
            press: s.press * self.size,
            press_fade: s.press_fade,
            press_power: s.press_power,
            protrude: s.protrude,
            opens: s.opens,
            wrap,
        };
        if s.edge_rings == 0 && s.margin_reach == 0.0 {
            let vertices = self.zone(at, &s.groups, |p| sp.weight(p) > 0.0)?;
            return Ok(self.muscle(name, &s.muscle, Shape::Sphincter(sp), vertices));
        }
        let corners = match s.corners {
            Some(pair) if s.margin_reach > 0.0 => Some(lid_points("corners", pair)?),
            _ => None,
        };
        let (vertices, weights, closing) = self.edge_faded(at, s, &sp, outer, corners)?;
        Ok(Muscle { weights, closing, ..self.muscle(name, &s.muscle, Shape::Sphincter(sp), vertices) })
    }

    /// A lid's zone with its falloff beside the outer corner measured on the mesh
    /// ([`SphincterSpec::edge_rings`], MODEL.md §2d): on the side of the centre
    /// where the outer corner lies (`outer`, the sign of its Px), the vertices
    /// within `edge_rings` edges of the zone's edge (where the sphincter spans, in
    /// its depth range and above the lid line, but the ellipse does not reach),
    /// inside it and past it, relax (2 · rings)² times to the mean of their
    /// neighbours, never below their own falloff. Then, with `margin_reach` and
    /// the `corners` (rest positions), the margin's vertices ([`Points::lid_margin`])
    /// on the other side of the centre whose weight falls short of it are raised
    /// to the falloff that reaches ([`Sphincter::weight_to_reach`]), and the
    /// vertices within [`MARGIN_RINGS`] of them relax again: the falloff while the lid
    /// closes. The zone's vertices, their weights and (empty when no margin vertex
    /// is raised) their closing weights, in vertex order.
    fn edge_faded(
        &self,
        at: &str,
        s: &SphincterSpec,
        sp: &Sphincter,
        outer: f64,
        corners: Option<[DVec3; 2]>,
    ) -> Result<(Vec<u32>, Vec<f64>, Vec<f64>)> {
        let sel = self.selection(at, &s.groups)?;
        let rest = &self.mesh.positions;
        let raw: Vec<f64> = (0..rest.len()).map(|v| if sel[v] { sp.weight(rest[v]) } else { 0.0 }).collect();
        let outer_side = |v: usize| (rest[v] - sp.centre).dot(sp.x_axis) * outer > 0.0;
        let zone = |v: usize| raw[v] > 0.0;
        // Past the edge: where the sphincter spans but its ellipse does not reach
        // (not the lid's lining behind its depth range, nor the skin below the line).
        let beyond = |v: usize| !zone(v) && sp.spans(rest[v]);
        let past = self.rings((0..rest.len()).filter(|&v| zone(v)), s.edge_rings, &sel, |v| outer_side(v) && beyond(v));
        let inside = self
            .rings((0..rest.len()).filter(|&v| sel[v] && beyond(v)), s.edge_rings, &sel, |v| outer_side(v) && zone(v));
        let band: Vec<bool> = past.iter().zip(&inside).map(|(&a, &b)| a || b).collect();
        let w = self.smoothed(raw, &sel, &band, (2 * s.edge_rings).pow(2));
        let mut closing = w.clone();
        // The margin's vertices that fall short, raised; the lid round them (its own
        // half, in its depth range) relaxes again, never below what it has.
        let short: Vec<usize> = corners
            .map(|c| self.lid_margin(sp, &sel, c))
            .unwrap_or_default()
            .into_iter()
            .filter(|&v| {
                if outer_side(v) {
                    return false;
                }
                let reach = sp.weight_to_reach(rest[v], s.margin_reach);
                let short = reach > closing[v];
                closing[v] = closing[v].max(reach);
                short
            })
            .collect();
        let keep = |w: &[f64], zone: &[usize]| zone.iter().map(|&v| w[v]).collect::<Vec<f64>>();
        if short.is_empty() {
            let zone: Vec<usize> = (0..rest.len()).filter(|&v| w[v] > 0.0).collect();
            return Ok((zone.iter().map(|&v| v as u32).collect(), keep(&w, &zone), Vec::new()));
        }
        let around = self.rings(short.iter().copied(), MARGIN_RINGS, &sel, |v| sp.spans(rest[v]));
        let closing = self.smoothed(closing, &sel, &around, (2 * MARGIN_RINGS).pow(2));
        let zone: Vec<usize> = (0..rest.len()).filter(|&v| closing[v] > 0.0).collect();
        Ok((zone.iter().map(|&v| v as u32).collect(), keep(&w, &zone), keep(&closing, &zone)))
    }

    /// A lid part's margin on the mesh: the shortest path between the vertices
    /// nearest the two `corners` (rest positions) over the selected vertices the
    /// part spans (its half, in its depth range), each edge as long as it is seen
    /// along the plane's normal. The eye's opening is the gap the path goes round,
    /// and the lid's lining behind its margin is seen above it, so the path runs
    /// along the margin's row (its first vertex after a corner and its last before
    /// the other). The corners themselves are left out; empty when no path joins
    /// them.
    fn lid_margin(&self, sp: &Sphincter, sel: &[bool], corners: [DVec3; 2]) -> Vec<usize> {
        let rest = &self.mesh.positions;
        let n = sp.normal();
        let seen: Vec<DVec3> = rest.iter().map(|&p| p - n * (p - sp.centre).dot(n)).collect();
        let nearest = |c: DVec3| {
            (0..rest.len()).filter(|&v| sel[v]).min_by(|&a, &b| rest[a].distance(c).total_cmp(&rest[b].distance(c)))
        };
        let (Some(from), Some(to)) = (nearest(corners[0]), nearest(corners[1])) else { return Vec::new() };
        let open = |v: usize| sel[v] && (v == from || v == to || sp.spans(rest[v]));
        let neighbours = vertex_neighbours(&self.mesh.triangles(), rest.len(), |v| open(v as usize));
        let mut previous = HashMap::new();
        crate::input::mesh::shortest_paths(
            &seen,
            |v| neighbours[v as usize].iter().copied(),
            &[(from as u32, 0.0)],
            f64::INFINITY,
            |v, _, prev| {
                if let Some(p) = prev {
                    previous.insert(v, p);
                }
                v as usize == to
            },
        );
        let mut path = Vec::new();
        let mut v = to as u32;
        while let Some(&p) = previous.get(&v) {
            if p as usize == from {
                return path;
            }
            path.push(p as usize);
            v = p;
        }
        Vec::new()
    }

    fn bulge(&self, at: &str, name: String, s: &BulgeSpec, mirrored: bool) -> Result<Muscle> {
        let centre = self.point(&format!("{at}.centre"), &s.centre, mirrored)?;
        let axis = s
            .axis
            .map(|a| {
                let a = DVec3::from(a).try_normalize().ok_or_else(|| self.err(at, "axis is a zero vector"))?;
                Ok(if mirrored { DVec3::new(-a.x, a.y, a.z) } else { a })
            })
            .transpose()?;
        let b = Bulge { centre, radius: s.radius * self.size, scale: s.scale * self.size, axis };
        let vertices = self.zone(at, &s.groups, |p| b.weight(p) > 0.0)?;
        Ok(self.muscle(name, &s.muscle, Shape::Bulge(b), vertices))
    }

    fn muscle(&self, name: String, kind: &str, shape: Shape, vertices: Vec<u32>) -> Muscle {
        let region = self.facs.muscle(kind).expect("kind checked").region;
        Muscle { name, kind: kind.to_string(), region, shape, vertices, weights: Vec::new(), closing: Vec::new() }
    }

    /// The eye an entry describes and its mirror image, each with its side (0 = L).
    fn eyes(&self, at: &str, e: &EyeSpec) -> Result<Vec<(usize, Eye)>> {
        let side = match e.side {
            Side::L => 0,
            Side::R => 1,
            Side::Mid => return Err(self.err(at, "give side = \"L\" or \"R\"; the other eye is mirrored")),
        };
        let sides = if self.mirrors { &[(side, false), (1 - side, true)][..] } else { &[(side, false)][..] };
        sides
            .iter()
            .copied()
            .map(|(side, mirrored)| {
                let centre = self.point(&format!("{at}.centre"), &e.centre, mirrored)?;
                let groups: Vec<String> =
                    e.groups.iter().map(|g| if mirrored { mirror_name(g) } else { g.clone() }).collect();
                let sel = self.selection(at, &groups)?;
                let vertices: Vec<u32> = (0..sel.len() as u32).filter(|&v| sel[v as usize]).collect();
                if vertices.is_empty() {
                    return Err(self.err(at, format!("groups {groups:?} hold no vertex")));
                }
                Ok((side, Eye { centre, vertices, frame: self.frame }))
            })
            .collect()
    }

    fn jaw(&self, j: &JawSpec) -> Result<Jaw> {
        let at = "jaw";
        let pivot = self.point("jaw.pivot", &j.pivot, false)?;
        let axis = DVec3::from(j.axis).try_normalize().ok_or_else(|| self.err(at, "axis is a zero vector"))?;
        if !(j.l > 0.0 && j.big_l > j.l && j.big_l.is_finite()) {
            return Err(self.err(at, format!("need 0 < l < L, got l = {}, L = {}", j.l, j.big_l)));
        }
        let sel = self.selection(at, &j.groups)?;
        let weights = j.weight_map.as_deref().map(|w| self.weight_map(at, w)).transpose()?;
        if let Some([full, none]) = j.height_band {
            if !(full.is_finite() && none.is_finite() && full < none) {
                return Err(self.err(at, format!("height_band [{full}, {none}] must be [full, none] with full < none")));
            }
        }
        let band = |y: f64| j.height_band.map_or(1.0, |[full, none]| ((none - y) / (none - full)).clamp(0.0, 1.0));
        let d_origin = j.d_origin.as_ref().map(|p| self.point("jaw.d_origin", p, false)).transpose()?;
        let d = |p: DVec3| d_origin.map_or((p - pivot).dot(axis).abs(), |o| p.distance(o));
        if let Some(spread) = &j.spread {
            if !(1..=MAX_SPREAD).contains(&spread.rings) {
                return Err(self.err(at, format!("spread.rings {} is not from 1 to {MAX_SPREAD}", spread.rings)));
            }
        }
        if j.smooth > MAX_SMOOTH {
            return Err(self.err(at, format!("smooth {} is more than {MAX_SMOOTH} passes", j.smooth)));
        }
        let still = j
            .still_above
            .as_ref()
            .map(|s| {
                let centre = self.point("jaw.still_above.centre", &s.centre, false)?;
                Ok((centre, s.lx * self.size, s.dy * self.size, s.feather * self.size))
            })
            .transpose()?;
        let moves = |p: DVec3| still.is_none_or(|(c, lx, dy, _)| (p.x - c.x).abs() >= lx || p.y - c.y <= dy);
        // The share of its weight a vertex keeps beside the still skin: a smoothstep
        // from 0 at the box to 1 at `feather` from it (MODEL.md §3b).
        let feathered = |p: DVec3| {
            still.map_or(1.0, |(c, lx, dy, feather)| {
                if feather <= 0.0 {
                    return 1.0;
                }
                let across = ((p.x - c.x).abs() - lx).max(0.0);
                let below = (dy - (p.y - c.y)).max(0.0);
                crate::model::smoothstep(across.hypot(below) / feather)
            })
        };
        let raw: Vec<f64> = (0..self.mesh.positions.len())
            .map(|v| {
                let p = self.mesh.positions[v];
                if sel[v] && moves(p) {
                    weights.map_or(1.0, |w| w[v]) * band(p.y)
                } else {
                    0.0
                }
            })
            .collect();
        let spread = self.spread(j, &raw, &sel, &moves)?;
        let relaxes: Vec<bool> = raw.iter().zip(&spread).map(|(&x, &free)| free || (x > 0.0 && x < 1.0)).collect();
        let smoothed = self.smoothed(raw, &sel, &relaxes, j.smooth);
        let region = (0..self.mesh.positions.len())
            .filter(|&v| sel[v])
            .map(|v| (v as u32, smoothed[v] * feathered(self.mesh.positions[v])))
            .filter(|&(v, w)| w > 0.0 && w >= j.min_weight && d(self.mesh.positions[v as usize]) <= j.big_l * self.size)
            .collect();
        let rigid_sel = self.selection(at, &j.rigid_groups)?;
        let rigid: Vec<u32> =
            (0..self.mesh.positions.len() as u32).filter(|&v| rigid_sel[v as usize] && !sel[v as usize]).collect();
        let seal = j
            .seal
            .as_ref()
            .map(|s| {
                let centre = self.point("jaw.seal.centre", &s.centre, false)?;
                Ok(Seal { centre, lx: s.lx * self.size, ly: s.ly * self.size, frame: self.frame })
            })
            .transpose()?;
        let level = self.level(j, &rigid, axis)?;
        Ok(Jaw {
            pivot,
            axis,
            l: j.l * self.size,
            big_l: j.big_l * self.size,
            region,
            rigid,
            level,
            d_origin,
            seal,
            frame: self.frame,
        })
    }

    /// The jaw's rigid parts that keep level ([`JawSpec::level_groups`]): their
    /// vertices among `rigid` and their frontmost point (along `axis` × up).
    fn level(&self, j: &JawSpec, rigid: &[u32], axis: DVec3) -> Result<Option<Level>> {
        let at = "jaw.level";
        if !(0.0..=1.0).contains(&j.level) {
            return Err(self.err(at, format!("{} is not a share from 0 to 1", j.level)));
        }
        if j.level_groups.is_empty() {
            return Ok(None);
        }
        let sel = self.selection("jaw.level_groups", &j.level_groups)?;
        let vertices: Vec<u32> = rigid.iter().copied().filter(|&v| sel[v as usize]).collect();
        if vertices.is_empty() {
            return Err(self.err("jaw.level_groups", "selects no vertex of rigid_groups"));
        }
        let up = self.frame.up;
        let forward = axis.cross((up - up.dot(axis) * axis).normalize_or_zero());
        let at_rest = |v: &u32| self.mesh.positions[*v as usize];
        let tip = vertices.iter().map(at_rest).max_by(|a, b| a.dot(forward).total_cmp(&b.dot(forward)));
        Ok(tip.map(|tip| Level { vertices, tip, share: j.level }))
    }
}

/// The most smoothing passes a jaw may ask for.
const MAX_SMOOTH: u32 = 200;
/// The most rings a jaw's region may spread by.
const MAX_SPREAD: u32 = 20;

/// How many edge rings round a lid's raised margin relax with it (`margin_reach`):
/// on a coarse remesh 5 rings cover most of the lid, and 1–3 close it alike.
const MARGIN_RINGS: u32 = 2;

impl Context<'_> {
    /// The vertices of weight 0 that the region spreads into ([`JawSpec::spread`]):
    /// selected, moving (not kept still), lower than `spread.below` and within
    /// `spread.rings` edges of a vertex of positive weight.
    fn spread(&self, j: &JawSpec, raw: &[f64], sel: &[bool], moves: &dyn Fn(DVec3) -> bool) -> Result<Vec<bool>> {
        let Some(spread) = &j.spread else { return Ok(vec![false; raw.len()]) };
        let below = self.point("jaw.spread.below", &spread.below, false)?;
        let up = self.frame.up;
        let open = |v: usize| {
            let p = self.mesh.positions[v];
            raw[v] <= 0.0 && moves(p) && (p - below).dot(up) < 0.0
        };
        Ok(self.rings((0..raw.len()).filter(|&v| raw[v] > 0.0), spread.rings, sel, open))
    }

    /// The selected vertices that `open` admits within `rings` edges of a vertex of
    /// `seeds`, over edges between selected vertices and through admitted vertices
    /// only (the seeds themselves unless admitted).
    fn rings(
        &self,
        seeds: impl Iterator<Item = usize>,
        rings: u32,
        sel: &[bool],
        open: impl Fn(usize) -> bool,
    ) -> Vec<bool> {
        let mut reached = vec![false; sel.len()];
        let neighbours = vertex_neighbours(&self.mesh.triangles(), sel.len(), |v| sel[v as usize]);
        let mut ring: Vec<usize> = seeds.collect();
        for _ in 0..rings {
            let mut next = Vec::new();
            for &v in &ring {
                for &n in &neighbours[v] {
                    let n = n as usize;
                    if !reached[n] && sel[n] && open(n) {
                        reached[n] = true;
                        next.push(n);
                    }
                }
            }
            ring = next;
        }
        reached
    }

    /// `w` smoothed `passes` times over the edges between selected vertices: each
    /// pass sets every weight that `relaxes` to the mean of itself and its selected
    /// neighbours; the others stay. The jaw relaxes every weight strictly between
    /// 0 and 1 and every weight 0 of its spread, so the region grows only by its
    /// spread and its core still follows the jaw fully; the band between relaxes
    /// towards the harmonic, hence monotone, blend of the two. The result never
    /// lowers a given weight: smoothing fills the sculpt's dips (inside the mouth,
    /// at the lip corners) but keeps its gentle slopes, which a pinned core would
    /// steepen (under the chin, MODEL.md §3b).
    fn smoothed(&self, given: Vec<f64>, sel: &[bool], relaxes: &[bool], passes: u32) -> Vec<f64> {
        use rayon::prelude::*;
        if passes == 0 {
            return given;
        }
        let mut w = given.clone();
        let neighbours = vertex_neighbours(&self.mesh.triangles(), w.len(), |v| sel[v as usize]);
        // Each pass reads the previous one only: its vertices in parallel.
        for _ in 0..passes {
            w = (0..w.len())
                .into_par_iter()
                .map(|v| {
                    if relaxes[v] && !neighbours[v].is_empty() {
                        let sum: f64 = neighbours[v].iter().map(|&n| w[n as usize]).sum();
                        (w[v] + sum) / (1 + neighbours[v].len()) as f64
                    } else {
                        w[v]
                    }
                })
                .collect();
        }
        w.iter().zip(&given).map(|(s, g)| s.max(*g)).collect()
    }
}

fn positive(x: f64) -> std::result::Result<f64, ()> {
    if x > 0.0 && x.is_finite() {
        Ok(x)
    } else {
        Err(())
    }
}

/// `eye_L` ↔ `eye_R`; other names unchanged.
fn mirror_name(name: &str) -> String {
    if let Some(stem) = name.strip_suffix("_L") {
        format!("{stem}_R")
    } else if let Some(stem) = name.strip_suffix("_R") {
        format!("{stem}_L")
    } else {
        name.to_string()
    }
}

/// At most eight names (distinct, in order), then how many more.
fn few(names: &[&str]) -> String {
    let mut seen = std::collections::HashSet::new();
    let distinct: Vec<&str> = names.iter().copied().filter(|n| seen.insert(*n)).collect();
    match distinct.len() {
        0 => "none".into(),
        n if n <= 8 => distinct.join(", "),
        n => format!("{}, … ({} more)", distinct[..8].join(", "), n - 8),
    }
}

#[cfg(test)]
mod tests {
    use super::few;

    #[test]
    fn few_lists_at_most_eight_distinct_names() {
        let names: Vec<String> = (0..230).map(|i| format!("g{}", i % 20)).collect();
        let refs: Vec<&str> = names.iter().map(String::as_str).collect();
        assert_eq!(few(&refs), "g0, g1, g2, g3, g4, g5, g6, g7, … (12 more)");
        assert_eq!(few(&["a", "b", "a"]), "a, b");
        assert_eq!(few(&[]), "none");
    }
}
