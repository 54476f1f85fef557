//! `facebake render`: PNG previews and sheets.

use std::path::PathBuf;

use clap::Args;

use super::pose::PoseArgs;
use crate::error::{Error, Result};
use crate::input::Inputs;
use crate::model::pose::PoseBuilder;
use crate::model::Pose;

#[derive(Args, Debug)]
pub struct RenderArgs {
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
    a.pose.check()?;
    let l = a.inputs.load()?;
    let preview = FacePreview::new(&l.mesh);
    let write_png = |name: String, image: &crate::render::Image| -> Result<()> {
        let path = a.output.join(name);
        crate::write::atomic::write_file(&path, |w| image.write_png(w).map_err(std::io::Error::other))?;
        crate::say!("wrote {}", path.display());
        Ok(())
    };
    let posed = !a.pose.is_rest();
    if posed {
        let pose = a.pose.pose(&l.model, &l.facs)?;
        let image = preview.pair(&l.model.positions(&pose), a.size, a.heatmap);
        write_png(format!("{}.png", a.pose.label()), &image)?;
    }
    let sheet = |tiles: Vec<(String, Pose)>, pair: bool, cols: usize, title: String, file: &str| -> Result<()> {
        for (name, pose) in &tiles {
            pose.check_range().map_err(|m| {
                Error::input("command line", format!("{name} at --intensity {}: {m}", a.pose.intensity))
            })?;
        }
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
