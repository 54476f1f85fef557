//! Stage 2: the muscle model of a face and its evaluation.
//!
//! A [`FaceModel`] is a checked, resolved rig: every muscle with explicit points,
//! axes and radii in mesh units and the list of vertices it may move, plus the jaw.
//! [`FaceModel::displacements`] evaluates a [`Pose`] (one contraction per muscle and
//! a jaw angle): each muscle's displacement by its equation, summed over muscles
//! (seed section 2.3: "the displacements are summed"). One pose is evaluated
//! serially (about 50 µs on the built-in head); callers evaluate many poses in
//! parallel (targets, clip samples).

pub mod blend;
pub mod bulge;
pub mod eye;
pub mod jaw;
pub mod linear;
pub mod pose;
pub mod sphincter;
pub mod timing;

use std::collections::BTreeMap;

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::input::facs::{ActionUnit, Region};

/// The smoothstep 3t² − 2t³ of `t` clamped to [0, 1]: 0 at 0 and 1 at 1, with zero
/// slope at both ends, for the feathered edges of zones and regions.
pub fn smoothstep(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}
pub use blend::Blend;
pub use bulge::Bulge;
pub use eye::Eye;
pub use jaw::Jaw;
pub use linear::LinearMuscle;
pub use sphincter::{Direction, Falloff, Part, Sphincter};

/// The geometry of one muscle.
#[derive(Debug, Clone, Serialize)]
#[serde(tag = "model", rename_all = "lowercase")]
pub enum Shape {
    /// Eqs. (1)–(3).
    Linear(LinearMuscle),
    /// Eq. (4).
    Sphincter(Sphincter),
    /// A geometric shape, not a muscle (cheek puff, tongue out).
    Bulge(Bulge),
}

/// One muscle instance, e.g. `zygomaticus_major_L`.
#[derive(Debug, Clone, Serialize)]
pub struct Muscle {
    /// Instance name: the kind, plus `_L` / `_R` for paired kinds.
    pub name: String,
    /// Muscle kind id (a row of Table 3).
    pub kind: String,
    /// Table 2 region.
    pub region: Region,
    /// Geometry.
    #[serde(flatten)]
    pub shape: Shape,
    /// The vertices inside the zone, the only ones it can move.
    pub vertices: Vec<u32>,
    /// Per vertex of `vertices`, the falloff measured on the mesh that replaces
    /// the shape's own: a lid's beside its outer corner (`edge_rings`, docs/MODEL.md
    /// §2d). Empty: the shape's own falloff everywhere.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub weights: Vec<f64>,
    /// Per vertex of `vertices`, the falloff that replaces [`Muscle::weights`] while a
    /// lid closes (k > 0, or k < 0 for one that `opens`): its margin raised to reach
    /// the aim (`margin_reach`, docs/MODEL.md §2d). Empty: `weights` either way.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub closing: Vec<f64>,
}

impl Muscle {
    /// Displacement at contraction `k` of its `i`-th vertex (of `vertices`), at rest
    /// at `p`: its shape's equation, with the falloff [`Muscle::weights`] gives.
    pub fn displacement(&self, i: usize, p: DVec3, k: f64) -> DVec3 {
        match &self.shape {
            Shape::Linear(m) => m.displacement(p, k),
            Shape::Sphincter(s) => s.displacement_weighted(p, k, self.weights_at(s, k).get(i).copied()),
            Shape::Bulge(b) => b.displacement(p, k),
        }
    }

    /// The falloff measured on the mesh that sphincter `s` moves its vertices with
    /// at contraction `k`: [`Muscle::closing`] while it closes, if any, else
    /// [`Muscle::weights`].
    fn weights_at(&self, s: &Sphincter, k: f64) -> &[f64] {
        if !self.closing.is_empty() && (k > 0.0) != s.opens {
            &self.closing
        } else {
            &self.weights
        }
    }

    /// Whether its displacement at −k is minus that at k, so that one unit field
    /// gives every rate ([`FaceModel::unit_fields`]); a lid's is linear on each
    /// sign of k only ([`Sphincter::is_odd`], [`FaceModel::relax_fields`]).
    pub fn is_odd(&self) -> bool {
        match &self.shape {
            Shape::Sphincter(s) => s.is_odd(),
            Shape::Linear(_) | Shape::Bulge(_) => true,
        }
    }

