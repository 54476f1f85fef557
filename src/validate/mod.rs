//! Stage 5: validation. Re-imports a baked file ([`read`], through the `gltf` crate)
//! and compares it with direct evaluation of the model it came from: every morph
//! target (positions and normals) and every clip, sampled at every key, between
//! keys and at least 120 times a second, using the specification's interpolation
//! ([`interp`]).

pub mod external;
pub mod interp;
pub mod read;
pub mod reference;
pub mod stripped;

use std::collections::HashMap;
use std::path::Path;

use glam::DVec3;
use rayon::prelude::*;
use serde::Serialize;

use crate::bake::clips::Clip;
use crate::bake::targets::{PoseRecord, TargetSet};
use crate::error::{Error, Result};
use crate::input::Loaded;
use read::Imported;

/// Tolerance for morph targets, fraction of head height.
pub const TARGET_TOLERANCE: f64 = 1e-5;
/// Tolerance for clips, fraction of head height.
pub const CLIP_TOLERANCE: f64 = 1e-3;
/// Tolerance for target normals, degrees.
pub const NORMAL_TOLERANCE_DEG: f64 = 0.05;
/// Samples per second along a clip, at least.
pub const SAMPLE_RATE: f64 = 120.0;

/// Where the largest error sits.
#[derive(Debug, Clone, Serialize, Default)]
pub struct Worst {
    /// Mesh vertex.
    pub vertex: u32,
    /// Its hm08 index, when known.
    pub hm08: Option<u32>,
    /// Its group.
    pub group: String,
    /// Target or clip time where it occurs.
    pub at: String,
}

/// One row of the error table.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// Target set or clip name.
    pub name: String,
    /// Targets or samples compared.
    pub items: usize,
    /// Largest position error, millimetres.
    pub max_mm: f64,
    /// RMS position error, millimetres.
    pub rms_mm: f64,
    /// Largest error as a fraction of head height.
    pub max_of_height: f64,
    /// Largest normal error, degrees (targets only).
    pub max_normal_deg: Option<f64>,
    /// Allowed fraction of head height.
    pub tolerance: f64,
    /// Within tolerance.
    pub passed: bool,
    /// Where the largest error sits.
    pub worst: Worst,
}

/// The validation report.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// The file.
    pub file: String,
    /// Head height, millimetres.
    pub head_height_mm: f64,
    /// Per target set.
    pub targets: Vec<Row>,
    /// Per clip.
    pub clips: Vec<Row>,
    /// Every row passed.
    pub passed: bool,
}

impl Report {
    /// One line naming the failures.
    pub fn summary(&self) -> String {
        let failed: Vec<String> = self
            .targets
            .iter()
            .chain(&self.clips)
            .filter(|r| !r.passed)
            .map(|r| format!("{} ({:.4} mm at vertex {})", r.name, r.max_mm, r.worst.vertex))
            .collect();
        if failed.is_empty() {
            "all within tolerance".into()
        } else {
            format!("outside tolerance: {}", failed.join(", "))
        }
    }

    /// The error table.
    pub fn table(&self) -> String {
        let mut s = format!("{}  (head height {:.1} mm)\n", self.file, self.head_height_mm);
        s += &format!(
            "{:<32} {:>6} {:>11} {:>11} {:>10} {:>9} {:>5}  worst at\n",
            "targets / clip", "items", "max mm", "rms mm", "max/height", "normal°", "ok"
        );
        for r in self.targets.iter().chain(&self.clips) {
            let normal = r.max_normal_deg.map_or("-".to_string(), |d| format!("{d:.4}"));
            let hm = r.worst.hm08.map_or(String::new(), |h| format!(" (hm08 {h})"));
            s += &format!(
                "{:<32} {:>6} {:>11.6} {:>11.6} {:>10.2e} {:>9} {:>5}  vertex {}{hm} {} {}\n",
                r.name,
                r.items,
                r.max_mm,
                r.rms_mm,
                r.max_of_height,
                normal,
                if r.passed { "yes" } else { "NO" },
                r.worst.vertex,
                r.worst.group,
                r.worst.at
            );
        }
        s
    }
}

