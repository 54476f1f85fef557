//! Stage 1: the inputs of every command — mesh, rig and FACS tables — loaded and
//! resolved once into a checked [`Loaded`] (rig file → [`FaceModel`]).

pub mod face_sets;
pub mod facs;
pub mod gltf_file;
pub mod gltf_mesh;
pub mod hm08;
pub mod limits;
pub mod mesh;
pub mod mouth_interior;
pub mod rig;
pub mod subdivide;
pub mod timeline;

use std::path::{Path, PathBuf};

use clap::Args;

use crate::error::Result;
use crate::model::FaceModel;
use facs::Facs;
use mesh::Mesh;
use rig::RigFile;

/// Parses a facebake TOML file whose `format` field (read by `format`) must be
/// `expected`; `origin` names the file in errors.
pub fn parse_toml<T: serde::de::DeserializeOwned>(
    text: &str,
    origin: &str,
    expected: &str,
    format: impl Fn(&T) -> &str,
) -> Result<T> {
    let file: T = toml::from_str(text).map_err(|e| crate::error::Error::input(origin, e.to_string()))?;
    if format(&file) != expected {
        return Err(crate::error::Error::input(origin, format!("format `{}`, expected `{expected}`", format(&file))));
    }
    Ok(file)
}
/// Where the mesh, rig and tables come from.
#[derive(Args, Debug, Clone, Default)]
pub struct Inputs {
    /// A face mesh (OBJ, .glb or .gltf); default: the built-in MakeHuman hm08 head.
    /// With an hm08 rig (the built-in one) a MakeHuman character is recognised by its
    /// topology: the whole base mesh, a body without helpers, or a head cut.
    #[arg(long, value_name = "FILE")]
    pub mesh: Option<PathBuf>,
    /// With a .glb/.gltf/.vrm --mesh: read only the node (or mesh) of this name, to
    /// choose the head among several meshes; default: every mesh of the scene.
    #[arg(long, value_name = "NAME")]
    pub mesh_node: Option<String>,
    /// Metres per unit of --mesh, from 1e-6 to 1000 (default: detected from the
    /// head's size for an hm08 character, else 1).
    #[arg(long, value_name = "M")]
    pub unit: Option<f64>,
    /// Keep the whole character (every vertex; targets move the head only) instead
    /// of the head region.
    #[arg(long)]
    pub whole_mesh: bool,
    /// A rig file (TOML, docs/RIG.md), or a built-in rig: `default` (the hm08 rig with
    /// the extensions of docs/MODEL.md §2b) or `seed` (the paper's literal reading);
    /// default: `default`. A file called `seed` is `./seed`.
    #[arg(long, value_name = "TOML|seed|default")]
    pub rig: Option<PathBuf>,
    /// FACS tables (TOML, like assets/facs.toml); default: the built-in tables.
    #[arg(long, value_name = "TOML")]
    pub facs: Option<PathBuf>,
    /// Catmull–Clark levels applied to the mesh before the rig, from 0 to 4 (each
    /// about 4× the vertices: the built-in head's 4,832 become ~19 k, 76 k, 305 k,
    /// 1.2 M); hm08 ids, mirror table, joints and weight maps are carried, so the
    /// built-in rigs apply unchanged. Default 0.
    #[arg(long, value_name = "N", default_value_t = 0,
          value_parser = clap::value_parser!(u8).range(0..=subdivide::MAX_LEVELS as i64))]
    pub subdivide: u8,
    /// Keep the mesh's teeth and tongue where they are, without the rig's
    /// `[mouth_interior]` placement (`bake --into` does so: it writes the user's file
    /// back as it is, so its shapes are made on its own parts).
    #[arg(long)]
    pub keep_interior: bool,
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
    /// How an hm08 character was recognised in --mesh, when it was.
    pub recognition: Option<hm08::Recognition>,
    /// Whether the rig's `[mouth_interior]` placed the teeth and tongue (false: they
    /// are the mesh's own, as a fitted rig or `--keep-interior` leaves them).
    pub interior_placed: bool,
}

/// Reads a rig, FACS or timeline file (a regular file of at most
/// [`limits::MAX_TEXT_BYTES`]); errors name it.
pub fn read_text(path: &Path) -> Result<String> {
    limits::read_text(path, limits::MAX_TEXT_BYTES)
}

