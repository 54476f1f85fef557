//! `facebake eval`: one pose written as OBJ.

use std::path::PathBuf;

use clap::Args;

use super::pose::PoseArgs;
use crate::error::Result;
use crate::input::Inputs;

#[derive(Args, Debug)]
pub struct EvalArgs {
    #[command(flatten)]
    pub inputs: Inputs,
    #[command(flatten)]
    pub pose: PoseArgs,
    /// Output OBJ; default: `out/<pose>.obj`.
    #[arg(short, long, value_name = "OBJ")]
    pub output: Option<PathBuf>,
}

/// Evaluates and writes the pose.
pub fn run(a: &EvalArgs) -> Result<()> {
    let path = a.output.clone().unwrap_or_else(|| PathBuf::from("out").join(format!("{}.obj", a.pose.label())));
    crate::write::atomic::refuse_input("-o", &path, a.inputs.files())?;
    let l = a.inputs.load()?;
    let pose = a.pose.pose(&l.model, &l.facs)?;
    let positions = l.model.positions(&pose);
    let max = l.model.displacements(&pose).iter().map(|d| d.length()).fold(0.0, f64::max);
    crate::write::obj::write(&path, &l.mesh, &positions, &format!("facebake eval: {}", a.pose.label()))?;
    crate::say!(
        "wrote {} ({} vertices, largest displacement {:.2} mm)",
        path.display(),
        positions.len(),
        max * l.mesh.unit_m * 1000.0
    );
    Ok(())
}
