//! `facebake bake`: several inputs in parallel, with progress, a summary line and a
//! JSON report beside each output.

use std::io::IsTerminal;
use std::path::PathBuf;

use clap::Args;

use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde_json::{json, Value};

use super::manifest::{self, Shard};
use crate::bake::targets::TargetSet;
use crate::bake::{self, Format, Settings, Timer};
use crate::error::{Error, Result};
use crate::input::Inputs;
use crate::validate;

#[derive(Args, Debug)]
pub struct BakeArgs {
    /// Face meshes (OBJ, .glb, .gltf) to bake in one batch, e.g. a crowd of MakeHuman
    /// characters (recognised by topology); default: --mesh, else the built-in head.
    /// Several inputs also write DIR/batch.report.json.
    #[arg(value_name = "FILE")]
    pub meshes: Vec<PathBuf>,
    #[command(flatten)]
    pub inputs: Inputs,
    #[command(flatten)]
    pub selection: super::selection::Selection,
    /// Animation key interpolation.
    #[arg(long, value_enum, default_value_t = crate::bake::keys::Interpolation::Linear)]
    pub interpolation: crate::bake::keys::Interpolation,
    /// Output format.
    #[arg(long, value_enum, default_value_t = crate::bake::Format::Glb)]
    pub format: crate::bake::Format,
    /// Output folder.
    #[arg(short, long, value_name = "DIR", default_value = "out")]
    pub out_dir: PathBuf,
    /// Skip re-importing and validating the output.
    #[arg(long)]
    pub no_validate: bool,
    /// Also write the targets as a float32 EXR texture (row = target, column = vertex,
    /// RGB = displacement in metres).
    #[arg(long)]
    pub exr: bool,
    /// Write every morph target densely instead of sparse (larger; for comparison).
    #[arg(long)]
    pub dense: bool,
    /// Compress the file: `meshopt` writes EXT_meshopt_compression (about a fifth of
    /// the size; readers need meshoptimizer's decoder, docs/ENGINES.md).
    #[arg(long, value_enum, value_name = "CODEC")]
    pub compress: Option<crate::bake::Compression>,
    /// Also write a vertex animation texture (EXR, row = frame) per clip at this rate,
    /// above 0 and at most 1000 frames per second.
    #[arg(long, value_name = "FPS", allow_negative_numbers = true)]
    pub vat_fps: Option<f64>,
    /// A manifest of heads to bake (TOML: `[[entry]]` with mesh, rig, unit, stem,
    /// intensity, hold, pattern; README "Batch at scale"). Entries whose outputs and
    /// report already exist with the same input digests are skipped. Writes
    /// DIR/shard-K-of-N.summary.json.
    #[arg(long, value_name = "TOML", conflicts_with_all = ["meshes", "mesh"])]
    pub manifest: Option<PathBuf>,
    /// Bake only shard K of N of the manifest (1 ≤ K ≤ N ≤ 10000): entry i, counted
    /// from 0, belongs to shard i mod N + 1. Default: 1/1.
    #[arg(long, value_name = "K/N", requires = "manifest")]
    pub shard: Option<String>,
}

impl BakeArgs {
    pub fn to_job_args(&self) -> Result<BakeJobs> {
        use crate::input::limits::{self, MAX_FPS};
        if let Some(fps) = self.vat_fps {
            limits::positive("command line", "--vat-fps", fps, MAX_FPS)?;
        }
        if !self.meshes.is_empty() && self.inputs.mesh.is_some() {
            return Err(Error::input(
                "command line",
                "--mesh and OBJ arguments both name meshes; give the meshes either way, not both",
            ));
        }
        let check_rate = if self.no_validate { 0.0 } else { validate::SAMPLE_RATE } + self.vat_fps.unwrap_or(0.0);
        let settings = self.selection.settings(self.interpolation, check_rate)?;
        let manifest_origin = self.manifest.as_ref().map_or("command line".into(), |p| p.display().to_string());
        let shard = match &self.shard {
            Some(s) => Shard::parse(s, &manifest_origin)?,
            None => Shard { k: 1, n: 1 },
        };
        let (entries, manifest) = match &self.manifest {
            Some(path) => {
                let (all, digest) = manifest::read(path, &self.inputs, &settings)?;
                let total = all.len();
                let mine = all.into_iter().filter(|e| shard.holds(e.index)).collect();
                (mine, Some(ManifestRun { path: path.clone(), digest, shard, total }))
            }
            None => {
                let inputs = if self.meshes.is_empty() {
                    vec![self.inputs.clone()]
                } else {
                    self.meshes.iter().map(|m| Inputs { mesh: Some(m.clone()), ..self.inputs.clone() }).collect()
                };
                let entries = inputs
                    .into_iter()
                    .enumerate()
                    .map(|(index, inputs)| Entry { index, stem: stem(&inputs), inputs, settings: settings.clone() })
                    .collect();
                (entries, None)
            }
        };
        Ok(BakeJobs {
            entries,
            manifest,
            format: self.format,
            out_dir: self.out_dir.clone(),
            validate: !self.no_validate,
            exr: self.exr,
            vat_fps: self.vat_fps,
            dense: self.dense,
            compress: self.compress,
        })
    }
}

