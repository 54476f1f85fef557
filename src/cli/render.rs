//! `facebake render`: PNG previews and sheets.

use std::path::PathBuf;

use clap::Args;

use super::pose::PoseArgs;
use crate::error::Result;
use crate::input::Inputs;
use crate::model::pose::{PoseBuilder, Sides};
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
    /// Close-ups of the eyes and the mouth, front and three-quarter: for a pose, also
    /// `<pose>.closeups.png`; without one, the sheet `closeups.png` (neutral, the six
    /// expressions, and the eye and lip AUs).
    #[arg(long)]
    pub closeups: bool,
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

/// The Action Units the close-up sheet shows: the eyes' and the lips'.
const CLOSEUP_AUS: [u32; 9] = [43, 5, 6, 7, 4, 9, 10, 15, 16];

/// What a sheet's tile shows.
#[derive(Clone, Copy)]
enum Tile {
    /// Front and three-quarter.
    Pair,
    /// Front only.
    Front,
    /// Eyes and mouth, front and three-quarter.
    Closeups,
}

/// Renders the requested pose and sheets.
pub fn run(a: &RenderArgs) -> Result<()> {
    use crate::render::{contact_sheet, FacePreview};
    use rayon::prelude::*;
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
        let positions = l.model.positions(&pose);
        write_png(format!("{}.png", a.pose.label()), &preview.pair(&positions, a.size, a.heatmap))?;
        if a.closeups {
            let image = preview.closeups(&positions, a.size, a.size / 2, a.heatmap);
            write_png(format!("{}.closeups.png", a.pose.label()), &image)?;
        }
    }
    let sheet = |tiles: Vec<(String, Pose)>, tile: Tile, cols: usize, title: String, file: &str| -> Result<()> {
        let images: Vec<(String, crate::render::Image)> = tiles
            .par_iter()
            .map(|(name, pose)| {
                let p = l.model.positions(pose);
                let image = match tile {
                    Tile::Pair => preview.pair(&p, a.size / 2 + a.size / 4, a.heatmap),
                    Tile::Front => preview.render(&p, crate::render::View::Front, a.size / 2, a.heatmap),
                    Tile::Closeups => preview.closeups(&p, a.size / 2, a.size / 4, a.heatmap),
                };
                (name.clone(), image)
            })
            .collect();
        write_png(file.into(), &contact_sheet(&images, cols, &title))
    };
    if a.closeups && !posed {
        let mut tiles = vec![("neutral".to_string(), Pose::neutral(&l.model))];
        for e in &l.facs.expressions {
            tiles
                .push((e.id.clone(), PoseBuilder::new(&l.model, &l.facs).expression(&e.id, a.pose.intensity)?.build()));
        }
        for unit in l.facs.action_units.iter().filter(|u| CLOSEUP_AUS.contains(&u.au)) {
            let pose = PoseBuilder::new(&l.model, &l.facs).action_unit(unit.au, Sides::Both, a.pose.intensity)?.build();
            tiles.push((format!("AU{} {}", unit.au, unit.name), pose));
        }
        let title = format!("facebake: eyes and mouth close up (x {}), rig {}", a.pose.intensity, l.model.name);
        sheet(tiles, Tile::Closeups, 1, title, "closeups.png")?;
    }
    if a.sheet || (!posed && !a.emotions && !a.closeups) {
        let mut tiles = vec![("neutral".to_string(), Pose::neutral(&l.model))];
        for e in &l.facs.expressions {
            tiles
                .push((e.id.clone(), PoseBuilder::new(&l.model, &l.facs).expression(&e.id, a.pose.intensity)?.build()));
        }
        let title =
            format!("facebake: six basic expressions (Table 3 rates x {}), rig {}", a.pose.intensity, l.model.name);
        sheet(tiles, Tile::Pair, 2, title, "expressions.png")?;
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
            Tile::Front,
            6,
            format!("facebake: the 34 emotions of Table 2 (x {})", a.pose.intensity),
            "emotions.png",
        )?;
    }
    Ok(())
}
