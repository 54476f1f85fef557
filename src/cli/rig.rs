//! `facebake rig`: the resolved rig as JSON.

use std::path::PathBuf;

use clap::Args;

use crate::error::Result;
use crate::input::Inputs;

#[derive(Args, Debug)]
pub struct RigArgs {
    #[command(flatten)]
    pub inputs: Inputs,
    /// Print JSON (the only format; kept for clarity in scripts).
    #[arg(long)]
    pub json: bool,
    /// Write to a file instead of standard output.
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
}

/// Prints or writes the resolved rig.
pub fn run(a: &RigArgs) -> Result<()> {
    if let Some(p) = &a.output {
        crate::write::atomic::refuse_input("-o", p, a.inputs.files())?;
    }
    let l = a.inputs.load()?;
    let json = serde_json::to_string_pretty(&l.model).expect("model serialises");
    match &a.output {
        Some(p) => crate::write::atomic::write_bytes(p, json.as_bytes()),
        None => {
            crate::say!("{json}");
            Ok(())
        }
    }
}
