//! `facebake bake`: several inputs in parallel, with progress, a summary line and a
//! JSON report beside each output.

use std::io::IsTerminal;
use std::path::PathBuf;

use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde_json::{json, Value};

use crate::bake::{self, Format, Settings, Timer};
use crate::error::{Error, Result};
use crate::input::Inputs;
use crate::targets::TargetSet;
use crate::validate;

/// The jobs of one `bake` command.
pub struct BakeJobs {
    /// One entry per input mesh.
    pub inputs: Vec<Inputs>,
    /// Shared settings.
    pub settings: Settings,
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

    fn done(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// Runs all jobs; the first failure is returned after every job has finished.
pub fn run(jobs: &BakeJobs) -> Result<()> {
    let mut stems: Vec<String> = jobs.inputs.iter().map(stem).collect();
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
    let results: Vec<Result<String>> = jobs.inputs.par_iter().map(|inputs| run_one(jobs, inputs, &progress)).collect();
    let several = jobs.inputs.len() > 1;
    let mut first_error = None;
    for r in results {
        match r {
            Ok(summary) => crate::say!("{summary}"),
            Err(e) => {
                if several {
                    eprintln!("facebake: error: {e}");
                }
                first_error.get_or_insert(e);
            }
        }
    }
    match first_error {
        None => Ok(()),
        Some(e) if jobs.inputs.len() == 1 => Err(e),
        Some(e) => Err(Error::input("bake", format!("some inputs failed (first: {})", e.message()))),
    }
}

fn run_one(jobs: &BakeJobs, inputs: &Inputs, progress: &Progress) -> Result<String> {
    let timer = Timer::start();
    let stem = stem(inputs);
    let ext = match jobs.format {
        Format::Glb => "glb",
        Format::Gltf => "gltf",
    };
    let path = jobs.out_dir.join(format!("{stem}.{ext}"));
    let step = progress.job(&stem, 4 + jobs.validate as u64);
    step.next("loading mesh and rig");
    let l = inputs.load()?;
    step.next("evaluating targets and clips");
    let s = &jobs.settings;
    let baked = bake::bake(&l.model, &l.facs, &l.mesh, s)?;
    let bake_s = timer.seconds();
    step.next("writing glTF");
    let provenance = bake::provenance(&l, &baked, s);
    let options = bake::WriteOptions { format: jobs.format, interpolation: s.interpolation, dense: jobs.dense };
    let mut written = bake::write(&path, options, &l.mesh, &baked, provenance)?;
    let bytes: u64 = written.iter().map(|p| std::fs::metadata(p).map(|m| m.len()).unwrap_or(0)).sum();
    if jobs.exr {
        let exr = jobs.out_dir.join(format!("{stem}.targets.exr"));
        crate::exr_writer::write_rows(
            &exr,
            &crate::exr_writer::targets_rows(&l.mesh, &baked.targets),
            "facebake targets",
        )?;
        written.push(exr);
    }
    if let Some(fps) = jobs.vat_fps {
        for (clip, _) in &baked.clips {
            let vat = jobs.out_dir.join(format!("{stem}.{}.vat.exr", clip.name));
            crate::exr_writer::write_rows(
                &vat,
                &crate::exr_writer::clip_rows(&l.model, &l.mesh, clip, fps),
                &clip.name,
            )?;
            written.push(vat);
        }
    }
    let mut report = json!({
        "output": written.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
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
    });
    let mut verdict = String::new();
    if jobs.validate {
        step.next("re-importing and validating");
        let v = validate::validate_file(&path, &l)?;
        verdict = format!(", validation {}", if v.passed { "passed" } else { "FAILED" });
        report["validation"] = serde_json::to_value(&v).expect("report serialises");
        report["seconds"]["validate"] = json!(timer.seconds() - bake_s);
        if !v.passed {
            write_report(&path, &report)?;
            step.done();
            return Err(Error::ValidationFailed(format!("{}: {}", path.display(), v.summary())));
        }
    }
    report["seconds"]["total"] = json!(timer.seconds());
    write_report(&path, &report)?;
    step.done();
    Ok(format!(
        "{}: {} targets, {} clips, {:.2} MB, {:.1} s{verdict}; report {}",
        path.display(),
        baked.targets.len(),
        baked.clips.len(),
        bytes as f64 / 1e6,
        timer.seconds(),
        report_path(&path).display()
    ))
}

/// The output file stem of an input: its OBJ's stem, or `facebake_head`.
fn stem(inputs: &Inputs) -> String {
    inputs
        .mesh
        .as_ref()
        .and_then(|m| m.file_stem())
        .map_or("facebake_head".to_string(), |s| s.to_string_lossy().to_string())
}

fn report_path(path: &std::path::Path) -> PathBuf {
    path.with_extension("report.json")
}

fn write_report(path: &std::path::Path, report: &Value) -> Result<()> {
    crate::atomic::write_bytes(&report_path(path), serde_json::to_string_pretty(report).expect("JSON").as_bytes())
}
