//! Stage 5: validation. Re-imports a baked file ([`read`], through the `gltf` crate)
//! and compares it with direct evaluation of the model it came from: every morph
//! target (positions and normals) and every clip, sampled at every key, between
//! keys and at least 120 times a second, using the specification's interpolation
//! ([`interp`]).

pub mod external;
pub mod interp;
pub mod into;
pub mod read;
pub mod reference;
pub mod stripped;

use ahash::AHashMap as HashMap;
use std::cmp::Ordering;
use std::path::Path;

use glam::DVec3;
use rayon::prelude::*;
use serde::Serialize;

use crate::bake::clips::Clip;
use crate::bake::targets::{PoseRecord, TargetSet};
use crate::error::{Error, Result};
use crate::input::mesh::{Mesh, Rows, VertexFaces};
use crate::input::Loaded;
use crate::model::{JawLevers, Pose, SparseField};
use read::Imported;

/// Tolerance for morph targets, fraction of head height.
pub const TARGET_TOLERANCE: f64 = 1e-5;
/// Tolerance for clips, fraction of head height.
pub const CLIP_TOLERANCE: f64 = 1e-3;
/// Tolerance for target normals, degrees.
pub const NORMAL_TOLERANCE_DEG: f64 = 0.05;
/// Samples per second along a clip, at least.
pub use crate::input::limits::VALIDATION_SAMPLE_RATE as SAMPLE_RATE;
pub use crate::input::limits::{clip_stride, clip_vertices, CLIP_VERTICES};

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
    /// Allowed normal error, degrees (targets only).
    pub normal_tolerance_deg: Option<f64>,
    /// Within tolerance.
    pub passed: bool,
    /// Where the largest error sits.
    pub worst: Worst,
    /// Where the largest normal error sits (targets only).
    pub worst_normal: Option<Worst>,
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
    /// One line naming the failures: each failing row's quantity (position in mm,
    /// normal in degrees), its value and limit, and where (vertex, target or time).
    pub fn summary(&self) -> String {
        let height_mm = self.head_height_mm;
        let failed: Vec<String> = self
            .targets
            .iter()
            .chain(&self.clips)
            .filter(|r| !r.passed)
            .flat_map(|r| r.failures(height_mm).into_iter().map(move |f| format!("{}: {f}", r.name)))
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

impl Row {
    /// What is outside tolerance in this row, one phrase per quantity.
    fn failures(&self, head_height_mm: f64) -> Vec<String> {
        let place = |w: &Worst| {
            let hm = w.hm08.map_or(String::new(), |h| format!(", hm08 {h}"));
            format!("vertex {}{hm}, {}", w.vertex, w.at)
        };
        let mut out = Vec::new();
        if self.max_of_height > self.tolerance {
            out.push(format!(
                "position off by {:.4} mm (limit {:.4} mm) at {}",
                self.max_mm,
                self.tolerance * head_height_mm,
                place(&self.worst)
            ));
        }
        if let (Some(deg), Some(limit), Some(w)) = (self.max_normal_deg, self.normal_tolerance_deg, &self.worst_normal)
        {
            if deg > limit {
                let limit = (limit * 1e3).round() / 1e3;
                out.push(format!("normal off by {deg:.2}° (limit {limit}°) at {}", place(w)));
            }
        }
        if out.is_empty() {
            out.push(format!("outside tolerance ({:.4} mm at {})", self.max_mm, place(&self.worst)));
        }
        out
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
    let mut by_pos = HashMap::with_capacity(l.mesh.positions.len());
    for (i, p) in l.mesh.positions.iter().enumerate() {
        by_pos.entry(key((*p * l.mesh.unit_m).as_vec3().to_array())).or_insert(i as u32);
    }
    by_pos
}

/// The target tolerances for a file whose attributes carry `q`'s rounding: the
/// fraction of head height [`TARGET_TOLERANCE`] plus the largest rounding of a rest
/// position and of a delta, and [`NORMAL_TOLERANCE_DEG`] plus the angle of the
/// largest rounding of a rest normal and of its delta (docs/VALIDATION.md).
pub(crate) fn target_tolerances(q: &read::Quantization, l: &Loaded) -> (f64, f64) {
    let height_m = l.mesh.head_height() * l.mesh.unit_m;
    (TARGET_TOLERANCE + (q.position + q.delta) / height_m, NORMAL_TOLERANCE_DEG + (2.0 * q.normal).to_degrees())
}

/// The tolerance of a clip: [`CLIP_TOLERANCE`] plus the largest rounding of a rest
/// position and of the deltas, weighted by the largest sum of weights of a key.
pub(crate) fn clip_tolerance(q: &read::Quantization, sampler: &interp::Sampler, l: &Loaded) -> f64 {
    let height_m = l.mesh.head_height() * l.mesh.unit_m;
    let weights = sampler
        .outputs
        .chunks(sampler.width.max(1))
        .map(|key| key.iter().map(|w| f64::from(w.abs())).sum::<f64>())
        .fold(0.0, f64::max);
    CLIP_TOLERANCE + (q.position + q.delta * weights) / height_m
}

/// Mesh vertices by rest position within a distance: a grid of cells that wide,
/// each vertex in its cell; a query looks at the 27 cells around its own.
struct NearIndex {
    cell: f64,
    grid: HashMap<[i64; 3], Vec<u32>>,
    points: Vec<DVec3>,
}

impl NearIndex {
    fn new(l: &Loaded, radius: f64) -> NearIndex {
        let points: Vec<DVec3> = l.mesh.positions.iter().map(|p| *p * l.mesh.unit_m).collect();
        let cell = radius.max(1e-9);
        let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
        for (i, p) in points.iter().enumerate() {
            grid.entry(Self::cell_of(*p, cell)).or_default().push(i as u32);
        }
        NearIndex { cell, grid, points }
    }

    fn cell_of(p: DVec3, cell: f64) -> [i64; 3] {
        (p / cell).floor().as_i64vec3().to_array()
    }

    /// The nearest mesh vertex to `p` within the radius (the lowest index of equals).
    fn nearest(&self, p: DVec3) -> Option<u32> {
        let [x, y, z] = Self::cell_of(p, self.cell);
        let mut best: Option<(f64, u32)> = None;
        for c in (-1..=1).flat_map(|i| (-1..=1).flat_map(move |j| (-1..=1).map(move |k| [x + i, y + j, z + k]))) {
            for &v in self.grid.get(&c).into_iter().flatten() {
                let d = self.points[v as usize].distance(p);
                if d <= self.cell && best.is_none_or(|(bd, bv)| d < bd || (d == bd && v < bv)) {
                    best = Some((d, v));
                }
            }
        }
        best.map(|b| b.1)
    }
}

/// The mesh vertex of a file's rest position (metres): the one at the same float32
/// position, or when `radius` (the rounding of a quantized file) is above zero the
/// nearest within it.
fn vertex_finder(l: &Loaded, radius: f64) -> impl Fn(&[f32; 3]) -> Option<u32> {
    let by_pos = rest_index(l);
    let near = (radius > 0.0).then(|| NearIndex::new(l, radius));
    move |p: &[f32; 3]| by_pos.get(&key(*p)).copied().or_else(|| near.as_ref()?.nearest(f64s(p)))
}

fn match_vertices(imported: &Imported, l: &Loaded, origin: &str) -> Result<Matching> {
    let find = vertex_finder(l, imported.quantization.position);
    let vertex = imported
        .primitives
        .iter()
        .map(|prim| {
            prim.base
                .iter()
                .enumerate()
                .map(|(i, p)| find(p).ok_or_else(|| Error::input(origin, format!("{} vertex {i} at {p:?} m matches no vertex of the mesh {}; give the mesh it was baked from with --mesh", prim.group, l.mesh.origin))))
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
    /// The mesh vertex and target of `max_normal`.
    worst_normal: (u32, String),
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
        if o.max_normal > self.max_normal {
            self.max_normal = o.max_normal;
            self.worst_normal = o.worst_normal;
        }
        if o.max > self.max {
            self.max = o.max;
            self.worst = o.worst;
        }
        self
    }

    /// The row of these errors; `normals`: the normal tolerance, when normals are
    /// compared.
    fn row(&self, name: String, items: usize, l: &Loaded, tolerance: f64, normals: Option<f64>) -> Row {
        let normal_tolerance_deg = normals;
        let normals = normals.is_some();
        let height_m = l.mesh.head_height() * l.mesh.unit_m;
        let place = |(v, at): &(u32, String)| Worst {
            vertex: *v,
            hm08: l.mesh.hm08_index.as_ref().map(|h| h[*v as usize]).filter(|&h| h != crate::input::hm08::NOT_HM08),
            group: l.mesh.group_of(*v).map_or(String::new(), |g| g.name.clone()),
            at: at.clone(),
        };
        let worst = place(&self.worst);
        let max_of_height = self.max / height_m;
        let normal_ok = normal_tolerance_deg.is_none_or(|limit| self.max_normal <= limit);
        Row {
            name,
            items,
            max_mm: self.max * 1e3,
            rms_mm: (self.sum_sq / self.n.max(1) as f64).sqrt() * 1e3,
            max_of_height,
            max_normal_deg: normals.then_some(self.max_normal),
            tolerance,
            normal_tolerance_deg,
            passed: max_of_height <= tolerance && normal_ok,
            worst,
            worst_normal: normals.then(|| place(&self.worst_normal)),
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
    validate_matched(imported, matching, path, l)
}

/// [`validate_imported`] with the mesh vertex of every glTF vertex given (per
/// primitive), for a file whose positions are not the mesh's own in metres (a
/// user's file baked `--into`, brought into the mesh's frame by [`into`]); the
/// digests checked already.
fn validate_matched(imported: &Imported, matching: Matching, path: &Path, l: &Loaded) -> Result<Report> {
    let origin = path.display().to_string();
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
    check_recipes(&records, l, &origin)?;
    let context = Context::new(imported, &matching, l);
    let targets = compare_targets(&context, &records, &origin)?;
    let clips = compare_clips(&context, imported, &origin)?;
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

/// Every target of a recipe set (the AUs, expressions, ARKit, visemes) must hold
/// the pose its recipe gives, planned again from the given rig and tables: a record
/// edited to match edited vertices still fails.
fn check_recipes(records: &[(String, TargetSet, PoseRecord)], l: &Loaded, origin: &str) -> Result<()> {
    let sets: Vec<TargetSet> = TargetSet::ALL
        .into_iter()
        .filter(|s| *s != TargetSet::Muscles && records.iter().any(|(_, r, _)| r == s))
        .collect();
    let jaw = crate::bake::targets::JawSteps { max_deg: 0.0, count: 0 };
    let planned = crate::bake::targets::plan(&l.model, &l.facs, &sets, jaw)?;
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + a.abs());
    for (name, set, record) in records.iter().filter(|(_, s, _)| *s != TargetSet::Muscles) {
        let want = planned.iter().find(|(n, _, _)| n == name).map(|(_, _, p)| PoseRecord::of(&l.model, p));
        let same = want.as_ref().is_some_and(|w| {
            w.contraction.len() == record.contraction.len()
                && w.contraction.iter().all(|(m, k)| record.contraction.get(m).is_some_and(|r| close(*k, *r)))
                && close(w.jaw_deg, record.jaw_deg)
                && w.motion.values().iter().zip(record.motion.values()).all(|(a, b)| close(*a, b))
        });
        if !same {
            return Err(Error::ValidationFailed(format!(
                "{origin}: target `{name}` ({} set) does not hold the pose its recipe gives with this rig and these tables ({}); pass the --rig and --facs it was baked with",
                set.name(),
                match want {
                    Some(w) => format!("recipe: {}", serde_json::to_string(&w).unwrap_or_default()),
                    None => "no such recipe".to_string(),
                }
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
            let hint = match (what, p["mesh"]["origin"].as_str()) {
                ("mesh", Some(from)) => {
                    let whole = if p["mesh"]["hm08"]["whole_mesh"] == true { " --whole-mesh" } else { "" };
                    format!(" (`{from}`): --mesh {from}{whole}")
                }
                _ => String::new(),
            };
            return Err(Error::input(origin, format!("{what} digest mismatch: the file was baked from {what} {}, the given {what} is {want}; pass the {what} it was baked from{hint}", field)));
        }
    }
    Ok(())
}

/// The file's vertices, every primitive's in order (a "file vertex" `g`), with what
/// holds at every sample: the mesh vertex each re-imports, where it rests against
/// the model, and the non-zero deltas of every target.
struct FileVertices {
    /// Per file vertex, its mesh vertex.
    mesh_vertex: Vec<u32>,
    /// Per mesh vertex, its file vertices (compressed rows).
    copies: Rows,
    /// Per file vertex, base position − rest position of the model, metres.
    rest_offset: Vec<DVec3>,
    /// Its length, and the sum of their squares.
    rest_err: Vec<f64>,
    /// Active file vertices by `rest_err`, largest first (lowest index first among
    /// equals), and their sum of squares.
    by_rest_err: Vec<u32>,
    active_rest_sum_sq: f64,
    /// Per file vertex, its base normal (when its primitive has normals).
    base_normal: Vec<Option<DVec3>>,
    /// Angle between the base normal and the model's rest normal, degrees.
    rest_angle: Vec<f64>,
    /// File vertices with a normal by `rest_angle`, largest first.
    by_rest_angle: Vec<u32>,
    /// Per primitive, its first file vertex.
    primitive_start: Vec<u32>,
    /// Per target: (file vertex, position delta), non-zero, at the vertices clips
    /// are compared at.
    position_deltas: Vec<Vec<(u32, [f32; 3])>>,
    /// Per file vertex: some target of the file or some muscle or the jaw of the
    /// model moves it ("active").
    active: Vec<bool>,
    /// The others stay at rest in every pose and every sample (no delta in the file,
    /// outside every unit field and the jaw): their largest rest error (the lowest
    /// file vertex among equals) and sum of squares.
    still: SampleErrors,
    /// On a large mesh, the file vertices at which clips are compared (see
    /// [`CLIP_VERTICES`]), ascending; `None`: every vertex.
    clip_subset: Option<Vec<u32>>,
}

fn largest_first(values: &[f64], keep: impl Fn(usize) -> bool) -> Vec<u32> {
    let mut order: Vec<u32> = (0..values.len() as u32).filter(|&g| keep(g as usize)).collect();
    order.sort_by(|&a, &b| values[b as usize].total_cmp(&values[a as usize]).then(a.cmp(&b)));
    order
}

impl FileVertices {
    fn new(
        imported: &Imported,
        m: &Matching,
        l: &Loaded,
        rest_normals: &[DVec3],
        fields: &[SparseField],
        nonlinear: &NonLinear,
    ) -> FileVertices {
        let unit = l.mesh.unit_m;
        let mesh_vertex: Vec<u32> = m.vertex.iter().flatten().copied().collect();
        let copies = Rows::new(l.mesh.positions.len(), mesh_vertex.iter().enumerate().map(|(g, &v)| (v, g as u32)));
        let base: Vec<DVec3> = imported.primitives.iter().flat_map(|p| p.base.iter().map(f64s)).collect();
        let rest_offset: Vec<DVec3> =
            base.iter().zip(&mesh_vertex).map(|(b, &v)| *b - l.model.rest[v as usize] * unit).collect();
        let rest_err: Vec<f64> = rest_offset.iter().map(|o| o.length()).collect();
        let base_normal: Vec<Option<DVec3>> =
            imported.primitives.iter().flat_map(|p| (0..p.base.len()).map(|i| p.normals.get(i).map(f64s))).collect();
        let rest_angle: Vec<f64> = base_normal
            .iter()
            .zip(&mesh_vertex)
            .map(|(n, &v)| n.map_or(0.0, |n| angle_deg(n, rest_normals[v as usize])))
            .collect();
        let width = imported.primitives.first().map_or(0, |p| p.targets.len());
        let primitive_start: Vec<u32> = imported
            .primitives
            .iter()
            .scan(0u32, |start, p| {
                let first = *start;
                *start += p.base.len() as u32;
                Some(first)
            })
            .collect();
        let deltas = |j: usize| FileVertices::target_deltas(imported, &primitive_start, j);
        let mut moves = vec![false; l.model.rest.len()];
        for &v in fields.iter().flat_map(|f| &f.vertices).chain(&nonlinear.vertices) {
            moves[v as usize] = true;
        }
        let mut active_file = vec![false; mesh_vertex.len()];
        for (g, dp, _) in (0..width).flat_map(deltas) {
            if dp != [0.0; 3] {
                active_file[g as usize] = true;
                moves[mesh_vertex[g as usize] as usize] = true;
            }
        }
        for (g, &v) in mesh_vertex.iter().enumerate() {
            active_file[g] |= moves[v as usize];
        }
        let mut still = SampleErrors { max: -1.0, worst: 0, sum_sq: 0.0 };
        for g in (0..mesh_vertex.len() as u32).filter(|&g| !active_file[g as usize]) {
            still.sum_sq += rest_err[g as usize] * rest_err[g as usize];
            still.offer(rest_err[g as usize], g);
        }
        let stride = clip_stride(l.model.rest.len());
        let clip_subset = (stride > 1).then(|| {
            let mut chosen = vec![false; l.model.rest.len()];
            for v in (0..chosen.len()).step_by(stride) {
                chosen[v] = true;
            }
            for field in fields {
                let largest = field
                    .vertices
                    .iter()
                    .zip(&field.displacement)
                    .max_by(|a, b| a.1.length_squared().total_cmp(&b.1.length_squared()).then(b.0.cmp(a.0)));
                if let Some((&v, _)) = largest {
                    chosen[v as usize] = true;
                }
            }
            (0..mesh_vertex.len() as u32).filter(|&g| chosen[mesh_vertex[g as usize] as usize]).collect::<Vec<u32>>()
        });
        let in_subset = |g: u32| clip_subset.as_ref().is_none_or(|s| s.binary_search(&g).is_ok());
        let position_deltas = (0..width)
            .into_par_iter()
            .map(|j| deltas(j).filter(|x| x.1 != [0.0; 3] && in_subset(x.0)).map(|(g, dp, _)| (g, dp)).collect())
            .collect();
        FileVertices {
            clip_subset,
            position_deltas,
            by_rest_err: largest_first(&rest_err, |g| active_file[g]),
            active_rest_sum_sq: (0..rest_err.len())
                .filter(|&g| active_file[g])
                .map(|g| rest_err[g] * rest_err[g])
                .sum(),
            active: active_file,
            still,
            by_rest_angle: largest_first(&rest_angle, |g| base_normal[g].is_some()),
            mesh_vertex,
            copies,
            rest_offset,
            rest_err,
            base_normal,
            rest_angle,
            primitive_start,
        }
    }

    /// Target `j`'s deltas as the file stores them, on the file vertices, ascending:
    /// read from `imported` (not copied: 28 bytes each).
    fn target_deltas<'i>(
        imported: &'i Imported,
        primitive_start: &'i [u32],
        j: usize,
    ) -> impl Iterator<Item = FileDelta> + 'i {
        imported.primitives.iter().zip(primitive_start).flat_map(move |(p, &start)| {
            let t = &p.targets[j];
            t.vertices.iter().zip(&t.positions).zip(&t.normals).map(move |((&v, &dp), &dn)| (start + v, dp, dn))
        })
    }

    fn len(&self) -> usize {
        self.mesh_vertex.len()
    }

    fn copies(&self, v: u32) -> &[u32] {
        self.copies.of(v)
    }
}

/// One target's deltas at one file vertex: (file vertex, position delta, normal
/// delta), float32 as the file stores them.
type FileDelta = (u32, [f32; 3], [f32; 3]);

/// A float32 vector of the file, as f64 (exactly).
fn f64s(p: &[f32; 3]) -> DVec3 {
    DVec3::from(p.map(f64::from))
}

/// The angle between `n` (normalised here) and the unit normal `want`, degrees.
fn angle_deg(n: DVec3, want: DVec3) -> f64 {
    n.normalize_or_zero().dot(want).clamp(-1.0, 1.0).acos().to_degrees()
}

/// The model's terms that are not linear in the pose's inputs, today the jaw
/// (eq. 5, evaluated by [`JawLevers`]); the muscles (eqs. 1–4) are linear and come
/// from the unit fields. Every evaluation of them in validation goes through here.
struct NonLinear {
    jaw: Option<JawLevers>,
    /// The mesh vertices they may move in some pose.
    vertices: Vec<u32>,
}

impl NonLinear {
    fn new(l: &Loaded) -> NonLinear {
        NonLinear { jaw: l.model.jaw_levers(), vertices: l.model.rigid_vertices().collect() }
    }

    /// The same terms at the mesh vertices `keep` marks only (clips on a subset).
    fn restricted(&self, keep: &[bool]) -> NonLinear {
        NonLinear {
            jaw: self.jaw.as_ref().map(|j| j.restricted(|v| keep[v as usize])),
            vertices: self.vertices.iter().copied().filter(|&v| keep[v as usize]).collect(),
        }
    }

    /// Whether they move anything in `pose`.
    fn active(pose: &Pose) -> bool {
        pose.jaw_deg != 0.0 || !pose.motion.is_rest()
    }

    /// Orders poses by these terms' inputs: equal poses have the same displacement.
    fn order(a: &Pose, b: &Pose) -> Ordering {
        let motions = a.motion.values().into_iter().zip(b.motion.values());
        motions.fold(a.jaw_deg.total_cmp(&b.jaw_deg), |o, (x, y)| o.then(x.total_cmp(&y)))
    }

    /// Their displacement in `pose` into `at`, again only when [`NonLinear::order`]
    /// says `pose` differs from the one `at` holds.
    fn evaluate(&self, model: &crate::model::FaceModel, pose: &Pose, at: &mut NonLinearField) {
        if at.pose.as_ref().is_some_and(|p| NonLinear::order(p, pose).is_eq()) {
            return;
        }
        for &(v, _) in &at.sparse {
            at.dense[v as usize] = DVec3::ZERO;
        }
        match &self.jaw {
            // Gaze and the jaw's other motions (a few face-set targets, no clip)
            // go through the model's own rigid field.
            _ if !pose.motion.is_rest() => model.rigid_field(pose, &mut at.sparse),
            Some(jaw) => jaw.field(pose.jaw_deg, &mut at.sparse),
            None => at.sparse.clear(),
        }
        for &(v, d) in &at.sparse {
            at.dense[v as usize] += d;
        }
        at.pose = Some(Pose { contraction: Vec::new(), ..pose.clone() });
    }
}

/// One worker's last evaluation of the [`NonLinear`] terms: for `pose` (none yet:
/// nothing), as `(mesh vertex, displacement)` and per mesh vertex, mesh units.
struct NonLinearField {
    pose: Option<Pose>,
    sparse: Vec<(u32, DVec3)>,
    dense: Vec<DVec3>,
}

/// One worker's buffers, reused from sample to sample: the model's displacement
/// per mesh vertex and the file's per file vertex, non-zero only at the vertices
/// listed as moved / touched.
struct Scratch {
    /// Model displacement per mesh vertex, mesh units.
    disp: Vec<DVec3>,
    moved: Vec<u32>,
    moved_mark: Vec<u32>,
    /// Mesh vertices sharing a face with a moved one, and their normal.
    near: Vec<u32>,
    near_mark: Vec<u32>,
    normal: Vec<DVec3>,
    /// Per face, its normal in this sample once computed (marked).
    face_mark: Vec<u32>,
    face_normal: Vec<DVec3>,
    /// File displacement (position, normal) per file vertex, metres.
    got: Vec<DVec3>,
    got_normal: Vec<DVec3>,
    touched: Vec<u32>,
    touched_mark: Vec<u32>,
    /// Per touched file vertex, its row in a [`ClipPlan`].
    row: Vec<u32>,
    /// Current epoch of the marks.
    epoch: u32,
    /// The non-linear terms last evaluated.
    nonlinear: NonLinearField,
}

impl Scratch {
    fn new(mesh_vertices: usize, file_vertices: usize, faces: usize) -> Scratch {
        Scratch {
            disp: vec![DVec3::ZERO; mesh_vertices],
            moved: Vec::new(),
            moved_mark: vec![0; mesh_vertices],
            near: Vec::new(),
            near_mark: vec![0; mesh_vertices],
            normal: vec![DVec3::ZERO; mesh_vertices],
            face_mark: vec![0; faces],
            face_normal: vec![DVec3::ZERO; faces],
            got: vec![DVec3::ZERO; file_vertices],
            got_normal: vec![DVec3::ZERO; file_vertices],
            touched: Vec::new(),
            touched_mark: vec![0; file_vertices],
            row: vec![0; file_vertices],
            epoch: 0,
            nonlinear: NonLinearField { pose: None, sparse: Vec::new(), dense: vec![DVec3::ZERO; mesh_vertices] },
        }
    }

    /// Clears the previous sample.
    fn begin(&mut self) {
        for &v in &self.moved {
            self.disp[v as usize] = DVec3::ZERO;
        }
        for &g in &self.touched {
            self.got[g as usize] = DVec3::ZERO;
            self.got_normal[g as usize] = DVec3::ZERO;
        }
        self.moved.clear();
        self.near.clear();
        self.touched.clear();
        self.epoch += 1;
    }

    fn touch(&mut self, g: u32) {
        if self.touched_mark[g as usize] != self.epoch {
            self.touched_mark[g as usize] = self.epoch;
            self.touched.push(g);
        }
    }

    fn is_touched(&self, g: u32) -> bool {
        self.touched_mark[g as usize] == self.epoch
    }

    fn move_by(&mut self, v: u32, d: DVec3) {
        if self.moved_mark[v as usize] != self.epoch {
            self.moved_mark[v as usize] = self.epoch;
            self.moved.push(v);
        }
        self.disp[v as usize] += d;
    }

    /// The model's displacement of `pose`: Σ k · unit field, plus the non-linear
    /// terms.
    fn pose(&mut self, c: &Context, pose: &Pose) {
        for (m, &k) in pose.contraction.iter().enumerate().filter(|(_, k)| **k != 0.0) {
            let (i, k) = c.term(m, k);
            let f = &c.fields[i];
            for (&v, &u) in f.vertices.iter().zip(&f.displacement) {
                self.move_by(v, k * u);
            }
        }
        c.nonlinear.evaluate(&c.l.model, pose, &mut self.nonlinear);
        for i in 0..self.nonlinear.sparse.len() {
            let (v, d) = self.nonlinear.sparse[i];
            self.move_by(v, d);
        }
    }

    /// Touches every file copy of a moved mesh vertex.
    fn touch_moved(&mut self, f: &FileVertices) {
        for i in 0..self.moved.len() {
            for &g in f.copies(self.moved[i]) {
                self.touch(g);
            }
        }
    }

    /// The normals of the mesh vertices sharing a face with a moved one (the only
    /// normals a pose changes), and touches their file copies.
    fn near_normals(&mut self, l: &Loaded, faces: &VertexFaces, f: &FileVertices) {
        for i in 0..self.moved.len() {
            for &face in faces.of(self.moved[i]) {
                for &v in l.mesh.face(face as usize) {
                    if self.near_mark[v as usize] != self.epoch {
                        self.near_mark[v as usize] = self.epoch;
                        self.near.push(v);
                    }
                }
            }
        }
        let rest = &l.model.rest;
        for i in 0..self.near.len() {
            let v = self.near[i];
            let (disp, epoch) = (&self.disp, self.epoch);
            let (face_mark, face_normal) = (&mut self.face_mark, &mut self.face_normal);
            // Each face's normal once per sample, for all of its vertices.
            let normal = Mesh::vertex_normal_of(faces, v, |face| {
                if face_mark[face as usize] != epoch {
                    face_mark[face as usize] = epoch;
                    face_normal[face as usize] =
                        l.mesh.face_normal(face as usize, |u| rest[u as usize] + disp[u as usize]);
                }
                face_normal[face as usize]
            });
            self.normal[v as usize] = l.mesh.along_crowns(v, normal);
            for &g in f.copies(v) {
                self.touch(g);
            }
        }
    }

    /// Position errors of this sample: the touched active vertices computed, the
    /// other active ones at their rest error (neither the model nor the file moves
    /// them in this sample), the still ones as precomputed.
    fn position_errors(&self, f: &FileVertices, unit: f64) -> SampleErrors {
        let mut s = SampleErrors { sum_sq: f.still.sum_sq + f.active_rest_sum_sq, ..f.still };
        let mut rest_sq = 0.0;
        for &g in self.touched.iter().filter(|&&g| f.active[g as usize]) {
            let v = f.mesh_vertex[g as usize];
            let err = (f.rest_offset[g as usize] + self.got[g as usize] - self.disp[v as usize] * unit).length();
            rest_sq += f.rest_err[g as usize] * f.rest_err[g as usize];
            s.sum_sq += err * err;
            s.offer(err, g);
        }
        s.sum_sq = (s.sum_sq - rest_sq).max(0.0);
        if let Some(&g) = f.by_rest_err.iter().find(|&&g| !self.is_touched(g)) {
            s.offer(f.rest_err[g as usize], g);
        }
        s
    }

    /// Largest normal error of this sample, degrees, and its mesh vertex.
    fn normal_error(&self, f: &FileVertices, rest_normals: &[DVec3]) -> (f64, u32) {
        let still = f.by_rest_angle.iter().find(|&&g| !self.is_touched(g));
        let mut max = still.map_or((0.0, 0), |&g| (f.rest_angle[g as usize], f.mesh_vertex[g as usize]));
        for &g in &self.touched {
            if let Some(n0) = f.base_normal[g as usize] {
                let v = f.mesh_vertex[g as usize];
                let want = if self.near_mark[v as usize] == self.epoch {
                    self.normal[v as usize]
                } else {
                    rest_normals[v as usize]
                };
                let angle = angle_deg(n0 + self.got_normal[g as usize], want);
                if angle > max.0 {
                    max = (angle, v);
                }
            }
        }
        max
    }
}

/// The position errors of one sample.
#[derive(Clone, Copy)]
struct SampleErrors {
    max: f64,
    /// The file vertex of `max` (the lowest among equals).
    worst: u32,
    sum_sq: f64,
}

impl SampleErrors {
    fn offer(&mut self, err: f64, g: u32) {
        if err > self.max || (err == self.max && g < self.worst) {
            self.max = err;
            self.worst = g;
        }
    }
}

impl Errors {
    fn add_sample(&mut self, s: &SampleErrors, f: &FileVertices, at: impl FnOnce() -> String) {
        self.sum_sq += s.sum_sq;
        self.n += f.len();
        if s.max > self.max {
            self.max = s.max;
            self.worst = (f.mesh_vertex[s.worst as usize], at());
        }
    }
}

/// Scratch buffers shared by the workers of one validation, each taken by one task
/// at a time.
struct Pool {
    free: std::sync::Mutex<Vec<Scratch>>,
    mesh_vertices: usize,
    file_vertices: usize,
    faces: usize,
}

impl Pool {
    fn with<R>(&self, work: impl FnOnce(&mut Scratch) -> R) -> R {
        let taken = self.free.lock().expect("scratch pool").pop();
        let mut s = taken.unwrap_or_else(|| Scratch::new(self.mesh_vertices, self.file_vertices, self.faces));
        let r = work(&mut s);
        self.free.lock().expect("scratch pool").push(s);
        r
    }
}

/// What every comparison shares: the file's vertices, the model's unit fields and
/// rest normals, the mesh's faces around each vertex, the scratch buffers.
struct Context<'a> {
    l: &'a Loaded,
    imported: &'a Imported,
    file: FileVertices,
    /// The model's unit fields, one per muscle in rig order, then the relax fields
    /// of the muscles that are not odd in k ([`crate::model::FaceModel::relax_fields`]).
    fields: Vec<SparseField>,
    /// Per muscle, the index in `fields` of its relax field, if it has one.
    relax: Vec<Option<usize>>,
    nonlinear: NonLinear,
    /// Per unit field, at the file vertices clips are compared at: (file vertex,
    /// −unit field in metres); and the file vertices the non-linear terms may move.
    clip_fields: Vec<Vec<(u32, DVec3)>>,
    clip_nonlinear: Vec<u32>,
    /// On a subset, the non-linear terms at its mesh vertices only.
    clip_nonlinear_terms: Option<NonLinear>,
    rest_normals: Vec<DVec3>,
    faces: VertexFaces,
    pool: Pool,
}

impl<'a> Context<'a> {
    /// The field of `fields` that muscle `m` at rate `k` moves by, and its
    /// coefficient: its relax field times −k at k < 0 where it has one, else its
    /// unit field times k.
    fn term(&self, m: usize, k: f64) -> (usize, f64) {
        match self.relax[m] {
            Some(i) if k < 0.0 => (i, -k),
            _ => (m, k),
        }
    }

    fn new(imported: &'a Imported, m: &Matching, l: &'a Loaded) -> Context<'a> {
        let (rest_normals, (mut fields, relaxed)) = rayon::join(
            || l.mesh.vertex_normals(&l.model.rest),
            || rayon::join(|| l.model.unit_fields(), || l.model.relax_fields()),
        );
        let mut relax = Vec::with_capacity(relaxed.len());
        for field in relaxed {
            relax.push(field.map(|f| {
                fields.push(f);
                fields.len() - 1
            }));
        }
        let nonlinear = NonLinear::new(l);
        let file = FileVertices::new(imported, m, l, &rest_normals, &fields, &nonlinear);
        let kept = |g: &u32| file.clip_subset.as_ref().is_none_or(|s| s.binary_search(g).is_ok());
        let unit = l.mesh.unit_m;
        let clip_fields = fields
            .par_iter()
            .map(|field| {
                let each = field.vertices.iter().zip(&field.displacement);
                each.flat_map(|(&v, &u)| file.copies(v).iter().filter(|g| kept(g)).map(move |&g| (g, -u * unit)))
                    .collect()
            })
            .collect();
        let clip_nonlinear =
            nonlinear.vertices.iter().flat_map(|&v| file.copies(v).iter().copied().filter(|g| kept(g))).collect();
        let clip_nonlinear_terms = file.clip_subset.as_ref().map(|subset| {
            let mut keep = vec![false; l.model.rest.len()];
            for &g in subset {
                keep[file.mesh_vertex[g as usize] as usize] = true;
            }
            nonlinear.restricted(&keep)
        });
        let pool = Pool {
            free: std::sync::Mutex::new(Vec::new()),
            mesh_vertices: l.model.rest.len(),
            file_vertices: file.len(),
            faces: l.mesh.face_count(),
        };
        Context {
            l,
            imported,
            fields,
            relax,
            nonlinear,
            clip_fields,
            clip_nonlinear,
            clip_nonlinear_terms,
            faces: l.mesh.vertex_faces(),
            rest_normals,
            file,
            pool,
        }
    }
}

fn compare_targets(c: &Context, records: &[(String, TargetSet, PoseRecord)], origin: &str) -> Result<Vec<Row>> {
    let (l, f) = (c.l, &c.file);
    let per_target: Vec<(TargetSet, Errors)> = records
        .par_iter()
        .enumerate()
        .map(|(j, (name, set, pose))| {
            let pose = pose.pose(&l.model, origin)?;
            let e = c.pool.with(|s| {
                s.begin();
                for (g, dp, dn) in FileVertices::target_deltas(c.imported, &f.primitive_start, j) {
                    s.touch(g);
                    s.got[g as usize] = f64s(&dp);
                    s.got_normal[g as usize] = f64s(&dn);
                }
                s.pose(c, &pose);
                s.touch_moved(f);
                s.near_normals(l, &c.faces, f);
                let mut e = Errors::default();
                e.add_sample(&s.position_errors(f, l.mesh.unit_m), f, || name.clone());
                let (max_normal, vertex) = s.normal_error(f, &c.rest_normals);
                e.max_normal = max_normal;
                e.worst_normal = (vertex, name.clone());
                e
            });
            Ok((*set, e))
        })
        .collect::<Result<_>>()?;
    let mut rows = Vec::new();
    for set in TargetSet::ALL {
        let of_set: Vec<Errors> = per_target.iter().filter(|(s, _)| *s == set).map(|(_, e)| e.clone()).collect();
        if of_set.is_empty() {
            continue;
        }
        let n = of_set.len();
        let e = of_set.into_iter().fold(Errors::default(), Errors::merge);
        let (tolerance, normals) = target_tolerances(&c.imported.quantization, l);
        rows.push(e.row(format!("targets: {}", set.name()), n, l, tolerance, Some(normals)));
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

/// A clip sample, sparse: the file's target weights and the model's contraction
/// rates that are not zero, and the rest of the model's input.
struct Sample {
    /// Target j is `j`, muscle m is `targets + m`, ascending.
    driven: Vec<u32>,
    /// Their weights and rates.
    values: Vec<f64>,
    /// The model's input without the rates (the jaw angle).
    nonlinear: Pose,
}

impl Sample {
    /// A sample of the file's `weights` and the model's `pose`; a muscle drives
    /// its field in `c.fields` ([`Context::term`]), numbered after the targets.
    fn new(c: &Context, weights: Vec<f64>, pose: Pose) -> Sample {
        let (mut driven, mut values) = (Vec::new(), Vec::new());
        for (i, &x) in weights.iter().enumerate().filter(|(_, x)| **x != 0.0) {
            driven.push(i as u32);
            values.push(x);
        }
        for (m, &k) in pose.contraction.iter().enumerate().filter(|(_, k)| **k != 0.0) {
            let (i, k) = c.term(m, k);
            driven.push((weights.len() + i) as u32);
            values.push(k);
        }
        Sample { driven, values, nonlinear: Pose { contraction: Vec::new(), ..pose } }
    }

    /// What its plan depends on: the targets and muscles it drives and whether the
    /// non-linear terms move anything.
    fn key(&self) -> (&[u32], bool) {
        (&self.driven, NonLinear::active(&self.nonlinear))
    }
}

/// The samples that drive one set of targets and muscles: the file vertices those
/// touch and, per vertex, its terms (a coefficient of the sample times a vector,
/// compressed rows). A coefficient is a target weight (the vector: the file's
/// delta) or a contraction rate (the vector: −unit field, metres), in the order of
/// [`Sample::values`].
struct ClipPlan {
    /// The touched file vertices, ascending; their mesh vertices and their
    /// [`FileVertices::rest_offset`].
    touched: Vec<u32>,
    vertex: Vec<u32>,
    offset: Vec<DVec3>,
    term_start: Vec<u32>,
    terms: Vec<(u32, DVec3)>,
    /// Errors of the untouched vertices (at rest in every sample of the plan).
    untouched: SampleErrors,
}

impl ClipPlan {
    fn new(c: &Context, s: &mut Scratch, (driven, nonlinear): (&[u32], bool)) -> ClipPlan {
        let f = &c.file;
        let width = f.position_deltas.len();
        let targets: Vec<usize> = driven.iter().map(|&i| i as usize).filter(|&j| j < width).collect();
        let muscles: Vec<usize> = driven.iter().map(|&i| i as usize).filter_map(|i| i.checked_sub(width)).collect();
        // Every term as (file vertex, coefficient, vector): the targets', then the
        // muscles'; at the vertices clips are compared at.
        let each_term = |add: &mut dyn FnMut(u32, u32, DVec3)| {
            for (a, &j) in targets.iter().enumerate() {
                for &(g, dp) in &f.position_deltas[j] {
                    add(g, a as u32, f64s(&dp));
                }
            }
            for (b, &m) in muscles.iter().enumerate() {
                for &(g, x) in &c.clip_fields[m] {
                    add(g, (targets.len() + b) as u32, x);
                }
            }
        };
        s.begin();
        each_term(&mut |g, _, _| s.touch(g));
        if nonlinear {
            for &g in &c.clip_nonlinear {
                s.touch(g);
            }
        }
        let mut touched = s.touched.clone();
        touched.sort_unstable();
        // Rows by counting (each row's terms in the order above).
        for (i, &g) in touched.iter().enumerate() {
            s.row[g as usize] = i as u32;
        }
        let mut term_start = vec![0u32; touched.len() + 1];
        each_term(&mut |g, _, _| term_start[s.row[g as usize] as usize + 1] += 1);
        for i in 0..touched.len() {
            term_start[i + 1] += term_start[i];
        }
        let mut fill = term_start.clone();
        let mut terms = vec![(0u32, DVec3::ZERO); term_start[touched.len()] as usize];
        each_term(&mut |g, a, x| {
            let r = s.row[g as usize] as usize;
            terms[fill[r] as usize] = (a, x);
            fill[r] += 1;
        });
        let untouched = match &f.clip_subset {
            None => {
                let mut u = SampleErrors { sum_sq: f.still.sum_sq + f.active_rest_sum_sq, ..f.still };
                u.sum_sq -= touched.iter().map(|&g| f.rest_err[g as usize] * f.rest_err[g as usize]).sum::<f64>();
                u.sum_sq = u.sum_sq.max(0.0);
                if let Some(&g) = f.by_rest_err.iter().find(|&&g| !s.is_touched(g)) {
                    u.offer(f.rest_err[g as usize], g);
                }
                u
            }
            Some(subset) => {
                // The subset's vertices that no term of the plan moves, at rest.
                let mut u = SampleErrors { max: -1.0, worst: 0, sum_sq: 0.0 };
                for &g in subset.iter().filter(|g| touched.binary_search(g).is_err()) {
                    u.sum_sq += f.rest_err[g as usize] * f.rest_err[g as usize];
                    u.offer(f.rest_err[g as usize], g);
                }
                u
            }
        };
        let vertex = touched.iter().map(|&g| f.mesh_vertex[g as usize]).collect();
        let offset = touched.iter().map(|&g| f.rest_offset[g as usize]).collect();
        ClipPlan { touched, vertex, offset, term_start, terms, untouched }
    }

    /// The errors of one sample of the plan.
    /// The errors of one sample of the plan: per touched vertex, rest offset − the
    /// model's non-linear terms + Σ coefficient · vector.
    fn errors(&self, c: &Context, s: &mut Scratch, sample: &Sample) -> SampleErrors {
        c.clip_nonlinear_terms.as_ref().unwrap_or(&c.nonlinear).evaluate(
            &c.l.model,
            &sample.nonlinear,
            &mut s.nonlinear,
        );
        let (coefficient, nonlinear) = (&sample.values, &s.nonlinear.dense);
        let unit = c.l.mesh.unit_m;
        // The largest squared error, at the lowest vertex among equals (ascending).
        let (mut sum_sq, mut max_sq, mut worst) = (0.0, -1.0, 0);
        for (i, (&v, &offset)) in self.vertex.iter().zip(&self.offset).enumerate() {
            let mut d = offset - nonlinear[v as usize] * unit;
            for &(a, x) in &self.terms[self.term_start[i] as usize..self.term_start[i + 1] as usize] {
                d += coefficient[a as usize] * x;
            }
            let sq = d.length_squared();
            sum_sq += sq;
            if sq > max_sq {
                (max_sq, worst) = (sq, i);
            }
        }
        let mut e = self.untouched;
        e.sum_sq += sum_sq;
        if max_sq >= 0.0 {
            e.offer(max_sq.sqrt(), self.touched[worst]);
        }
        e
    }
}

/// Samples per task when clips are split over threads.
const SAMPLES_PER_TASK: usize = 64;

fn compare_clips(c: &Context, imported: &Imported, origin: &str) -> Result<Vec<Row>> {
    let (l, f) = (c.l, &c.file);
    let clips: Vec<(Clip, Vec<f64>)> = imported
        .animations
        .iter()
        .map(|anim| {
            let clip: Clip = anim
                .extras
                .as_ref()
                .and_then(|e| e.get("facebake")?.get("clip").cloned())
                .map(serde_json::from_value)
                .transpose()
                .map_err(|e| Error::input(origin, format!("animation `{}`: extras.facebake.clip: {e}", anim.name)))?
                .ok_or_else(|| {
                    Error::input(
                        origin,
                        format!("animation `{}` has no extras.facebake.clip to compare with", anim.name),
                    )
                })?;
            let times = sample_times(&anim.sampler.times, clip.duration);
            Ok((clip, times))
        })
        .collect::<Result<_>>()?;
    // Every sample of every clip, clip by clip in time order: the file's weights,
    // the model's input, and which targets and muscles they drive.
    let at: Vec<(usize, f64)> =
        clips.iter().enumerate().flat_map(|(ci, (_, times))| times.iter().map(move |&t| (ci, t))).collect();
    let samples: Vec<Sample> = at
        .par_iter()
        .map(|&(ci, t)| Sample::new(c, imported.animations[ci].sampler.sample(t), clips[ci].0.pose_at(&l.model, t)))
        .collect();
    // One plan per set of targets and muscles driven (and non-linear terms active
    // or not), shared by every sample that drives that set.
    let mut by_key: Vec<usize> = (0..samples.len()).collect();
    by_key.par_sort_by(|&a, &b| samples[a].key().cmp(&samples[b].key()));
    let mut plan_of = vec![0; samples.len()];
    let mut plan_keys = Vec::new();
    for (i, &k) in by_key.iter().enumerate() {
        if i == 0 || samples[k].key() != samples[by_key[i - 1]].key() {
            plan_keys.push(samples[k].key());
        }
        plan_of[k] = plan_keys.len() - 1;
    }
    let plans: Vec<ClipPlan> = plan_keys.par_iter().map(|&key| c.pool.with(|s| ClipPlan::new(c, s, key))).collect();
    // In order of the non-linear terms' inputs (the jaw angle: eq. 5 is evaluated
    // once per distinct angle), then of plan and values: equal samples (a hold,
    // clips sharing a pose) are neighbours, and their errors are computed once.
    let by = |&a: &usize, &b: &usize| {
        let (x, y) = (&samples[a], &samples[b]);
        NonLinear::order(&x.nonlinear, &y.nonlinear).then(plan_of[a].cmp(&plan_of[b])).then_with(|| {
            x.values.iter().zip(&y.values).map(|(p, q)| p.total_cmp(q)).find(|o| o.is_ne()).unwrap_or(Ordering::Equal)
        })
    };
    let mut order: Vec<usize> = (0..samples.len()).collect();
    order.par_sort_by(by);
    let mut distinct: Vec<usize> = Vec::new();
    let mut distinct_of = vec![0; samples.len()];
    for (i, &k) in order.iter().enumerate() {
        if i == 0 || by(&order[i - 1], &k).is_ne() {
            distinct.push(k);
        }
        distinct_of[k] = distinct.len() - 1;
    }
    let tasks: Vec<&[usize]> = distinct.chunks(SAMPLES_PER_TASK).collect();
    let errors: Vec<SampleErrors> = tasks
        .par_iter()
        .flat_map_iter(|run| {
            c.pool.with(|s| run.iter().map(|&i| plans[plan_of[i]].errors(c, s, &samples[i])).collect::<Vec<_>>())
        })
        .collect();
    let mut rows = Vec::new();
    let mut next = 0;
    for (ci, (_, times)) in clips.iter().enumerate() {
        let mut e = Errors::default();
        for &t in times {
            e.add_sample(&errors[distinct_of[next]], f, || format!("t = {t:.4} s"));
            next += 1;
        }
        if let Some(subset) = &f.clip_subset {
            e.n = times.len() * subset.len();
        }
        let tolerance = clip_tolerance(&imported.quantization, &imported.animations[ci].sampler, l);
        rows.push(e.row(format!("clip: {}", imported.animations[ci].name), times.len(), l, tolerance, None));
    }
    Ok(rows)
}
