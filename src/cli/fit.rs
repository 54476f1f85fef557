//! `facebake fit`: the built-in rig fitted to another head (src/fit/, docs/FIT.md).

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use crate::error::Result;
use crate::fit::autolandmarks;
use crate::fit::landmarks::{LandmarkFile, MIN_POINTS};
use crate::fit::prior::ShapePrior;
use crate::input::facs::Facs;
use crate::input::rig::RigFile;

#[derive(Args, Debug)]
pub struct FitArgs {
    /// The head to rig: OBJ, .glb or .gltf, any scale, position and orientation.
    #[arg(value_name = "HEAD")]
    pub head: PathBuf,
    /// Landmarks on HEAD (TOML, docs/FIT.md): vertex indices or positions of the
    /// named set, and optionally which groups are the eyeballs, teeth and tongue.
    /// Without it, or with fewer than 8 points, the rest are found on the surface.
    #[arg(long, value_name = "LM.toml")]
    pub landmarks: Option<PathBuf>,
    /// Write the landmarks the fit used (those given and those found on the
    /// surface) as a landmark file, to check or correct and give back with --landmarks.
    #[arg(long, value_name = "LM.toml")]
    pub save_landmarks: Option<PathBuf>,
    /// Metres per unit of HEAD, from 1e-6 to 1000 (default 1); sets the report's millimetres.
    #[arg(long, value_name = "M")]
    pub unit: Option<f64>,
    /// With a glTF HEAD: rig only the node (or mesh) of this name; `bake --mesh-node`
    /// then bakes it with the rig.
    #[arg(long, value_name = "NAME")]
    pub mesh_node: Option<String>,
    /// The shape the registration starts from: `human` reshapes the built-in head
    /// within the range of human head shapes (a morphable model of MakeHuman's
    /// identity targets) to fit the landmarks and the surface best; `none` starts
    /// from the built-in head as it is, for heads not human-proportioned (stylised).
    #[arg(long, value_enum, default_value_t = ShapePriorArg::Human, value_name = "PRIOR")]
    pub shape_prior: ShapePriorArg,
    /// The rig to write (default: HEAD with `.rig.toml`); the registration report
    /// goes beside it as `.fit.json`.
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
}

/// `--shape-prior`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ShapePriorArg {
    /// Human head shapes (the built-in prior).
    Human,
    /// None: the built-in head's own shape.
    None,
}

/// Fits, checks that the carried rig resolves on the head, and writes it and the report.
pub fn run(a: &FitArgs) -> Result<()> {
    if let Some(unit) = a.unit {
        crate::input::limits::number("command line", "--unit", unit, crate::input::limits::UNIT_M)?;
    }
    let mesh = crate::input::load_mesh_node(&a.head, a.unit.unwrap_or(1.0), a.mesh_node.as_deref())?;
    let given = a.landmarks.as_ref().map(|p| LandmarkFile::read_some(p)).transpose()?;
    let lm_origin =
        a.landmarks.as_ref().map_or(format!("landmarks found on {}", a.head.display()), |p| p.display().to_string());
    let file = match given {
        Some(file) if file.points.len() >= MIN_POINTS => file,
        given => {
            let (file, finding) = autolandmarks::complete(&mesh, given.as_ref(), &lm_origin)?;
            crate::say!("{}", finding.table());
            file
        }
    };
    let facs = Facs::builtin();
    let prior = match a.shape_prior {
        ShapePriorArg::Human => Some(ShapePrior::builtin()?),
        ShapePriorArg::None => None,
    };
    let fit = crate::fit::fit_with(&mesh, &file, &lm_origin, &facs, None, prior.as_ref())?;
    let out = a.output.clone().unwrap_or_else(|| a.head.with_extension("rig.toml"));
    let origin = out.display().to_string();
    // The rig must load as any rig file does, on the head it was fitted to.
    let rig = RigFile::from_toml(&fit.rig, &origin)?;
    let mut named = mesh.clone();
    rig.name_groups(&mut named, &origin)?;
    crate::input::rig::resolve(&rig, &origin, &named, &facs)?;
    let report_path = out.with_extension("").with_extension("fit.json");
    let json = serde_json::to_string_pretty(&fit.report).expect("report serialises");
    if let Some(path) = &a.save_landmarks {
        crate::write::atomic::write_bytes(path, autolandmarks::to_toml(&file).as_bytes())?;
    }
    crate::write::atomic::write_bytes(&out, fit.rig.as_bytes())?;
    crate::write::atomic::write_bytes(&report_path, json.as_bytes())?;
    crate::say!("{}", fit.report.table());
    crate::say!("{}: fitted rig; report {}", out.display(), report_path.display());
    Ok(())
}
