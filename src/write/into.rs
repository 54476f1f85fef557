//! Writer: the user's own glTF (.glb, .vrm, or .gltf with its files) written back
//! with facebake's morph targets and clips on its head (`bake --into`).
//!
//! The file is read as JSON ([`serde_json::Value`]) plus its binary chunk, and
//! only added to: new buffer views and accessors go after the file's own (their
//! bytes after the GLB's binary chunk, or in a new `.bin` buffer for `.gltf`); each
//! head mesh gets facebake's targets after its own on every primitive, its
//! `weights` and `extras.targetNames` extended; each clip becomes an animation of
//! the head nodes' weights; a VRM gets its expression presets bound to the baked
//! shapes ([`vrm`]). Nodes, skins, materials, textures, images, other meshes,
//! animations, extensions, extras and fields this module does not know are kept
//! as they are.
//!
//! The head is found in the file's scene space: each vertex of the file that the
//! model's mesh holds (by its place, see [`locate`]) moves by the model's
//! displacement, brought into its mesh's own space (units and node transform:
//! `inverse(linear part of the node's world matrix)`; normal deltas by the
//! transpose of that part over its scale, exact for rotations and uniform scales).

use std::path::{Path, PathBuf};

use ahash::AHashMap as HashMap;
use glam::{DMat3, DVec3};
use rayon::prelude::*;
use serde_json::{json, Value};

use crate::bake::keys::Interpolation;
use crate::bake::Baked;
use crate::error::{Error, Result};
use crate::input::gltf_mesh::{self, MeshNode};
use crate::input::limits;
use crate::input::mesh::Rows;
use crate::input::{Inputs, Loaded};
use crate::write::gltf::{self, Builder, Delta, SampledClip};

/// A file vertex that is none of the model's mesh vertices.
pub const NOT_HEAD: u32 = u32::MAX;

/// The user's file as read: its JSON (every field kept) and its GLB binary chunk.
pub struct UserFile {
    /// Where it was read from.
    pub path: PathBuf,
    /// The whole JSON.
    pub json: Value,
    /// The GLB's BIN chunk (buffer 0); empty for `.gltf`.
    pub bin: Vec<u8>,
    /// Binary glTF (.glb, .vrm) or JSON (.gltf).
    pub glb: bool,
}

/// A mesh of the user's file that holds head vertices.
pub struct HeadMesh {
    /// The node that draws it (its world transform places the head).
    pub node: MeshNode,
    /// Per primitive of the mesh, in order: per vertex of its POSITION, the model's
    /// mesh vertex or [`NOT_HEAD`]; empty for a primitive that is not triangles.
    pub vertex: Vec<Vec<u32>>,
    /// Morph targets the mesh had already (facebake's come after them).
    pub own_targets: usize,
}

/// Where facebake's shapes go in the user's file.
pub struct Head {
    /// The meshes that hold head vertices.
    pub meshes: Vec<HeadMesh>,
    /// File units (scene space) per model mesh unit.
    pub scale: f64,
    /// Metres per file unit.
    pub file_unit_m: f64,
}

fn json_type_error(origin: &str, at: &str, what: &str) -> Error {
    Error::input(origin, format!("{at}: expected {what}"))
}

/// `v[key]` as an index below `len`; `at` names `v` in errors.
fn index(v: &Value, key: &str, len: usize, origin: &str, at: &str) -> Result<usize> {
    v[key]
        .as_u64()
        .map(|i| i as usize)
        .filter(|&i| i < len)
        .ok_or_else(|| json_type_error(origin, &format!("{at}.{key}"), &format!("an index below {len}")))
}

/// `json[key]`'s length, 0 when absent; an error when it is not an array.
fn array_len(json: &Value, key: &str, origin: &str) -> Result<usize> {
    match &json[key] {
        Value::Null => Ok(0),
        Value::Array(a) => Ok(a.len()),
        _ => Err(json_type_error(origin, key, "an array")),
    }
}

