//! Writer: glTF 2.0 (binary `.glb`, or `.gltf` + `.bin`) with morph targets and
//! weight animations (glTF 2.0 specification §3.7.2.2 morph targets, §3.8
//! animations, §3.6.2.3 sparse accessors, Binary glTF §4.4).
//!
//! One mesh, one primitive per mesh group (skin, eyes, teeth, tongue), every
//! primitive with the same targets: POSITION and NORMAL deltas as float32, sparse
//! where a target moves a minority of the primitive's vertices. Positions in metres,
//! +Y up, face towards +Z. Names go to `mesh.extras.targetNames`; what each target
//! and clip was made from goes to `extras.facebake`, so `validate` can recompute it.
//! This is the only module that knows glTF's JSON layout.

use std::collections::HashMap;

use glam::DVec3;
use rayon::prelude::*;
use serde_json::{json, Value};

use crate::bake::clips::Clip;
use crate::bake::keys::{Interpolation, Keys};
use crate::bake::targets::Target;
use crate::input::mesh::{Group, Mesh, VertexFaces};
use crate::write::palette::Part;

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_SHORT: u32 = 5123;
const UNSIGNED_INT: u32 = 5125;

/// A clip with its sampled keys.
pub struct SampledClip<'a> {
    /// The clip.
    pub clip: &'a Clip,
    /// Its keys.
    pub keys: &'a Keys,
    /// Their interpolation.
    pub interpolation: Interpolation,
}

/// Everything one asset holds.
pub struct Asset<'a> {
    /// The mesh at rest.
    pub mesh: &'a Mesh,
    /// Morph targets, in order.
    pub targets: &'a [Target],
    /// Animations.
    pub clips: Vec<SampledClip<'a>>,
    /// Stored as `asset.extras.facebake`.
    pub provenance: Value,
    /// Write every target densely (for comparison; sparse is the default).
    pub dense: bool,
}