/// Loads an OBJ, .glb, .vrm or .gltf file by its extension; `unit_m` is metres per unit.
pub fn load_mesh(path: &Path, unit_m: f64) -> Result<Mesh> {
    load_mesh_node(path, unit_m, None)
}

/// Whether `path` names a glTF file (.glb, .gltf, .vrm) by its extension.
pub fn is_gltf(path: &Path) -> bool {
    let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
    matches!(ext.as_deref(), Some("glb" | "gltf" | "vrm"))
}

/// [`load_mesh`] of only the glTF node (or mesh) `node` names, when given.
pub fn load_mesh_node(path: &Path, unit_m: f64, node: Option<&str>) -> Result<Mesh> {
    match (is_gltf(path), node) {
        (true, _) => Ok(gltf_mesh::read(path, unit_m, node)?.0),
        (false, None) => Mesh::from_obj_file(path, unit_m),
        (false, Some(_)) => Err(crate::error::Error::input(
            path.display(),
            "--mesh-node names a node of a glTF file; this mesh is an OBJ (give its objects as separate files)",
        )),
    }
}

impl Inputs {
    /// The files named (mesh, rig, tables), for the check that no output replaces
    /// one of them.
    pub fn files(&self) -> impl Iterator<Item = &Path> {
        [&self.mesh, &self.rig, &self.facs].into_iter().flatten().map(|p| p.as_path())
    }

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
        if let Some(unit) = self.unit {
            limits::number("command line", "--unit", unit, limits::UNIT_M)?;
        }
        let (rig_text, origin) = match (&self.rig, rig) {
            (Some(p), _) => match p.to_str().and_then(rig::builtin_named) {
                Some((origin, text)) => (text.to_string(), format!("built-in rig ({origin})")),
                None => (read_text(p)?, p.display().to_string()),
            },
            (None, Some((origin, text))) => (text, origin),
            (None, None) => (rig::BUILTIN_TOML.to_string(), "built-in rig".to_string()),
        };
        let file = RigFile::from_toml(&rig_text, &origin)?;
        let (mesh, recognition) = match &self.mesh {
            None if self.mesh_node.is_some() => {
                return Err(crate::error::Error::input(
                    "command line",
                    "--mesh-node chooses a node of --mesh: give the glTF file with --mesh",
                ))
            }
            None => (Mesh::builtin_head(), None),
            Some(p) => {
                let mut raw = load_mesh_node(p, self.unit.unwrap_or(1.0), self.mesh_node.as_deref())?;
                file.name_groups(&mut raw, &origin)?;
                if file.vertex_ids == rig::VertexIds::Hm08 {
                    let (mesh, r) = hm08::recognise(&raw, self.unit, self.whole_mesh)?;
                    eprintln!("{}", r.summary(&raw.origin));
                    (mesh, Some(r))
                } else {
                    (raw, None)
                }
            }
        };
        let mut mesh = mesh;
        let interior_placed = !self.keep_interior && file.mouth_interior.is_some();
        if interior_placed {
            mouth_interior::place(&file, &origin, &mut mesh, &facs)?;
        }
        // Each level has four times the faces of the one before; resolving the rig
        // on the result takes about four times its last level (--subdivide 4: 3 s
        // of levels, then 10 s of rig).
        let cost = |level: u8| 4u64.pow(u32::from(level));
        let rig_cost = 4 * cost(self.subdivide);
        let total = (1..=self.subdivide).map(cost).sum::<u64>() + rig_cost;
        let bar = crate::progress::Bar::new("--subdivide", if self.subdivide > 0 { total } else { 0 });
        for level in 1..=self.subdivide {
            bar.next(&format!("level {level} of {}", self.subdivide));
            mesh = subdivide::subdivide(&mesh, 1)?;
            bar.inc_by(cost(level) - 1);
        }
        if self.subdivide > 0 {
            bar.next(&format!("resolving the rig on {} vertices", mesh.positions.len()));
        }
        let model = rig::resolve(&file, &origin, &mesh, &facs)?;
        bar.inc_by(rig_cost - 1);
        drop(bar);
        Ok(Loaded { mesh, facs, rig_text, facs_text, model, recognition, interior_placed })
    }
}
