//! Stage 3b: morph targets, the model evaluated offline.
//!
//! Three sets, each target a [`Pose`] evaluated by the model:
//! * **muscles** — every muscle at k_max, the largest rate the tables give it
//!   (`M_<muscle>`; [`rate_ranges`]), a relaxation target (`M_<muscle>_relax`, at
//!   the most negative rate) for muscles that Table 3 or Table 1 relax (the upper
//!   eyelid), and the jaw as in-betweens `JAW_<i>of<n>` at i/n of the largest
//!   angle. Each target's pose record (`extras`) holds its k at weight 1. Clips
//!   drive this basis with weight k / k_max: eqs. (1)–(4) are linear in k, so that
//!   is exact; eq. (5) is not, hence in-betweens.
//! * **facs** — the Action Units of Table 1 at their weight-1.0 rates,
//!   `AU12_lip_corner_puller_L` / `_R` where the muscles are paired.
//! * **expressions** — the six basic expressions at Table 3 rates, `EXPR_happiness`.

use std::collections::BTreeMap;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::input::face_sets::FaceSet;
use crate::input::facs::Facs;
use crate::model::pose::{PoseBuilder, Sides};
use crate::model::{FaceModel, Motion, Pose, SparseField};

/// A set of targets the user can choose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum TargetSet {
    /// Unit muscle contractions, relaxations and jaw in-betweens (drive the clips).
    Muscles,
    /// Table 1 Action Units, left and right.
    Facs,
    /// Table 3 basic expressions.
    Expressions,
    /// Apple ARKit's 52 blendshapes (`assets/sets/arkit.toml`).
    Arkit,
    /// The 15 Oculus/Meta visemes and VRM 1.0's expression presets
    /// (`assets/sets/visemes.toml`).
    Visemes,
    /// The basic emotions as FACS prototypes, `PROTO_*` (`assets/sets/prototypes.toml`).
    Prototypes,
}

impl TargetSet {
    /// The set's name.
    pub fn name(self) -> &'static str {
        match self {
            TargetSet::Muscles => "muscles",
            TargetSet::Facs => "facs",
            TargetSet::Expressions => "expressions",
            TargetSet::Arkit => "arkit",
            TargetSet::Visemes => "visemes",
            TargetSet::Prototypes => "prototypes",
        }
    }

    /// Every set, in target order.
    pub const ALL: [TargetSet; 6] = [
        TargetSet::Muscles,
        TargetSet::Facs,
        TargetSet::Expressions,
        TargetSet::Arkit,
        TargetSet::Visemes,
        TargetSet::Prototypes,
    ];

    /// The recipe table of a face set (ARKit, visemes, prototypes); `None` for the others.
    pub fn recipes(self) -> Option<FaceSet> {
        matches!(self, TargetSet::Arkit | TargetSet::Visemes | TargetSet::Prototypes)
            .then(|| FaceSet::builtin(self.name()))
    }
}

/// What a target was made from, as stored in glTF `extras`: enough to re-evaluate
/// the model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoseRecord {
    /// Muscle instance → contraction (zeros omitted).
    pub contraction: BTreeMap<String, f64>,
    /// Jaw angle θ, degrees.
    pub jaw_deg: f64,
    /// The jaw's other motions and gaze (absent = none).
    #[serde(default, skip_serializing_if = "Motion::is_rest")]
    pub motion: Motion,
}

impl PoseRecord {
    /// Records `pose` of `model`.
    pub fn of(model: &FaceModel, pose: &Pose) -> PoseRecord {
        let contraction = model
            .muscles
            .iter()
            .zip(&pose.contraction)
            .filter(|(_, k)| **k != 0.0)
            .map(|(m, k)| (m.name.clone(), *k))
            .collect();
        PoseRecord { contraction, jaw_deg: pose.jaw_deg, motion: pose.motion }
    }

    /// The pose again, for `model`; unknown muscle names and rates out of
    /// [`Pose::check_range`] are errors.
    pub fn pose(&self, model: &FaceModel, origin: &str) -> Result<Pose> {
        let mut pose = Pose::neutral(model);
        pose.jaw_deg = self.jaw_deg;
        pose.motion = self.motion;
        for (name, k) in &self.contraction {
            let i = model
                .muscle_index(name)
                .ok_or_else(|| Error::input(origin, format!("names muscle `{name}`, which the rig does not have")))?;
            pose.contraction[i] = *k;
        }
        pose.check_range().map_err(|m| Error::input(origin, format!("a target's pose record has {m}")))?;
        Ok(pose)
    }
}

/// One morph target.
#[derive(Debug, Clone)]
pub struct Target {
    /// Name, unique in the asset.
    pub name: String,
    /// The set it belongs to.
    pub set: TargetSet,
    /// What it was made from.
    pub pose: PoseRecord,
    /// The displacement from rest of the vertices it moves, mesh units.
    pub field: SparseField,
}

