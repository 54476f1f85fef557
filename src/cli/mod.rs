//! The `facebake` command line: parses flags into checked inputs, then runs a stage.

pub mod bake;
pub mod blender_addon;
pub mod decide;
pub mod eval;
pub mod fit;
pub mod inspect;
pub mod list;
pub mod manifest;
pub mod merge_reports;
pub mod pick;
pub mod pose;
pub mod render;
pub mod rig;
pub mod selection;
pub mod solve;
pub mod validate;
pub mod vdm;
pub mod view;

use clap::{Parser, Subcommand};

use crate::error::Result;

/// Bake facial muscle simulation into glTF 2.0 blendshapes and animations.
///
/// With no arguments, `facebake bake` bakes the built-in MakeHuman head into out/.
#[derive(Parser, Debug)]
#[command(
    name = "facebake",
    version,
    about,
    long_about = None,
    after_help = "Examples:\n  facebake bake                                  bake the built-in head into out/facebake_head.glb\n  facebake render                                out/render/expressions.png\n  facebake eval --emotion determination          out/determination.obj\n  facebake validate out/facebake_head.glb        re-import and compare with the model\n  facebake inspect --gates none                  quality report of every shape\n\nDocs: README.md, docs/MODEL.md (the model), docs/RIG.md (rig files), docs/TIMELINE.md."
)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// List muscles, Action Units, expressions, emotions and time patterns.
    List(list::ListArgs),
    /// Pose the head and write an OBJ (metres).
    Eval(eval::EvalArgs),
    /// Print the resolved rig: every muscle with explicit points and vertices.
    Rig(rig::RigArgs),
    /// Fit the built-in rig to another head from landmarks; writes a rig file and a registration report.
    Fit(fit::FitArgs),
    /// Shaded PNG previews: a pose (front and three-quarter) or the six expressions.
    Render(render::RenderArgs),
    /// Bake morph targets and animations to glTF 2.0 (default: the built-in head into out/).
    Bake(bake::BakeArgs),
    /// Re-import a baked .glb/.gltf and compare it with direct evaluation of the model.
    Validate(validate::ValidateArgs),
    /// Vector displacement maps of chosen targets: OpenEXR in UV space, JSON sidecars.
    Vdm(vdm::VdmArgs),
    /// Serve the viewer page and a baked .glb on 127.0.0.1 and print the URL.
    View(view::ViewArgs),
    /// Quality report of every shape (inversions, creases, eyes, mouth, sculpt comparison) with gates.
    Inspect(inspect::InspectArgs),
    /// Decide Tables 3 and 4 from the paper's two experiments' results, as a FACS file.
    Decide(decide::DecideArgs),
    /// The muscle rates and jaw angle that best match a target shape.
    Solve(solve::SolveArgs),
    /// Merge the shard summaries of a `bake --manifest --shard K/N` run into one run summary.
    MergeReports(merge_reports::MergeReportsArgs),
    /// Write the Blender add-on as a zip to install in Blender (docs/BLENDER.md).
    BlenderAddon(blender_addon::BlenderAddonArgs),
}

/// Runs the command line.
pub fn run(cli: Cli) -> Result<()> {
    // An output file on standard output: messages go to standard error.
    let to_stdout = match &cli.command {
        Command::Eval(a) => a.output.as_deref(),
        Command::Rig(a) => a.output.as_deref(),
        Command::Validate(a) => a.json.as_deref(),
        Command::Inspect(a) => a.json.as_deref(),
        Command::MergeReports(a) => a.out.as_deref(),
        _ => None,
    };
    if to_stdout.is_some_and(crate::write::atomic::is_stdout) {
        crate::write::atomic::take_stdout();
    }
    match cli.command {
        Command::List(a) => list::run(&a),
        Command::Eval(a) => eval::run(&a),
        Command::Rig(a) => rig::run(&a),
        Command::Fit(a) => fit::run(&a),
        Command::Render(a) => render::run(&a),
        Command::Bake(a) => bake::run(&a.to_job_args()?),
        Command::Validate(a) => validate::run(&a),
        Command::Vdm(a) => vdm::run(&a),
        Command::View(a) => view::run(&a),
        Command::Inspect(a) => inspect::run(&a),
        Command::Decide(a) => decide::run(&a),
        Command::Solve(a) => solve::run(&a),
        Command::MergeReports(a) => merge_reports::run(&a),
        Command::BlenderAddon(a) => blender_addon::run(&a),
    }
}
