//! Stage orchestration for `facebake bake`: targets and clips from one loaded model,
//! written as glTF, re-imported and validated, with a JSON report beside it.

pub mod clips;
pub mod keys;
pub mod targets;

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde_json::{json, Value};
use sha2::{Digest, Sha256};

use crate::error::{Error, Result};
use crate::input::facs::Facs;
use crate::input::limits;
use crate::input::mesh::Mesh;
use crate::input::timeline::Timeline;
use crate::input::Loaded;
use crate::model::timing::Pattern;
use crate::model::{FaceModel, Pose};
use crate::write::gltf::{self, Asset, SampledClip};
use clips::{Clip, TimeChoice};
use keys::{Interpolation, Keys, TargetLayout};
use targets::{jaw_target_name, muscle_target_name, JawSteps, Target, TargetSet};

/// Which clips to bake.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ClipSet {
    /// Onset and offset of each basic expression.
    Onsets,
    /// One clip per emotion of Table 2.
    Emotions,
    /// The timelines (`--timeline`, default: the built-in story).
    Timelines,
}

/// Bake settings.
#[derive(Debug, Clone)]
pub struct Settings {
    /// Target sets.
    pub sets: Vec<TargetSet>,
    /// Clip sets.
    pub clips: Vec<ClipSet>,
    /// Only these emotions (empty = all 34).
    pub emotions: Vec<String>,
    /// Timelines as (origin, text).
    pub timelines: Vec<(String, String)>,
    /// Time-variation pattern.
    pub pattern: Pattern,
    /// Table 4 time.
    pub time: TimeChoice,
    /// Intensity factor.
    pub intensity: f64,
    /// Emotion hold, seconds.
    pub hold: f64,
    /// Key interpolation.
    pub interpolation: Interpolation,
    /// Key tolerance, fraction of a transition's range.
    pub key_tolerance: f64,
    /// Jaw in-between tolerance, fraction of head height.
    pub jaw_tolerance: f64,
    /// Times per clip second the vertices clips are validated at
    /// ([`crate::input::limits::clip_vertices`]) are evaluated after the bake (the
    /// validation grid plus vertex animation texture frames, which the texture's
    /// memory limit bounds besides), for the work budget.
    pub check_rate: f64,
}

impl Default for Settings {
    /// The settings of a plain `facebake bake` (every set and clip, pattern III,
    /// representative times, intensity 1, 1 s hold, linear keys).
    fn default() -> Settings {
        Settings {
            sets: vec![TargetSet::Muscles, TargetSet::Facs, TargetSet::Expressions],
            clips: vec![ClipSet::Onsets, ClipSet::Emotions, ClipSet::Timelines],
            emotions: vec![],
            timelines: vec![("assets/story.timeline.toml".into(), STORY.into())],
            pattern: Pattern::III,
            time: TimeChoice::Representative,
            intensity: 1.0,
            hold: 1.0,
            interpolation: Interpolation::Linear,
            key_tolerance: 2e-3,
            jaw_tolerance: 2.5e-4,
            check_rate: crate::input::limits::VALIDATION_SAMPLE_RATE,
        }
    }
}

/// The built-in story timeline.
pub const STORY: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/story.timeline.toml"));

/// Everything baked for one input, before writing.
pub struct Baked {
    /// Targets.
    pub targets: Vec<Target>,
    /// Clips with their keys.
    pub clips: Vec<(Clip, Keys)>,
    /// Jaw in-betweens.
    pub jaw: JawSteps,
}

/// Hex SHA-256 of a mesh's rest positions and faces.
pub fn mesh_digest(mesh: &Mesh) -> String {
    let mut h = Sha256::new();
    for p in &mesh.positions {
        for c in p.to_array() {
            h.update(c.to_le_bytes());
        }
    }
    for c in &mesh.corner_vertex {
        h.update(c.to_le_bytes());
    }
    hex(h.finalize().as_slice())
}

