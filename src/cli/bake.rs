//! `facebake bake`: several inputs in parallel, with progress, a summary line and a
//! JSON report beside each output.

use std::path::PathBuf;

use clap::Args;

use rayon::prelude::*;
use serde_json::{json, Value};

use super::manifest::{self, Entry, Shard};
use crate::bake::targets::TargetSet;
use crate::bake::{self, Format, Timer};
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
    /// Where the file's origin is: `keep` the input's frame, or put the head's `base`
    /// at the origin (moves the glTF node, not the vertices). Default: base for the
    /// built-in head, keep for a given mesh (a character's head stays on its body).
    #[arg(long, value_enum, value_name = "WHERE")]
    pub origin: Option<crate::bake::Origin>,
    /// Compress the file: `meshopt` writes EXT_meshopt_compression over
    /// KHR_mesh_quantization (about 23 % of the size; readers need meshoptimizer's
    /// decoder: three.js, Babylon.js, not Blender or Godot 3; docs/ENGINES.md).
    #[arg(long, value_enum, value_name = "CODEC")]
    pub compress: Option<crate::bake::Compression>,
    /// Also write a vertex animation texture (EXR, row = frame) per clip at this rate,
    /// above 0 and at most 1000 frames per second.
    #[arg(long, value_name = "FPS", allow_negative_numbers = true)]
    pub vat_fps: Option<f64>,
    /// A manifest of heads to bake (TOML: `[[entry]]` with mesh, rig, unit, stem,
    /// intensity, hold, pattern; docs/BATCH.md). Entries whose outputs and
    /// report already exist with the same input digests are skipped. Writes
    /// DIR/shard-K-of-N.summary.json.
    #[arg(long, value_name = "TOML", conflicts_with_all = ["meshes", "mesh"])]
    pub manifest: Option<PathBuf>,
    /// Write the shapes into this glTF or VRM file (.glb, .gltf, .vrm) instead of a
    /// new one: its head mesh (--mesh-node, else the meshes holding the head) gets the
    /// targets on every primitive and the clips, in its own units and transform, and
    /// everything else is kept (docs/INTO.md). A VRM's expression presets are bound
    /// (the visemes set is added). Writes DIR/<its name>, never over the file itself.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["meshes", "mesh", "manifest"])]
    pub into: Option<PathBuf>,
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
        let mut settings = self.selection.settings(self.interpolation, check_rate)?;
        let mut inputs = self.inputs.clone();
        let mut format = self.format;
        if let Some(into) = &self.into {
            if !crate::input::is_gltf(into) {
                return Err(Error::input(into.display(), "--into takes a .glb, .gltf or .vrm file"));
            }
            if self.inputs.subdivide > 0 {
                return Err(Error::input("command line", "--into keeps the file's own vertices: drop --subdivide"));
            }
            let ext = extension(into);
            if ext == "vrm" && !settings.sets.contains(&TargetSet::Visemes) {
                eprintln!("{}: a VRM's expression presets are bound to the visemes set; baking it too", into.display());
                settings.sets.push(TargetSet::Visemes);
            }
            format = if ext == "gltf" { Format::Gltf } else { Format::Glb };
            inputs.mesh = Some(into.clone());
            let name = into.file_name().expect("a file name");
            let out = std::fs::canonicalize(&self.out_dir).map(|d| d.join(name));
            if out.is_ok_and(|o| std::fs::canonicalize(into).is_ok_and(|i| i == o)) {
                return Err(Error::input(
                    into.display(),
                    "bake --into would write over the file itself; choose another --out-dir",
                ));
            }
        }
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
                    vec![inputs]
                } else {
                    self.meshes.iter().map(|m| Inputs { mesh: Some(m.clone()), ..inputs.clone() }).collect()
                };
                let entries = inputs
                    .into_iter()
                    .enumerate()
                    .map(|(index, inputs)| {
                        Ok(Entry { index, stem: stem(&inputs)?, inputs, settings: settings.clone() })
                    })
                    .collect::<Result<_>>()?;
                (entries, None)
            }
        };
        Ok(BakeJobs {
            entries,
            manifest,
            into: self.into.clone(),
            format,
            out_dir: self.out_dir.clone(),
            validate: !self.no_validate,
            exr: self.exr,
            vat_fps: self.vat_fps,
            dense: self.dense,
            origin: self.origin,
            compress: self.compress,
        })
    }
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
    /// The user's file the shapes are written into (`--into`), when one is given.
    pub into: Option<PathBuf>,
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
    /// `--origin`; `None`: base for the built-in head, keep for a given mesh.
    pub origin: Option<crate::bake::Origin>,
    /// Compress the buffers.
    pub compress: Option<crate::bake::Compression>,
}

