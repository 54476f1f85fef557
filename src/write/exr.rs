//! Writer: float32 OpenEXR textures of displacements, for engines that morph on the
//! GPU from textures (vertex animation textures).
//!
//! * **targets texture** — one row per morph target, one column per mesh vertex,
//!   RGB = the target's displacement in metres (+Y up, +Z front);
//! * **vertex animation texture** — one row per frame of a clip, RGB = the
//!   displacement from rest at that frame, evaluated directly by the model.

use std::io::Cursor;
use std::path::Path;

use exr::prelude::*;
use rayon::prelude::*;

use crate::bake::clips::Clip;
use crate::bake::targets::Target;
use crate::error::{Error, Result};
use crate::input::mesh::Mesh;
use crate::model::FaceModel;

/// Writes `rows` (each one value per column) as an RGB float32 EXR, atomically.
pub fn write_rows(path: &Path, rows: &[Vec<[f32; 3]>], name: &str) -> Result<()> {
    let width = rows.first().map_or(0, Vec::len);
    if width == 0 || rows.iter().any(|r| r.len() != width) {
        return Err(Error::input(path.display(), "nothing to write: rows must be non-empty and of equal length"));
    }
    let layer = Layer::new(
        (width, rows.len()),
        LayerAttributes::named(name),
        Encoding::SMALL_LOSSLESS,
        SpecificChannels::rgb(|p: Vec2<usize>| {
            let [r, g, b] = rows[p.y()][p.x()];
            (r, g, b)
        }),
    );
    let mut bytes = Cursor::new(Vec::new());
    Image::from_layer(layer)
        .write()
        .to_buffered(&mut bytes)
        .map_err(|e| Error::input(path.display(), format!("EXR encoding failed: {e}")))?;
    crate::write::atomic::write_bytes(path, &bytes.into_inner())
}

/// The targets texture of `targets` on `mesh`.
pub fn targets_rows(mesh: &Mesh, targets: &[Target]) -> Vec<Vec<[f32; 3]>> {
    let n = mesh.positions.len();
    targets.iter().map(|t| t.field.dense(n).iter().map(|d| (*d * mesh.unit_m).as_vec3().to_array()).collect()).collect()
}

/// The vertex animation texture of `clip` at `fps` frames per second (first and
/// last frame included).
pub fn clip_rows(model: &FaceModel, mesh: &Mesh, clip: &Clip, fps: f64) -> Vec<Vec<[f32; 3]>> {
    let frames = (clip.duration * fps).ceil().max(1.0) as usize;
    let bar = crate::progress::Bar::new(&format!("{} frames", clip.name), frames as u64 + 1);
    (0..=frames)
        .into_par_iter()
        .map(|f| {
            let t = (f as f64 / fps).min(clip.duration);
            let row = model
                .displacements(&clip.pose_at(model, t))
                .iter()
                .map(|d| (*d * mesh.unit_m).as_vec3().to_array())
                .collect();
            bar.inc();
            row
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_round_trip_through_an_exr_reader() {
        let rows = vec![vec![[0.0, 1.5, -2.0], [1e-4, 0.25, 3.0]], vec![[7.0, 8.0, 9.0], [-1.0, -0.5, 0.125]]];
        let path = std::env::temp_dir().join(format!("facebake-exr-{}.exr", std::process::id()));
        write_rows(&path, &rows, "test").unwrap();
        let image = read_first_rgba_layer_from_file(
            &path,
            |resolution, _| vec![vec![[0f32; 3]; resolution.width()]; resolution.height()],
            |px: &mut Vec<Vec<[f32; 3]>>, pos, (r, g, b, _a): (f32, f32, f32, f32)| px[pos.y()][pos.x()] = [r, g, b],
        )
        .unwrap();
        assert_eq!(image.layer_data.channel_data.pixels, rows);
        std::fs::remove_file(path).unwrap();
        assert!(write_rows(Path::new("/tmp/x.exr"), &[], "empty").is_err());
    }
}
