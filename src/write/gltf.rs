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

use ahash::AHashMap as HashMap;
use std::io::Write;
use std::sync::Mutex;

use glam::DVec3;
use rayon::prelude::*;
use serde_json::{json, Value};

use crate::bake::clips::Clip;
use crate::bake::keys::{Interpolation, Keys};
use crate::bake::targets::Target;
use crate::input::mesh::{Group, Mesh, Rows, VertexFaces};
use crate::model::SparseField;
use crate::write::palette::{Albedo, Part};

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_SHORT: u32 = 5123;
const UNSIGNED_INT: u32 = 5125;
/// Byte stride of the zero base view of sparse targets (see [`Builder::zeros`]).
const ZERO_STRIDE: usize = 16;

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
pub(crate) struct Builder {
    pub(crate) dense: bool,
    /// Elements of the largest primitive: the length of the zero base view.
    largest: usize,
    /// The zero-filled base views shared by the sparse targets, with their lengths.
    zeros: Vec<(usize, usize)>,
    pub(crate) bin: Vec<u8>,
    pub(crate) views: Vec<Value>,
    pub(crate) accessors: Vec<Value>,
}

impl Builder {
    /// An empty builder; `largest` is the most vertices of any primitive it writes.
    pub(crate) fn new(dense: bool, largest: usize) -> Builder {
        Builder { dense, largest, ..Builder::default() }
    }

    /// A buffer view of the bytes `write` appends to the buffer (straight into it,
    /// no copy), 4-byte aligned.
    fn view(&mut self, target: Option<u32>, write: impl FnOnce(&mut Vec<u8>)) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let start = self.bin.len();
        write(&mut self.bin);
        let mut v = json!({ "buffer": 0, "byteOffset": start, "byteLength": self.bin.len() - start });
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        self.views.push(v);
        self.views.len() - 1
    }

    fn accessor(&mut self, a: Value) -> usize {
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    pub(crate) fn floats(&mut self, data: &[f32], kind: &str, target: Option<u32>, min_max: bool) -> usize {
        let width = components(kind);
        let view = self.view(target, |bin| put_f32(bin, data.iter().copied()));
        let mut a = json!({ "bufferView": view, "componentType": FLOAT, "count": data.len() / width, "type": kind });
        if min_max {
            let (lo, hi) = bounds(data.chunks_exact(width), width);
            a["min"] = json!(lo);
            a["max"] = json!(hi);
        }
        self.accessor(a)
    }

    fn indices(&mut self, data: impl Iterator<Item = u32> + Clone, target: Option<u32>) -> (usize, u32) {
        let mut component = UNSIGNED_SHORT;
        let view = self.view(target, |bin| component = put_indices(bin, data));
        (view, component)
    }

    /// The view of zeros that sparse targets start from, made on first use for the
    /// largest primitive and shared by all (another is made only for a primitive
    /// longer than `largest`). glTF allows a sparse accessor without a bufferView
    /// (zeros implied), but Godot 3 then reads the unlisted vertices at twice their
    /// rest position. Its stride is 16 bytes, not the 12 of a VEC3: Babylon.js
    /// writes sparse values into a tightly packed float view in place, so every
    /// target sharing it would get the others' values; with a wider stride it
    /// copies (docs/ENGINES.md).
    fn zeros(&mut self, count: usize) -> usize {
        if let Some(&(view, _)) = self.zeros.iter().find(|z| z.1 >= count) {
            return view;
        }
        let elements = self.largest.max(count);
        let bytes = elements * ZERO_STRIDE;
        let view = self.view(Some(ARRAY_BUFFER), |bin| bin.resize(bin.len() + bytes, 0));
        self.views[view]["byteStride"] = json!(ZERO_STRIDE);
        self.zeros.push((view, elements));
        view
    }

    /// A target attribute encoded by [`Delta::new`]: its bytes appended, its
    /// accessor made.
    pub(crate) fn delta(&mut self, d: Delta) -> usize {
        let mut a = match d.sparse {
            None => {
                let view = self.view(Some(ARRAY_BUFFER), |bin| bin.extend_from_slice(&d.values));
                json!({ "bufferView": view, "componentType": FLOAT, "count": d.count, "type": "VEC3" })
            }
            Some((entries, component)) => {
                let base = self.zeros(d.count);
                let iv = self.view(None, |bin| bin.extend_from_slice(&d.indices));
                let vv = self.view(None, |bin| bin.extend_from_slice(&d.values));
                json!({ "bufferView": base, "componentType": FLOAT, "count": d.count, "type": "VEC3", "sparse": {
                    "count": entries,
                    "indices": { "bufferView": iv, "componentType": component },
                    "values": { "bufferView": vv } } })
            }
        };
        if let Some((lo, hi)) = d.bounds {
            a["min"] = json!(lo);
            a["max"] = json!(hi);
        }
        self.accessor(a)
    }
}