    /// [`Muscle::displacement`] at contraction `k` of each of its vertices (rest
    /// positions `rest`), in their order, given to `each` as (vertex, displacement);
    /// the muscle's constants (a linear muscle's axis) computed once.
    pub fn each_displacement(&self, rest: &[DVec3], k: f64, mut each: impl FnMut(u32, DVec3)) {
        let at = |v: u32| rest[v as usize];
        match &self.shape {
            Shape::Linear(m) => {
                let axis = m.axis();
                self.vertices.iter().for_each(|&v| each(v, m.displacement_along(axis, at(v), k)));
            }
            Shape::Sphincter(s) => {
                let weights = self.weights_at(s, k);
                self.vertices
                    .iter()
                    .enumerate()
                    .for_each(|(i, &v)| each(v, s.displacement_weighted(at(v), k, weights.get(i).copied())))
            }
            Shape::Bulge(b) => self.vertices.iter().for_each(|&v| each(v, b.displacement(at(v), k))),
        }
    }
}

/// The head's directions in mesh space (a rig's `frame`): the character's left,
/// up and front, orthonormal and right-handed (left = up × front).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Frame {
    /// The character's left.
    pub left: DVec3,
    /// Up.
    pub up: DVec3,
    /// Front, the way the face looks.
    pub front: DVec3,
}

impl Default for Frame {
    /// +X left, +Y up, +Z front (MakeHuman's, and the default of every rig).
    fn default() -> Frame {
        Frame { left: DVec3::X, up: DVec3::Y, front: DVec3::Z }
    }
}

/// A resolved rig on a mesh.
#[derive(Debug, Clone, Serialize)]
pub struct FaceModel {
    /// Rig name.
    pub name: String,
    /// Muscles, in rig order; a [`Pose`] has one contraction per muscle.
    pub muscles: Vec<Muscle>,
    /// The jaw, when the rig has one.
    pub jaw: Option<Jaw>,
    /// The eyeballs that turn with gaze (index 0 the character's left, 1 the right),
    /// when the rig has them.
    pub eyes: [Option<Eye>; 2],
    /// Muscle kinds the rig adds to Action Units' recipes, by AU: kind → the
    /// contraction at the AU's weight 1 (rig files' `[[action_unit]]`).
    pub action_unit_additions: BTreeMap<u32, BTreeMap<String, f64>>,
    /// The head's directions in mesh space.
    pub frame: Frame,
    /// Muscles that other muscles recruit (rig files' `[[recruit]]`).
    pub recruits: Vec<Recruit>,
    /// Rest positions of the mesh the rig was resolved on, mesh units.
    #[serde(skip)]
    pub rest: Vec<DVec3>,
}

/// A muscle another recruits (extension, docs/MODEL.md §2f): muscle `by`
/// contracted by k also contracts muscle `muscle` by `share` · k, so its field is
/// its own plus `share` times the recruited one's (still linear in k).
#[derive(Debug, Clone, Serialize)]
pub struct Recruit {
    /// The recruiting muscle's instance name.
    pub by: String,
    /// The recruited muscle's instance name.
    pub muscle: String,
    /// Its share of the recruiting muscle's contraction, 0–1.
    pub share: f64,
    /// Indices of `by` and `muscle` in [`FaceModel::muscles`].
    #[serde(skip)]
    pub indices: (usize, usize),
}

/// A displacement field, sparse: the vertices it moves and how far (28 bytes per
/// moved vertex, none for the others). A pose's ([`FaceModel::field`], a morph
/// target's) or one muscle's at unit contraction k = 1: eqs. (1)–(4) are linear in
/// k, so the muscle's displacement at any k is k times that field
/// ([`FaceModel::unit_fields`]), or at k < 0 −k times its field at k = −1 for a
/// muscle that is not odd in k ([`FaceModel::relax_fields`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SparseField {
    /// Mesh vertices with a non-zero displacement, ascending.
    pub vertices: Vec<u32>,
    /// Their displacement, mesh units.
    pub displacement: Vec<DVec3>,
}

impl SparseField {
    /// `(vertex, displacement)` pairs, vertices ascending.
    pub fn iter(&self) -> impl Iterator<Item = (u32, DVec3)> + '_ {
        self.vertices.iter().copied().zip(self.displacement.iter().copied())
    }

    /// The field on all `count` vertices (zero where it moves nothing).
    pub fn dense(&self, count: usize) -> Vec<DVec3> {
        let mut out = vec![DVec3::ZERO; count];
        for (v, d) in self.iter() {
            out[v as usize] = d;
        }
        out
    }

    /// This field plus `factor` times `other`, vertices ascending (a vertex whose
    /// sum is zero left out).
    pub fn plus(&self, other: &SparseField, factor: f64) -> SparseField {
        let mut terms: Vec<(u32, DVec3)> = self.iter().chain(other.iter().map(|(v, d)| (v, factor * d))).collect();
        terms.sort_by_key(|t| t.0);
        let mut out = SparseField::default();
        for run in terms.chunk_by(|a, b| a.0 == b.0) {
            let d = run.iter().fold(DVec3::ZERO, |sum, t| sum + t.1);
            if d != DVec3::ZERO {
                out.vertices.push(run[0].0);
                out.displacement.push(d);
            }
        }
        out
    }

    /// The largest displacement, mesh units (0 for an empty field).
    pub fn largest(&self) -> f64 {
        self.displacement.iter().map(|d| d.length()).fold(0.0, f64::max)
    }
}

