//! `facebake vdm`: vector displacement maps of chosen targets (OpenEXR in UV space,
//! a JSON sidecar each); see [`crate::write::vdm`].

use std::path::PathBuf;

use clap::Args;
use serde_json::json;

use crate::bake::targets::TargetSet;
use crate::error::{Error, Result};
use crate::input::Inputs;
use crate::write::vdm::{self, Precision, Space, MAX_RESOLUTION};

#[derive(Args, Debug)]
#[command(
    after_help = "Examples:\n  facebake vdm                                   the six EXPR_ targets, 1024 x 1024, float32\n  facebake vdm --target AU12_lip_corner_puller_L --resolution 2048 --precision half\n  facebake vdm --target M_zygomaticus_major_L --space tangent -o out/vdm"
)]
pub struct VdmArgs {
    #[command(flatten)]
    pub inputs: Inputs,
    /// Targets, as `bake` names them (M_…, JAW_iofn, AU…, EXPR_…; repeatable);
    /// default: the six basic expressions.
    #[arg(long = "target", value_name = "NAME")]
    pub targets: Vec<String>,
    /// Map side in texels, 16-8192.
    #[arg(long, value_name = "PX", default_value_t = 1024, value_parser = clap::value_parser!(u32).range(16..=MAX_RESOLUTION as i64))]
    pub resolution: u32,
    /// Space of the vectors: object (metres along X, Y, Z) or tangent (d·T, d·B, d·N).
    #[arg(long, value_enum, default_value_t = Space::Object)]
    pub space: Space,
    /// Sample type: float (32-bit) or half (16-bit).
    #[arg(long, value_enum, default_value_t = Precision::Float)]
    pub precision: Precision,
    /// Texels of dilation around the UV islands, 0-64.
    #[arg(long, value_name = "PX", default_value_t = 8, value_parser = clap::value_parser!(u32).range(0..=64))]
    pub dilate: u32,
    /// The mesh group whose UV layout is used (groups may overlap in UV space).
    #[arg(long, value_name = "GROUP", default_value = "skin")]
    pub group: String,
    /// Output folder.
    #[arg(short, long, value_name = "DIR", default_value = "out/vdm")]
    pub output: PathBuf,
}

/// Writes one EXR and one sidecar per target.
pub fn run(a: &VdmArgs) -> Result<()> {
    // One map at a time: per texel three f32 values and a coverage flag, and the
    // copy dilation makes.
    let texels = (a.resolution as f64).powi(2);
    crate::input::limits::Budget::memory(
        "command line",
        &format!("a {0} x {0} map", a.resolution),
        texels * (3.0 * 4.0 + 1.0) * 2.0,
        "lower --resolution",
    )?;
    let l = a.inputs.load()?;
    vdm::check_uvs(&l.mesh)?;
    let group = l.mesh.group(&a.group).ok_or_else(|| {
        let names: Vec<&str> = l.mesh.groups.iter().map(|g| g.name.as_str()).collect();
        Error::input(&l.mesh.origin, format!("--group {}: no such group; the mesh has {}", a.group, names.join(", ")))
    })?;
    // The default targets, no clips (a VDM holds one target).
    let settings = crate::bake::Settings { clips: vec![], timelines: vec![], ..crate::bake::Settings::default() };
    let baked = crate::bake::bake(&l.model, &l.facs, &l.mesh, &settings)?;
    let wanted: Vec<String> = if a.targets.is_empty() {
        baked.targets.iter().filter(|t| t.set == TargetSet::Expressions).map(|t| t.name.clone()).collect()
    } else {
        a.targets.clone()
    };
    let resolution = a.resolution as usize;
    for name in &wanted {
        let target = baked.targets.iter().find(|t| &t.name == name).ok_or_else(|| {
            let names: Vec<&str> = baked.targets.iter().map(|t| t.name.as_str()).collect();
            Error::input("--target", format!("{name}: no such target; targets are {}", names.join(", ")))
        })?;
        let values = vdm::stored_values(&l.mesh, &target.field.dense(l.mesh.positions.len()), a.space);
        let mut map = vdm::rasterize(&l.mesh, group.faces.clone(), &values, resolution);
        let islands = map.covered.iter().filter(|&&c| c).count();
        vdm::dilate(&mut map, a.dilate as usize);
        let exr = a.output.join(format!("{name}.vdm.exr"));
        vdm::write(&exr, &map, a.precision, name)?;
        let largest = target.field.largest() * l.mesh.unit_m;
        let sidecar = json!({
            "format": "facebake-vdm-1",
            "image": exr.file_name().and_then(|n| n.to_str()),
            "target": name,
            "set": target.set.name(),
            "units": "metres",
            "scale": 1.0,
            "space": a.space,
            "tangent_basis": if a.space == Space::Tangent { "T = dP/du at rest orthogonalised to N, B = N x T, N = rest vertex normal; RGB = (d.T, d.B, d.N)" } else { "none: RGB = (dX, dY, dZ), +Y up, +Z front, +X the character's left" },
            "precision": a.precision,
            "resolution": resolution,
            "uv": "TEXCOORD_0 of the baked glTF: texel (x, y) centred at u = (x + 0.5)/R, v = (y + 0.5)/R, row 0 at v = 0 (the OBJ's v is 1 - v)",
            "group": a.group,
            "island_texels": islands,
            "dilation_texels": a.dilate,
            "largest_displacement_m": largest,
            "mesh": l.mesh.origin,
        });
        let side = a.output.join(format!("{name}.vdm.json"));
        let text = serde_json::to_string_pretty(&sidecar).expect("JSON serialises") + "\n";
        crate::write::atomic::write_bytes(&side, text.as_bytes())?;
        crate::say!(
            "wrote {} ({resolution} x {resolution}, {:?}, {:?}) and {}",
            exr.display(),
            a.space,
            a.precision,
            side.display()
        );
    }
    Ok(())
}
