//! VRM avatars: the expression presets bound to the baked shapes of the same names
//! (the visemes set, `assets/sets/visemes.toml`).
//!
//! * VRM 1.0 (`extensions.VRMC_vrm.expressions.preset`): each of the 18 presets
//!   gets `morphTargetBinds` of weight 1 to its target on every head node; the
//!   preset's other fields (material binds, `isBinary`, overrides) are kept.
//! * VRM 0.x (`extensions.VRM.blendShapeMaster.blendShapeGroups`): the group of each
//!   preset's `presetName` gets `binds` of weight 100 to its target on every head
//!   mesh (made when the file has none); `surprised`, which 0.x lacks, is a group
//!   named `surprised` with `presetName` `unknown`.

use serde_json::{json, Value};

use super::Head;
use crate::error::{Error, Result};

/// VRM 1.0's expression presets, each with VRM 0.x's `presetName` (none for
/// `surprised`).
pub const PRESETS: [(&str, Option<&str>); 18] = [
    ("happy", Some("joy")),
    ("angry", Some("angry")),
    ("sad", Some("sorrow")),
    ("relaxed", Some("fun")),
    ("surprised", None),
    ("aa", Some("a")),
    ("ih", Some("i")),
    ("ou", Some("u")),
    ("ee", Some("e")),
    ("oh", Some("o")),
    ("blink", Some("blink")),
    ("blinkLeft", Some("blink_l")),
    ("blinkRight", Some("blink_r")),
    ("lookUp", Some("lookup")),
    ("lookDown", Some("lookdown")),
    ("lookLeft", Some("lookleft")),
    ("lookRight", Some("lookright")),
    ("neutral", Some("neutral")),
];

/// Whether `json` is a VRM (1.0 or 0.x).
pub fn is_vrm(json: &Value) -> bool {
    json["extensions"].get("VRMC_vrm").is_some() || json["extensions"].get("VRM").is_some()
}

/// Binds every preset of a VRM in `json` to the target index `target` gives for
/// its name (on the head's meshes); nothing for a file that is not a VRM.
pub fn bind(json: &mut Value, head: &Head, target: impl Fn(&str) -> Option<usize>, origin: &str) -> Result<()> {
    if !is_vrm(json) {
        return Ok(());
    }
    let mut indices = Vec::new();
    for (name, _) in PRESETS {
        let index = target(name).ok_or_else(|| {
            Error::input(
                origin,
                format!("is a VRM, whose expression presets need the visemes set (target `{name}` was not baked): add visemes to --sets"),
            )
        })?;
        indices.push(index);
    }
    let bad = |at: &str| Error::input(origin, format!("{at}: expected an object"));
    if let Some(vrm) = json["extensions"].get_mut("VRMC_vrm") {
        let expressions = vrm.as_object_mut().ok_or_else(|| bad("extensions.VRMC_vrm"))?;
        let expressions = expressions.entry("expressions").or_insert_with(|| json!({}));
        let preset = expressions
            .as_object_mut()
            .ok_or_else(|| bad("extensions.VRMC_vrm.expressions"))?
            .entry("preset")
            .or_insert_with(|| json!({}))
            .as_object_mut()
            .ok_or_else(|| bad("extensions.VRMC_vrm.expressions.preset"))?;
        for ((name, _), &index) in PRESETS.iter().zip(&indices) {
            let entry = preset.entry(name.to_string()).or_insert_with(|| json!({}));
            let entry =
                entry.as_object_mut().ok_or_else(|| bad(&format!("extensions.VRMC_vrm.expressions.preset.{name}")))?;
            let binds: Vec<Value> =
                head.meshes.iter().map(|h| json!({ "node": h.node.node, "index": index, "weight": 1.0 })).collect();
            entry.insert("morphTargetBinds".into(), Value::Array(binds));
        }
    }
    if let Some(vrm) = json["extensions"].get_mut("VRM") {
        let master = vrm
            .as_object_mut()
            .ok_or_else(|| bad("extensions.VRM"))?
            .entry("blendShapeMaster")
            .or_insert_with(|| json!({}))
            .as_object_mut()
            .ok_or_else(|| bad("extensions.VRM.blendShapeMaster"))?;
        let groups = master.entry("blendShapeGroups").or_insert_with(|| json!([]));
        let groups = groups.as_array_mut().ok_or_else(|| {
            Error::input(origin, "extensions.VRM.blendShapeMaster.blendShapeGroups: expected an array")
        })?;
        for ((name, preset0), &index) in PRESETS.iter().zip(&indices) {
            let preset0 = preset0.unwrap_or("unknown");
            let binds: Vec<Value> =
                head.meshes.iter().map(|h| json!({ "mesh": h.node.mesh, "index": index, "weight": 100.0 })).collect();
            let same =
                |g: &Value| g["presetName"] == preset0 && (preset0 != "unknown" || g["name"].as_str() == Some(name));
            match groups.iter_mut().find(|g| same(g)) {
                Some(g) if g.is_object() => g["binds"] = Value::Array(binds),
                _ => groups.push(json!({ "name": name, "presetName": preset0, "binds": binds,
                    "materialValues": [], "isBinary": false })),
            }
        }
    }
    Ok(())
}