/// The jaw of eq. (5) prepared for evaluation at many angles (validation evaluates
/// it at every distinct angle of every clip). Each vertex turns about the jaw axis
/// by α = θ · ratio, eq. (5) being linear in θ (ratio = w · α(d)/θ for the skin,
/// 1 for the rigid parts), and a point at offset r⊥ from the axis turned by α
/// moves by (cos α − 1) r⊥ + sin α (axis × r⊥): one `sin_cos` per distinct ratio of
/// the skin and one for all rigid vertices. Equal to [`FaceModel::jaw_field`] to
/// rounding.
#[derive(Debug, Clone)]
pub struct JawLevers {
    /// Per vertex (skin region, then rigid parts): the vertex, its ratio α/θ (an
    /// index of `ratios`; [`RIGID`] for rigid: 1), r⊥ (mesh units) and axis × r⊥;
    /// for a vertex that keeps level ([`LEVELLED`]) r⊥ is taken from the level's tip.
    levers: Vec<(u32, u32, DVec3, DVec3)>,
    /// The skin's distinct ratios.
    ratios: Vec<f64>,
    /// The jaw's [`jaw::Level`]: 1 − its share (the ratio its vertices turn by
    /// about the tip), and the tip's r⊥ and axis × r⊥ (it turns by θ).
    level: Option<(f64, DVec3, DVec3)>,
}

/// The ratio index of a rigid part's lever ([`JawLevers`]).
const RIGID: u32 = u32::MAX;
/// The ratio index of a lever that keeps level ([`JawLevers`]).
const LEVELLED: u32 = u32::MAX - 1;

impl JawLevers {
    /// [`FaceModel::jaw_field`] at `jaw_deg`, in the same order.
    pub fn field(&self, jaw_deg: f64, out: &mut Vec<(u32, DVec3)>) {
        out.clear();
        if jaw_deg == 0.0 {
            return;
        }
        let theta = jaw_deg.to_radians();
        let turns: Vec<(f64, f64)> = self.ratios.iter().map(|r| (theta * r).sin_cos()).collect();
        let whole = theta.sin_cos();
        // A levelled vertex moves with its tip (turned by θ) and turns about it by
        // (1 − share) θ.
        let level = self
            .level
            .map(|(ratio, radial, tangent)| ((theta * ratio).sin_cos(), (whole.1 - 1.0) * radial + whole.0 * tangent));
        out.extend(self.levers.iter().map(|&(v, ratio, radial, tangent)| match (ratio, level) {
            (LEVELLED, Some(((sin, cos), tip))) => (v, tip + (cos - 1.0) * radial + sin * tangent),
            _ => {
                let (sin, cos) = turns.get(ratio as usize).copied().unwrap_or(whole);
                (v, (cos - 1.0) * radial + sin * tangent)
            }
        }));
    }

    /// The same levers at the vertices `keep` holds only (a validation that
    /// compares clips at a subset of a large mesh).
    pub fn restricted(&self, keep: impl Fn(u32) -> bool) -> JawLevers {
        let mut ratios = Vec::new();
        let mut index = vec![u32::MAX; self.ratios.len()];
        let levers = self
            .levers
            .iter()
            .filter(|l| keep(l.0))
            .map(|&(v, ratio, radial, tangent)| {
                let Some(slot) = index.get_mut(ratio as usize) else { return (v, ratio, radial, tangent) };
                if *slot == u32::MAX {
                    *slot = ratios.len() as u32;
                    ratios.push(self.ratios[ratio as usize]);
                }
                (v, *slot, radial, tangent)
            })
            .collect();
        JawLevers { levers, ratios, level: self.level }
    }
}

/// The model's input: contraction rates and a jaw angle.
#[derive(Debug, Clone, PartialEq)]
pub struct Pose {
    /// Contraction rate per muscle of the [`FaceModel`] (0 = relaxed, < 0 relaxation).
    pub contraction: Vec<f64>,
    /// Jaw rotation θ, degrees.
    pub jaw_deg: f64,
    /// Rigid motions beside eq. (5)'s opening: the jaw sideways and forward, gaze.
    pub motion: Motion,
}

