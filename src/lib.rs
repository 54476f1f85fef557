//! # facebake
//!
//! Bakes the facial expression synthesis system of Shimoda, Yang, Ishii and
//! Yoshikawa (Kyoto University) — Waters linear muscles, elliptical sphincters and a
//! jaw rotation driven by FACS data — into glTF 2.0 morph targets and animations.
//!
//! The pipeline runs one way, one module per stage:
//!
//! ```text
//!  mesh (OBJ) ─┐
//!              ├─ rig::resolve ─► model::FaceModel ─► pose / timing ─► targets, clips
//!  rig (TOML) ─┘       ▲                 │                                 │
//!  facs (TOML) ────────┘          displacements          writers: obj, gltf, render (PNG)
//!                                                                          │
//!                                                               validate (re-import)
//! ```
//!
//! * [`input`] loads and checks everything a command needs, once.
//! * [`mesh`] loads the face mesh (the built-in MakeHuman hm08 head or a user OBJ).
//! * [`facs`] holds the paper's Tables 1–4.
//! * [`rig`] parses a rig file and resolves it on a mesh into a [`model::FaceModel`].
//! * [`model`] evaluates eqs. (1)–(5) for a [`model::Pose`].
//! * [`pose`] turns expressions, emotions, AUs and muscle rates into poses.
//! * [`targets`], [`clips`], [`timeline`] and [`keys`] make morph targets and
//!   animation keys; [`gltf_writer`], [`obj`], [`exr_writer`] and [`render`] write
//!   them; [`validate`] re-imports and compares.
//!
//! ```
//! use facebake::{facs::Facs, mesh::Mesh, pose, rig};
//! let mesh = Mesh::builtin_head();
//! let facs = Facs::builtin();
//! let model = rig::resolve(&rig::RigFile::builtin(), "built-in rig", &mesh, &facs).unwrap();
//! let smile = pose::PoseBuilder::new(&model, &facs).expression("happiness", 1.0).unwrap().build();
//! let moved = model.displacements(&smile);
//! assert!(moved.iter().any(|d| d.length() > 0.05)); // mouth corners move ~1 cm
//! ```

pub mod atomic;
pub mod bake;
pub mod bake_cli;
pub mod cli;
pub mod clips;
/// `println!` that ignores a closed standard output (for example
/// `facebake validate FILE | head`) instead of panicking; the command still runs
/// to the end and exits with its own code.
#[macro_export]
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

pub mod error;
pub mod exr_writer;
pub mod facs;
pub mod gltf_writer;
pub mod input;
pub mod keys;
pub mod mesh;
pub mod model;
pub mod obj;
pub mod palette;
pub mod pose;
pub mod render;
pub mod rig;
pub mod targets;
pub mod timeline;
pub mod timing;
pub mod validate;