/// The binary buffer and the JSON objects that point into it.
#[derive(Default)]
struct Builder {
    dense: bool,
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Builder {
    fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let mut v = json!({ "buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len() });
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        self.bin.extend_from_slice(bytes);
        self.views.push(v);
        self.views.len() - 1
    }

    fn accessor(&mut self, a: Value) -> usize {
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    fn floats(&mut self, data: &[f32], kind: &str, target: Option<u32>, min_max: bool) -> usize {
        let width = components(kind);
        let view = self.view(&f32_bytes(data), target);
        let mut a = json!({ "bufferView": view, "componentType": FLOAT, "count": data.len() / width, "type": kind });
        if min_max {
            let (lo, hi) = bounds(data, width);
            a["min"] = json!(lo);
            a["max"] = json!(hi);
        }
        self.accessor(a)
    }

    fn indices(&mut self, data: &[u32], target: Option<u32>) -> (usize, u32) {
        if data.iter().all(|&i| i < u16::MAX as u32) {
            let bytes: Vec<u8> = data.iter().flat_map(|&i| (i as u16).to_le_bytes()).collect();
            (self.view(&bytes, target), UNSIGNED_SHORT)
        } else {
            let bytes: Vec<u8> = data.iter().flat_map(|i| i.to_le_bytes()).collect();
            (self.view(&bytes, target), UNSIGNED_INT)
        }
    }

    /// A VEC3 target attribute of `count` elements: sparse when that is smaller
    /// than dense (one zero entry when nothing moves).
    fn vec3_delta(&mut self, values: &[[f32; 3]], with_bounds: bool) -> usize {
        let count = values.len();
        let moved: Vec<u32> = (0..count as u32).filter(|&i| values[i as usize] != [0.0; 3]).collect();
        let flat: Vec<f32> = values.iter().flatten().copied().collect();
        let mut a = if self.dense {
            let view = self.view(&f32_bytes(&flat), Some(ARRAY_BUFFER));
            json!({ "bufferView": view, "componentType": FLOAT, "count": count, "type": "VEC3" })
        } else if moved.is_empty() {
            // Sparse with one explicit zero: some readers (the gltf crate among them)
            // reject accessors that have neither a bufferView nor sparse data.
            let (iv, ity) = self.indices(&[0], None);
            let vv = self.view(&f32_bytes(&[0.0; 3]), None);
            json!({ "componentType": FLOAT, "count": count, "type": "VEC3", "sparse": {
                "count": 1,
                "indices": { "bufferView": iv, "componentType": ity },
                "values": { "bufferView": vv } } })
        } else if moved.len() * 16 < count * 12 {
            let (iv, ity) = self.indices(&moved, None);
            let sub: Vec<f32> = moved.iter().flat_map(|&i| values[i as usize]).collect();
            let vv = self.view(&f32_bytes(&sub), None);
            json!({ "componentType": FLOAT, "count": count, "type": "VEC3", "sparse": {
                "count": moved.len(),
                "indices": { "bufferView": iv, "componentType": ity },
                "values": { "bufferView": vv } } })
        } else {
            let view = self.view(&f32_bytes(&flat), Some(ARRAY_BUFFER));
            json!({ "bufferView": view, "componentType": FLOAT, "count": count, "type": "VEC3" })
        };
        if with_bounds {
            let (lo, hi) = bounds(&flat, 3);
            a["min"] = json!(lo);
            a["max"] = json!(hi);
        }
        self.accessor(a)
    }
}

fn components(kind: &str) -> usize {
    match kind {
        "SCALAR" => 1,
        "VEC2" => 2,
        "VEC3" => 3,
        _ => 4,
    }
}

fn f32_bytes(data: &[f32]) -> Vec<u8> {
    data.iter().flat_map(|f| f.to_le_bytes()).collect()
}

/// Per-component min and max of the stored float32 values.
fn bounds(data: &[f32], width: usize) -> (Vec<f32>, Vec<f32>) {
    let mut lo = vec![f32::INFINITY; width];
    let mut hi = vec![f32::NEG_INFINITY; width];
    for chunk in data.chunks_exact(width) {
        for (i, &x) in chunk.iter().enumerate() {
            lo[i] = lo[i].min(x);
            hi[i] = hi[i].max(x);
        }
    }
    (lo, hi)
}

/// One primitive's vertices: each (mesh vertex, UV) pair becomes a glTF vertex.
struct Split {
    vertex: Vec<u32>,
    uv: Vec<Option<u32>>,
    triangles: Vec<u32>,
}

fn split(mesh: &Mesh, group: &Group) -> Split {
    let mut index: HashMap<(u32, Option<u32>), u32> = HashMap::new();
    let mut s = Split { vertex: Vec::new(), uv: Vec::new(), triangles: Vec::new() };
    for f in group.faces.start as usize..group.faces.end as usize {
        let corners: Vec<u32> = (mesh.face_start[f]..mesh.face_start[f + 1])
            .map(|c| {
                let key = (mesh.corner_vertex[c as usize], mesh.corner_uv.get(c as usize).copied());
                *index.entry(key).or_insert_with(|| {
                    s.vertex.push(key.0);
                    s.uv.push(key.1);
                    s.vertex.len() as u32 - 1
                })
            })
            .collect();
        for i in 1..corners.len().saturating_sub(1) {
            s.triangles.extend([corners[0], corners[i], corners[i + 1]]);
        }
    }
    s
}

fn material(part: Part) -> Value {
    let [r, g, b] = part.albedo();
    json!({ "name": part.name(), "pbrMetallicRoughness": {
        "baseColorFactor": [r, g, b, 1.0], "metallicFactor": 0.0, "roughnessFactor": part.roughness() } })
}

/// The asset as glTF JSON and its binary buffer.
pub fn build(asset: &Asset) -> (Value, Vec<u8>) {
    let mesh = asset.mesh;
    let unit = mesh.unit_m;
    let rest_normals = mesh.vertex_normals(&mesh.positions);
    let albedo = crate::write::palette::vertex_albedo(mesh);
    let faces = mesh.vertex_faces();
    let target_normals: Vec<Vec<DVec3>> =
        asset.targets.par_iter().map(|t| normal_deltas(mesh, &faces, &rest_normals, &t.displacement)).collect();
    let mut b = Builder { dense: asset.dense, ..Builder::default() };
    let mut primitives = Vec::new();
    for group in mesh.groups.iter().filter(|g| !g.faces.is_empty()) {
        let s = split(mesh, group);
        let pos: Vec<f32> =
            s.vertex.iter().flat_map(|&v| (mesh.positions[v as usize] * unit).as_vec3().to_array()).collect();
        let nrm: Vec<f32> = s.vertex.iter().flat_map(|&v| rest_normals[v as usize].as_vec3().to_array()).collect();
        let mut attributes = json!({
            "POSITION": b.floats(&pos, "VEC3", Some(ARRAY_BUFFER), true),
            "NORMAL": b.floats(&nrm, "VEC3", Some(ARRAY_BUFFER), false),
        });
        if s.uv.iter().all(Option::is_some) && !mesh.uvs.is_empty() {
            let uv: Vec<f32> =
                s.uv.iter()
                    .flat_map(|t| {
                        let [u, v] = mesh.uvs[t.expect("checked") as usize];
                        [u, 1.0 - v]
                    })
                    .collect();
            attributes["TEXCOORD_0"] = json!(b.floats(&uv, "VEC2", Some(ARRAY_BUFFER), false));
        }
        let part = Part::of_group(&group.name);
        if part == Part::Eye {
            let colors: Vec<f32> = s.vertex.iter().flat_map(|&v| albedo[v as usize]).collect();
            attributes["COLOR_0"] = json!(b.floats(&colors, "VEC3", Some(ARRAY_BUFFER), false));
        }
        let (iview, itype) = b.indices(&s.triangles, Some(ELEMENT_ARRAY_BUFFER));
        let indices = b.accessor(
            json!({ "bufferView": iview, "componentType": itype, "count": s.triangles.len(), "type": "SCALAR" }),
        );
        let targets: Vec<Value> = asset
            .targets
            .iter()
            .zip(&target_normals)
            .map(|(t, tn)| {
                let dp: Vec<[f32; 3]> =
                    s.vertex.iter().map(|&v| (t.displacement[v as usize] * unit).as_vec3().to_array()).collect();
                let dn: Vec<[f32; 3]> = s.vertex.iter().map(|&v| tn[v as usize].as_vec3().to_array()).collect();
                json!({ "POSITION": b.vec3_delta(&dp, true), "NORMAL": b.vec3_delta(&dn, false) })
            })
            .collect();
        let mut prim = json!({ "attributes": attributes, "indices": indices, "material": Part::ALL.iter().position(|p| *p == part).expect("every part has a material"), "mode": 4,
            "extras": { "facebake": { "group": group.name } } });
        if !targets.is_empty() {
            prim["targets"] = json!(targets);
        }
        primitives.push(prim);
    }
    let names: Vec<&str> = asset.targets.iter().map(|t| t.name.as_str()).collect();
    let records: Vec<Value> =
        asset.targets.iter().map(|t| json!({ "name": t.name, "set": t.set, "pose": t.pose })).collect();
    let mut gltf_mesh = json!({ "name": "head", "primitives": primitives,
        "extras": { "targetNames": names, "facebake": { "targets": records } } });
    if !asset.targets.is_empty() {
        gltf_mesh["weights"] = json!(vec![0.0; asset.targets.len()]);
    }
    let animations: Vec<Value> = asset.clips.iter().map(|c| animation(&mut b, c)).collect();
    let mut root = json!({
        "asset": { "version": "2.0", "generator": concat!("facebake ", env!("CARGO_PKG_VERSION")),
            "copyright": "mesh: MakeHuman hm08 (CC0 1.0) unless a user mesh was baked",
            "extras": { "facebake": asset.provenance } },
        "scene": 0,
        "scenes": [{ "name": "facebake", "nodes": [0] }],
        "nodes": [{ "name": "head", "mesh": 0 }],
        "meshes": [gltf_mesh],
        "materials": Part::ALL.map(material),
    });
    if !animations.is_empty() {
        root["animations"] = json!(animations);
    }
    root["accessors"] = json!(b.accessors);
    root["bufferViews"] = json!(b.views);
    root["buffers"] = json!([{ "byteLength": b.bin.len() }]);
    (root, b.bin)
}

/// Per vertex, the normal at `displacement` minus the rest normal: recomputed only
/// for the vertices that share a face with a moved one (the others' faces do not
/// change, so their delta is exactly zero).
fn normal_deltas(mesh: &Mesh, faces: &VertexFaces, rest_normals: &[DVec3], displacement: &[DVec3]) -> Vec<DVec3> {
    let mut near = vec![false; mesh.positions.len()];
    for (v, _) in displacement.iter().enumerate().filter(|(_, d)| **d != DVec3::ZERO) {
        for &f in faces.of(v as u32) {
            for &u in mesh.face(f as usize) {
                near[u as usize] = true;
            }
        }
    }
    let posed = |u: u32| mesh.positions[u as usize] + displacement[u as usize];
    (0..mesh.positions.len())
        .map(|v| if near[v] { mesh.vertex_normal(faces, v as u32, posed) - rest_normals[v] } else { DVec3::ZERO })
        .collect()
}

fn animation(b: &mut Builder, c: &SampledClip) -> Value {
    let times: Vec<f32> = c.keys.times.iter().map(|&t| t as f32).collect();
    let input = b.floats(&times, "SCALAR", None, true);
    let mut out: Vec<f32> = Vec::new();
    for (i, values) in c.keys.values.iter().enumerate() {
        match &c.keys.tangents {
            Some(tangents) => {
                out.extend(tangents[i].0.iter().map(|&x| x as f32));
                out.extend(values.iter().map(|&x| x as f32));
                out.extend(tangents[i].1.iter().map(|&x| x as f32));
            }
            None => out.extend(values.iter().map(|&x| x as f32)),
        }
    }
    let output = b.floats(&out, "SCALAR", None, false);
    let interpolation = match c.interpolation {
        Interpolation::Linear => "LINEAR",
        Interpolation::Cubicspline => "CUBICSPLINE",
    };
    json!({ "name": c.clip.name,
        "samplers": [{ "input": input, "output": output, "interpolation": interpolation }],
        "channels": [{ "sampler": 0, "target": { "node": 0, "path": "weights" } }],
        "extras": { "facebake": { "clip": c.clip } } })
}

/// A binary glTF (GLB) file.
pub fn glb(json: &Value, bin: &[u8]) -> Vec<u8> {
    let mut j = serde_json::to_vec(json).expect("JSON serialises");
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let mut bin = bin.to_vec();
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + j.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(j.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&j);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}