/// Rigid motions the paper does not model (extensions, docs/MODEL.md §11b): the jaw
/// sideways (AU30) and forward (AU29), spread over the skin by eq. (5)'s profile
/// like its opening, and the eyeballs turning (AU61–64, gaze). Rotations, so not
/// linear in their angles: targets hold one angle each (in-betweens where clips
/// need others).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Motion {
    /// Jaw sideways: rotation about the vertical axis through the pivot, degrees;
    /// positive moves the chin to the character's left (+X).
    pub jaw_sideways_deg: f64,
    /// Jaw thrust: forward translation of the lower jaw, as a fraction of the
    /// jaw's half-width L.
    pub jaw_thrust: f64,
    /// Eye yaw per eye (left, right), degrees; positive turns the eye towards the
    /// character's left.
    pub eye_yaw_deg: [f64; 2],
    /// Eye pitch per eye (left, right), degrees; positive turns the eye up.
    pub eye_pitch_deg: [f64; 2],
    /// The lips held together against a jaw opened by this many degrees (ARKit's
    /// `mouthClose` corrective): the jaw's motion at that angle with the lips sealed
    /// minus without ([`Jaw::sealed_displacement`]); 0 = none.
    pub lips_sealed_deg: f64,
}

impl Motion {
    /// No motion.
    pub fn is_rest(&self) -> bool {
        *self == Motion::default()
    }

    /// Whether the jaw moves other than by eq. (5)'s opening.
    pub fn moves_jaw(&self) -> bool {
        self.jaw_sideways_deg != 0.0 || self.jaw_thrust != 0.0 || self.lips_sealed_deg != 0.0
    }

    /// Every angle and the thrust times `factor`.
    pub fn scaled(&self, factor: f64) -> Motion {
        Motion {
            jaw_sideways_deg: self.jaw_sideways_deg * factor,
            jaw_thrust: self.jaw_thrust * factor,
            eye_yaw_deg: self.eye_yaw_deg.map(|a| a * factor),
            eye_pitch_deg: self.eye_pitch_deg.map(|a| a * factor),
            lips_sealed_deg: self.lips_sealed_deg * factor,
        }
    }

    /// Every angle and the thrust, in field order.
    pub fn values(&self) -> [f64; 7] {
        let (y, p) = (self.eye_yaw_deg, self.eye_pitch_deg);
        [self.jaw_sideways_deg, self.jaw_thrust, y[0], y[1], p[0], p[1], self.lips_sealed_deg]
    }
}

impl Pose {
    /// The rest pose of `model`.
    pub fn neutral(model: &FaceModel) -> Pose {
        Pose { contraction: vec![0.0; model.muscles.len()], jaw_deg: 0.0, motion: Motion::default() }
    }

    /// A pose of the jaw alone (no muscle), opened by `jaw_deg`.
    pub fn jaw_only(jaw_deg: f64) -> Pose {
        Pose { contraction: Vec::new(), jaw_deg, motion: Motion::default() }
    }

    /// Largest |contraction| a pose may use (Table 3's largest is 0.65).
    pub const MAX_CONTRACTION: f64 = crate::input::facs::MAX_CONTRACTION;
    /// Largest |jaw angle|, degrees.
    pub const MAX_JAW_DEG: f64 = crate::input::facs::MAX_JAW_DEG;

    /// `Err` with a reason when a rate or the jaw angle is not finite or beyond
    /// [`Pose::MAX_CONTRACTION`] / [`Pose::MAX_JAW_DEG`], where the model would fold
    /// the face inside out.
    pub fn check_range(&self) -> Result<(), String> {
        if self.contraction.iter().any(|k| k.is_nan() || k.abs() > Pose::MAX_CONTRACTION) {
            return Err(format!("a contraction rate beyond ±{} (Table 3's largest is 0.65)", Pose::MAX_CONTRACTION));
        }
        if self.jaw_deg.is_nan() || self.jaw_deg.abs() > Pose::MAX_JAW_DEG {
            return Err(format!("jaw angle {}° beyond ±{}°", self.jaw_deg, Pose::MAX_JAW_DEG));
        }
        if self.motion.values().iter().any(|a| a.is_nan() || a.abs() > Pose::MAX_MOTION_DEG) {
            return Err(format!("a jaw sideways, jaw thrust or eye angle beyond ±{}", Pose::MAX_MOTION_DEG));
        }
        Ok(())
    }

    /// Largest |angle| of a [`Motion`], degrees (and its largest |thrust|).
    pub const MAX_MOTION_DEG: f64 = crate::input::facs::MAX_MOTION_DEG;