/// Hex SHA-256 of a text (rig, tables).
pub fn text_digest(text: &str) -> String {
    hex(Sha256::digest(text.as_bytes()).as_slice())
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// The clips of `settings` for `model`.
pub fn build_clips(model: &FaceModel, facs: &Facs, s: &Settings) -> Result<Vec<Clip>> {
    let mut out = Vec::new();
    if s.clips.contains(&ClipSet::Onsets) {
        for e in &facs.expressions {
            for onset in [true, false] {
                out.push(clips::expression_clip(model, facs, &e.id, onset, s.time, s.pattern, s.intensity)?);
            }
        }
    }
    if s.clips.contains(&ClipSet::Emotions) {
        let ids: Vec<String> = if s.emotions.is_empty() {
            facs.emotions.iter().map(|e| e.id.clone()).collect()
        } else {
            s.emotions.clone()
        };
        for id in ids {
            let clip = clips::emotion_clip(model, facs, &id, s.hold, s.time, s.pattern, s.intensity)?;
            // `--emotion 33 --emotion determination` name the same clip once.
            if !out.iter().any(|c: &Clip| c.name == clip.name) {
                out.push(clip);
            }
        }
    }
    if s.clips.contains(&ClipSet::Timelines) {
        for (origin, text) in &s.timelines {
            let clip = Timeline::from_toml(text, origin)?.clip(model, facs, origin)?;
            if out.iter().any(|c| c.name == clip.name) {
                return Err(Error::input(
                    origin,
                    format!("another timeline is also called `{}`; clip names must be unique", clip.info.subject),
                ));
            }
            out.push(clip);
        }
    }
    Ok(out)
}

/// Evaluates targets and samples clips.
pub fn bake(model: &FaceModel, facs: &Facs, mesh: &Mesh, s: &Settings) -> Result<Baked> {
    let clips = build_clips(model, facs, s)?;
    check_clips(&clips, mesh, s)?;
    if !clips.is_empty() && !s.sets.contains(&TargetSet::Muscles) {
        return Err(Error::input(
            "command line",
            "clips drive the muscle basis: add `muscles` to --sets, or bake with --clips none",
        ));
    }
    let jaw = jaw_steps(model, facs, mesh, &clips, s)?;
    let largest_jaw = jaw.max_deg;
    let planned = targets::plan(model, facs, &s.sets, jaw)?;
    if planned.len() > limits::MAX_TARGETS {
        return Err(Error::input(
            "command line",
            format!(
                "{} morph targets ({} jaw in-betweens for {largest_jaw:.1}°), over the limit of {}; bake fewer --sets or lower --intensity",
                planned.len(),
                jaw.count,
                limits::MAX_TARGETS
            ),
        ));
    }
    let targets = targets::evaluate(model, &planned);
    // Bounded inputs make bounded targets; this keeps a non-finite float (which a
    // glTF reader cannot take) from ever reaching a file.
    if let Some(t) = targets
        .iter()
        .find(|t| t.field.displacement.iter().any(|d| !d.is_finite() || d.abs().max_element() > limits::MAX_COORDINATE))
    {
        return Err(Error::input(
            format!("rig `{}`", model.name),
            format!(
                "target `{}` moves a vertex by a non-finite or huge amount; check the rig's lengths and scales",
                t.name
            ),
        ));
    }
    let layout = layout(model, &targets, jaw);
    let clips = clips
        .into_iter()
        .map(|c| {
            let keys = keys::sample(&c, &layout, s.interpolation, s.key_tolerance);
            (c, keys)
        })
        .collect();
    Ok(Baked { targets, clips, jaw })
}

/// The jaw in-betweens for `clips` and the tables' largest jaw angle (times
/// `--intensity` when above 1), refused beyond [`Pose::MAX_JAW_DEG`].
pub fn jaw_steps(model: &FaceModel, facs: &Facs, mesh: &Mesh, clips: &[Clip], s: &Settings) -> Result<JawSteps> {
    let largest_jaw = clips.iter().flat_map(|c| c.jaw.transitions.iter().flat_map(|x| [x.from, x.to])).fold(
        facs.expressions.iter().filter_map(|e| e.rates.get("jaw")).fold(0.0, |a: f64, b| a.max(*b))
            * s.intensity.max(1.0),
        f64::max,
    );
    if largest_jaw > Pose::MAX_JAW_DEG {
        return Err(Error::input(
            "command line",
            format!(
                "--intensity {} opens the jaw to {largest_jaw:.1}°, beyond the model's {}°; lower --intensity",
                s.intensity,
                Pose::MAX_JAW_DEG
            ),
        ));
    }
    Ok(JawSteps::plan(model, largest_jaw, s.jaw_tolerance * mesh.head_height()))
}

/// Every clip's values within the model's range (contraction rates within
/// ±[`Pose::MAX_CONTRACTION`], the jaw within ±[`limits::MAX_CLIP_JAW_DEG`]), and the
/// work of validating and texturing them within [`limits::WORK_BUDGET`], before
/// anything is evaluated.
fn check_clips(clips: &[Clip], mesh: &Mesh, s: &Settings) -> Result<()> {
    let mut budget = limits::Budget::default();
    for c in clips {
        let tracks = c.muscles.iter().map(|(m, t)| (m.as_str(), t, Pose::MAX_CONTRACTION));
        for (name, track, max) in tracks.chain(std::iter::once(("jaw", &c.jaw, limits::MAX_CLIP_JAW_DEG))) {
            if let Some(x) = track.transitions.iter().find(|x| !(x.to.abs() <= max && x.from.abs() <= max)) {
                return Err(Error::input(
                    "command line",
                    format!(
                        "clip `{}`: {name} reaches {} at {:.3} s, beyond the model's ±{max}; lower --intensity",
                        c.name,
                        if x.to.abs() > x.from.abs() { x.to } else { x.from },
                        x.start
                    ),
                ));
            }
        }
        let keys: usize = c.tracks().map(|t| t.transitions.len()).sum();
        budget.add(
            format!("clip `{}`, {:.1} s", c.name, c.duration),
            c.duration,
            s.check_rate,
            keys,
            crate::input::limits::clip_vertices(mesh.positions.len()),
        );
    }
    budget.check(
        "command line",
        "shorten the clips (--hold, a timeline's `end`), bake fewer (--emotion, --clips), lower --vat-fps, or add --no-validate",
    )
}

/// Where the muscle basis sits among `targets`, with the contraction each basis
/// target holds at weight 1 (read from its pose record).
pub fn layout(model: &FaceModel, targets: &[Target], jaw: JawSteps) -> TargetLayout {
    let find = |name: &str| {
        let i = targets.iter().position(|t| t.name == name)?;
        Some((i, targets[i].pose.contraction.values().next().copied().unwrap_or(1.0)))
    };
    let muscles = model
        .muscles
        .iter()
        .filter_map(|m| {
            Some((
                m.name.clone(),
                (find(&muscle_target_name(&m.name, false))?, find(&muscle_target_name(&m.name, true))),
            ))
        })
        .collect();
    let jaw = (jaw.count > 0).then(|| find(&jaw_target_name(1, jaw.count)).map(|(i, _)| (jaw, i))).flatten();
    TargetLayout { target_count: targets.len(), muscles, jaw }
}

/// Output file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Binary glTF, one file.
    Glb,
    /// JSON glTF with a separate .bin.
    Gltf,
}

