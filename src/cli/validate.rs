//! `facebake validate`: re-import a baked file and compare it with the model.

use std::path::{Path, PathBuf};

use clap::Args;

use crate::error::{Error, Result};
use crate::input::Inputs;

#[derive(Args, Debug)]
pub struct ValidateArgs {
    /// The baked file (.glb or .gltf).
    pub file: PathBuf,
    /// The mesh it was baked from (OBJ, .glb or .gltf; default: the built-in head).
    #[arg(long, value_name = "FILE")]
    pub mesh: Option<PathBuf>,
    /// Metres per unit of --mesh, from 1e-6 to 1e3 (default: as `bake`).
    #[arg(long, value_name = "M")]
    pub unit: Option<f64>,
    /// The file was baked with --whole-mesh.
    #[arg(long)]
    pub whole_mesh: bool,
    /// The rig it was baked from (default: the rig stored in the file).
    #[arg(long, value_name = "TOML")]
    pub rig: Option<PathBuf>,
    /// FACS tables (default: built-in).
    #[arg(long, value_name = "TOML")]
    pub facs: Option<PathBuf>,
    /// Where to write the report as JSON (default: FILE with .validation.json).
    #[arg(long, value_name = "JSON")]
    pub json: Option<PathBuf>,
    /// Also compare vertex positions computed by another reader (three.js,
    /// pygltflib: see tools/) with direct evaluation.
    #[arg(long, value_name = "JSON")]
    pub external: Vec<PathBuf>,
    /// Compare with another file instead (e.g. ours re-saved by Blender): target by
    /// target and clip by clip.
    #[arg(long, value_name = "FILE")]
    pub reference: Option<PathBuf>,
}

/// Validates and reports.
pub fn run(a: &ValidateArgs) -> Result<()> {
    use crate::validate;
    if let Some(other) = &a.reference {
        let report = validate::reference::compare(&a.file, other)?;
        crate::say!("{}", report.table().trim_end());
        write_json(&a.json.clone().unwrap_or_else(|| a.file.with_extension("reference.json")), &report)?;
        return finish(report.passed, &report.summary());
    }
    let imported = validate::read::read(&a.file)?;
    let rig = match &a.rig {
        Some(_) => None,
        None => Some(validate::read::stored_rig(&imported, &a.file)?),
    };
    let inputs = Inputs {
        mesh: a.mesh.clone(),
        unit: a.unit,
        whole_mesh: a.whole_mesh,
        rig: a.rig.clone(),
        facs: a.facs.clone(),
    };
    let l = inputs.load_with_rig_text(rig)?;
    let mut report = validate::validate_imported(&imported, &a.file, &l)?;
    for ext in &a.external {
        report.clips.push(validate::external::compare(ext, &l)?);
    }
    report.passed = report.targets.iter().chain(&report.clips).all(|r| r.passed);
    crate::say!("{}", report.table().trim_end());
    write_json(&a.json.clone().unwrap_or_else(|| a.file.with_extension("validation.json")), &report)?;
    finish(report.passed, &report.summary())
}

fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<()> {
    crate::write::atomic::write_bytes(path, serde_json::to_string_pretty(value).expect("JSON").as_bytes())?;
    crate::say!("report: {}", path.display());
    Ok(())
}

fn finish(passed: bool, summary: &str) -> Result<()> {
    if passed {
        crate::say!("PASSED: {summary}");
        Ok(())
    } else {
        Err(Error::ValidationFailed(summary.to_string()))
    }
}