    /// The sum of two poses of the same model (displacements sum, seed section 2.3,
    /// except the jaw's and the eyes', which combine their angles).
    pub fn plus(&self, other: &Pose) -> Pose {
        let (a, b) = (self.motion.values(), other.motion.values());
        let m: Vec<f64> = a.iter().zip(b).map(|(x, y)| x + y).collect();
        Pose {
            contraction: self.contraction.iter().zip(&other.contraction).map(|(x, y)| x + y).collect(),
            jaw_deg: self.jaw_deg + other.jaw_deg,
            motion: Motion {
                jaw_sideways_deg: m[0],
                jaw_thrust: m[1],
                eye_yaw_deg: [m[2], m[3]],
                eye_pitch_deg: [m[4], m[5]],
                lips_sealed_deg: m[6],
            },
        }
    }

    /// Every rate, the jaw angle and the motions times `factor`.
    pub fn scaled(&self, factor: f64) -> Pose {
        Pose {
            contraction: self.contraction.iter().map(|k| k * factor).collect(),
            jaw_deg: self.jaw_deg * factor,
            motion: self.motion.scaled(factor),
        }
    }
}

impl FaceModel {
    /// What weight 1 of Action Unit `au` contracts: its recipe in the FACS tables
    /// and the muscles this rig adds to it, summed per kind.
    pub fn action_unit_rates(&self, au: &ActionUnit) -> BTreeMap<String, f64> {
        let mut rates = au.rates.clone();
        for (kind, k) in self.action_unit_additions.get(&au.au).into_iter().flatten() {
            *rates.entry(kind.clone()).or_default() += k;
        }
        rates
    }

    /// The index of muscle `name`.
    pub fn muscle_index(&self, name: &str) -> Option<usize> {
        self.muscles.iter().position(|m| m.name == name)
    }

    /// Per-vertex displacement of `pose` from the rest positions.
    pub fn displacements(&self, pose: &Pose) -> Vec<DVec3> {
        self.field(pose).dense(self.rest.len())
    }