/// Compression of the glTF's buffers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Compression {
    /// EXT_meshopt_compression (meshoptimizer's codecs) over KHR_mesh_quantization
    /// (integer position deltas, weights and UVs; 8-bit normals and normal deltas,
    /// the few beyond [-1, 1] through the exponential filter), within validation's
    /// tolerances widened by that rounding.
    Meshopt,
}

/// How to write a baked asset.
#[derive(Debug, Clone, Copy)]
pub struct WriteOptions {
    /// `.glb` or `.gltf` + `.bin`.
    pub format: Format,
    /// Key interpolation of the clips.
    pub interpolation: Interpolation,
    /// Every target dense instead of sparse (for size comparisons).
    pub dense: bool,
    /// Where the file's origin is.
    pub origin: Origin,
    /// Compress the buffers.
    pub compress: Option<Compression>,
}

/// Where a baked file puts the world origin (`bake --origin`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Origin {
    /// The input file's own frame: a character's head stays where it sits on the body.
    Keep,
    /// The head's base at the origin: the node is moved so that the lowest point of
    /// the skin is at height 0, centred left-right and front-back (the vertices keep
    /// the input's coordinates).
    Base,
}

impl Origin {
    /// The node translation (metres, glTF axes) that puts `mesh` where `self` says.
    pub fn translation(self, mesh: &Mesh) -> Option<[f64; 3]> {
        match self {
            Origin::Keep => None,
            Origin::Base => {
                let (lo, hi) = mesh.bounds(mesh.group("skin").map(|g| g.vertices.clone()));
                let base = glam::DVec3::new((lo.x + hi.x) / 2.0, lo.y, (lo.z + hi.z) / 2.0);
                // `+ 0.0` writes a centred axis as 0, not -0.
                Some((-base * mesh.unit_m).to_array().map(|v| v + 0.0))
            }
        }
    }
}