/// The object at `v[key]`, made when absent; an error when it is something else.
fn object<'a>(v: &'a mut Value, key: &str, origin: &str, at: &str) -> Result<&'a mut serde_json::Map<String, Value>> {
    if v[key].is_null() {
        v[key] = json!({});
    }
    v[key].as_object_mut().ok_or_else(|| json_type_error(origin, &format!("{at}.{key}"), "an object"))
}

/// Reads the user's file: checked first by the reader `validate` uses (GLB header,
/// every index, count, byteOffset and byteLength against its buffer), then kept as
/// JSON and binary chunk.
pub fn open(path: &Path) -> Result<UserFile> {
    let origin = path.display().to_string();
    crate::input::gltf_file::open(path)?;
    let bytes = limits::read_bytes(path, limits::MAX_GLTF_BYTES)?;
    let bad = |e: String| Error::input(&origin, format!("not a valid glTF 2.0 file: {e}"));
    let (json, bin, glb) = if bytes.starts_with(b"glTF") {
        let glb = ::gltf::Glb::from_slice(&bytes).map_err(|e| bad(e.to_string()))?;
        let json: Value = serde_json::from_slice(&glb.json).map_err(|e| bad(e.to_string()))?;
        (json, glb.bin.map(|b| b.into_owned()).unwrap_or_default(), true)
    } else {
        (serde_json::from_slice(&bytes).map_err(|e| bad(e.to_string()))?, Vec::new(), false)
    };
    if !json.is_object() {
        return Err(bad("the JSON is not an object".into()));
    }
    Ok(UserFile { path: path.to_path_buf(), json, bin, glb })
}

/// Finds the head in `user`: the file's meshes (all of the scene's, or the one
/// `--mesh-node` names) are read again as `inputs.load` read them, and each vertex
/// is the model's mesh vertex at its place (a recognised hm08 character keeps the
/// file's positions, scaled to the mesh's units; a rig of the mesh's own vertices
/// takes them as they are).
pub fn locate(user: &UserFile, inputs: &Inputs, l: &Loaded) -> Result<Head> {
    let origin = user.path.display().to_string();
    let (raw, placements) = gltf_mesh::read(&user.path, inputs.unit.unwrap_or(1.0), inputs.mesh_node.as_deref())?;
    let (model_vertex, file_unit_m): (Vec<u32>, f64) = match &l.recognition {
        Some(r) => {
            let to_model = r.unit_m / l.mesh.unit_m;
            let bits = |p: DVec3| p.to_array().map(f64::to_bits);
            let by_place: HashMap<[u64; 3], u32> =
                l.mesh.positions.iter().enumerate().map(|(v, p)| (bits(*p), v as u32)).collect();
            let found = raw.positions.iter().map(|p| by_place.get(&bits(*p * to_model)).copied().unwrap_or(NOT_HEAD));
            (found.collect(), r.unit_m)
        }
        None if raw.positions.len() == l.mesh.positions.len() => {
            ((0..raw.positions.len() as u32).collect(), raw.unit_m)
        }
        None => {
            return Err(Error::input(
                &origin,
                format!(
                    "the rig's mesh has {} vertices but the file's meshes {}; bake --into needs the file's own vertices (no --subdivide)",
                    l.mesh.positions.len(),
                    raw.positions.len()
                ),
            ))
        }
    };
    let mesh_count = array_len(&user.json, "meshes", &origin)?;
    let mut meshes: Vec<HeadMesh> = Vec::new();
    for (group, place) in raw.groups.iter().zip(&placements) {
        let vertex = &model_vertex[group.vertices.start as usize..group.vertices.end as usize];
        if vertex.iter().all(|&v| v == NOT_HEAD) {
            continue;
        }
        let m = place.node.mesh;
        let at = format!("meshes[{m}]");
        let primitives = user.json["meshes"][m]["primitives"]
            .as_array()
            .filter(|_| m < mesh_count)
            .ok_or_else(|| json_type_error(&origin, &format!("{at}.primitives"), "an array"))?;
        if let Some(other) = meshes.iter().find(|h| h.node.mesh == m && h.node.node != place.node.node) {
            return Err(Error::input(
                &origin,
                format!(
                    "{} and {} draw the same mesh and both hold parts of the head; one mesh's morph targets cannot move them apart: give each its own mesh",
                    other.node.describe(),
                    place.node.describe()
                ),
            ));
        }
        let head = match meshes.iter_mut().position(|h| h.node.node == place.node.node) {
            Some(i) => &mut meshes[i],
            None => {
                let own: Vec<usize> = primitives.iter().map(|p| p["targets"].as_array().map_or(0, Vec::len)).collect();
                if own.windows(2).any(|w| w[0] != w[1]) {
                    return Err(Error::input(
                        &origin,
                        format!("{at}: its primitives have different target counts {own:?}; glTF requires the same"),
                    ));
                }
                meshes.push(HeadMesh {
                    node: place.node.clone(),
                    vertex: vec![Vec::new(); primitives.len()],
                    own_targets: own.first().copied().unwrap_or(0),
                });
                meshes.last_mut().expect("pushed")
            }
        };
        head.vertex[place.primitive] = vertex.to_vec();
    }
    if meshes.is_empty() {
        return Err(Error::input(&origin, "no vertex of the file's meshes is one of the head's"));
    }
    if meshes.windows(2).any(|w| w[0].own_targets != w[1].own_targets) {
        return Err(Error::input(
            &origin,
            format!(
                "the head's meshes have different numbers of their own targets ({}); one clip cannot drive them all: choose one with --mesh-node",
                meshes.iter().map(|h| format!("{}: {}", h.node.describe(), h.own_targets)).collect::<Vec<_>>().join(", ")
            ),
        ));
    }
    refuse_weight_animations(user, &meshes, &origin)?;
    Ok(Head { meshes, scale: l.mesh.unit_m / file_unit_m, file_unit_m })
}