/// A VEC3 target attribute's bytes and bounds, encoded apart from the buffer (in
/// parallel, target by target) and appended by [`Builder::delta`].
pub(crate) struct Delta {
    /// Elements of the attribute.
    count: usize,
    /// Sparse: entries stored and the indices' component type; `None`: dense.
    sparse: Option<(usize, u32)>,
    indices: Vec<u8>,
    values: Vec<u8>,
    bounds: Option<(Vec<f32>, Vec<f32>)>,
}

impl Delta {
    /// `count` elements given as `(element, value)` pairs, elements ascending (zero
    /// elsewhere): sparse when that is smaller than dense (one zero entry when
    /// nothing moves), dense always when `dense`.
    pub(crate) fn new(count: usize, values: &[(u32, [f32; 3])], dense: bool, with_bounds: bool) -> Delta {
        let moved = || values.iter().filter(|(_, d)| *d != [0.0; 3]);
        let moved_count = moved().count();
        let (mut indices, mut bytes) = (Vec::new(), Vec::new());
        let sparse = if dense || (moved_count > 0 && moved_count * 16 >= count * 12) {
            bytes.resize(count * 12, 0);
            for &(i, d) in values {
                let at = i as usize * 12;
                put_f32_at(&mut bytes[at..at + 12], d);
            }
            None
        } else if moved_count == 0 {
            // Sparse with one explicit zero: some readers (the gltf crate among them)
            // reject accessors that have neither a bufferView nor sparse data.
            let component = put_indices(&mut indices, std::iter::once(0));
            put_f32(&mut bytes, [0.0; 3].into_iter());
            Some((1, component))
        } else {
            let component = put_indices(&mut indices, moved().map(|m| m.0));
            bytes.reserve_exact(moved_count * 12);
            put_f32(&mut bytes, moved().flat_map(|m| m.1));
            Some((moved_count, component))
        };
        let bounds = with_bounds.then(|| bounds(with_zeros(count, values), 3));
        Delta { count, sparse, indices, values: bytes, bounds }
    }
}

/// Appends `data` to `bin` as little-endian u16 when every index fits, else u32;
/// the glTF component type used.
fn put_indices(bin: &mut Vec<u8>, data: impl Iterator<Item = u32> + Clone) -> u32 {
    let narrow = data.clone().all(|i| i < u16::MAX as u32);
    bin.reserve(data.clone().count() * if narrow { 2 } else { 4 });
    if narrow {
        data.for_each(|i| bin.extend_from_slice(&(i as u16).to_le_bytes()));
        UNSIGNED_SHORT
    } else {
        data.for_each(|i| bin.extend_from_slice(&i.to_le_bytes()));
        UNSIGNED_INT
    }
}

/// A sparse VEC3 attribute's values in element order, each run of the zeros
/// between them as one zero: all [`bounds`] needs, as min and max ignore repeats.
fn with_zeros(count: usize, values: &[(u32, [f32; 3])]) -> impl Iterator<Item = &[f32]> {
    static ZERO: [f32; 3] = [0.0; 3];
    let mut next = 0;
    let tail = values.last().map_or(0, |v| v.0 as usize + 1) < count;
    values
        .iter()
        .flat_map(move |(i, d)| {
            let gap = *i > next;
            next = i + 1;
            gap.then_some(&ZERO[..]).into_iter().chain(std::iter::once(&d[..]))
        })
        .chain(tail.then_some(&ZERO[..]))
}