/// glTF vertices matched to mesh vertices by their rest position.
struct Matching {
    /// Per primitive, per glTF vertex: the mesh vertex.
    vertex: Vec<Vec<u32>>,
}

fn key(p: [f32; 3]) -> [u32; 3] {
    p.map(f32::to_bits)
}

/// Mesh vertices by the float32 bits of their rest position in metres, as a glTF
/// reader sees them.
fn rest_index(l: &Loaded) -> HashMap<[u32; 3], u32> {
    let mut by_pos = HashMap::new();
    for (i, p) in l.mesh.positions.iter().enumerate() {
        by_pos.entry(key((*p * l.mesh.unit_m).as_vec3().to_array())).or_insert(i as u32);
    }
    by_pos
}

fn match_vertices(imported: &Imported, l: &Loaded, origin: &str) -> Result<Matching> {
    let by_pos = rest_index(l);
    let vertex = imported
        .primitives
        .iter()
        .map(|prim| {
            prim.base
                .iter()
                .enumerate()
                .map(|(i, p)| by_pos.get(&key(*p)).copied().ok_or_else(|| Error::input(origin, format!("{} vertex {i} at {p:?} m matches no vertex of the mesh {}; give the mesh it was baked from with --mesh", prim.group, l.mesh.origin))))
                .collect::<Result<Vec<u32>>>()
        })
        .collect::<Result<_>>()?;
    Ok(Matching { vertex })
}

/// Accumulates errors.
#[derive(Default, Clone)]
struct Errors {
    max: f64,
    sum_sq: f64,
    n: usize,
    worst: (u32, String),
    max_normal: f64,
}

impl Errors {
    fn add(&mut self, err: f64, vertex: u32, at: &str) {
        self.sum_sq += err * err;
        self.n += 1;
        if err > self.max {
            self.max = err;
            self.worst = (vertex, at.to_string());
        }
    }

    fn merge(mut self, o: Errors) -> Errors {
        self.sum_sq += o.sum_sq;
        self.n += o.n;
        self.max_normal = self.max_normal.max(o.max_normal);
        if o.max > self.max {
            self.max = o.max;
            self.worst = o.worst;
        }
        self
    }

    fn row(&self, name: String, items: usize, l: &Loaded, tolerance: f64, normals: bool) -> Row {
        let height_m = l.mesh.head_height() * l.mesh.unit_m;
        let v = self.worst.0;
        let worst = Worst {
            vertex: v,
            hm08: l.mesh.hm08_index.as_ref().map(|h| h[v as usize]),
            group: l.mesh.group_of(v).map_or(String::new(), |g| g.name.clone()),
            at: self.worst.1.clone(),
        };
        let max_of_height = self.max / height_m;
        let normal_ok = !normals || self.max_normal <= NORMAL_TOLERANCE_DEG;
        Row {
            name,
            items,
            max_mm: self.max * 1e3,
            rms_mm: (self.sum_sq / self.n.max(1) as f64).sqrt() * 1e3,
            max_of_height,
            max_normal_deg: normals.then_some(self.max_normal),
            tolerance,
            passed: max_of_height <= tolerance && normal_ok,
            worst,
        }
    }
}

/// Validates `path` against the model in `l`; fails (as input) when the file's
/// digests do not match it.
pub fn validate_file(path: &Path, l: &Loaded) -> Result<Report> {
    validate_imported(&read::read(path)?, path, l)
}