    /// Each muscle's contraction in `pose` with what the muscles that recruit it
    /// add ([`Recruit`]).
    pub fn recruited<'a>(&self, pose: &'a Pose) -> std::borrow::Cow<'a, [f64]> {
        if self.recruits.iter().all(|r| pose.contraction.get(r.indices.0).is_none_or(|k| *k == 0.0)) {
            return std::borrow::Cow::Borrowed(&pose.contraction);
        }
        let mut k = pose.contraction.clone();
        for r in &self.recruits {
            k[r.indices.1] += r.share * pose.contraction[r.indices.0];
        }
        std::borrow::Cow::Owned(k)
    }

    /// The displacement of `pose` from the rest positions, sparse: each moved
    /// vertex's terms summed in rig order (the muscles', then the jaw's and eyes'),
    /// vertices whose sum is zero left out. Muscles contract as [`FaceModel::recruited`] says.
    pub fn field(&self, pose: &Pose) -> SparseField {
        let contraction = self.recruited(pose);
        let active = || self.muscles.iter().zip(contraction.iter()).filter(|(_, k)| **k != 0.0);
        let mut rigid = Vec::new();
        self.rigid_field(pose, &mut rigid);
        let count = active().map(|(m, _)| m.vertices.len()).sum::<usize>() + rigid.len();
        let mut field = SparseField::default();
        let mut keep = |v: u32, d: DVec3| {
            if d != DVec3::ZERO {
                field.vertices.push(v);
                field.displacement.push(d);
            }
        };
        if count * 4 >= self.rest.len() {
            // Many terms: summed per vertex in place (in the same order), then read
            // in vertex order.
            let mut sum = vec![DVec3::ZERO; self.rest.len()];
            for (m, &k) in active() {
                m.each_displacement(&self.rest, k, |v, d| sum[v as usize] += d);
            }
            for (v, d) in rigid {
                sum[v as usize] += d;
            }
            sum.into_iter().enumerate().for_each(|(v, d)| keep(v as u32, d));
        } else {
            let mut terms: Vec<(u32, DVec3)> = Vec::with_capacity(count);
            for (m, &k) in active() {
                m.each_displacement(&self.rest, k, |v, d| terms.push((v, d)));
            }
            terms.extend(rigid);
            // Stable: each vertex's terms stay in the order they are summed in.
            terms.sort_by_key(|t| t.0);
            for run in terms.chunk_by(|a, b| a.0 == b.0) {
                keep(run[0].0, run.iter().fold(DVec3::ZERO, |sum, t| sum + t.1));
            }
        }
        field
    }

    /// Every muscle's unit field ([`SparseField`] at k = 1), in rig order, evaluated once by
    /// [`Muscle::displacement`] at k = 1 (in parallel over muscles). A pose's muscle
    /// displacement is then `Σ k · field` (a recruiting muscle's field holds its
    /// recruits' shares, [`Recruit`]) where its rates are ≥ 0 or its muscles odd in
    /// k ([`FaceModel::relax_fields`] for the others); the jaw (eq. 5, not linear
    /// in θ) is [`FaceModel::jaw_field`].
    pub fn unit_fields(&self) -> Vec<SparseField> {
        use rayon::prelude::*;
        let own: Vec<SparseField> = self.muscles.par_iter().map(|m| self.own_field(m, 1.0)).collect();
        let mut fields = own.clone();
        for r in &self.recruits {
            let by = &mut fields[r.indices.0];
            *by = by.plus(&own[r.indices.1], r.share);
        }
        fields
    }

    /// Per muscle, its field at k = −1 where that is not minus its unit field (it
    /// or a muscle it recruits is not odd in k, [`Muscle::is_odd`]; `None` for the
    /// others, which share their unit field): its displacement at k < 0 is −k
    /// times that field.
    pub fn relax_fields(&self) -> Vec<Option<SparseField>> {
        use rayon::prelude::*;
        let odd = |m: usize| {
            self.muscles[m].is_odd()
                && self.recruits.iter().filter(|r| r.indices.0 == m).all(|r| self.muscles[r.indices.1].is_odd())
        };
        (0..self.muscles.len())
            .into_par_iter()
            .map(|m| {
                (!odd(m)).then(|| {
                    let field = self.own_field(&self.muscles[m], -1.0);
                    self.recruits
                        .iter()
                        .filter(|r| r.indices.0 == m)
                        .fold(field, |field, r| field.plus(&self.own_field(&self.muscles[r.indices.1], -1.0), r.share))
                })
            })
            .collect()
    }

    /// One muscle's own field at contraction `k` (its recruits' not included).
    fn own_field(&self, m: &Muscle, k: f64) -> SparseField {
        let mut field = SparseField::default();
        m.each_displacement(&self.rest, k, |v, d| {
            if d != DVec3::ZERO {
                field.vertices.push(v);
                field.displacement.push(d);
            }
        });
        field
    }

    /// The jaw's displacement at `jaw_deg` (skin region and rigid parts), sparse as
    /// `(vertex, displacement)`, into `out` (cleared first; reused from call to
    /// call); empty without a jaw or at 0°.
    pub fn jaw_field(&self, jaw_deg: f64, out: &mut Vec<(u32, DVec3)>) {
        self.rigid_field(&Pose::jaw_only(jaw_deg), out);
    }

    /// The displacement of the parts of `pose` that are not linear in their inputs:
    /// the jaw (eq. 5 and the [`Motion`]s of the jaw) and the eyeballs, sparse as
    /// `(vertex, displacement)`, into `out` (cleared first); the muscles are not
    /// included. A vertex appears at most once (the jaw's and the eyes' vertices
    /// are disjoint).
    pub fn rigid_field(&self, pose: &Pose, out: &mut Vec<(u32, DVec3)>) {
        out.clear();
        let m = &pose.motion;
        if let Some(jaw) = self.jaw.as_ref().filter(|_| pose.jaw_deg != 0.0 || m.moves_jaw()) {
            let rest = |v: u32| self.rest[v as usize];
            if m.moves_jaw() {
                for &(v, w) in &jaw.region {
                    let share = w * jaw::angle_at(jaw.distance(rest(v)), 1.0, jaw.l, jaw.big_l);
                    let sealed = if m.lips_sealed_deg != 0.0 {
                        jaw.sealed_displacement(rest(v), w, m.lips_sealed_deg)
                    } else {
                        DVec3::ZERO
                    };
                    out.push((v, jaw.moved(rest(v), share, pose.jaw_deg, m) + sealed));
                }
                out.extend(jaw.rigid.iter().map(|&v| {
                    let q = jaw.levelled(v, rest(v), pose.jaw_deg);
                    (v, jaw.moved(q, 1.0, pose.jaw_deg, m) + q - rest(v))
                }));
            } else {
                for &(v, w) in &jaw.region {
                    out.push((v, jaw.skin_displacement(rest(v), w, pose.jaw_deg)));
                }
                out.extend(jaw.rigid.iter().map(|&v| {
                    let q = jaw.levelled(v, rest(v), pose.jaw_deg);
                    (v, jaw.rigid_displacement(q, pose.jaw_deg) + q - rest(v))
                }));
            }
        }
        for (i, eye) in self.eyes.iter().enumerate() {
            let (yaw, pitch) = (m.eye_yaw_deg[i], m.eye_pitch_deg[i]);
            if let Some(eye) = eye.as_ref().filter(|_| yaw != 0.0 || pitch != 0.0) {
                let turn = eye.rotation(yaw, pitch);
                out.extend(eye.vertices.iter().map(|&v| (v, eye.turned(self.rest[v as usize], turn))));
            }
        }
    }

    /// The jaw prepared for evaluation at many angles ([`JawLevers`]); `None`
    /// without a jaw.
    pub fn jaw_levers(&self) -> Option<JawLevers> {
        let jaw = self.jaw.as_ref()?;
        // r⊥ of offset r from the axis, and axis × r⊥.
        let perpendicular = |r: DVec3| {
            let radial = r - r.dot(jaw.axis) * jaw.axis;
            (radial, jaw.axis.cross(radial))
        };
        let lever = |v: u32, ratio: f64| {
            let (radial, tangent) = perpendicular(self.rest[v as usize] - jaw.pivot);
            (v, ratio, radial, tangent)
        };
        let skin: Vec<_> = jaw
            .region
            .iter()
            .map(|&(v, w)| lever(v, w * jaw::angle_at(jaw.distance(self.rest[v as usize]), 1.0, jaw.l, jaw.big_l)))
            .collect();
        // Mirrored vertices share their ratio: one `sin_cos` for each distinct one.
        let mut ratios: Vec<f64> = skin.iter().map(|l| l.1).collect();
        ratios.sort_by(f64::total_cmp);
        ratios.dedup_by(|a, b| a.total_cmp(b).is_eq());
        let index = |r: f64| ratios.binary_search_by(|x| x.total_cmp(&r)).expect("a ratio of the list") as u32;
        let levelled = |v: u32| jaw.level.as_ref().filter(|l| l.vertices.binary_search(&v).is_ok());
        let levers = skin
            .iter()
            .map(|&(v, r, radial, tangent)| (v, index(r), radial, tangent))
            .chain(jaw.rigid.iter().map(|&v| match levelled(v) {
                Some(l) => {
                    let (radial, tangent) = perpendicular(self.rest[v as usize] - l.tip);
                    (v, LEVELLED, radial, tangent)
                }
                None => {
                    let (v, _, radial, tangent) = lever(v, 1.0);
                    (v, RIGID, radial, tangent)
                }
            }))
            .collect();
        let level = jaw.level.as_ref().map(|l| {
            let (radial, tangent) = perpendicular(l.tip - jaw.pivot);
            (1.0 - l.share, radial, tangent)
        });
        Some(JawLevers { levers, ratios, level })
    }

    /// The vertices the jaw may move at some angle (its skin region and rigid
    /// parts), in that order.
    pub fn jaw_vertices(&self) -> impl Iterator<Item = u32> + '_ {
        self.jaw.iter().flat_map(|j| j.region.iter().map(|&(v, _)| v).chain(j.rigid.iter().copied()))
    }

    /// Every vertex [`FaceModel::rigid_field`] may move: the jaw's, then the eyes'.
    pub fn rigid_vertices(&self) -> impl Iterator<Item = u32> + '_ {
        self.jaw_vertices().chain(self.eyes.iter().flatten().flat_map(|e| e.vertices.iter().copied()))
    }

    /// Deformed positions of `pose`.
    pub fn positions(&self, pose: &Pose) -> Vec<DVec3> {
        self.rest.iter().zip(self.displacements(pose)).map(|(p, d)| *p + d).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::{facs::Facs, mesh::Mesh, rig};

    fn builtin() -> FaceModel {
        rig::resolve(&rig::RigFile::builtin(), "built-in rig", &Mesh::builtin_head(), &Facs::builtin()).unwrap()
    }

    #[test]
    fn unit_fields_scaled_by_k_are_each_muscles_direct_displacement() {
        let model = builtin();
        let (fields, relax) = (model.unit_fields(), model.relax_fields());
        assert_eq!(fields.len(), model.muscles.len());
        assert_eq!(relax.len(), model.muscles.len());
        for (m, (muscle, unit)) in model.muscles.iter().zip(&fields).enumerate() {
            assert!(!unit.vertices.is_empty(), "{} moves nothing", muscle.name);
            assert!(unit.vertices.windows(2).all(|w| w[0] < w[1]));
            // A relax field where, and only where, the muscle is not odd in k.
            assert_eq!(relax[m].is_some(), !muscle.is_odd(), "{}", muscle.name);
            for k in [-1.0, -0.48, 0.37, 0.65] {
                let mut pose = Pose::neutral(&model);
                pose.contraction[m] = k;
                let direct = model.displacements(&pose);
                let (field, factor) = match &relax[m] {
                    Some(relaxed) if k < 0.0 => (relaxed, -k),
                    _ => (unit, k),
                };
                let mut combined = vec![DVec3::ZERO; direct.len()];
                for (&v, &u) in field.vertices.iter().zip(&field.displacement) {
                    combined[v as usize] = factor * u;
                }
                for (v, (a, b)) in direct.iter().zip(&combined).enumerate() {
                    assert!((*a - *b).length() <= 1e-15 * (1.0 + a.length()), "{} k={k} vertex {v}", muscle.name);
                }
            }
        }
    }

    #[test]
    fn a_poses_field_is_its_summed_displacement_where_it_moves() {
        let model = builtin();
        let mut pose = Pose::neutral(&model);
        for (i, k) in pose.contraction.iter_mut().enumerate() {
            *k = 0.1 + 0.01 * i as f64;
        }
        pose.jaw_deg = 9.0;
        // Every muscle's displacement by its equation, then the jaw's, summed per
        // vertex in that order (seed section 2.3).
        let mut sum = vec![DVec3::ZERO; model.rest.len()];
        for (m, &k) in model.muscles.iter().zip(model.recruited(&pose).iter()) {
            for (i, &v) in m.vertices.iter().enumerate() {
                sum[v as usize] += m.displacement(i, model.rest[v as usize], k);
            }
        }
        let mut rigid = Vec::new();
        model.rigid_field(&pose, &mut rigid);
        for (v, d) in rigid {
            sum[v as usize] += d;
        }
        let field = model.field(&pose);
        assert!(field.vertices.windows(2).all(|w| w[0] < w[1]));
        assert!(field.displacement.iter().all(|d| *d != DVec3::ZERO));
        assert_eq!(field.vertices.len(), sum.iter().filter(|d| **d != DVec3::ZERO).count());
        assert_eq!(field.dense(model.rest.len()), sum);
        assert_eq!(model.displacements(&pose), sum);
        assert_eq!(field.largest(), sum.iter().map(|d| d.length()).fold(0.0, f64::max));
    }

    #[test]
    fn a_recruiting_muscle_moves_as_it_and_its_recruits_together() {
        let model = builtin();
        let mut bare = model.clone();
        bare.recruits.clear();
        let zyg = model.muscle_index("zygomaticus_major_L").unwrap();
        let mut pose = Pose::neutral(&model);
        pose.contraction[zyg] = 0.19;
        // The same side's levator and zygomaticus minor at 0.3 of it, by hand.
        let mut by_hand = pose.clone();
        for name in ["levator_labii_superioris_L", "zygomaticus_minor_L"] {
            by_hand.contraction[model.muscle_index(name).unwrap()] = 0.3 * 0.19;
        }
        let (ours, theirs) = (model.displacements(&pose), bare.displacements(&by_hand));
        assert!(ours.iter().zip(&theirs).all(|(a, b)| a.distance(*b) < 1e-15));
        // The unit field holds them too.
        let unit = &model.unit_fields()[zyg];
        for (v, d) in unit.iter() {
            assert!((0.19 * d).distance(theirs[v as usize]) < 1e-15);
        }
        assert!(unit.vertices.len() > bare.unit_fields()[zyg].vertices.len());
        // Each side recruits its own side's muscles.
        for r in &model.recruits {
            assert_eq!(r.by.rsplit('_').next(), r.muscle.rsplit('_').next(), "{r:?}");
        }
    }

    #[test]
    fn jaw_field_is_the_jaw_part_of_a_pose() {
        let model = builtin();
        let mut field = Vec::new();
        model.jaw_field(0.0, &mut field);
        assert!(field.is_empty());
        for deg in [3.5, 14.4, -2.0] {
            model.jaw_field(deg, &mut field);
            let mut sum = vec![DVec3::ZERO; model.rest.len()];
            for &(v, d) in &field {
                sum[v as usize] += d;
            }
            let direct = model.displacements(&Pose { jaw_deg: deg, ..Pose::neutral(&model) });
            assert_eq!(sum, direct, "{deg}°");
            let moved: std::collections::BTreeSet<u32> = model.jaw_vertices().collect();
            assert!(direct.iter().enumerate().all(|(v, d)| *d == DVec3::ZERO || moved.contains(&(v as u32))));
        }
    }

    #[test]
    fn jaw_levers_give_the_jaw_field_to_rounding() {
        let model = builtin();
        let levers = model.jaw_levers().unwrap();
        let (mut field, mut levered) = (Vec::new(), Vec::new());
        levers.field(0.0, &mut levered);
        assert!(levered.is_empty());
        let mut worst: f64 = 0.0;
        for deg in [0.01, 3.5, 14.4, -2.0, 45.0] {
            model.jaw_field(deg, &mut field);
            levers.field(deg, &mut levered);
            assert_eq!(levered.len(), field.len());
            for (&(v, d), &(u, e)) in levered.iter().zip(&field) {
                assert_eq!(v, u);
                worst = worst.max((d - e).length() / (1.0 + e.length()));
            }
        }
        // Rounding: a few units in the last place of the displacement (mesh units
        // of about 1); a wrong angle or axis is off by 1e-3 or more.
        assert!(worst <= 1e-14, "{worst}");
    }
}