/// One head to bake: its index in the batch or manifest, inputs, output stem and
/// settings.
pub struct Entry {
    /// Index in the batch or manifest, from 0.
    pub index: usize,
    /// Mesh, rig and tables.
    pub inputs: Inputs,
    /// Output file stem.
    pub stem: String,
    /// Bake settings (a manifest entry's options applied).
    pub settings: Settings,
}

/// A manifest run: which manifest, which shard, how many entries in all.
pub struct ManifestRun {
    /// The manifest.
    pub path: PathBuf,
    /// Its text's digest (every shard of one run reads the same manifest).
    pub digest: String,
    /// This shard.
    pub shard: Shard,
    /// Entries in the whole manifest.
    pub total: usize,
}

/// The jobs of one `bake` command.
pub struct BakeJobs {
    /// One entry per input mesh (of this shard, for a manifest).
    pub entries: Vec<Entry>,
    /// The manifest and shard, when the entries come from one.
    pub manifest: Option<ManifestRun>,
    /// Output format.
    pub format: Format,
    /// Output folder.
    pub out_dir: PathBuf,
    /// Re-import and validate each output.
    pub validate: bool,
    /// Also write the targets texture (EXR).
    pub exr: bool,
    /// Also write a vertex animation texture per clip at this frame rate.
    pub vat_fps: Option<f64>,
    /// Write targets densely.
    pub dense: bool,
    /// Compress the buffers.
    pub compress: Option<crate::bake::Compression>,
}

/// Progress: bars on a terminal, plain lines otherwise.
enum Progress {
    Bars(MultiProgress),
    Lines,
}

impl Progress {
    fn new() -> Progress {
        if std::io::stderr().is_terminal() {
            Progress::Bars(MultiProgress::new())
        } else {
            Progress::Lines
        }
    }

    fn job(&self, name: &str, steps: u64) -> Step {
        match self {
            Progress::Bars(m) => {
                let bar = m.add(ProgressBar::new(steps));
                bar.set_style(
                    ProgressStyle::with_template("{prefix:>24} [{bar:30}] {pos}/{len} {msg}")
                        .expect("template")
                        .progress_chars("=> "),
                );
                bar.set_prefix(name.to_string());
                Step { name: name.to_string(), bar: Some(bar) }
            }
            Progress::Lines => Step { name: name.to_string(), bar: None },
        }
    }
}

struct Step {
    name: String,
    bar: Option<ProgressBar>,
}

impl Step {
    fn next(&self, what: &str) {
        match &self.bar {
            Some(b) => {
                b.inc(1);
                b.set_message(what.to_string());
            }
            None => eprintln!("{}: {what}", self.name),
        }
    }
}

