//! Files whose facebake extras were dropped. A Blender re-save, for one, keeps the
//! target names (`mesh.extras.targetNames`) and the animation names but none of
//! `extras.facebake`: no digests, no target records, no clip descriptions. Given the
//! rig (and tables) on the command line, [`restore`] rebuilds what was lost by name
//! from a plain `facebake bake` of those inputs, so the comparison can still run;
//! the notes it returns say what was assumed.

use serde_json::{json, Value};

use super::read::Imported;
use crate::bake::{self, targets, Settings};
use crate::error::{Error, Result};
use crate::input::Loaded;

/// Fills in the provenance, target records and clip descriptions `imported` lacks,
/// from the default bake of `l`; animations that are not one of its clips are
/// dropped (with a note). Returns the notes.
pub fn restore(imported: &mut Imported, l: &Loaded, origin: &str) -> Result<Vec<String>> {
    let mut notes = vec![format!(
        "asset.extras.facebake is missing (extras dropped, e.g. by a Blender re-save): compared with the rig {} and the \
         tables given on the command line at the default bake settings; the file's digests cannot be checked",
        l.model.name
    )];
    imported.provenance = Some(json!({
        "mesh": { "digest": bake::mesh_digest(&l.mesh), "unit_m": l.mesh.unit_m },
        "rig": { "digest": bake::text_digest(&l.rig_text) },
    }));
    let s = Settings::default();
    let clips = bake::build_clips(&l.model, &l.facs, &s)?;
    if imported.target_records.is_none() {
        let jaw = bake::jaw_steps(&l.model, &l.facs, &l.mesh, &clips, &s)?;
        let planned = targets::plan(&l.model, &l.facs, &s.sets, jaw)?;
        let records = imported
            .target_names
            .iter()
            .enumerate()
            .map(|(i, name)| {
                let (_, set, pose) = planned.iter().find(|(n, _, _)| n == name).ok_or_else(|| {
                    Error::input(
                        origin,
                        format!(
                            "mesh.extras.targetNames[{i}] `{name}` is not a target of a default bake with these inputs; \
                             without the file's extras.facebake it cannot be compared"
                        ),
                    )
                })?;
                Ok(json!({ "name": name, "set": set, "pose": targets::PoseRecord::of(&l.model, pose) }))
            })
            .collect::<Result<Vec<Value>>>()?;
        imported.target_records = Some(Value::Array(records));
    }
    imported.animations.retain_mut(|a| {
        if a.extras.as_ref().is_some_and(|e| e.get("facebake").is_some()) {
            return true;
        }
        match clips.iter().find(|c| c.name == a.name) {
            Some(c) => {
                a.extras = Some(json!({ "facebake": { "clip": c } }));
                true
            }
            None => {
                notes.push(format!("animation `{}` is not a clip of a default bake; not compared", a.name));
                false
            }
        }
    });
    Ok(notes)
}
