//! `facebake render`: PNG previews and sheets.

use std::path::PathBuf;

use clap::Args;

use super::pose::PoseArgs;
use crate::error::Result;
use crate::input::Inputs;
use crate::model::pose::PoseBuilder;
use crate::model::Pose;

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// Several meshes (OBJ, .glb, .gltf): one contact sheet, crowd.png, a row per
    /// character (neutral, the six expressions and three emotions, front views).
    #[arg(value_name = "FILE")]
    pub meshes: Vec<PathBuf>,
    #[command(flatten)]
    pub inputs: Inputs,
    #[command(flatten)]
    pub pose: PoseArgs,
    /// Render the sheet of neutral and the six basic expressions (the seed's Fig. 9);
    /// the default when no pose is given.
    #[arg(long)]
    pub sheet: bool,
    /// Render the sheet of the 34 emotions of Table 2 (front views).
    #[arg(long)]
    pub emotions: bool,
    /// Tint skin by how far it moved (red = the pose's largest displacement).
    #[arg(long)]
    pub heatmap: bool,
    /// Pixels per view (square).
    #[arg(long, value_name = "PX", default_value_t = 512, value_parser = clap::value_parser!(u32).range(64..=4096))]
    pub size: u32,
    /// Output folder.
    #[arg(short, long, value_name = "DIR", default_value = "out/render")]
    pub output: PathBuf,
}

/// Renders the requested pose and sheets.
pub fn run(a: &RenderArgs) -> Result<()> {
    use crate::render::{contact_sheet, FacePreview};
    use rayon::prelude::*;
    if !a.meshes.is_empty() {
        return crowd(a);
    }
    let l = a.inputs.load()?;
    let preview = FacePreview::new(&l.mesh);
    let write_png = |name: String, image: &crate::render::Image| -> Result<()> {
        let path = a.output.join(name);
        crate::write::atomic::write_file(&path, |w| image.write_png(w).map_err(std::io::Error::other))?;
        crate::say!("wrote {}", path.display());
        Ok(())
    };
    let posed = a.pose.label() != "neutral";
    if posed {
        let pose = a.pose.pose(&l.model, &l.facs)?;
        let image = preview.pair(&l.model.positions(&pose), a.size, a.heatmap);
        write_png(format!("{}.png", a.pose.label()), &image)?;
    }
    let sheet = |tiles: Vec<(String, Pose)>, pair: bool, cols: usize, title: String, file: &str| -> Result<()> {
        let size = if pair { a.size / 2 + a.size / 4 } else { a.size / 2 };
        let images: Vec<(String, crate::render::Image)> = tiles
            .par_iter()
            .map(|(name, pose)| {
                let p = l.model.positions(pose);
                let image = if pair {
                    preview.pair(&p, size, a.heatmap)
                } else {
                    preview.render(&p, crate::render::View::Front, size, a.heatmap)
                };
                (name.clone(), image)
            })
            .collect();
        write_png(file.into(), &contact_sheet(&images, cols, &title))
    };
    if a.sheet || (!posed && !a.emotions) {
        let mut tiles = vec![("neutral".to_string(), Pose::neutral(&l.model))];
        for e in &l.facs.expressions {
            tiles
                .push((e.id.clone(), PoseBuilder::new(&l.model, &l.facs).expression(&e.id, a.pose.intensity)?.build()));
        }
        let title =
            format!("facebake: six basic expressions (Table 3 rates x {}), rig {}", a.pose.intensity, l.model.name);
        sheet(tiles, true, 2, title, "expressions.png")?;
    }
    if a.emotions {
        let tiles = l
            .facs
            .emotions
            .iter()
            .map(|e| {
                Ok((
                    format!("{} {}", e.number, e.id),
                    PoseBuilder::new(&l.model, &l.facs).emotion(&e.id, a.pose.intensity)?.build(),
                ))
            })
            .collect::<Result<_>>()?;
        sheet(
            tiles,
            false,
            6,
            format!("facebake: the 34 emotions of Table 2 (x {})", a.pose.intensity),
            "emotions.png",
        )?;
    }
    Ok(())
}

/// The emotions of the crowd sheet, after neutral and the six expressions.
const CROWD_EMOTIONS: [&str; 3] = ["polite_smile", "contempt", "determination"];

/// One row per mesh: neutral, the six expressions, [`CROWD_EMOTIONS`].
fn crowd(a: &RenderArgs) -> Result<()> {
    use crate::render::{contact_sheet, FacePreview, View};
    use rayon::prelude::*;
    let size = a.size / 2;
    let rows: Vec<Vec<(String, crate::render::Image)>> = a
        .meshes
        .par_iter()
        .map(|m| {
            let l = Inputs { mesh: Some(m.clone()), ..a.inputs.clone() }.load()?;
            let stem = m.file_stem().map_or(String::new(), |s| s.to_string_lossy().to_string());
            let build = || PoseBuilder::new(&l.model, &l.facs);
            let mut poses = vec![("neutral".to_string(), Pose::neutral(&l.model))];
            for e in &l.facs.expressions {
                poses.push((e.id.clone(), build().expression(&e.id, a.pose.intensity)?.build()));
            }
            for e in CROWD_EMOTIONS {
                poses.push((e.to_string(), build().emotion(e, a.pose.intensity)?.build()));
            }
            let preview = FacePreview::new(&l.mesh);
            Ok(poses
                .into_iter()
                .enumerate()
                .map(|(i, (name, pose))| {
                    let image = preview.render(&l.model.positions(&pose), View::Front, size, a.heatmap);
                    (if i == 0 { stem.clone() } else { name }, image)
                })
                .collect())
        })
        .collect::<Result<_>>()?;
    let cols = rows[0].len();
    let mut tiles: Vec<(String, crate::render::Image)> = Vec::new();
    for (r, row) in rows.into_iter().enumerate() {
        // Expression names on the first row; each row starts with the character.
        tiles.extend(
            row.into_iter()
                .enumerate()
                .map(|(c, (label, image))| (if r == 0 || c == 0 { label } else { String::new() }, image)),
        );
    }
    let title = format!(
        "facebake: {} characters x neutral, six expressions, {} (x {})",
        a.meshes.len(),
        CROWD_EMOTIONS.join(", "),
        a.pose.intensity
    );
    let path = a.output.join("crowd.png");
    let image = contact_sheet(&tiles, cols, &title);
    crate::write::atomic::write_file(&path, |w| image.write_png(w).map_err(std::io::Error::other))?;
    crate::say!("wrote {}", path.display());
    Ok(())
}