/// The file name of a mesh origin, without its folder: a baked file never holds a
/// local path, and the same mesh given two ways gives the same bytes.
fn mesh_file_name(origin: &str) -> String {
    Path::new(origin).file_name().map_or(origin.to_string(), |n| n.to_string_lossy().to_string())
}

/// What a file was made from, stored as `asset.extras.facebake`: the mesh's file
/// name (never its folder) and digest, the rig's digest (and the rig itself), the
/// tables' digest, jaw in-betweens, settings.
pub fn provenance(l: &Loaded, baked: &Baked, s: &Settings) -> Value {
    json!({
        "mesh": { "file": mesh_file_name(&l.mesh.origin), "digest": mesh_digest(&l.mesh), "unit_m": l.mesh.unit_m, "vertices": l.mesh.positions.len(),
            "hm08": l.recognition },
        "rig": { "name": l.model.name, "digest": text_digest(&l.rig_text), "text": l.rig_text },
        "facs": { "digest": text_digest(&l.facs_text) },
        "jaw_steps": baked.jaw,
        "settings": { "pattern": s.pattern.name(), "time": s.time.name(), "intensity": s.intensity, "hold_s": s.hold,
            "key_tolerance": s.key_tolerance, "jaw_tolerance_of_head_height": s.jaw_tolerance },
    })
}

/// Writes the baked asset; returns the paths written.
pub fn write(
    path: &Path,
    options: WriteOptions,
    mesh: &Mesh,
    baked: &Baked,
    provenance: Value,
) -> Result<Vec<PathBuf>> {
    let WriteOptions { format, interpolation, dense, origin, compress } = options;
    let clips = baked.clips.iter().map(|(clip, keys)| SampledClip { clip, keys, interpolation }).collect();
    let asset = Asset { mesh, targets: &baked.targets, clips, provenance, dense };
    let (mut json, mut bin) = gltf::build(&asset);
    if let Some(t) = origin.translation(mesh) {
        json["nodes"][0]["translation"] = json!(t);
        // For readers of a quantized re-save, whose node's transform merges this
        // placement with the dequantization (validate takes it off).
        json["asset"]["extras"]["facebake"]["placement"] = json!(t);
    }
    if compress == Some(Compression::Meshopt) {
        bin = crate::write::meshopt::compress(&mut json, &bin);
    }
    match format {
        Format::Glb => {
            crate::write::atomic::write_file(path, |w| gltf::write_glb(w, &json, &bin))?;
            Ok(vec![path.to_path_buf()])
        }
        Format::Gltf => {
            let bin_path = path.with_extension("bin");
            let uri = bin_path.file_name().expect("file name").to_string_lossy().to_string();
            json["buffers"][0]["uri"] = json!(uri);
            crate::write::atomic::write_bytes(&bin_path, &bin)?;
            crate::write::atomic::write_bytes(path, serde_json::to_string_pretty(&json).expect("JSON").as_bytes())?;
            Ok(vec![path.to_path_buf(), bin_path])
        }
    }
}

/// A stopwatch for the report.
pub struct Timer(Instant);

impl Timer {
    /// Starts.
    pub fn start() -> Timer {
        Timer(Instant::now())
    }
    /// Seconds since start.
    pub fn seconds(&self) -> f64 {
        self.0.elapsed().as_secs_f64()
    }
}
