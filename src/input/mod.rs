//! Stage 1: the inputs of every command — mesh, rig and FACS tables — loaded and
//! resolved once into a checked [`Loaded`] (rig file → [`FaceModel`]).

pub mod facs;
pub mod limits;
pub mod mesh;
pub mod rig;
pub mod timeline;

use std::path::{Path, PathBuf};

use clap::Args;

use crate::error::Result;
use crate::model::FaceModel;
use facs::Facs;
use mesh::Mesh;
use rig::RigFile;

/// Where the mesh, rig and tables come from.
#[derive(Args, Debug, Clone, Default)]
pub struct Inputs {
    /// A face mesh (OBJ); default: the built-in MakeHuman hm08 head.
    #[arg(long, value_name = "OBJ")]
    pub mesh: Option<PathBuf>,
    /// Metres per unit of --mesh, from 1e-6 to 1000 (0.1 for MakeHuman's decimetres).
    #[arg(long, value_name = "M", default_value_t = 1.0)]
    pub unit: f64,
    /// A rig file (TOML, docs/RIG.md); default: the built-in hm08 rig.
    #[arg(long, value_name = "TOML")]
    pub rig: Option<PathBuf>,
    /// FACS tables (TOML, like assets/facs.toml); default: the built-in tables.
    #[arg(long, value_name = "TOML")]
    pub facs: Option<PathBuf>,
}

/// The loaded, checked inputs.
pub struct Loaded {
    /// The mesh.
    pub mesh: Mesh,
    /// The tables.
    pub facs: Facs,
    /// The rig text, for digests.
    pub rig_text: String,
    /// The FACS tables' text, for digests.
    pub facs_text: String,
    /// The resolved model.
    pub model: FaceModel,
}

/// Reads a rig, FACS or timeline file (a regular file of at most
/// [`limits::MAX_TEXT_BYTES`]); errors name it.
pub fn read_text(path: &Path) -> Result<String> {
    limits::read_text(path, limits::MAX_TEXT_BYTES)
}

impl Inputs {
    /// Loads and resolves everything once.
    pub fn load(&self) -> Result<Loaded> {
        self.load_with_rig_text(None)
    }

    /// Like [`Inputs::load`], with the rig given as `(origin, text)` instead of a file.
    pub fn load_with_rig_text(&self, rig: Option<(String, String)>) -> Result<Loaded> {
        let facs_text = match &self.facs {
            Some(p) => read_text(p)?,
            None => crate::input::facs::BUILTIN_TOML.to_string(),
        };
        let facs_origin = self.facs.as_ref().map_or("assets/facs.toml".to_string(), |p| p.display().to_string());
        let facs = Facs::from_toml(&facs_text, &facs_origin)?;
        limits::number("command line", "--unit", self.unit, limits::UNIT_M)?;
        let mesh = match &self.mesh {
            Some(p) => Mesh::from_obj_file(p, self.unit)?,
            None => Mesh::builtin_head(),
        };
        let (rig_text, origin) = match (&self.rig, rig) {
            (Some(p), _) => (read_text(p)?, p.display().to_string()),
            (None, Some((origin, text))) => (text, origin),
            (None, None) => (rig::BUILTIN_TOML.to_string(), "built-in rig".to_string()),
        };
        let file = RigFile::from_toml(&rig_text, &origin)?;
        let model = rig::resolve(&file, &origin, &mesh, &facs)?;
        Ok(Loaded { mesh, facs, rig_text, facs_text, model })
    }
}
