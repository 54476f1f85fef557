//! Positions computed by another reader (three.js, Babylon.js, Godot, Blender,
//! pygltflib; see `tools/`) compared with direct evaluation of the model: targets at
//! weight 1 (the others 0) within the targets' tolerance, clips at the same times
//! within the clips'.
//!
//! The JSON such a tool writes:
//!
//! ```json
//! { "reader": "three.js 0.170.0", "file": "out/facebake_head.glb",
//!   "base": [[x, y, z, …], …],                      // per primitive, metres
//!   "samples": [{ "clip": "emotion_01_surprise", "t": 0.5,
//!                 "positions": [[x, y, z, …], …] },  // per primitive
//!               { "target": "EXPR_happiness", "positions": [[x, y, z, …], …] }] }
//! ```
//!
//! A reader may list its primitives' vertices in its own order (Godot, Blender):
//! each is matched to a mesh vertex by its rest position.

use std::collections::HashMap;
use std::path::Path;

use glam::DVec3;
use serde::Deserialize;

use super::{Errors, Row, CLIP_TOLERANCE};
use crate::bake::clips::Clip;
use crate::bake::targets::PoseRecord;
use crate::error::{Error, Result};
use crate::input::Loaded;

#[derive(Deserialize)]
struct External {
    reader: String,
    file: String,
    base: Vec<Vec<f32>>,
    samples: Vec<Sample>,
}

/// A clip at a time (`clip`, `t`) or a target at weight 1 (`target`).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Sample {
    #[serde(default)]
    clip: Option<String>,
    #[serde(default)]
    t: Option<f64>,
    #[serde(default)]
    target: Option<String>,
    positions: Vec<Vec<f32>>,
}

#[derive(Deserialize)]
struct TargetRecord {
    name: String,
    pose: PoseRecord,
}

/// Compares the positions in `path` with the model in `l`: one row for the target
/// samples, one for the clip samples (those it has). The clips and targets are read
/// from the baked file the JSON names (relative to the current folder).
pub fn compare(path: &Path, l: &Loaded) -> Result<Vec<Row>> {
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
    let targets: Vec<TargetRecord> = match &imported.target_records {
        Some(r) => serde_json::from_value(r.clone())
            .map_err(|e| Error::input(&ext.file, format!("mesh.extras.facebake.targets: {e}")))?,
        None => Vec::new(),
    };
    let find = super::vertex_finder(l, imported.quantization.position);
    let vertex: Vec<Vec<u32>> = ext
        .base
        .iter()
        .map(|prim| {
            prim.chunks_exact(3)
                .map(|p| {
                    find(&[p[0], p[1], p[2]])
                        .ok_or_else(|| Error::input(&origin, format!("base vertex {p:?} matches no mesh vertex")))
                })
                .collect()
        })
        .collect::<Result<_>>()?;
    let (mut on_targets, mut on_clips) = (Errors::default(), Errors::default());
    let (mut target_count, mut clip_count) = (0, 0);
    for s in &ext.samples {
        let (pose, at, e) = match (&s.clip, s.t, &s.target) {
            (Some(name), Some(t), None) => {
                let clip = clips
                    .get(name)
                    .ok_or_else(|| Error::input(&origin, format!("clip `{name}` is not in {}", ext.file)))?;
                clip_count += 1;
                (clip.pose_at(&l.model, t), format!("{name} t = {t:.3} s"), &mut on_clips)
            }
            (None, None, Some(name)) => {
                let record = targets
                    .iter()
                    .find(|r| r.name == *name)
                    .ok_or_else(|| Error::input(&origin, format!("target `{name}` is not in {}", ext.file)))?;
                target_count += 1;
                (record.pose.pose(&l.model, &ext.file)?, format!("{name} at weight 1"), &mut on_targets)
            }
            _ => return Err(Error::input(&origin, "a sample gives either `clip` and `t`, or `target`")),
        };
        let want = l.model.positions(&pose);
        if s.positions.len() != vertex.len() {
            return Err(Error::input(
                &origin,
                format!("sample {at} has {} primitives, base has {}", s.positions.len(), vertex.len()),
            ));
        }
        for (pi, prim) in s.positions.iter().enumerate() {
            if prim.len() != 3 * vertex[pi].len() {
                return Err(Error::input(
                    &origin,
                    format!("sample {at}: primitive {pi} has {} values for {} vertices", prim.len(), vertex[pi].len()),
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
    // The file's quantization rounding widens both, as in its own validation.
    let (target_tolerance, _) = super::target_tolerances(&imported.quantization, l);
    let clip_tolerance = imported
        .animations
        .iter()
        .map(|a| super::clip_tolerance(&imported.quantization, &a.sampler, l))
        .fold(CLIP_TOLERANCE, f64::max);
    let mut rows = Vec::new();
    if target_count > 0 {
        let name = format!("{}: {target_count} targets at 1", ext.reader);
        rows.push(on_targets.row(name, target_count, l, target_tolerance, None));
    }
    if clip_count > 0 {
        rows.push(on_clips.row(format!("{}: {clip_count} samples", ext.reader), clip_count, l, clip_tolerance, None));
    }
    Ok(rows)
}