/// The jaw in-betweens: `count` targets at `i / count · max_deg`, i = 1..=count.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct JawSteps {
    /// Largest angle, degrees.
    pub max_deg: f64,
    /// Number of in-between targets.
    pub count: usize,
}

impl JawSteps {
    /// Enough in-betweens that linear blending between neighbours departs from the
    /// exact rotation of eq. (5) by at most `tolerance` mesh units: a point at
    /// distance r from the axis rotating by c·θ deviates from its chord by at most
    /// r·(c·Δθ)²/8.
    pub fn plan(model: &FaceModel, max_deg: f64, tolerance: f64) -> JawSteps {
        let Some(jaw) = &model.jaw else {
            return JawSteps { max_deg, count: 0 };
        };
        let radius = |v: u32| {
            let p = model.rest[v as usize] - jaw.pivot;
            (p - p.dot(jaw.axis) * jaw.axis).length()
        };
        let worst = jaw
            .region
            .iter()
            .map(|&(v, w)| radius(v) * w * w)
            .chain(jaw.rigid.iter().map(|&v| radius(v)))
            .fold(0.0, f64::max);
        let max_step = (8.0 * tolerance / worst.max(1e-12)).sqrt();
        let count = (max_deg.to_radians() / max_step).ceil().max(1.0) as usize;
        JawSteps { max_deg, count }
    }

    /// The angle of in-between `i` (1-based), degrees.
    pub fn angle(&self, i: usize) -> f64 {
        self.max_deg * i as f64 / self.count as f64
    }

    /// Target weights for jaw angle `deg`: piecewise-linear between neighbouring
    /// in-betweens (0 = rest), extrapolated beyond the largest.
    pub fn weights(&self, deg: f64) -> Vec<f64> {
        let mut w = vec![0.0; self.count];
        if self.count == 0 || deg == 0.0 {
            return w;
        }
        let step = self.max_deg / self.count as f64;
        let x = deg / step;
        let seg = (x.floor().max(0.0) as usize).min(self.count - 1);
        let t = x - seg as f64;
        if seg > 0 {
            w[seg - 1] = 1.0 - t;
        }
        w[seg] = t;
        w
    }
}

/// Names: `M_<muscle>`, `M_<muscle>_relax`, `JAW_<i>of<n>`, `AU<nn>_<name>[_L|_R]`,
/// `EXPR_<expression>`.
pub fn muscle_target_name(muscle: &str, relax: bool) -> String {
    if relax {
        format!("M_{muscle}_relax")
    } else {
        format!("M_{muscle}")
    }
}

/// The name of jaw in-between `i` of `n`.
pub fn jaw_target_name(i: usize, n: usize) -> String {
    format!("JAW_{i}of{n}")
}

/// The contraction range the tables use, per muscle kind: `(k_max, k_min)`, the
/// largest rate of any basic expression (Table 3) or AU recipe (Table 1 with the
/// rig's additions), and the
/// most negative one (0 when no table relaxes the kind). A muscle target at weight
/// 1 holds k_max (1 for a kind no table uses), its relaxation target k_min, so a
/// slider's whole range is a face the tables make.
pub fn rate_ranges(facs: &Facs, model: &FaceModel) -> BTreeMap<String, (f64, f64)> {
    let mut ranges: BTreeMap<String, (f64, f64)> = BTreeMap::new();
    let recipes: Vec<_> = facs.action_units.iter().map(|a| model.action_unit_rates(a)).collect();
    let rates = facs.expressions.iter().flat_map(|e| e.rates.iter()).chain(recipes.iter().flatten());
    for (kind, &r) in rates {
        let range = ranges.entry(kind.clone()).or_insert((0.0, 0.0));
        *range = (range.0.max(r), range.1.min(r));
    }
    for range in ranges.values_mut() {
        if range.0 <= 0.0 {
            range.0 = 1.0;
        }
    }
    ranges
}