/// A finished or failed input clears its bar, so an error is not drawn over.
impl Drop for Step {
    fn drop(&mut self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// Runs all jobs; the first failure is returned after every job has finished.
pub fn run(jobs: &BakeJobs) -> Result<()> {
    let mut stems: Vec<&String> = jobs.entries.iter().map(|e| &e.stem).collect();
    stems.sort();
    if let Some(w) = stems.windows(2).find(|w| w[0] == w[1]) {
        return Err(Error::input(
            "command line",
            format!(
                "two inputs would both write `{}` in {}; rename one or bake them separately",
                w[0],
                jobs.out_dir.display()
            ),
        ));
    }
    std::fs::create_dir_all(&jobs.out_dir).map_err(|e| Error::io(&jobs.out_dir, e))?;
    let progress = Progress::new();
    let timer = Timer::start();
    let results: Vec<Result<Outcome>> = jobs.entries.par_iter().map(|e| run_one(jobs, e, &progress)).collect();
    let wall = timer.seconds();
    let mut failed = Vec::new();
    let mut entries = Vec::new();
    let mut skipped = Vec::new();
    let mut failures = Vec::new();
    for (job, r) in jobs.entries.iter().zip(results) {
        match r {
            Ok(Outcome::Baked(done)) => {
                crate::say!("{}", done.line);
                entries.push(json!({ "index": job.index, "report": done.report, "entry": done.entry }));
            }
            Ok(Outcome::Skipped(report)) => {
                crate::say!("{}: skipped, already baked from the same inputs ({})", job.stem, report.display());
                skipped.push(json!({ "index": job.index, "mesh": job.stem, "report": report.display().to_string() }));
            }
            Err(e) if jobs.entries.len() == 1 && jobs.manifest.is_none() => return Err(e),
            Err(e) => {
                eprintln!("facebake: error: {e}");
                failures.push(json!({ "index": job.index, "mesh": job.stem, "error": e.to_string() }));
                entries.push(json!({ "index": job.index, "entry":
                    json!({ "mesh": job.stem, "error": e.to_string(), "checks": { "bake": { "passed": false } } }) }));
                failed.push(e);
            }
        }
    }
    let characters: Vec<Value> = entries.iter().map(|e| e["entry"].clone()).collect();
    if let Some(m) = &jobs.manifest {
        let summary = json!({
            "manifest": m.path.display().to_string(),
            "manifest_digest": m.digest,
            "shard": { "k": m.shard.k, "n": m.shard.n },
            "manifest_entries": m.total,
            "wall_s": wall,
            "baked": entries.iter().filter(|e| e["entry"]["error"].is_null()).cloned().collect::<Vec<_>>(),
            "skipped": skipped,
            "failed": failures,
        });
        let path = jobs.out_dir.join(m.shard.summary_name());
        crate::write::atomic::write_bytes(&path, serde_json::to_string_pretty(&summary).expect("JSON").as_bytes())?;
        if !characters.is_empty() {
            crate::say!("{}", batch_table(&characters, wall));
        }
        crate::say!("shard summary {}", path.display());
    } else if jobs.entries.len() > 1 {
        let entries = characters;
        let batch = batch_report(&entries, wall);
        crate::say!("{}", batch_table(&entries, wall));
        let path = jobs.out_dir.join("batch.report.json");
        crate::write::atomic::write_bytes(&path, serde_json::to_string_pretty(&batch).expect("JSON").as_bytes())?;
        crate::say!("batch report {}", path.display());
    }
    match failed.len() {
        0 => Ok(()),
        n => Err(match &failed[0] {
            Error::ValidationFailed(_) => {
                Error::ValidationFailed(format!("{n} of {} inputs failed (listed above)", jobs.entries.len()))
            }
            _ => Error::input("bake", format!("{n} of {} inputs failed (listed above)", jobs.entries.len())),
        }),
    }
}

/// One input's result: the summary line, its report and its entry in the batch report.
struct Baked {
    line: String,
    report: String,
    entry: Value,
}

/// What became of one input: baked, or skipped as already baked from the same inputs
/// (its report).
enum Outcome {
    Baked(Baked),
    Skipped(PathBuf),
}

/// The batch report: one entry per input, each with `checks` (name → `passed` and
/// figures; further gates add their own), the worst figures and the throughput.
fn batch_report(entries: &[Value], wall_s: f64) -> Value {
    let worst = |key: &str| {
        entries
            .iter()
            .filter_map(|e| {
                Some((e["mesh"].as_str()?, e["worst"][key]["mm"].as_f64()?, e["worst"][key]["name"].as_str()?))
            })
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(mesh, mm, name)| json!({ "mesh": mesh, "mm": mm, "name": name }))
    };
    let passed = entries
        .iter()
        .filter(|e| e["checks"].as_object().is_some_and(|c| c.values().all(|c| c["passed"] == true)))
        .count();
    json!({
        "inputs": entries.len(),
        "passed": passed,
        "wall_s": wall_s,
        "characters_per_s": entries.len() as f64 / wall_s.max(1e-9),
        "worst": { "validation": worst("validation"), "displacement": worst("displacement") },
        "characters": entries,
    })
}

/// The batch as a table: per character the layout, head height, largest
/// displacement and worst validation error; then the throughput.
fn batch_table(entries: &[Value], wall_s: f64) -> String {
    let mut out = format!(
        "{:<36} {:<9} {:>8} {:>26} {:>26} {:>7}\n",
        "character", "layout", "head cm", "largest displacement mm", "worst validation mm", "checks"
    );
    for e in entries {
        let fig = |key: &str| match (e["worst"][key]["mm"].as_f64(), e["worst"][key]["name"].as_str()) {
            (Some(mm), Some(name)) => format!("{mm:.3} {name}"),
            _ => "-".into(),
        };
        let ok = e["checks"].as_object().is_some_and(|c| c.values().all(|c| c["passed"] == true));
        out += &format!(
            "{:<36} {:<9} {:>8} {:>26} {:>26} {:>7}\n",
            e["mesh"].as_str().unwrap_or("?"),
            e["hm08"]["layout"].as_str().unwrap_or("-"),
            e["head_height_mm"].as_f64().map_or("-".into(), |h| format!("{:.1}", h / 10.0)),
            fig("displacement"),
            fig("validation"),
            if ok { "passed" } else { "FAILED" }
        );
    }
    out + &format!(
        "{} characters in {wall_s:.1} s: {:.2} characters per second",
        entries.len(),
        entries.len() as f64 / wall_s.max(1e-9)
    )
}

fn run_one(jobs: &BakeJobs, job: &Entry, progress: &Progress) -> Result<Outcome> {
    let timer = Timer::start();
    let stem = job.stem.clone();
    let ext = match jobs.format {
        Format::Glb => "glb",
        Format::Gltf => "gltf",
    };
    let step = progress.job(&stem, 4 + jobs.validate as u64);
    step.next("loading mesh and rig");
    let l = job.inputs.load()?;
    let s = &job.settings;
    let settings_key = format!(
        "{s:?} {:?} dense={} exr={} vat={:?} validate={}",
        jobs.format, jobs.dense, jobs.exr, jobs.vat_fps, jobs.validate
    );
    let digests = manifest::input_digests(&l, &settings_key);
    if jobs.manifest.is_some() {
        if let Some(report) = manifest::already_baked(&jobs.out_dir, &stem, &digests) {
            return Ok(Outcome::Skipped(report));
        }
    }
    step.next("evaluating targets and clips");
    let baked = bake::bake(&l.model, &l.facs, &l.mesh, s)?;
    if let Some(fps) = jobs.vat_fps {
        for (clip, _) in &baked.clips {
            let bytes = ((clip.duration * fps).ceil() + 1.0) * l.mesh.positions.len() as f64 * 12.0;
            crate::input::limits::Budget::memory(
                "command line",
                &format!("the vertex animation texture of clip `{}` at --vat-fps {fps}", clip.name),
                bytes,
                "lower --vat-fps or shorten the clip",
            )?;
        }
    }
    let bake_s = timer.seconds();
    step.next("writing glTF");
    // Every file goes to a staging folder first and is renamed into place only
    // when the whole set (and its validation) succeeded.
    let mut set = crate::write::atomic::OutputSet::new(&jobs.out_dir, &stem)?;
    if jobs.format == Format::Gltf {
        set.stage(&format!("{stem}.bin"))?;
    }
    let name = format!("{stem}.{ext}");
    let path = set.stage(&name)?;
    let final_path = set.final_path(&name);
    let provenance = bake::provenance(&l, &baked, s);
    let options = bake::WriteOptions {
        format: jobs.format,
        interpolation: s.interpolation,
        dense: jobs.dense,
        compress: jobs.compress,
    };
    let gltf_files = bake::write(&path, options, &l.mesh, &baked, provenance)?;
    let bytes: u64 = gltf_files.iter().map(|p| std::fs::metadata(p).map(|m| m.len()).unwrap_or(0)).sum();
    if jobs.exr {
        crate::write::exr::write_rows(
            &set.stage(&format!("{stem}.targets.exr"))?,
            &crate::write::exr::targets_rows(&l.mesh, &baked.targets),
            "facebake targets",
        )?;
    }
    if let Some(fps) = jobs.vat_fps {
        for (clip, _) in &baked.clips {
            crate::write::exr::write_rows(
                &set.stage(&format!("{stem}.{}.vat.exr", clip.name))?,
                &crate::write::exr::clip_rows(&l.model, &l.mesh, clip, fps),
                &clip.name,
            )?;
        }
    }
    let report_name = format!("{stem}.report.json");
    let report_path = set.stage(&report_name)?;
    let mut report = json!({
        "output": set_names(&set, &report_name),
        "bytes": bytes,
        "mesh": l.mesh.origin,
        "targets": {
            "total": baked.targets.len(),
            "muscles": baked.targets.iter().filter(|t| t.set == TargetSet::Muscles).count(),
            "facs": baked.targets.iter().filter(|t| t.set == TargetSet::Facs).count(),
            "expressions": baked.targets.iter().filter(|t| t.set == TargetSet::Expressions).count(),
            "jaw_inbetweens": baked.jaw.count,
        },
        "clips": baked.clips.iter().map(|(c, k)| json!({ "name": c.name, "duration_s": c.duration, "keys": k.times.len() })).collect::<Vec<_>>(),
        "seconds": { "bake": bake_s },
        "inputs": digests,
    });
    let unit_mm = l.mesh.unit_m * 1e3;
    let largest =
        baked.targets.iter().map(|t| (t.name.as_str(), t.field.largest() * unit_mm)).max_by(|a, b| a.1.total_cmp(&b.1));
    let mut entry = json!({
        "mesh": stem,
        "output": final_path.display().to_string(),
        "hm08": l.recognition,
        "head_height_mm": l.mesh.head_height() * unit_mm,
        "worst": { "displacement": largest.map(|(name, mm)| json!({ "name": name, "mm": mm })) },
        "checks": { "bake": { "passed": true } },
    });
    let mut verdict = String::new();
    // The targets are in the file now: validation reads them from there.
    let counts = (baked.targets.len(), baked.clips.len());
    drop(baked);
    if jobs.validate {
        step.next("re-importing and validating");
        let mut v = validate::validate_file(&path, &l).map_err(|e| renamed(e, &path, &final_path))?;
        v.file = final_path.display().to_string();
        if !v.passed {
            return Err(Error::ValidationFailed(format!(
                "{}: {}; nothing was written (bake with --no-validate to keep the file for inspection)",
                final_path.display(),
                v.summary()
            )));
        }
        verdict = ", validation passed".to_string();
        report["validation"] = serde_json::to_value(&v).expect("report serialises");
        report["seconds"]["validate"] = json!(timer.seconds() - bake_s);
        let worst = v.targets.iter().chain(&v.clips).max_by(|a, b| a.max_mm.total_cmp(&b.max_mm));
        entry["worst"]["validation"] = json!(worst.map(|r| json!({ "name": r.name, "mm": r.max_mm })));
        entry["checks"]["validation"] = json!({ "passed": v.passed });
    }
    report["seconds"]["total"] = json!(timer.seconds());
    entry["seconds"] = report["seconds"].clone();
    crate::write::atomic::write_bytes(&report_path, serde_json::to_string_pretty(&report).expect("JSON").as_bytes())?;
    let report_final = set.final_path(&report_name);
    set.commit()?;
    let line = format!(
        "{}: {} targets, {} clips, {:.2} MB, {:.1} s{verdict}; report {}",
        final_path.display(),
        counts.0,
        counts.1,
        bytes as f64 / 1e6,
        timer.seconds(),
        report_final.display()
    );
    Ok(Outcome::Baked(Baked { line, report: report_final.display().to_string(), entry }))
}

/// The final paths of the files staged so far, without the report itself.
fn set_names(set: &crate::write::atomic::OutputSet, report: &str) -> Vec<String> {
    set.names().iter().filter(|n| *n != report).map(|n| set.final_path(n).display().to_string()).collect()
}

/// An error about the staged file, told under its final name.
fn renamed(e: Error, staged: &std::path::Path, final_path: &std::path::Path) -> Error {
    let (staged, to) = (staged.display().to_string(), final_path.display().to_string());
    match e {
        Error::Input { origin, message } => Error::Input { origin: origin.replace(&staged, &to), message },
        other => other,
    }
}

/// The output file stem of an input: its OBJ's stem, or `facebake_head`.
fn stem(inputs: &Inputs) -> String {
    inputs
        .mesh
        .as_ref()
        .and_then(|m| m.file_stem())
        .map_or("facebake_head".to_string(), |s| s.to_string_lossy().to_string())
}