/// Runs all jobs; the first failure is returned after every job has finished.
pub fn run(jobs: &BakeJobs) -> Result<()> {
    let mut stems: Vec<String> = jobs.entries.iter().map(|e| e.stem.to_lowercase()).collect();
    stems.sort();
    if let Some(w) = stems.windows(2).find(|w| w[0] == w[1]) {
        return Err(Error::input(
            "command line",
            format!(
                "two inputs would both write `{}` in {} (names that differ only by case are one file on \
                 case-insensitive file systems); rename one or bake them separately",
                w[0],
                jobs.out_dir.display()
            ),
        ));
    }
    refuse_clobbering(jobs)?;
    std::fs::create_dir_all(&jobs.out_dir).map_err(|e| Error::io(&jobs.out_dir, e))?;
    let all = crate::progress::Bar::new("inputs", if jobs.entries.len() > 1 { jobs.entries.len() as u64 } else { 0 });
    let timer = Timer::start();
    let results: Vec<Result<Outcome>> = jobs
        .entries
        .par_iter()
        .map(|e| {
            let r = run_one(jobs, e);
            all.inc();
            r
        })
        .collect();
    drop(all);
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

fn run_one(jobs: &BakeJobs, job: &Entry) -> Result<Outcome> {
    let timer = Timer::start();
    let stem = job.stem.clone();
    let ext = match (&jobs.into, jobs.format) {
        (Some(into), _) => extension(into),
        (None, Format::Glb) => "glb".to_string(),
        (None, Format::Gltf) => "gltf".to_string(),
    };
    let step = crate::progress::Bar::new(&stem, 4 + jobs.validate as u64);
    step.next("loading mesh and rig");
    // Baked --into a user's file, the shapes are made on its own teeth and tongue.
    let l = Inputs { keep_interior: jobs.into.is_some(), ..job.inputs.clone() }.load()?;
    let s = &job.settings;
    let settings_key = format!(
        "{s:?} {:?} dense={} exr={} vat={:?} validate={} origin={:?}",
        jobs.format, jobs.dense, jobs.exr, jobs.vat_fps, jobs.validate, jobs.origin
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
    if jobs.format == Format::Gltf && jobs.into.is_none() {
        set.stage(&format!("{stem}.bin"))?;
    }
    let name = format!("{stem}.{ext}");
    let path = set.stage(&name)?;
    let final_path = set.final_path(&name);
    let provenance = bake::provenance(&l, &baked, s);
    let origin = jobs.origin.unwrap_or(if job.inputs.mesh.is_none() { bake::Origin::Base } else { bake::Origin::Keep });
    let options = bake::WriteOptions {
        format: jobs.format,
        interpolation: s.interpolation,
        dense: jobs.dense,
        origin,
        compress: jobs.compress,
    };
    let (gltf_files, head) = match &jobs.into {
        Some(into) => {
            let user = crate::write::into::open(into)?;
            let head = crate::write::into::locate(&user, &job.inputs, &l)?;
            let into_options = crate::write::into::IntoOptions { interpolation: s.interpolation, dense: jobs.dense };
            let bin_name = format!("{stem}.facebake.bin");
            let (json, bin) = crate::write::into::build(&user, &head, &l, &baked, provenance, into_options, &bin_name)?;
            let mut files = vec![path.clone()];
            if user.glb {
                crate::write::atomic::write_file(&path, |w| crate::write::gltf::write_glb(w, &json, &bin))?;
            } else {
                for (name, source) in crate::write::into::resources(&user)? {
                    if name == bin_name {
                        return Err(Error::input(
                            into.display(),
                            format!("a file it uses is called `{name}`, the name of the new buffer; rename it"),
                        ));
                    }
                    let staged = set.stage(&name)?;
                    std::fs::copy(&source, &staged).map_err(|e| Error::io(&source, e))?;
                    files.push(staged);
                }
                let bin_path = set.stage(&bin_name)?;
                crate::write::atomic::write_bytes(&bin_path, &bin)?;
                crate::write::atomic::write_bytes(
                    &path,
                    serde_json::to_string_pretty(&json).expect("JSON").as_bytes(),
                )?;
                files.push(bin_path);
            }
            (files, Some(head))
        }
        None => (bake::write(&path, options, &l.mesh, &baked, provenance)?, None),
    };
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
        let v = match &head {
            Some(head) => validate::into::validate_into(&path, head, &l),
            None => validate::validate_file(&path, &l),
        };
        let mut v = v.map_err(|e| renamed(e, &path, &final_path))?;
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

/// A file's extension, lower case.
fn extension(path: &std::path::Path) -> String {
    path.extension().map_or(String::new(), |e| e.to_string_lossy().to_ascii_lowercase())
}

/// The output file stem of an input: its mesh file's stem, or `facebake_head`.
/// A stem that would make a hidden file or a name with control characters (`..obj`,
/// `.obj`, a newline) is refused.
fn stem(inputs: &Inputs) -> Result<String> {
    let Some(mesh) = &inputs.mesh else { return Ok("facebake_head".to_string()) };
    let stem = mesh.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
    if stem.is_empty() || stem.starts_with('.') || stem.chars().any(char::is_control) {
        return Err(Error::input(
            mesh.display().to_string().escape_debug(),
            format!(
                "output stem `{}`: a stem may not be empty, start with `.` or hold control characters; rename \
                 the file, or bake it through a manifest with `stem = \"...\"`",
                stem.escape_debug()
            ),
        ));
    }
    Ok(stem)
}

/// Refuses a run whose outputs would replace one of its inputs (`bake --mesh
/// out/head.glb -o out`), naming both.
fn refuse_clobbering(jobs: &BakeJobs) -> Result<()> {
    let inputs: Vec<&std::path::Path> = jobs
        .entries
        .iter()
        .flat_map(|e| e.inputs.files().chain(e.settings.timelines.iter().map(|(p, _)| std::path::Path::new(p))))
        .chain(jobs.manifest.as_ref().map(|m| m.path.as_path()))
        .collect();
    let Ok(out) = jobs.out_dir.canonicalize() else { return Ok(()) };
    for input in inputs {
        let (Ok(full), Some(name)) = (input.canonicalize(), input.file_name().and_then(|n| n.to_str())) else {
            continue;
        };
        if full.parent() != Some(out.as_path()) {
            continue;
        }
        let summary = jobs.manifest.as_ref().map(|m| m.shard.summary_name());
        let written = name == "batch.report.json"
            || summary.as_deref() == Some(name)
            || jobs.entries.iter().any(|e| {
                let own = name.strip_prefix(&e.stem).and_then(|rest| rest.strip_prefix('.'));
                own.is_some_and(|ext| {
                    ["glb", "gltf", "bin", "report.json", "targets.exr"].contains(&ext) || ext.ends_with(".vat.exr")
                })
            });
        if written {
            return Err(Error::input(
                "command line",
                format!(
                    "--out-dir {} would replace {}, an input of this run; bake into another folder",
                    jobs.out_dir.display(),
                    input.display()
                ),
            ));
        }
    }
    Ok(())
}