fn components(kind: &str) -> usize {
    match kind {
        "SCALAR" => 1,
        "VEC2" => 2,
        "VEC3" => 3,
        _ => 4,
    }
}

/// Appends `data` to `bin` as little-endian float32.
fn put_f32(bin: &mut Vec<u8>, data: impl Iterator<Item = f32>) {
    bin.reserve(data.size_hint().0 * 4);
    data.for_each(|f| bin.extend_from_slice(&f.to_le_bytes()));
}

/// Writes `d` into the 12 bytes `at` as little-endian float32.
fn put_f32_at(at: &mut [u8], d: [f32; 3]) {
    for (bytes, x) in at.chunks_exact_mut(4).zip(d) {
        bytes.copy_from_slice(&x.to_le_bytes());
    }
}

/// Per-component min and max of the stored float32 values, element by element.
fn bounds<'a>(elements: impl Iterator<Item = &'a [f32]>, width: usize) -> (Vec<f32>, Vec<f32>) {
    let mut lo = vec![f32::INFINITY; width];
    let mut hi = vec![f32::NEG_INFINITY; width];
    for chunk in elements {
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

/// A primitive's glTF vertices of each mesh vertex.
struct Copies(Rows);

impl Copies {
    fn new(vertex_count: usize, split: &Split) -> Copies {
        Copies(Rows::new(vertex_count, split.vertex.iter().enumerate().map(|(g, &v)| (v, g as u32))))
    }

    fn of(&self, v: u32) -> &[u32] {
        self.0.of(v)
    }

    /// `(mesh vertex, value)` pairs on the primitive's vertices as `(glTF vertex,
    /// value)` pairs, ascending: each mesh vertex's copies, with its value.
    fn values(&self, moved: impl Iterator<Item = (u32, [f32; 3])>, gather: &mut Gather) -> Vec<(u32, [f32; 3])> {
        for (v, x) in moved {
            for &g in self.of(v) {
                gather.set[g as usize / 64] |= 1 << (g % 64);
                gather.value[g as usize] = x;
            }
        }
        let mut out = Vec::new();
        for (w, word) in gather.set.iter_mut().enumerate() {
            while *word != 0 {
                let g = w * 64 + word.trailing_zeros() as usize;
                out.push((g as u32, gather.value[g]));
                *word &= *word - 1;
            }
        }
        out
    }
}

/// Working space of [`Copies::values`], per glTF vertex a bit (clear between
/// calls) and a value: the pairs come out in vertex order without a sort.
struct Gather {
    set: Vec<u64>,
    value: Vec<[f32; 3]>,
}

impl Gather {
    fn new(count: usize) -> Gather {
        Gather { set: vec![0; count.div_ceil(64)], value: vec![[0.0; 3]; count] }
    }
}

/// Working space of [`normal_deltas`], per mesh vertex a displacement (zero
/// between calls) and a mark, per face a mark and its normal (marks clear between
/// calls).
struct Scratch {
    displacement: Vec<DVec3>,
    near: Vec<bool>,
    face_done: Vec<bool>,
    face_normal: Vec<DVec3>,
}

impl Scratch {
    fn new(mesh: &Mesh) -> Scratch {
        let (n, f) = (mesh.positions.len(), mesh.face_count());
        Scratch {
            displacement: vec![DVec3::ZERO; n],
            near: vec![false; n],
            face_done: vec![false; f],
            face_normal: vec![DVec3::ZERO; f],
        }
    }
}

/// One working space per worker thread, made on first use and reused by every
/// later task of that thread (instead of one per task: they are sized by the mesh).
struct PerThread<T>(Vec<Mutex<Option<T>>>);

impl<T> PerThread<T> {
    fn new() -> PerThread<T> {
        PerThread((0..rayon::current_num_threads()).map(|_| Mutex::new(None)).collect())
    }

    fn with<R>(&self, make: impl FnOnce() -> T, work: impl FnOnce(&mut T) -> R) -> R {
        let i = rayon::current_thread_index().unwrap_or(0) % self.0.len();
        let mut slot = self.0[i].lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        work(slot.get_or_insert_with(make))
    }
}

/// `group`'s glTF vertices: one per (mesh vertex, UV) pair, or with `own_uvs` (the
/// eyes, whose coordinates come from their positions) one per mesh vertex.
fn split(mesh: &Mesh, group: &Group, own_uvs: bool) -> Split {
    let mut index: HashMap<(u32, Option<u32>), u32> = HashMap::new();
    let mut s = Split { vertex: Vec::new(), uv: Vec::new(), triangles: Vec::new() };
    for f in group.faces.start as usize..group.faces.end as usize {
        let corners: Vec<u32> = (mesh.face_start[f]..mesh.face_start[f + 1])
            .map(|c| {
                let uv = if own_uvs { None } else { mesh.corner_uv.get(c as usize).copied() };
                let key = (mesh.corner_vertex[c as usize], uv);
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

/// The material of `part`; a painted part samples texture `texture`.
fn material(part: Part, texture: Option<usize>) -> Value {
    let [r, g, b] = if texture.is_some() { [1.0; 3] } else { part.albedo() };
    let mut m = json!({ "name": part.name(), "pbrMetallicRoughness": {
        "baseColorFactor": [r, g, b, 1.0], "metallicFactor": 0.0, "roughnessFactor": part.roughness() } });
    if let Some(i) = texture {
        m["pbrMetallicRoughness"]["baseColorTexture"] = json!({ "index": i });
    }
    m
}

/// A texture of `albedo`, `width` × `height`, as an 8-bit sRGB PNG.
fn texture_png((albedo, width, height): (Albedo, u32, u32)) -> Vec<u8> {
    let texels = crate::write::palette::texture(width, height, albedo);
    let rgb = texels.iter().flat_map(|c| c.to_array().map(crate::render::linear_to_srgb)).collect();
    let mut png = Vec::new();
    crate::render::Image { width, height, rgb }.write_png(&mut png).expect("encoding into memory does not fail");
    png
}

/// The asset as glTF JSON and its binary buffer.
pub fn build(asset: &Asset) -> (Value, Vec<u8>) {
    let mesh = asset.mesh;
    let unit = mesh.unit_m;
    let rest_normals = mesh.vertex_normals(&mesh.positions);
    let target_normals = target_normals(mesh, asset.targets, &rest_normals);
    let painted_groups = crate::write::palette::painted_groups(mesh);
    let drawn = || mesh.groups.iter().zip(&painted_groups).filter(|(g, _)| !g.faces.is_empty());
    let splits: Vec<Split> = drawn().map(|(group, own)| split(mesh, group, own.is_some())).collect();
    let largest = splits.iter().map(|s| s.vertex.len()).max().unwrap_or(0);
    let mut b = Builder::new(asset.dense, largest);
    let mut primitives = Vec::new();
    // The parts with a texture, in material order: each one's index is its texture's.
    let painted: Vec<(Part, (Albedo, u32, u32))> = Part::ALL
        .into_iter()
        .filter(|p| drawn().any(|(g, uv)| uv.is_some() && Part::of_group(&g.name) == *p))
        .filter_map(|p| Some((p, p.texture()?)))
        .collect();
    // The mouth's lining (skin hidden at rest round the lips: cavity_vertices)
    // darkened to the cavity's colour by COLOR_0, which glTF multiplies into the
    // base colour: the inside of an open mouth reads dark behind the teeth in every
    // engine.
    let mut lining = vec![false; mesh.positions.len()];
    crate::write::palette::cavity_vertices(mesh).into_iter().for_each(|v| lining[v as usize] = true);
    let cavity = crate::write::palette::cavity_tint();
    for ((group, own), s) in drawn().zip(splits) {
        let part = Part::of_group(&group.name);
        let pos: Vec<f32> =
            s.vertex.iter().flat_map(|&v| (mesh.positions[v as usize] * unit).as_vec3().to_array()).collect();
        let nrm: Vec<f32> = s.vertex.iter().flat_map(|&v| rest_normals[v as usize].as_vec3().to_array()).collect();
        let mut attributes = json!({
            "POSITION": b.floats(&pos, "VEC3", Some(ARRAY_BUFFER), true),
            "NORMAL": b.floats(&nrm, "VEC3", Some(ARRAY_BUFFER), false),
        });
        // A painted part's own coordinates for its texture (hm08's eyes and teeth
        // map to corners of the body's atlas); the mesh's elsewhere.
        if let Some(own) = own {
            // painted_groups: a painted group's faces use its own vertices only.
            let uv: Vec<f32> = s.vertex.iter().flat_map(|&v| own[(v - group.vertices.start) as usize]).collect();
            attributes["TEXCOORD_0"] = json!(b.floats(&uv, "VEC2", Some(ARRAY_BUFFER), false));
        } else if s.uv.iter().all(Option::is_some) && !mesh.uvs.is_empty() {
            let uv: Vec<f32> =
                s.uv.iter()
                    .flat_map(|t| {
                        let [u, v] = mesh.uvs[t.expect("checked") as usize];
                        [u, 1.0 - v]
                    })
                    .collect();
            attributes["TEXCOORD_0"] = json!(b.floats(&uv, "VEC2", Some(ARRAY_BUFFER), false));
        }
        if part == Part::Skin && s.vertex.iter().any(|&v| lining[v as usize]) {
            let tint: Vec<f32> =
                s.vertex.iter().flat_map(|&v| if lining[v as usize] { cavity } else { [1.0; 3] }).collect();
            attributes["COLOR_0"] = json!(b.floats(&tint, "VEC3", Some(ARRAY_BUFFER), false));
        }
        let (iview, itype) = b.indices(s.triangles.iter().copied(), Some(ELEMENT_ARRAY_BUFFER));
        let indices = b.accessor(
            json!({ "bufferView": iview, "componentType": itype, "count": s.triangles.len(), "type": "SCALAR" }),
        );
        let copies = Copies::new(mesh.positions.len(), &s);
        let count = s.vertex.len();
        let mut targets = Vec::new();
        // A few targets at a time in parallel: only their deltas are held at once.
        let pairs: Vec<_> = asset.targets.iter().zip(&target_normals).collect();
        let gather = PerThread::new();
        let dense = b.dense;
        for chunk in pairs.chunks(16) {
            let deltas: Vec<_> = chunk
                .par_iter()
                .map(|(t, tn)| {
                    gather.with(
                        || Gather::new(count),
                        |g| {
                            let positions = t.field.iter().map(|(v, d)| (v, (d * unit).as_vec3().to_array()));
                            let (dp, dn) = (copies.values(positions, g), copies.values(tn.iter().copied(), g));
                            (Delta::new(count, &dp, dense, true), Delta::new(count, &dn, dense, false))
                        },
                    )
                })
                .collect();
            for (dp, dn) in deltas {
                targets.push(json!({ "POSITION": b.delta(dp), "NORMAL": b.delta(dn) }));
            }
        }
        let mut prim = json!({ "indices": indices, "material": Part::ALL.iter().position(|p| *p == part).expect("every part has a material"), "mode": 4,
            "extras": { "facebake": { "group": group.name } } });
        // Large values are moved in (`json!` would copy them through `to_value`).
        prim["attributes"] = attributes;
        if !targets.is_empty() {
            prim["targets"] = Value::Array(targets);
        }
        primitives.push(prim);
    }
    let names: Vec<&str> = asset.targets.iter().map(|t| t.name.as_str()).collect();
    let records: Vec<Value> =
        asset.targets.iter().map(|t| json!({ "name": t.name, "set": t.set, "pose": t.pose })).collect();
    let mut gltf_mesh = json!({ "name": "head", "extras": { "targetNames": names } });
    gltf_mesh["primitives"] = Value::Array(primitives);
    gltf_mesh["extras"]["facebake"] = json!({});
    gltf_mesh["extras"]["facebake"]["targets"] = Value::Array(records);
    if !asset.targets.is_empty() {
        gltf_mesh["weights"] = json!(vec![0.0; asset.targets.len()]);
    }
    let animations: Vec<Value> = asset.clips.iter().map(|c| animation(&mut b, c, 0, 0)).collect();
    let mut root = json!({
        "asset": { "version": "2.0", "generator": concat!("facebake ", env!("CARGO_PKG_VERSION")),
            "copyright": "mesh: MakeHuman hm08 (CC0 1.0) unless a user mesh was baked",
            "extras": { "facebake": asset.provenance } },
        "scene": 0,
        "scenes": [{ "name": "facebake", "nodes": [0] }],
        "nodes": [{ "name": "head", "mesh": 0 }],
        "materials": Part::ALL.map(|p| material(p, painted.iter().position(|(q, _)| *q == p))),
    });
    if !painted.is_empty() {
        let mut images = Vec::new();
        for (part, texture) in &painted {
            let png = texture_png(*texture);
            let view = b.view(None, |bin| bin.extend_from_slice(&png));
            images.push(json!({ "name": part.name(), "bufferView": view, "mimeType": "image/png" }));
        }
        let textures: Vec<Value> = painted
            .iter()
            .enumerate()
            .map(|(i, (p, _))| json!({ "name": p.name(), "sampler": 0, "source": i }))
            .collect();
        root["images"] = Value::Array(images);
        root["samplers"] = json!([{ "magFilter": 9729, "minFilter": 9987, "wrapS": 33071, "wrapT": 33071 }]);
        root["textures"] = Value::Array(textures);
    }
    root["meshes"] = Value::Array(vec![gltf_mesh]);
    if !animations.is_empty() {
        root["animations"] = Value::Array(animations);
    }
    root["accessors"] = Value::Array(b.accessors);
    root["bufferViews"] = Value::Array(b.views);
    root["buffers"] = json!([{ "byteLength": b.bin.len() }]);
    (root, b.bin)
}

/// Every target's normal deltas on `mesh` (whose rest normals are `rest_normals`),
/// targets in parallel.
pub(crate) fn target_normals(mesh: &Mesh, targets: &[Target], rest_normals: &[DVec3]) -> Vec<NormalDeltas> {
    let faces = mesh.vertex_faces();
    let scratch = PerThread::new();
    targets
        .par_iter()
        .map(|t| scratch.with(|| Scratch::new(mesh), |s| normal_deltas(mesh, &faces, rest_normals, &t.field, s)))
        .collect()
}

/// A target's normal deltas as stored: `(mesh vertex, float32 delta)`, vertices
/// ascending (16 bytes per entry).
pub(crate) type NormalDeltas = Vec<(u32, [f32; 3])>;

/// The normal at `field` minus the rest normal, sparse: recomputed only for the
/// vertices that share a face with a moved one (the others' faces do not change,
/// so their delta is exactly zero), zero deltas left out; rounded to float32 as
/// the file stores them.
fn normal_deltas(
    mesh: &Mesh,
    faces: &VertexFaces,
    rest_normals: &[DVec3],
    field: &SparseField,
    scratch: &mut Scratch,
) -> NormalDeltas {
    let mut near = Vec::new();
    for &f in field.vertices.iter().flat_map(|&v| faces.of(v)) {
        for &u in mesh.face(f as usize) {
            if !scratch.near[u as usize] {
                scratch.near[u as usize] = true;
                near.push(u);
            }
        }
    }
    near.sort_unstable();
    for (v, d) in field.iter() {
        scratch.displacement[v as usize] = d;
    }
    // Each face's normal once, for all of its vertices.
    let Scratch { displacement, face_done, face_normal, .. } = &mut *scratch;
    let posed = |u: u32| mesh.positions[u as usize] + displacement[u as usize];
    let mut done = Vec::new();
    let mut out = Vec::new();
    for &v in &near {
        let normal = Mesh::vertex_normal_of(faces, v, |f| {
            if !face_done[f as usize] {
                face_done[f as usize] = true;
                face_normal[f as usize] = mesh.face_normal(f as usize, posed);
                done.push(f);
            }
            face_normal[f as usize]
        });
        let normal = mesh.along_crowns(v, normal);
        let delta = normal - rest_normals[v as usize];
        if delta != DVec3::ZERO {
            out.push((v, delta.as_vec3().to_array()));
        }
    }
    for f in done {
        face_done[f as usize] = false;
    }
    for &v in &field.vertices {
        scratch.displacement[v as usize] = DVec3::ZERO;
    }
    for &u in &near {
        scratch.near[u as usize] = false;
    }
    out
}

/// Clip `c` as an animation of node `node`'s weights, each key's values after
/// `leading` zero weights (the node's mesh's own targets before facebake's).
pub(crate) fn animation(b: &mut Builder, c: &SampledClip, node: usize, leading: usize) -> Value {
    let times: Vec<f32> = c.keys.times.iter().map(|&t| t as f32).collect();
    let input = b.floats(&times, "SCALAR", None, true);
    let mut out: Vec<f32> = Vec::new();
    for (i, values) in c.keys.values.iter().enumerate() {
        match &c.keys.tangents {
            Some(tangents) => {
                for block in [&tangents[i].0, values, &tangents[i].1] {
                    out.extend(std::iter::repeat_n(0.0, leading));
                    out.extend(block.iter().map(|&x| x as f32));
                }
            }
            None => {
                out.extend(std::iter::repeat_n(0.0, leading));
                out.extend(values.iter().map(|&x| x as f32));
            }
        }
    }
    let output = b.floats(&out, "SCALAR", None, false);
    let interpolation = match c.interpolation {
        Interpolation::Linear => "LINEAR",
        Interpolation::Cubicspline => "CUBICSPLINE",
    };
    json!({ "name": c.clip.name,
        "samplers": [{ "input": input, "output": output, "interpolation": interpolation }],
        "channels": [{ "sampler": 0, "target": { "node": node, "path": "weights" } }],
        "extras": { "facebake": { "clip": c.clip } } })
}

/// Writes a binary glTF (GLB) file of `json` and `bin` to `w`, the buffer as it
/// is (no copy of it is made).
pub fn write_glb(w: &mut dyn Write, json: &Value, bin: &[u8]) -> std::io::Result<()> {
    let mut j = serde_json::to_vec(json).expect("JSON serialises");
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let padding = bin.len().next_multiple_of(4) - bin.len();
    let total = 12 + 8 + j.len() + 8 + bin.len() + padding;
    w.write_all(b"glTF")?;
    w.write_all(&2u32.to_le_bytes())?;
    w.write_all(&(total as u32).to_le_bytes())?;
    w.write_all(&(j.len() as u32).to_le_bytes())?;
    w.write_all(b"JSON")?;
    w.write_all(&j)?;
    w.write_all(&((bin.len() + padding) as u32).to_le_bytes())?;
    w.write_all(b"BIN\0")?;
    w.write_all(bin)?;
    w.write_all(&[0; 3][..padding])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sparse_bounds_are_the_dense_bounds() {
        let values = [(1, [1.0, -2.0, 0.5]), (2, [-3.0, 4.0, 0.25]), (5, [0.5, 0.5, -0.5])];
        for count in [6, 7, 9] {
            let mut flat = vec![0.0f32; count * 3];
            for &(i, d) in &values {
                flat[i as usize * 3..i as usize * 3 + 3].copy_from_slice(&d);
            }
            assert_eq!(bounds(with_zeros(count, &values), 3), bounds(flat.chunks_exact(3), 3), "{count}");
        }
        assert_eq!(bounds(with_zeros(6, &values), 3), (vec![-3.0, -2.0, -0.5], vec![1.0, 4.0, 0.5]));
        // Moved everywhere: no zero is added.
        let all = [(0, [1.0, 1.0, 1.0]), (1, [2.0, 2.0, 2.0])];
        assert_eq!(bounds(with_zeros(2, &all), 3), (vec![1.0; 3], vec![2.0; 3]));
    }
}
