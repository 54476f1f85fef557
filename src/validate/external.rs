//! Positions computed by another reader (three.js's AnimationMixer, pygltflib; see
//! `tools/`) compared with direct evaluation of the model at the same clip times.
//!
//! The JSON such a tool writes:
//!
//! ```json
//! { "reader": "three.js 0.170.0", "file": "out/facebake_head.glb",
//!   "base": [[x, y, z, …], …],                      // per primitive, metres
//!   "samples": [{ "clip": "emotion_01_surprise", "t": 0.5,
//!                 "positions": [[x, y, z, …], …] }] }  // per primitive
//! ```

use std::collections::HashMap;
use std::path::Path;

use glam::DVec3;
use serde::Deserialize;

use super::{key, Errors, Row, CLIP_TOLERANCE};
use crate::bake::clips::Clip;
use crate::error::{Error, Result};
use crate::input::Loaded;

#[derive(Deserialize)]
struct External {
    reader: String,
    file: String,
    base: Vec<Vec<f32>>,
    samples: Vec<Sample>,
}

#[derive(Deserialize)]
struct Sample {
    clip: String,
    t: f64,
    positions: Vec<Vec<f32>>,
}

/// Compares the positions in `path` with the model in `l`; the clips are read from
/// the baked file the JSON names (relative to the current folder).
pub fn compare(path: &Path, l: &Loaded) -> Result<Row> {
    let origin = path.display().to_string();
    let text = crate::input::limits::read_text(path, crate::input::limits::MAX_GLTF_BYTES)?;
    let ext: External = serde_json::from_str(&text).map_err(|e| Error::input(&origin, e.to_string()))?;
    let imported = super::read::read(Path::new(&ext.file))?;
    let clips: HashMap<String, Clip> = imported
        .animations
        .iter()
        .filter_map(|a| {
            Some((
                a.name.clone(),
                serde_json::from_value(a.extras.as_ref()?.get("facebake")?.get("clip")?.clone()).ok()?,
            ))
        })
        .collect();
    let by_pos = super::rest_index(l);
    let vertex: Vec<Vec<u32>> = ext
        .base
        .iter()
        .map(|prim| {
            prim.chunks_exact(3)
                .map(|p| {
                    by_pos
                        .get(&key([p[0], p[1], p[2]]))
                        .copied()
                        .ok_or_else(|| Error::input(&origin, format!("base vertex {p:?} matches no mesh vertex")))
                })
                .collect()
        })
        .collect::<Result<_>>()?;
    let mut e = Errors::default();
    for s in &ext.samples {
        let clip = clips
            .get(&s.clip)
            .ok_or_else(|| Error::input(&origin, format!("clip `{}` is not in {}", s.clip, ext.file)))?;
        let want = l.model.positions(&clip.pose_at(&l.model, s.t));
        if s.positions.len() != vertex.len() {
            return Err(Error::input(
                &origin,
                format!("sample at {} s has {} primitives, base has {}", s.t, s.positions.len(), vertex.len()),
            ));
        }
        let at = format!("{} t = {:.3} s", s.clip, s.t);
        for (pi, prim) in s.positions.iter().enumerate() {
            if prim.len() != 3 * vertex[pi].len() {
                return Err(Error::input(
                    &origin,
                    format!(
                        "sample at {} s: primitive {pi} has {} values for {} vertices",
                        s.t,
                        prim.len(),
                        vertex[pi].len()
                    ),
                ));
            }
            for (i, p) in prim.chunks_exact(3).enumerate() {
                let v = vertex[pi][i];
                let got = DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
                e.add((got - want[v as usize] * l.mesh.unit_m).length(), v, &at);
            }
        }
    }
    if ext.samples.is_empty() {
        return Err(Error::input(&origin, "has no samples"));
    }
    Ok(e.row(format!("{}: {} samples", ext.reader, ext.samples.len()), ext.samples.len(), l, CLIP_TOLERANCE, false))
}
