//! # facebake
//!
//! Bakes the facial expression synthesis system of Shimoda, Yang, Ishii and
//! Yoshikawa (Kyoto University) — Waters linear muscles, elliptical sphincters and a
//! jaw rotation driven by FACS data — into glTF 2.0 morph targets and animations.
//!
//! The pipeline runs one way, one folder per stage:
//!
//! ```text
//!  input ──────────────► model ─────────────► bake ──────────► write ──► validate
//!  mesh, rig, FACS,      FaceModel: eqs.      targets, clips,   glTF,      re-import,
//!  timelines (checked)   (1)-(5), poses,      animation keys    EXR, OBJ   compare
//!                        timing patterns
//!                              ├──────► inspect (quality report, beside the pipeline)
//!                              └──────► render (PNG previews, beside the pipeline)
//! ```
//!
//! * [`input`] loads and checks everything a command needs, once: the face mesh,
//!   the paper's Tables 1–4 ([`input::facs`]), rig files ([`input::rig`], resolved
//!   into a [`model::FaceModel`]) and timelines.
//! * [`model`] evaluates eqs. (1)–(5) for a [`model::Pose`]; [`model::pose`] turns
//!   expressions, emotions, AUs and muscle rates into poses; [`model::timing`] holds
//!   the time-variation patterns I–V.
//! * [`bake`] makes morph targets, clips and animation keys.
//! * [`write`](mod@write) writes glTF, EXR and OBJ files (atomically).
//! * [`validate`] re-imports a written file and compares it with the model.
//! * [`inspect`] measures every shape a rig gives (inversions, creases, lids, lips,
//!   MakeHuman's sculpted units) against quality gates.
//! * [`render`] draws shaded previews; [`cli`] has one file per command.
//! * [`fit`] registers the built-in head onto another head from landmarks and
//!   carries the rig across (`facebake fit`), beside the pipeline before input.
//!
//! ```
//! use facebake::input::{facs::Facs, mesh::Mesh, rig};
//! use facebake::model::pose;
//! let mesh = Mesh::builtin_head();
//! let facs = Facs::builtin();
//! let model = rig::resolve(&rig::RigFile::builtin(), "built-in rig", &mesh, &facs).unwrap();
//! let smile = pose::PoseBuilder::new(&model, &facs).expression("happiness", 1.0).unwrap().build();
//! let moved = model.displacements(&smile);
//! assert!(moved.iter().any(|d| d.length() > 0.05)); // mouth corners move ~1 cm
//! ```

/// `println!` that ignores a closed standard output (for example
/// `facebake validate FILE | head`) instead of panicking; the command still runs
/// to the end and exits with its own code. Once an output file goes to standard
/// output (`-o -`), messages go to standard error.
#[macro_export]
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        if $crate::write::atomic::stdout_taken() {
            let _ = writeln!(std::io::stderr(), $($arg)*);
        } else {
            let _ = writeln!(std::io::stdout(), $($arg)*);
        }
    }};
}

pub mod bake;
pub mod cli;
pub mod decide;
pub mod error;
pub mod fit;
pub mod input;
pub mod inspect;
pub mod model;
pub mod progress;
pub mod render;
pub mod validate;
pub mod write;
