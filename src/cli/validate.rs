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
    /// The node (or mesh) of a glTF --mesh it was baked from (`--mesh-node`).
    #[arg(long, value_name = "NAME")]
    pub mesh_node: Option<String>,
    /// Metres per unit of --mesh, from 1e-6 to 1000 (default: as `bake`).
    #[arg(long, value_name = "M")]
    pub unit: Option<f64>,
    /// The file was baked with --whole-mesh.
    #[arg(long)]
    pub whole_mesh: bool,
    /// The rig it was baked from (default: the rig stored in the file). Needed for
    /// files whose extras were dropped (Blender re-saves): they are then compared
    /// with a default bake of --rig/--facs, matched by target and clip name.
    #[arg(long, value_name = "TOML")]
    pub rig: Option<PathBuf>,
    /// FACS tables (default: built-in).
    #[arg(long, value_name = "TOML")]
    pub facs: Option<PathBuf>,
    /// The Catmull–Clark levels the file was baked with (`bake --subdivide`), 0 to 4.
    #[arg(long, value_name = "N", default_value_t = 0,
          value_parser = clap::value_parser!(u8).range(0..=crate::input::subdivide::MAX_LEVELS as i64))]
    pub subdivide: u8,
    /// Where to write the report as JSON (default: FILE with .validation.json beside
    /// FILE, or in the current folder when FILE's folder cannot be written). Never
    /// the input file itself.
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
    let inputs_given = [Some(&a.file), a.reference.as_ref(), a.rig.as_ref(), a.facs.as_ref(), a.mesh.as_ref()];
    let json_path = |ext: &str| -> Result<(PathBuf, bool)> {
        match &a.json {
            Some(p) => {
                let inputs = inputs_given.into_iter().flatten().chain(&a.external).map(|p| p.as_path());
                crate::write::atomic::refuse_input("--json", p, inputs)?;
                Ok((p.clone(), true))
            }
            None => Ok((a.file.with_extension(ext), false)),
        }
    };
    if let Some(other) = &a.reference {
        let json = json_path("reference.json")?;
        let report = validate::reference::compare(&a.file, other)?;
        crate::say!("{}", report.table().trim_end());
        write_json(json, &report)?;
        return finish(report.passed, &report.summary());
    }
    let json = json_path("validation.json")?;
    let written = crate::write::into::open(&a.file)?;
    if written.json["asset"]["extras"]["facebake"]["into"].is_object() {
        return validate_into(a, &written, json);
    }
    drop(written);
    let mut imported = validate::read::read(&a.file)?;
    let stripped = imported.provenance.is_none();
    let rig = match (&a.rig, stripped) {
        (Some(_), _) => None,
        (None, false) => Some(validate::read::stored_rig(&imported, &a.file)?),
        (None, true) => {
            return Err(Error::input(
                a.file.display(),
                "asset.extras.facebake is missing: not a facebake file, or its extras were dropped (a Blender \
                 re-save drops them); give the rig and tables it was baked with: --rig FILE [--facs FILE]",
            ))
        }
    };
    let inputs = inputs_of(a, a.mesh.clone(), false);
    let l = inputs.load_with_rig_text(rig)?;
    let origin = a.file.display().to_string();
    if stripped {
        let notes = validate::stripped::restore(&mut imported, &l, &origin)?;
        imported.notes.extend(notes);
    }
    for note in &imported.notes {
        crate::say!("note: {note}");
    }
    let mut report = validate::validate_imported(&imported, &a.file, &l)?;
    for ext in &a.external {
        report.clips.extend(validate::external::compare(ext, &l)?);
    }
    report.passed = report.targets.iter().chain(&report.clips).all(|r| r.passed);
    crate::say!("{}", report.table().trim_end());
    write_json(json, &report)?;
    finish(report.passed, &report.summary())
}

/// The inputs the file is compared against: `mesh`, and the rest from the flags
/// (`keep_interior` for a file baked `--into`, made on the user's own parts).
fn inputs_of(a: &ValidateArgs, mesh: Option<PathBuf>, keep_interior: bool) -> Inputs {
    Inputs {
        mesh,
        mesh_node: a.mesh_node.clone(),
        unit: a.unit,
        whole_mesh: a.whole_mesh,
        rig: a.rig.clone(),
        facs: a.facs.clone(),
        subdivide: a.subdivide,
        keep_interior,
    }
}

/// A file baked `--into` the user's file given as --mesh: compared in that file's
/// space, with the rig stored in it (or --rig).
fn validate_into(a: &ValidateArgs, written: &crate::write::into::UserFile, json: (PathBuf, bool)) -> Result<()> {
    let Some(user) = &a.mesh else {
        return Err(Error::input(
            a.file.display(),
            "was baked --into a user's file: give that file with --mesh (and --mesh-node if it was baked with one)",
        ));
    };
    let provenance = &written.json["asset"]["extras"]["facebake"];
    let rig = match (&a.rig, provenance["rig"]["text"].as_str()) {
        (Some(_), _) => None,
        (None, Some(text)) => Some((format!("{} (stored rig)", a.file.display()), text.to_string())),
        (None, None) => {
            return Err(Error::input(
                a.file.display(),
                "asset.extras.facebake.rig.text is missing: give the rig with --rig",
            ))
        }
    };
    let inputs = inputs_of(a, Some(user.clone()), true);
    let l = inputs.load_with_rig_text(rig)?;
    let head = crate::write::into::locate(&crate::write::into::open(user)?, &inputs, &l)?;
    let report = crate::validate::into::validate_into(&a.file, &head, &l)?;
    crate::say!("{}", report.table().trim_end());
    write_json(json, &report)?;
    finish(report.passed, &report.summary())
}

/// Writes the JSON report to `path`; a default path whose folder cannot be written
/// falls back to the current folder, and failing that the report stays on
/// standard output only (the verdict and exit code do not depend on it).
fn write_json((path, explicit): (PathBuf, bool), value: &impl serde::Serialize) -> Result<()> {
    let text = serde_json::to_string_pretty(value).expect("JSON");
    let write = |p: &Path| crate::write::atomic::write_bytes(p, text.as_bytes());
    match write(&path) {
        Ok(()) => crate::say!("report: {}", path.display()),
        Err(e) if explicit => return Err(e),
        Err(e) => {
            let here = PathBuf::from(path.file_name().expect("a file name"));
            match write(&here) {
                Ok(()) => crate::say!("report: {} (could not write beside the input: {e})", here.display()),
                Err(_) => crate::say!("report not written ({e}); give --json PATH to keep it"),
            }
        }
    }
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