/// The poses of the chosen sets, named, in a fixed order.
pub fn plan(
    model: &FaceModel,
    facs: &Facs,
    sets: &[TargetSet],
    jaw: JawSteps,
) -> Result<Vec<(String, TargetSet, Pose)>> {
    let mut out = Vec::new();
    let ranges = rate_ranges(facs, model);
    if sets.contains(&TargetSet::Muscles) {
        for (i, m) in model.muscles.iter().enumerate() {
            let (k_max, k_min) = ranges.get(&m.kind).copied().unwrap_or((1.0, 0.0));
            let mut unit = Pose::neutral(model);
            unit.contraction[i] = 1.0;
            out.push((muscle_target_name(&m.name, false), TargetSet::Muscles, unit.scaled(k_max)));
            if k_min < 0.0 {
                out.push((muscle_target_name(&m.name, true), TargetSet::Muscles, unit.scaled(k_min)));
            }
        }
        for i in 1..=jaw.count {
            out.push((
                jaw_target_name(i, jaw.count),
                TargetSet::Muscles,
                Pose { jaw_deg: jaw.angle(i), ..Pose::neutral(model) },
            ));
        }
    }
    if sets.contains(&TargetSet::Facs) {
        let mut aus: Vec<_> = facs.action_units.iter().collect();
        aus.sort_by_key(|a| a.au);
        for au in aus {
            let paired = facs.paired(au);
            let base = format!("AU{:02}_{}", au.au, au.name.replace(' ', "_"));
            let sides: &[(Sides, &str)] =
                if paired { &[(Sides::Left, "_L"), (Sides::Right, "_R")] } else { &[(Sides::Both, "")] };
            for (sides, suffix) in sides {
                let pose = PoseBuilder::new(model, facs).action_unit(au.au, *sides, 1.0)?.build();
                // An AU none of whose muscles the rig has (the seed rig has only the
                // paper's) would be an empty target: left out.
                if pose != Pose::neutral(model) {
                    out.push((format!("{base}{suffix}"), TargetSet::Facs, pose));
                }
            }
        }
    }
    if sets.contains(&TargetSet::Expressions) {
        for e in &facs.expressions {
            let pose = PoseBuilder::new(model, facs).expression(&e.id, 1.0)?.build();
            out.push((format!("EXPR_{}", e.id), TargetSet::Expressions, pose));
        }
    }
    for set in TargetSet::ALL.into_iter().filter(|s| sets.contains(s)) {
        let Some(table) = set.recipes() else { continue };
        for shape in &table.shapes {
            let pose = shape
                .recipe
                .iter()
                .try_fold(PoseBuilder::new(model, facs), |b, (term, &w)| b.term(term, w))
                .map_err(|e| {
                    Error::input(
                        format!("assets/sets/{}.toml", table.name),
                        format!("shape `{}`: {}", shape.name, e.message()),
                    )
                })?
                .build();
            out.push((shape.name.clone(), set, pose));
        }
    }
    Ok(out)
}

/// Evaluates the planned poses in parallel.
pub fn evaluate(model: &FaceModel, planned: &[(String, TargetSet, Pose)]) -> Vec<Target> {
    planned
        .par_iter()
        .map(|(name, set, pose)| Target {
            name: name.clone(),
            set: *set,
            pose: PoseRecord::of(model, pose),
            field: model.field(pose),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jaw_weights_interpolate_between_neighbours() {
        let s = JawSteps { max_deg: 12.0, count: 4 };
        assert_eq!(s.weights(0.0), [0.0; 4]);
        assert_eq!(s.weights(3.0), [1.0, 0.0, 0.0, 0.0]);
        assert_eq!(s.weights(4.5), [0.5, 0.5, 0.0, 0.0]);
        assert_eq!(s.weights(12.0), [0.0, 0.0, 0.0, 1.0]);
        assert_eq!(s.weights(1.5), [0.5, 0.0, 0.0, 0.0]);
        let beyond = s.weights(15.0);
        assert!((beyond[2] + 1.0).abs() < 1e-12 && (beyond[3] - 2.0).abs() < 1e-12, "{beyond:?}");
    }

    #[test]
    fn rate_ranges_are_the_tables_extremes() {
        use crate::input::{mesh::Mesh, rig};
        let facs = Facs::builtin();
        let seed = rig::resolve(&rig::RigFile::seed(), "seed rig", &Mesh::builtin_head(), &facs).unwrap();
        let ranges = rate_ranges(&facs, &seed);
        let relaxed: Vec<_> = ranges.iter().filter(|(_, r)| r.1 < 0.0).map(|(k, _)| k.as_str()).collect();
        // The seed relaxes the upper lid only; the reconstructed AUs relax the lips
        // (AU22, AU25), the cheeks (AU35) and turn the eyes and jaw both ways.
        assert_eq!(
            relaxed,
            [
                "cheek_puff",
                "eye_pitch",
                "eye_yaw",
                "orbicularis_oculi_upper",
                "orbicularis_oris_marginal_lower",
                "orbicularis_oris_marginal_upper"
            ]
        );
        // Table 3's largest rates: procerus 0.58 (fear), zygomaticus major 0.19; the
        // upper lid 1.0 (AU43) and −0.48 (surprise, AU5); the jaw 14.4° (surprise).
        assert_eq!(ranges["procerus"], (0.58, 0.0));
        assert_eq!(ranges["zygomaticus_major"], (0.19, 0.0));
        assert_eq!(ranges["orbicularis_oculi_upper"], (1.0, -0.48));
        // A rig's addition to an AU counts as that AU's rate: beyond the tables'
        // largest it raises k_max; the other kinds keep theirs.
        let mut more = seed.clone();
        more.action_unit_additions.insert(7, [("orbicularis_oculi_upper".to_string(), 1.5)].into());
        let widened = rate_ranges(&facs, &more);
        assert_eq!(widened["orbicularis_oculi_upper"], (1.5, -0.48));
        assert_eq!(widened.len(), ranges.len());
        assert!(widened.iter().all(|(k, r)| k == "orbicularis_oculi_upper" || ranges[k] == *r));
    }
}
