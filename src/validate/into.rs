//! Validation of a user's file baked `--into`: its head meshes re-imported through
//! the `gltf` crate and compared with the model in that file's space.
//!
//! Every primitive of every head mesh is read with facebake's targets (those after
//! the mesh's own); each vertex's rest position and deltas are carried by its
//! node's world transform (the written file's) and the file's unit into the model's frame, metres, and
//! compared with direct evaluation as for any baked file ([`super::validate_matched`]),
//! each file vertex paired with the mesh vertex found at its place. A vertex that
//! is not the head's must not move in any of facebake's targets. Normals are the
//! user's own, so only positions are compared.

use std::path::Path;

use glam::{DMat3, DVec3};

use super::read::{self, Primitive, TargetDeltas};
use super::{Matching, Report};
use crate::error::{Error, Result};
use crate::input::Loaded;
use crate::write::into::{Head, NOT_HEAD};

/// Validates the file `path` written by [`crate::write::into::build`] for `head`.
pub fn validate_into(path: &Path, head: &Head, l: &Loaded) -> Result<Report> {
    let origin = path.display().to_string();
    let meshes: Vec<usize> = head.meshes.iter().map(|h| h.node.mesh).collect();
    let mut imported = read::read_meshes(path, Some(&meshes))?;
    super::check_digests(&imported, l, &origin)?;
    let own = head.meshes[0].own_targets;
    let names = std::mem::take(&mut imported.target_names);
    imported.target_names = names.get(own..).map_or(Vec::new(), <[String]>::to_vec);
    let ours = imported.target_names.len();
    let mut read_primitives = std::mem::take(&mut imported.primitives).into_iter();
    let mut vertex = Vec::new();
    // The written file's own node transforms place its head.
    let nodes = crate::input::gltf_mesh::mesh_nodes(&read::open(path)?.0, &origin)?;
    for hm in &head.meshes {
        let world = nodes.iter().find(|n| n.node == hm.node.node && n.mesh == hm.node.mesh).map(|n| n.world);
        let world = world.ok_or_else(|| {
            Error::ValidationFailed(format!("{origin}: {} no longer draws the head", hm.node.describe()))
        })?;
        let place = DMat3::from_mat4(world) * head.file_unit_m;
        let offset = world.w_axis.truncate() * head.file_unit_m;
        let to_model = |p: &[f32; 3]| (place * DVec3::from(p.map(f64::from))).as_vec3().to_array();
        for (p, map) in hm.vertex.iter().enumerate() {
            let at = format!("meshes[{}].primitives[{p}]", hm.node.mesh);
            let prim = read_primitives
                .next()
                .ok_or_else(|| Error::input(&origin, format!("{at} is missing from the written file")))?;
            if prim.targets.len() != own + ours {
                return Err(Error::ValidationFailed(format!(
                    "{origin}: {at} has {} targets, expected {own} of its own and {ours} of facebake's",
                    prim.targets.len()
                )));
            }
            let head_vertex = |g: u32| map.get(g as usize).copied().unwrap_or(NOT_HEAD);
            let mut renumber = vec![NOT_HEAD; prim.base.len()];
            let mut kept = Vec::new();
            for g in 0..prim.base.len() as u32 {
                if head_vertex(g) != NOT_HEAD {
                    renumber[g as usize] = kept.len() as u32;
                    kept.push(g);
                }
            }
            let mut targets = Vec::with_capacity(ours);
            for (j, t) in prim.targets[own..].iter().enumerate() {
                let mut out = TargetDeltas::default();
                for (&g, dp) in t.vertices.iter().zip(&t.positions) {
                    match renumber.get(g as usize).copied().unwrap_or(NOT_HEAD) {
                        NOT_HEAD if *dp != [0.0; 3] => {
                            return Err(Error::ValidationFailed(format!(
                                "{origin}: {at}: vertex {g} is not the head's, but target `{}` moves it",
                                imported.target_names[j]
                            )))
                        }
                        NOT_HEAD => {}
                        k => {
                            out.vertices.push(k);
                            out.positions.push(to_model(dp));
                            out.normals.push([0.0; 3]);
                        }
                    }
                }
                targets.push(out);
            }
            let base = kept
                .iter()
                .map(|&g| {
                    let p = DVec3::from(prim.base[g as usize].map(f64::from));
                    (place * p + offset).as_vec3().to_array()
                })
                .collect();
            vertex.push(kept.iter().map(|&g| head_vertex(g)).collect());
            imported.primitives.push(Primitive { base, normals: Vec::new(), targets, triangles: Vec::new(), ..prim });
        }
    }
    imported.animations.retain(|a| a.extras.as_ref().is_some_and(|e| e.get("facebake").is_some()));
    for a in &mut imported.animations {
        let s = &mut a.sampler;
        let width = s.width;
        s.outputs = s.outputs.chunks_exact(width.max(1)).flat_map(|key| key[own.min(width)..].to_vec()).collect();
        s.width = width.saturating_sub(own);
    }
    super::validate_matched(&imported, Matching { vertex }, path, l)
}