/// A weight animation of a head node holds one value per target per key: adding
/// targets would make it invalid, so such a file is refused.
fn refuse_weight_animations(user: &UserFile, meshes: &[HeadMesh], origin: &str) -> Result<()> {
    let node_count = array_len(&user.json, "nodes", origin)?;
    let animations = user.json["animations"].as_array().map_or(&[][..], Vec::as_slice);
    for (a, anim) in animations.iter().enumerate() {
        for (c, channel) in anim["channels"].as_array().map_or(&[][..], Vec::as_slice).iter().enumerate() {
            let at = format!("animations[{a}].channels[{c}].target");
            if channel["target"]["path"] != "weights" || channel["target"]["node"].is_null() {
                continue;
            }
            let node = index(&channel["target"], "node", node_count, origin, &at)?;
            let mesh = user.json["nodes"][node]["mesh"].as_u64();
            if meshes.iter().any(|h| Some(h.node.mesh as u64) == mesh) {
                return Err(Error::input(
                    origin,
                    format!(
                        "{at}: animates the morph weights of node {node}, which would gain facebake's targets (its keys would no longer match); remove that animation from a copy, or bake another node with --mesh-node"
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The files a `.gltf` names by relative URI (buffers and images), each `(its
/// name, where it is)`: copied beside the written file, so that file reads the same.
/// A URI into another folder is refused (re-save the file as .glb, or with its
/// files beside it).
pub fn resources(user: &UserFile) -> Result<Vec<(String, PathBuf)>> {
    let origin = user.path.display().to_string();
    let dir = user.path.parent().unwrap_or(Path::new("."));
    let mut out: Vec<(String, PathBuf)> = Vec::new();
    for key in ["buffers", "images"] {
        for (i, item) in user.json[key].as_array().map_or(&[][..], Vec::as_slice).iter().enumerate() {
            let Some(uri) = item["uri"].as_str() else { continue };
            if uri.starts_with("data:") {
                continue;
            }
            let plain = !uri.is_empty() && !uri.contains(['/', '\\', ':', '%', '?', '#']) && uri != "." && uri != "..";
            if !plain {
                return Err(Error::input(
                    &origin,
                    format!("{key}[{i}].uri `{uri}` is not a file beside it; bake --into copies a .gltf's files by name: re-save it as .glb, or with its files beside it"),
                ));
            }
            if !out.iter().any(|(n, _)| n == uri) {
                out.push((uri.to_string(), dir.join(uri)));
            }
        }
    }
    Ok(out)
}

/// How to write the shapes.
#[derive(Clone, Copy)]
pub struct IntoOptions {
    /// Key interpolation of the clips.
    pub interpolation: Interpolation,
    /// Every target dense instead of sparse.
    pub dense: bool,
}

/// The user's JSON with facebake's targets, clips, provenance (and VRM presets)
/// added, and the binary data: the GLB's whole new BIN chunk, or for `.gltf` the
/// new buffer written beside it as `bin_uri`.
pub fn build(
    user: &UserFile,
    head: &Head,
    l: &Loaded,
    baked: &Baked,
    provenance: Value,
    options: IntoOptions,
    bin_uri: &str,
) -> Result<(Value, Vec<u8>)> {
    let origin = user.path.display().to_string();
    let mut json = user.json.clone();
    let largest = head.meshes.iter().flat_map(|hm| hm.vertex.iter().map(Vec::len)).max().unwrap_or(0);
    let mut b = Builder::new(options.dense, largest);
    let rest_normals = l.mesh.vertex_normals(&l.mesh.positions);
    let normals = gltf::target_normals(&l.mesh, &baked.targets, &rest_normals);
    let accessor_count = array_len(&json, "accessors", &origin)?;
    let ours = baked.targets.len();
    for hm in &head.meshes {
        let m = hm.node.mesh;
        let linear = DMat3::from_mat4(hm.node.world);
        let det = linear.determinant();
        if !det.is_finite() || det.abs() < 1e-30 {
            return Err(Error::input(
                &origin,
                format!("{}: its world transform is singular (no morph target can be placed)", hm.node.describe()),
            ));
        }
        let (to_local, to_local_normal) = (linear.inverse() * head.scale, linear.transpose() / det.abs().cbrt());
        // Primitives sharing their POSITION and NORMAL accessors share targets.
        let mut done: HashMap<(u64, Option<u64>), Vec<Value>> = HashMap::new();
        for (p, vertex) in hm.vertex.iter().enumerate() {
            let at = format!("meshes[{m}].primitives[{p}]");
            let prim = &json["meshes"][m]["primitives"][p];
            let position =
                index(&prim["attributes"], "POSITION", accessor_count, &origin, &format!("{at}.attributes"))?;
            let normal = match prim["attributes"].get("NORMAL") {
                Some(_) => {
                    Some(index(&prim["attributes"], "NORMAL", accessor_count, &origin, &format!("{at}.attributes"))?)
                }
                None => None,
            };
            let count = json["accessors"][position]["count"]
                .as_u64()
                .filter(|&c| vertex.is_empty() || c == vertex.len() as u64)
                .ok_or_else(|| {
                    json_type_error(&origin, &format!("accessors[{position}].count"), "the primitive's vertex count")
                })? as usize;
            let key = (position as u64, normal.map(|n| n as u64));
            let targets = match done.get(&key) {
                Some(t) => t.clone(),
                None => {
                    let copies = Rows::new(
                        l.mesh.positions.len(),
                        vertex.iter().enumerate().filter(|(_, &v)| v != NOT_HEAD).map(|(g, &v)| (v, g as u32)),
                    );
                    let local = |field: &mut dyn Iterator<Item = (u32, DVec3)>, map: DMat3| {
                        let mut out: Vec<(u32, [f32; 3])> = field
                            .flat_map(|(v, d)| copies.of(v).iter().map(move |&g| (g, (map * d).as_vec3().to_array())))
                            .collect();
                        out.sort_unstable_by_key(|x| x.0);
                        out
                    };
                    let deltas: Vec<(Delta, Option<Delta>)> = baked
                        .targets
                        .par_iter()
                        .zip(&normals)
                        .map(|(t, tn)| {
                            let dp = local(&mut t.field.iter(), to_local);
                            let dn = normal.map(|_| {
                                let mut tn = tn.iter().map(|(v, d)| (*v, DVec3::from(d.map(f64::from))));
                                Delta::new(count, &local(&mut tn, to_local_normal), options.dense, false)
                            });
                            (Delta::new(count, &dp, options.dense, true), dn)
                        })
                        .collect();
                    let targets: Vec<Value> = deltas
                        .into_iter()
                        .map(|(dp, dn)| {
                            let mut t = json!({ "POSITION": accessor_count + b.delta(dp) });
                            if let Some(dn) = dn {
                                t["NORMAL"] = json!(accessor_count + b.delta(dn));
                            }
                            t
                        })
                        .collect();
                    done.insert(key, targets.clone());
                    targets
                }
            };
            let prim = &mut json["meshes"][m]["primitives"][p];
            if prim["targets"].is_null() {
                prim["targets"] = json!([]);
            }
            prim["targets"]
                .as_array_mut()
                .ok_or_else(|| json_type_error(&origin, &format!("{at}.targets"), "an array"))?
                .extend(targets);
        }
        extend_mesh(&mut json, hm, baked, &origin)?;
    }
    add_clips(&mut json, &mut b, head, baked, options.interpolation, accessor_count);
    let at_ours =
        |name: &str| baked.targets.iter().position(|t| t.name == name).map(|k| head.meshes[0].own_targets + k);
    vrm::bind(&mut json, head, at_ours, &origin)?;
    let asset = object(&mut json, "asset", &origin, "")?;
    let extras = asset.entry("extras").or_insert_with(|| json!({}));
    let extras = extras.as_object_mut().ok_or_else(|| json_type_error(&origin, "asset.extras", "an object"))?;
    let mut provenance = provenance;
    provenance["into"] = json!({
        "file": user.path.file_name().map(|n| n.to_string_lossy().to_string()),
        "nodes": head.meshes.iter().map(|h| h.node.node).collect::<Vec<_>>(),
        "meshes": head.meshes.iter().map(|h| h.node.mesh).collect::<Vec<_>>(),
        "first_target": head.meshes[0].own_targets,
        "targets": ours,
        "file_unit_m": head.file_unit_m,
    });
    extras.insert("facebake".into(), provenance);
    let bin = append_data(&mut json, user, b, bin_uri, &origin)?;
    Ok((json, bin))
}

/// Weights (the mesh's and its nodes') and target names extended with zeros and
/// facebake's names; the target records stored for validation.
fn extend_mesh(json: &mut Value, hm: &HeadMesh, baked: &Baked, origin: &str) -> Result<()> {
    let m = hm.node.mesh;
    let own = hm.own_targets;
    let zeros = vec![json!(0.0); baked.targets.len()];
    {
        let (at, holder) = (format!("meshes[{m}]"), &mut json["meshes"][m]);
        match &mut holder["weights"] {
            Value::Array(w) => w.extend(zeros.iter().cloned()),
            Value::Null => holder["weights"] = Value::Array(vec![json!(0.0); own + baked.targets.len()]),
            _ => return Err(json_type_error(origin, &format!("{at}.weights"), "an array")),
        }
        let extras = object(holder, "extras", origin, &at)?;
        let names = extras
            .entry("targetNames")
            .or_insert_with(|| Value::Array((0..own).map(|i| json!(format!("target {i}"))).collect()));
        names
            .as_array_mut()
            .ok_or_else(|| json_type_error(origin, &format!("{at}.extras.targetNames"), "an array"))?
            .extend(baked.targets.iter().map(|t| json!(t.name)));
        let records: Vec<Value> =
            baked.targets.iter().map(|t| json!({ "name": t.name, "set": t.set, "pose": t.pose })).collect();
        extras.insert("facebake".into(), json!({ "targets": records, "first_target": own }));
    }
    if let Some(nodes) = json["nodes"].as_array_mut() {
        for (n, node) in nodes.iter_mut().enumerate() {
            if node["mesh"].as_u64() == Some(m as u64) {
                match node.get_mut("weights") {
                    Some(Value::Array(w)) => w.extend(zeros.iter().cloned()),
                    None => {}
                    Some(_) => return Err(json_type_error(origin, &format!("nodes[{n}].weights"), "an array")),
                }
            }
        }
    }
    Ok(())
}

/// Each clip as an animation: one sampler, a channel per head node.
fn add_clips(json: &mut Value, b: &mut Builder, head: &Head, baked: &Baked, interpolation: Interpolation, base: usize) {
    if baked.clips.is_empty() {
        return;
    }
    let own = head.meshes[0].own_targets;
    let mut added = Vec::new();
    for (clip, keys) in &baked.clips {
        let c = SampledClip { clip, keys, interpolation };
        let mut anim = gltf::animation(b, &c, head.meshes[0].node.node, own);
        for key in ["input", "output"] {
            anim["samplers"][0][key] = json!(anim["samplers"][0][key].as_u64().unwrap_or(0) as usize + base);
        }
        let channels = anim["channels"].as_array_mut().expect("one channel");
        for hm in &head.meshes[1..] {
            channels.push(json!({ "sampler": 0, "target": { "node": hm.node.node, "path": "weights" } }));
        }
        added.push(anim);
    }
    match json["animations"].as_array_mut() {
        Some(a) => a.extend(added),
        None => json["animations"] = Value::Array(added),
    }
}

/// The builder's views and accessors appended after the file's own, its bytes
/// after the GLB's chunk (buffer 0) or as a new buffer `bin_uri` (`.gltf`).
fn append_data(json: &mut Value, user: &UserFile, b: Builder, bin_uri: &str, origin: &str) -> Result<Vec<u8>> {
    let view_base = array_len(json, "bufferViews", origin)?;
    let buffer_count = array_len(json, "buffers", origin)?;
    let (buffer, byte_base, bin) = if user.glb {
        if buffer_count > 0 && !json["buffers"][0]["uri"].is_null() {
            return Err(Error::input(
                origin,
                "buffers[0] has a uri, so this GLB keeps no data in its binary chunk; re-save it with its data inside",
            ));
        }
        let mut bin = user.bin.clone();
        bin.resize(bin.len().next_multiple_of(4), 0);
        let start = bin.len();
        bin.extend_from_slice(&b.bin);
        if buffer_count == 0 {
            json["buffers"] = json!([{}]);
        }
        json["buffers"][0]["byteLength"] = json!(bin.len());
        (0, start, bin)
    } else {
        if json["buffers"].is_null() {
            json["buffers"] = json!([]);
        }
        let buffers = json["buffers"].as_array_mut().expect("checked an array");
        buffers.push(json!({ "byteLength": b.bin.len(), "uri": bin_uri }));
        (buffer_count, 0, b.bin)
    };
    let mut views = b.views;
    for v in &mut views {
        v["buffer"] = json!(buffer);
        v["byteOffset"] = json!(v["byteOffset"].as_u64().unwrap_or(0) as usize + byte_base);
    }
    let mut accessors = b.accessors;
    let shift = |v: Option<&mut Value>| {
        if let Some(v) = v {
            *v = json!(v.as_u64().unwrap_or(0) as usize + view_base);
        }
    };
    for a in &mut accessors {
        shift(a.get_mut("bufferView"));
        if let Some(sparse) = a.get_mut("sparse") {
            for part in ["indices", "values"] {
                shift(sparse.get_mut(part).and_then(|p| p.get_mut("bufferView")));
            }
        }
    }
    for (key, added) in [("bufferViews", views), ("accessors", accessors)] {
        match json[key].as_array_mut() {
            Some(a) => a.extend(added),
            None => json[key] = Value::Array(added),
        }
    }
    Ok(bin)
}

pub mod vrm;