/// [`validate_file`] for a file already read from `path`.
pub fn validate_imported(imported: &Imported, path: &Path, l: &Loaded) -> Result<Report> {
    let origin = path.display().to_string();
    check_digests(imported, l, &origin)?;
    let matching = match_vertices(imported, l, &origin)?;
    let records: Vec<(String, TargetSet, PoseRecord)> = imported
        .target_records
        .clone()
        .map(|r| {
            serde_json::from_value::<Vec<TargetRecord>>(r)
                .map_err(|e| Error::input(&origin, format!("mesh.extras.facebake.targets: {e}")))
        })
        .transpose()?
        .ok_or_else(|| {
            Error::input(
                &origin,
                "mesh.extras.facebake.targets is missing: not a facebake file, or its extras were stripped",
            )
        })?
        .into_iter()
        .map(|r| (r.name, r.set, r.pose))
        .collect();
    let width = imported.primitives.first().map_or(0, |p| p.targets.len());
    if records.len() != width || imported.target_names.len() != width {
        return Err(Error::input(
            &origin,
            format!("{width} targets but {} records and {} targetNames", records.len(), imported.target_names.len()),
        ));
    }
    check_target_names(&imported.target_names, &records, &origin)?;
    let targets = compare_targets(imported, &matching, l, &records, &origin)?;
    let clips = compare_clips(imported, &matching, l, &origin)?;
    let passed = targets.iter().chain(&clips).all(|r| r.passed);
    Ok(Report { file: origin, head_height_mm: l.mesh.head_height() * l.mesh.unit_m * 1e3, targets, clips, passed })
}

/// The names readers show (`targetNames`: Blender's shape keys, three.js's
/// dictionary) must be the stored targets', in order and each once.
fn check_target_names(names: &[String], records: &[(String, TargetSet, PoseRecord)], origin: &str) -> Result<()> {
    for (i, (name, (record, _, _))) in names.iter().zip(records).enumerate() {
        if name != record {
            return Err(Error::ValidationFailed(format!(
                "{origin}: mesh.extras.targetNames[{i}] is `{name}` but target {i} is `{record}`: readers would show the wrong label"
            )));
        }
        if names[..i].contains(name) {
            return Err(Error::ValidationFailed(format!(
                "{origin}: mesh.extras.targetNames[{i}] `{name}` names two targets"
            )));
        }
    }
    Ok(())
}

#[derive(serde::Deserialize)]
struct TargetRecord {
    name: String,
    set: TargetSet,
    pose: PoseRecord,
}

fn check_digests(imported: &Imported, l: &Loaded, origin: &str) -> Result<()> {
    let p = imported.provenance.as_ref().ok_or_else(|| {
        Error::input(origin, "asset.extras.facebake is missing: not a facebake file, or its extras were stripped")
    })?;
    if let Some(unit) = p["mesh"]["unit_m"].as_f64() {
        if unit != l.mesh.unit_m {
            return Err(Error::input(
                origin,
                format!(
                    "the file was baked with {unit} m per mesh unit, the given mesh has {}; pass --unit {unit}",
                    l.mesh.unit_m
                ),
            ));
        }
    }
    let want_mesh = crate::bake::mesh_digest(&l.mesh);
    let want_rig = crate::bake::text_digest(&l.rig_text);
    for (what, field, want) in [("mesh", &p["mesh"]["digest"], want_mesh), ("rig", &p["rig"]["digest"], want_rig)] {
        if field.as_str() != Some(want.as_str()) {
            return Err(Error::input(origin, format!("{what} digest mismatch: the file was baked from {what} {}, the given {what} is {want}; pass the {what} it was baked from", field)));
        }
    }
    Ok(())
}

fn compare_targets(
    imported: &Imported,
    m: &Matching,
    l: &Loaded,
    records: &[(String, TargetSet, PoseRecord)],
    origin: &str,
) -> Result<Vec<Row>> {
    let unit = l.mesh.unit_m;
    let per_target: Vec<(TargetSet, Errors)> = records
        .par_iter()
        .enumerate()
        .map(|(j, (name, set, pose))| {
            let pose = pose.pose(&l.model, origin)?;
            let posed = l.model.positions(&pose);
            let normals = l.mesh.vertex_normals(&posed);
            let mut e = Errors::default();
            for (pi, prim) in imported.primitives.iter().enumerate() {
                let (dp, dn) = &prim.targets[j];
                for (i, &v) in m.vertex[pi].iter().enumerate() {
                    let got = DVec3::from(prim.base[i].map(f64::from)) + DVec3::from(dp[i].map(f64::from));
                    e.add((got - posed[v as usize] * unit).length(), v, name);
                    if let Some(n0) = prim.normals.get(i) {
                        let n =
                            (DVec3::from(n0.map(f64::from)) + DVec3::from(dn[i].map(f64::from))).normalize_or_zero();
                        let angle = n.dot(normals[v as usize]).clamp(-1.0, 1.0).acos().to_degrees();
                        e.max_normal = e.max_normal.max(angle);
                    }
                }
            }
            Ok((*set, e))
        })
        .collect::<Result<_>>()?;
    let mut rows = Vec::new();
    for set in [TargetSet::Muscles, TargetSet::Facs, TargetSet::Expressions] {
        let of_set: Vec<Errors> = per_target.iter().filter(|(s, _)| *s == set).map(|(_, e)| e.clone()).collect();
        if of_set.is_empty() {
            continue;
        }
        let n = of_set.len();
        let e = of_set.into_iter().fold(Errors::default(), Errors::merge);
        rows.push(e.row(format!("targets: {}", set.name()), n, l, TARGET_TOLERANCE, true));
    }
    Ok(rows)
}

/// Sample times: every key, the middle of every key interval, and a uniform grid of
/// at least `SAMPLE_RATE` per second.
fn sample_times(keys: &[f32], duration: f64) -> Vec<f64> {
    let mut t: Vec<f64> = keys.iter().map(|&k| k as f64).collect();
    t.extend(keys.windows(2).map(|w| 0.5 * (w[0] as f64 + w[1] as f64)));
    let n = (duration * SAMPLE_RATE).ceil() as usize;
    t.extend((0..=n).map(|i| duration * i as f64 / n.max(1) as f64));
    t.sort_by(f64::total_cmp);
    t.dedup();
    t
}

fn compare_clips(imported: &Imported, m: &Matching, l: &Loaded, origin: &str) -> Result<Vec<Row>> {
    let unit = l.mesh.unit_m;
    // Per target, the non-zero deltas: (primitive, glTF vertex, delta).
    let width = imported.primitives.first().map_or(0, |p| p.targets.len());
    let deltas: Vec<Vec<(usize, usize, DVec3)>> = (0..width)
        .map(|j| {
            imported
                .primitives
                .iter()
                .enumerate()
                .flat_map(|(pi, p)| {
                    p.targets[j]
                        .0
                        .iter()
                        .enumerate()
                        .filter(|(_, d)| **d != [0.0; 3])
                        .map(move |(i, d)| (pi, i, DVec3::from(d.map(f64::from))))
                })
                .collect()
        })
        .collect();
    let mut rows = Vec::new();
    for anim in &imported.animations {
        let clip: Clip = anim
            .extras
            .as_ref()
            .and_then(|e| e.get("facebake")?.get("clip").cloned())
            .map(serde_json::from_value)
            .transpose()
            .map_err(|e| Error::input(origin, format!("animation `{}`: extras.facebake.clip: {e}", anim.name)))?
            .ok_or_else(|| {
                Error::input(origin, format!("animation `{}` has no extras.facebake.clip to compare with", anim.name))
            })?;
        let times = sample_times(&anim.sampler.times, clip.duration);
        let e = times
            .par_iter()
            .map(|&t| {
                let weights = anim.sampler.sample(t);
                let mut got: Vec<Vec<DVec3>> = imported
                    .primitives
                    .iter()
                    .map(|p| p.base.iter().map(|b| DVec3::from(b.map(f64::from))).collect())
                    .collect();
                for (j, w) in weights.iter().enumerate().filter(|(_, w)| **w != 0.0) {
                    for &(pi, i, d) in &deltas[j] {
                        got[pi][i] += *w * d;
                    }
                }
                let want = l.model.positions(&clip.pose_at(&l.model, t));
                let mut e = Errors::default();
                let at = format!("t = {t:.4} s");
                for (pi, g) in got.iter().enumerate() {
                    for (i, p) in g.iter().enumerate() {
                        let v = m.vertex[pi][i];
                        e.add((*p - want[v as usize] * unit).length(), v, &at);
                    }
                }
                e
            })
            .reduce(Errors::default, Errors::merge);
        rows.push(e.row(format!("clip: {}", anim.name), times.len(), l, CLIP_TOLERANCE, false));
    }
    Ok(rows)
}
