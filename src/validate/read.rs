//! Re-import through the `gltf` crate (a reader independent of our writer), after
//! checking every accessor against its buffer so hostile files fail cleanly:
//! truncated or garbage GLB, accessors out of bounds, counts in the billions, URIs
//! that leave the file's folder.

use std::path::Path;

use glam::{DMat3, DMat4, DVec3};
use gltf::accessor::{DataType, Dimensions};
use gltf::Gltf;
use rayon::prelude::*;
use serde_json::Value;

use super::interp::{Interpolation, Sampler};
use crate::error::{Error, Result};
use crate::input::limits;

/// Largest accessor element count accepted (far above any face mesh).
const MAX_COUNT: usize = 1 << 26;
/// Largest file accepted, bytes.
const MAX_FILE: u64 = limits::MAX_GLTF_BYTES;
/// Largest zero-filled buffer made for accessors without data, bytes.
const MAX_ZEROS: u64 = 1 << 28;
/// Animation channel paths of glTF 2.0 itself.
const CHANNEL_PATHS: [&str; 4] = ["translation", "rotation", "scale", "weights"];
/// Required extensions that change how geometry is stored and that facebake does
/// not decode, with what to do instead.
const UNREADABLE_EXTENSIONS: [(&str, &str); 1] = [(
    "KHR_draco_mesh_compression",
    "Draco-compressed geometry, which facebake cannot decode; re-save it with meshopt compression (gltf-transform meshopt) or none",
)];
/// The extension whose bufferViews are decoded before reading.
const MESHOPT: &str = "EXT_meshopt_compression";
/// The extension whose integer attributes are converted to float32 after reading.
const QUANTIZATION: &str = "KHR_mesh_quantization";

/// One target's position and normal deltas on a primitive, sparse as glTF stores
/// them: the vertices where either is non-zero, ascending, and both there.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TargetDeltas {
    /// Vertices of the primitive, ascending.
    pub vertices: Vec<u32>,
    /// Their position deltas, metres.
    pub positions: Vec<[f32; 3]>,
    /// Their normal deltas.
    pub normals: Vec<[f32; 3]>,
}

impl TargetDeltas {
    /// Adds vertex `v` (above those already held) unless both deltas are zero.
    fn push(&mut self, v: u32, position: [f32; 3], normal: [f32; 3]) {
        if position != [0.0; 3] || normal != [0.0; 3] {
            self.vertices.push(v);
            self.positions.push(position);
            self.normals.push(normal);
        }
    }

    /// The deltas of sparse position and normal values, `(vertex, value)` pairs
    /// each ascending.
    fn merged(positions: &[(u32, [f32; 3])], normals: &[(u32, [f32; 3])]) -> TargetDeltas {
        // At least as many vertices as either list has, usually no more.
        let capacity = positions.len().max(normals.len());
        let mut out = TargetDeltas {
            vertices: Vec::with_capacity(capacity),
            positions: Vec::with_capacity(capacity),
            normals: Vec::with_capacity(capacity),
        };
        let (mut p, mut n) = (positions.iter().peekable(), normals.iter().peekable());
        loop {
            let at = |x: Option<&&(u32, [f32; 3])>| x.map_or(u32::MAX, |x| x.0);
            let v = at(p.peek()).min(at(n.peek()));
            if v == u32::MAX {
                return out;
            }
            let dp = p.next_if(|x| x.0 == v).map_or([0.0; 3], |x| x.1);
            let dn = n.next_if(|x| x.0 == v).map_or([0.0; 3], |x| x.1);
            out.push(v, dp, dn);
        }
    }

    /// Position and normal deltas on all `count` vertices (zero elsewhere).
    pub fn dense(&self, count: usize) -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
        let (mut p, mut n) = (vec![[0.0; 3]; count], vec![[0.0; 3]; count]);
        for (i, &v) in self.vertices.iter().enumerate() {
            p[v as usize] = self.positions[i];
            n[v as usize] = self.normals[i];
        }
        (p, n)
    }
}

/// One primitive as read back.
pub struct Primitive {
    /// `extras.facebake.group`, or `primitive N`.
    pub group: String,
    /// Base positions, metres.
    pub base: Vec<[f32; 3]>,
    /// Base normals.
    pub normals: Vec<[f32; 3]>,
    /// Per target: position and normal deltas.
    pub targets: Vec<TargetDeltas>,
    /// Triangles (vertex indices, each checked against the vertex count); empty
    /// when the primitive is not a triangle list.
    pub triangles: Vec<[u32; 3]>,
    /// `COLOR_0` as linear RGB (empty without one, or with a count unlike POSITION's).
    pub colors: Vec<[f32; 3]>,
    /// `TEXCOORD_0` (empty without one, or with a count unlike POSITION's).
    pub uvs: Vec<[f32; 2]>,
    /// Whether its material samples a base colour texture.
    pub textured: bool,
}

/// One animation as read back.
pub struct Animation {
    /// Name.
    pub name: String,
    /// Its weights sampler.
    pub sampler: Sampler,
    /// `extras.facebake`, if any.
    pub extras: Option<Value>,
}

/// A file as read back.
pub struct Imported {
    /// `asset.extras.facebake`.
    pub provenance: Option<Value>,
    /// `mesh.extras.targetNames`.
    pub target_names: Vec<String>,
    /// `mesh.extras.facebake.targets`.
    pub target_records: Option<Value>,
    /// Primitives of mesh 0.
    pub primitives: Vec<Primitive>,
    /// Animations targeting mesh 0's weights.
    pub animations: Vec<Animation>,
    /// What was read differently from the file or skipped (one line each).
    pub notes: Vec<String>,
    /// The rounding of its quantized attributes (zero when it has none), in metres
    /// of the mesh's frame.
    pub quantization: Quantization,
}

/// The largest error a file's quantized attributes (KHR_mesh_quantization) can
/// carry, read from the stored integers: per component half the grid step the
/// values of that kind of attribute lie on, as a vector length (√3 / 2 steps).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Quantization {
    /// Of a rest position (file units before the node's transform, metres after).
    pub position: f64,
    /// Of a target's position delta (as `position`).
    pub delta: f64,
    /// Of a rest normal plus a target's normal delta (a unit vector's length).
    pub normal: f64,
}

fn extras(raw: &gltf::json::Extras) -> Option<Value> {
    raw.as_ref().and_then(|r| serde_json::from_str(r.get()).ok())
}

/// The rig text stored in a baked file's `asset.extras.facebake.rig.text`, as
/// `(origin, text)`.
pub fn stored_rig(imported: &Imported, path: &Path) -> Result<(String, String)> {
    let provenance = imported.provenance.as_ref().ok_or_else(|| {
        Error::input(
            path.display(),
            "asset.extras.facebake is missing: not a facebake file, or its extras were stripped",
        )
    })?;
    let text = provenance["rig"]["text"].as_str().ok_or_else(|| {
        Error::input(path.display(), "asset.extras.facebake.rig.text is missing: give the rig with --rig")
    })?;
    Ok((format!("{} (stored rig)", path.display()), text.to_string()))
}

/// Reads and checks a .glb/.gltf file and its buffers (size limits, GLB header,
/// accessors inside their buffers, buffer URIs beside the file); errors name it.
/// Any glTF 2.0 file is read as the specification says, also where the `gltf`
/// crate would refuse or panic: see `patch`; the notes say what was read so. The
/// GLB's BIN chunk is in the buffers (the returned `blob` is `None`).
pub fn open(path: &Path) -> Result<(Gltf, Vec<Vec<u8>>, Vec<String>)> {
    load(path).map(|(gltf, buffers, notes, _)| (gltf, buffers, notes))
}

/// A file's document, its buffers, notes and the rounding of its quantized
/// attributes.
type Opened = (Gltf, Vec<Vec<u8>>, Vec<String>, Quantization);

/// [`open`], and the rounding of the file's quantized attributes, which are read
/// as float32 (KHR_mesh_quantization; see [`dequantize`]).
fn load(path: &Path) -> Result<Opened> {
    let origin = path.display().to_string();
    let bad = |m: String| Error::input(&origin, m);
    let bytes = limits::read_bytes(path, MAX_FILE)?;
    check_glb_header(&bytes).map_err(bad)?;
    let not_gltf = |e: String| bad(format!("not a valid glTF 2.0 file: {}", shorten(&e)));
    let (json, blob) = if bytes.starts_with(b"glTF") {
        let (json, bin) = {
            let glb = gltf::Glb::from_slice(&bytes).map_err(|e| not_gltf(e.to_string()))?;
            (glb.json.into_owned(), glb.bin.map(|b| (b.as_ptr() as usize - bytes.as_ptr() as usize, b.len())))
        };
        // The BIN chunk moved to the front of the file's own bytes: no copy of it.
        let blob = bin.map(|(at, len)| {
            let mut bytes = bytes;
            bytes.copy_within(at..at + len, 0);
            bytes.truncate(len);
            bytes
        });
        (json, blob)
    } else {
        (bytes, None)
    };
    // Straight to gltf-json's types when nothing needs patching (the usual case:
    // one parse instead of two); otherwise through `patch`.
    let (root, patched) = match serde_json::from_slice::<gltf::json::Root>(&json) {
        Ok(root) if !needs_patch(&root) => (root, Patched::default()),
        _ => {
            let mut json: Value = serde_json::from_slice(&json).map_err(|e| not_gltf(e.to_string()))?;
            let patched = patch(&mut json).map_err(bad)?;
            (serde_json::from_value(json).map_err(|e| not_gltf(e.to_string()))?, patched)
        }
    };
    // gltf-json's validation indexes `accessors` by each primitive's POSITION before
    // checking that index, so it is checked first here.
    check_position_indices(&root).map_err(bad)?;
    let gltf = Gltf { document: gltf::Document::from_json(root).map_err(|e| not_gltf(e.to_string()))?, blob: None };
    let mut zeros = patched.fallbacks.clone();
    zeros.extend(patched.zeros);
    let mut buffers = load_buffers(&gltf, path, &zeros, blob).map_err(bad)?;
    for c in &patched.compressed {
        c.decode(&mut buffers).map_err(bad)?;
    }
    check_accessors(&gltf, &buffers).map_err(bad)?;
    let mut notes = patched.notes;
    if gltf.extensions_used().any(|x| x == QUANTIZATION) {
        let (gltf, buffers, q, converted) = dequantize(&gltf, buffers).map_err(bad)?;
        check_accessors(&gltf, &buffers).map_err(bad)?;
        notes.push(format!("{QUANTIZATION}: {converted} integer accessors read as float32"));
        return Ok((gltf, buffers, notes, q));
    }
    Ok((gltf, buffers, notes, Quantization::default()))
}

/// Reads `path`; any problem is an input error naming the file.
pub fn read(path: &Path) -> Result<Imported> {
    read_meshes(path, None)
}

/// Reads the primitives of `meshes` in order (their first one's names and records)
/// and the weight animations of the nodes that draw them; `None`: mesh 0 and every
/// weight animation (a facebake file). Any problem is an input error naming the file.
pub fn read_meshes(path: &Path, meshes: Option<&[usize]>) -> Result<Imported> {
    let origin = path.display().to_string();
    let bad = |m: String| Error::input(&origin, m);
    let (gltf, buffers, notes, mut quantization) = load(path)?;
    let get = |b: gltf::Buffer| buffers.get(b.index()).map(|v| v.as_slice());
    let chosen: Vec<gltf::Mesh> = match meshes {
        None => vec![gltf.meshes().next().ok_or_else(|| bad("has no mesh".into()))?],
        Some(list) => list
            .iter()
            .map(|&m| gltf.meshes().nth(m).ok_or_else(|| bad(format!("meshes[{m}] does not exist"))))
            .collect::<Result<_>>()?,
    };
    let mesh = chosen.first().ok_or_else(|| bad("has no mesh".into()))?;
    let mesh_extras = extras(mesh.extras());
    let target_names = mesh_extras
        .as_ref()
        .and_then(|e| e.get("targetNames"))
        .and_then(|n| serde_json::from_value::<Vec<String>>(n.clone()).ok())
        .unwrap_or_default();
    let mut primitives = Vec::new();
    for (mi, pi, prim) in chosen.iter().flat_map(|m| m.primitives().enumerate().map(|(pi, p)| (m.index(), pi, p))) {
        let at = format!("meshes[{mi}].primitives[{pi}]");
        for (what, a) in
            [("POSITION", prim.get(&gltf::Semantic::Positions)), ("NORMAL", prim.get(&gltf::Semantic::Normals))]
        {
            float_vec3(a.as_ref()).map_err(|m| bad(format!("{at}.{what}: {m}")))?;
        }
        let reader = prim.reader(get);
        let base: Vec<[f32; 3]> = reader
            .read_positions()
            .ok_or_else(|| bad(format!("{at}: POSITION missing or out of its buffer")))?
            .collect();
        let normals: Vec<[f32; 3]> = reader.read_normals().map(|n| n.collect()).unwrap_or_default();
        // Targets decoded in parallel; the first bad one (in order) is reported.
        let morphs: Vec<_> = prim.morph_targets().zip(reader.read_morph_targets()).collect();
        let targets = morphs
            .into_par_iter()
            .enumerate()
            .map(|(ti, (mt, (pos, nrm, _)))| {
                let at = format!("{at}.targets[{ti}]");
                let p = read_vec3(mt.positions(), pos, base.len()).map_err(|m| bad(format!("{at}.POSITION: {m}")))?;
                let n = read_vec3(mt.normals(), nrm, base.len()).map_err(|m| bad(format!("{at}.NORMAL: {m}")))?;
                let sparse = |a: Option<gltf::Accessor>| a.map_or(Some(Vec::new()), |a| sparse_vec3(&a, &buffers));
                if let (Some(sp), Some(sn)) = (sparse(mt.positions()), sparse(mt.normals())) {
                    return Ok(TargetDeltas::merged(&sp, &sn));
                }
                let mut deltas = TargetDeltas::default();
                let (mut p, mut n) = (p.map(Iterator::fuse), n.map(Iterator::fuse));
                for i in 0..base.len() as u32 {
                    let dp = p.as_mut().map_or(Some([0.0; 3]), Iterator::next);
                    let dn = n.as_mut().map_or(Some([0.0; 3]), Iterator::next);
                    let (Some(dp), Some(dn)) = (dp, dn) else {
                        let what = if dp.is_none() { "POSITION" } else { "NORMAL" };
                        return Err(bad(format!("{at}.{what}: {i} elements for {} vertices", base.len())));
                    };
                    deltas.push(i, dp, dn);
                }
                for (what, extra) in [
                    ("POSITION", p.is_some_and(|mut p| p.next().is_some())),
                    ("NORMAL", n.is_some_and(|mut n| n.next().is_some())),
                ] {
                    if extra {
                        return Err(bad(format!("{at}.{what}: more elements than the {} vertices", base.len())));
                    }
                }
                Ok(deltas)
            })
            .collect::<Vec<Result<TargetDeltas>>>()
            .into_iter()
            .collect::<Result<Vec<_>>>()?;
        let group = extras(prim.extras())
            .and_then(|e| e["facebake"]["group"].as_str().map(str::to_string))
            .unwrap_or(format!("primitive {pi}"));
        let triangles = triangles(&prim, &reader, base.len()).map_err(|m| bad(format!("{at}.indices: {m}")))?;
        let colors: Vec<[f32; 3]> = reader
            .read_colors(0)
            .map(|c| c.into_rgb_f32().collect::<Vec<_>>())
            .filter(|c| c.len() == base.len())
            .unwrap_or_default();
        let uvs: Vec<[f32; 2]> = reader
            .read_tex_coords(0)
            .map(|t| t.into_f32().collect::<Vec<_>>())
            .filter(|t| t.len() == base.len())
            .unwrap_or_default();
        let textured = prim.material().pbr_metallic_roughness().base_color_texture().is_some();
        primitives.push(Primitive { group, base, normals, targets, triangles, colors, uvs, textured });
    }
    if meshes.is_none() && gltf.extensions_used().any(|x| x == QUANTIZATION) {
        quantization = place_quantized(&gltf, &origin, &mut primitives, quantization).map_err(bad)?;
    }
    let counts: Vec<usize> = primitives.iter().map(|p| p.targets.len()).collect();
    if counts.windows(2).any(|w| w[0] != w[1]) {
        return Err(bad(format!(
            "primitives have different target counts {counts:?}; glTF requires the same targets on every primitive"
        )));
    }
    let width = counts.first().copied().unwrap_or(0);
    let mut animations = Vec::new();
    // gltf-json does not check channel targets, and the gltf crate's
    // `Target::node` unwraps them.
    let root = gltf.document.as_json();
    for (ai, anim) in root.animations.iter().enumerate() {
        for (ci, c) in anim.channels.iter().enumerate() {
            if c.target.node.value() >= root.nodes.len() {
                return Err(bad(format!(
                    "animations[{ai}].channels[{ci}].target.node: node {} does not exist ({} nodes)",
                    c.target.node.value(),
                    root.nodes.len()
                )));
            }
        }
    }
    for (ai, anim) in gltf.animations().enumerate() {
        let drawn = |c: &gltf::animation::Channel| {
            meshes.is_none_or(|list| c.target().node().mesh().is_some_and(|m| list.contains(&m.index())))
        };
        for channel in anim
            .channels()
            .filter(|c| c.target().property() == gltf::animation::Property::MorphTargetWeights && drawn(c))
        {
            let at = format!("animations[{ai}]");
            let (input, output) = (channel.sampler().input(), channel.sampler().output());
            // The gltf crate reads inputs as f32 whatever they hold, and panics on
            // UNSIGNED_INT weights.
            if input.dimensions() != Dimensions::Scalar
                || input.data_type() != DataType::F32
                || output.dimensions() != Dimensions::Scalar
                || output.data_type() == DataType::U32
            {
                return Err(bad(format!("{at}: sampler input must be SCALAR FLOAT and output SCALAR FLOAT or normalized BYTE/SHORT, not {:?} {:?} and {:?} {:?}",
                    input.dimensions(), input.data_type(), output.dimensions(), output.data_type())));
            }
            let r = channel.reader(get);
            let times: Vec<f32> =
                r.read_inputs().ok_or_else(|| bad(format!("{at}: sampler input out of its buffer")))?.collect();
            let outputs: Vec<f32> = match r.read_outputs() {
                Some(gltf::animation::util::ReadOutputs::MorphTargetWeights(w)) => w.into_f32().collect(),
                _ => return Err(bad(format!("{at}: sampler output is not morph weights"))),
            };
            let interpolation = match channel.sampler().interpolation() {
                gltf::animation::Interpolation::Step => Interpolation::Step,
                gltf::animation::Interpolation::Linear => Interpolation::Linear,
                gltf::animation::Interpolation::CubicSpline => Interpolation::CubicSpline,
            };
            let per_key = width * if interpolation == Interpolation::CubicSpline { 3 } else { 1 };
            if times.is_empty() || outputs.len() != times.len() * per_key {
                return Err(bad(format!(
                    "{at}: {} outputs for {} keys of {width} targets",
                    outputs.len(),
                    times.len()
                )));
            }
            if times.iter().any(|t| !t.is_finite()) || times.windows(2).any(|w| w[0] >= w[1]) {
                return Err(bad(format!("{at}: key times are not strictly increasing")));
            }
            let name = anim.name().unwrap_or("").to_string();
            animations.push(Animation {
                name,
                sampler: Sampler { interpolation, times, outputs, width },
                extras: extras(anim.extras()),
            });
        }
    }
    check_work(&animations, primitives.iter().map(|p| p.base.len()).sum()).map_err(bad)?;
    Ok(Imported {
        notes,
        provenance: extras(&gltf.document.as_json().asset.extras).and_then(|e| e.get("facebake").cloned()),
        target_names,
        target_records: mesh_extras.and_then(|e| e.get("facebake").and_then(|f| f.get("targets")).cloned()),
        primitives,
        animations,
        quantization,
    })
}

/// A quantized file's mesh 0 in its node's frame: KHR_mesh_quantization stores the
/// dequantization as the node's transform, so the positions are carried by it (a
/// rotation, a uniform scale and a translation, the same for every node drawing
/// the mesh) less the translation `bake --origin` placed it by
/// (`asset.extras.facebake.placement`), the normals by its rotation, and the
/// rounding by its scale.
fn place_quantized(
    gltf: &Gltf,
    origin: &str,
    primitives: &mut [Primitive],
    q: Quantization,
) -> std::result::Result<Quantization, String> {
    let nodes = crate::input::gltf_mesh::mesh_nodes(gltf, origin).map_err(|e| e.message())?;
    let placement = extras(&gltf.document.as_json().asset.extras)
        .and_then(|e| serde_json::from_value::<[f32; 3]>(e["facebake"]["placement"].clone()).ok())
        // As float32, as the node's translation is read: the two cancel exactly.
        .map_or(DVec3::ZERO, |t| DVec3::from(t.map(f64::from)));
    let unplace = DMat4::from_translation(-placement);
    let worlds: Vec<DMat4> = nodes.iter().filter(|n| n.mesh == 0).map(|n| unplace * n.world).collect();
    let Some(&world) = worlds.first() else { return Ok(q) };
    if worlds.iter().any(|w| !w.abs_diff_eq(world, 1e-12)) {
        return Err(format!("{QUANTIZATION}: meshes[0] is drawn by nodes with different transforms; a quantized mesh is compared in its one node's frame"));
    }
    let linear = DMat3::from_mat4(world);
    let scale = linear.determinant().cbrt();
    let rotation = linear * (1.0 / scale);
    if !(scale > 0.0 && (rotation.transpose() * rotation).abs_diff_eq(DMat3::IDENTITY, 1e-9)) {
        return Err(format!("{QUANTIZATION}: the transform of the node drawing meshes[0] is not a rotation, a uniform scale and a translation, so its quantized positions cannot be compared"));
    }
    let f = |p: &[f32; 3]| DVec3::from(p.map(f64::from));
    for prim in primitives {
        for p in &mut prim.base {
            *p = world.transform_point3(f(p)).as_vec3().to_array();
        }
        for n in &mut prim.normals {
            *n = (rotation * f(n)).as_vec3().to_array();
        }
        for t in &mut prim.targets {
            for d in &mut t.positions {
                *d = (linear * f(d)).as_vec3().to_array();
            }
            for d in &mut t.normals {
                *d = (rotation * f(d)).as_vec3().to_array();
            }
        }
    }
    Ok(Quantization { position: q.position * scale, delta: q.delta * scale, normal: q.normal })
}

/// [`dequantize`]'s document, buffers, rounding and count of accessors converted.
type Dequantized = (Gltf, Vec<Vec<u8>>, Quantization, usize);

/// What a quantized accessor holds, for its rounding.
#[derive(Clone, Copy, PartialEq)]
enum Role {
    Position,
    Delta,
    Normal,
    Other,
}

/// KHR_mesh_quantization: every integer attribute of a mesh primitive or morph
/// target is rewritten as float32 into a new buffer (normalized integers as glTF
/// 2.0 section 3.11 defines them; sparse accessors stay sparse, on zeros when
/// their base is zeros), so it is read as any other file. Returns the new
/// document, its buffers, the largest rounding of each kind ([`Quantization`],
/// before the node's transform) and how many accessors were converted.
fn dequantize(gltf: &Gltf, mut buffers: Vec<Vec<u8>>) -> std::result::Result<Dequantized, String> {
    let mut json = serde_json::to_value(gltf.document.as_json()).map_err(|e| e.to_string())?;
    let mut roles: Vec<Option<Role>> = vec![None; gltf.accessors().len()];
    for mesh in gltf.meshes() {
        for prim in mesh.primitives() {
            let base = prim.attributes().map(|(s, a)| (s, a, false));
            let targets = prim.morph_targets().flat_map(|t| {
                [(gltf::Semantic::Positions, t.positions()), (gltf::Semantic::Normals, t.normals())]
                    .into_iter()
                    .filter_map(|(s, a)| Some((s, a?, true)))
            });
            for (semantic, a, target) in base.chain(targets) {
                let role = match (semantic, target) {
                    (gltf::Semantic::Positions, false) => Role::Position,
                    (gltf::Semantic::Positions, true) => Role::Delta,
                    (gltf::Semantic::Normals, _) => Role::Normal,
                    (gltf::Semantic::TexCoords(_), _) => Role::Other,
                    _ => continue,
                };
                roles[a.index()] = Some(role);
            }
        }
    }
    let new_buffer = buffers.len();
    let first_view = gltf.views().len();
    let mut out: Vec<u8> = Vec::new();
    let mut views: Vec<Value> = Vec::new();
    // Per kind of attribute and integer type: the smallest gap between two distinct
    // stored values of a component, over its accessors.
    let mut grids: Vec<(Role, Integer, i32)> = Vec::new();
    let mut converted = 0;
    let put = |values: &[f32], out: &mut Vec<u8>, views: &mut Vec<Value>| {
        while !out.len().is_multiple_of(4) {
            out.push(0);
        }
        views
            .push(serde_json::json!({ "buffer": new_buffer, "byteOffset": out.len(), "byteLength": values.len() * 4 }));
        values.iter().for_each(|x| out.extend_from_slice(&x.to_le_bytes()));
        first_view + views.len() - 1
    };
    for a in gltf.accessors() {
        let Some(role) = roles[a.index()] else { continue };
        if a.data_type() == DataType::F32 {
            continue;
        }
        let at = format!("accessors[{}]", a.index());
        let n = a.dimensions().multiplicity();
        let kind = Integer::of(a.data_type(), a.normalized())
            .filter(|_| matches!(a.dimensions(), Dimensions::Vec2 | Dimensions::Vec3 | Dimensions::Vec4))
            .ok_or_else(|| {
                format!("{at}: {:?} {:?} is not an attribute type {QUANTIZATION} allows", a.dimensions(), a.data_type())
            })?;
        let size = kind.size();
        // Stored integers per component, for the grid step.
        let mut stored: Vec<Vec<i32>> = vec![Vec::new(); n];
        let mut read = |bytes: &[u8], values: &mut Vec<f32>| {
            for (k, c) in bytes.chunks_exact(size).take(n).enumerate() {
                let i = kind.integer(c);
                stored[k].push(i);
                values.push(kind.value(i));
            }
        };
        let mut accessor = json["accessors"][a.index()].take();
        let base_zero = a.view().is_none_or(|v| {
            let stride = v.stride().unwrap_or(a.size());
            let start = v.offset() + a.offset();
            let bytes = &buffers[v.buffer().index()][start..start + stride * (a.count() - 1) + a.size()];
            a.sparse().is_some() && bytes.iter().all(|&b| b == 0)
        });
        let mut floats: Vec<f32> = Vec::new();
        match a.view() {
            Some(_) if base_zero => {
                accessor.as_object_mut().map(|o| o.remove("bufferView"));
            }
            Some(v) => {
                let stride = v.stride().unwrap_or(a.size());
                let buffer = &buffers[v.buffer().index()];
                let mut values = Vec::with_capacity(a.count() * n);
                for e in 0..a.count() {
                    let start = v.offset() + a.offset() + e * stride;
                    read(&buffer[start..start + a.size()], &mut values);
                }
                accessor["bufferView"] = Value::from(put(&values, &mut out, &mut views));
                floats = values;
            }
            None => {}
        }
        accessor.as_object_mut().map(|o| o.remove("byteOffset"));
        if let Some(s) = a.sparse() {
            let v = s.values().view();
            let start = v.offset() + s.values().offset();
            let bytes = &buffers[v.buffer().index()][start..start + s.count() * a.size()];
            let mut values = Vec::with_capacity(s.count() * n);
            bytes.chunks_exact(a.size()).for_each(|e| read(e, &mut values));
            accessor["sparse"]["values"] = serde_json::json!({ "bufferView": put(&values, &mut out, &mut views) });
            if base_zero || floats.is_empty() {
                floats.extend(std::iter::repeat_n(0.0, n));
            }
            floats.extend(values);
        }
        if accessor.get("min").is_some() || role == Role::Position {
            let (lo, hi) = bounds_of(&floats, n);
            accessor["min"] = serde_json::json!(lo);
            accessor["max"] = serde_json::json!(hi);
        }
        accessor["componentType"] = Value::from(5126);
        accessor.as_object_mut().map(|o| o.remove("normalized"));
        json["accessors"][a.index()] = accessor;
        if role != Role::Other {
            let gap = stored.iter_mut().take(3).filter_map(|s| Integer::gap(s)).min();
            match grids.iter_mut().find(|g| g.0 == role && g.1 == kind) {
                Some(g) => g.2 = g.2.min(gap.unwrap_or(i32::MAX)),
                None => grids.push((role, kind, gap.unwrap_or(i32::MAX))),
            }
        }
        converted += 1;
    }
    let mut q = Quantization::default();
    for (role, kind, gap) in grids {
        let slot = match role {
            Role::Position => &mut q.position,
            Role::Delta => &mut q.delta,
            Role::Normal => &mut q.normal,
            Role::Other => continue,
        };
        *slot = slot.max(0.5 * 3f64.sqrt() * kind.step(gap));
    }
    if let Some(v) = json["bufferViews"].as_array_mut() {
        v.extend(views);
    }
    if let Some(b) = json["buffers"].as_array_mut() {
        b.push(serde_json::json!({ "byteLength": out.len().max(1) }));
    }
    out.resize(out.len().max(1), 0);
    buffers.push(out);
    let root: gltf::json::Root = serde_json::from_value(json).map_err(|e| e.to_string())?;
    let document = gltf::Document::from_json(root).map_err(|e| format!("not a valid glTF 2.0 file: {e}"))?;
    Ok((Gltf { document, blob: None }, buffers, q, converted))
}

/// Per-component min and max of `values`, `n` a vector.
fn bounds_of(values: &[f32], n: usize) -> (Vec<f32>, Vec<f32>) {
    let mut lo = vec![f32::INFINITY; n];
    let mut hi = vec![f32::NEG_INFINITY; n];
    for e in values.chunks_exact(n) {
        for (k, &x) in e.iter().enumerate() {
            lo[k] = lo[k].min(x);
            hi[k] = hi[k].max(x);
        }
    }
    (lo, hi)
}

/// An integer component type of an attribute, and whether it is normalized.
#[derive(Clone, Copy, PartialEq)]
struct Integer {
    size: usize,
    signed: bool,
    normalized: bool,
}

impl Integer {
    fn of(t: DataType, normalized: bool) -> Option<Integer> {
        let (size, signed) = match t {
            DataType::I8 => (1, true),
            DataType::U8 => (1, false),
            DataType::I16 => (2, true),
            DataType::U16 => (2, false),
            _ => return None,
        };
        Some(Integer { size, signed, normalized })
    }

    fn size(self) -> usize {
        self.size
    }

    fn integer(self, b: &[u8]) -> i32 {
        match (self.size, self.signed) {
            (1, true) => i32::from(b[0] as i8),
            (1, false) => i32::from(b[0]),
            (_, true) => i32::from(i16::from_le_bytes([b[0], b[1]])),
            (_, false) => i32::from(u16::from_le_bytes([b[0], b[1]])),
        }
    }

    /// The largest integer: what a normalized value divides by (glTF 2.0 section 3.11).
    fn scale(self) -> f64 {
        if !self.normalized {
            return 1.0;
        }
        let bits = 8 * self.size as i32 - i32::from(self.signed);
        f64::from((1u32 << bits) - 1)
    }

    fn value(self, i: i32) -> f32 {
        let x = f64::from(i) / self.scale();
        if self.normalized {
            x.max(-1.0) as f32
        } else {
            x as f32
        }
    }

    /// The smallest difference between two distinct stored integers `values` of
    /// one component; `None` when they are all equal.
    fn gap(values: &mut [i32]) -> Option<i32> {
        values.sort_unstable();
        values.windows(2).map(|w| w[1] - w[0]).filter(|&d| d > 0).min()
    }

    /// The grid step of values whose smallest gap is `gap`, as a value: the gap
    /// (one more when above one: a grid of fewer bits stretched over this type's
    /// range is not evenly spaced), one unit when no two values differ.
    fn step(self, gap: i32) -> f64 {
        let units = match gap {
            i32::MAX | ..=1 => 1,
            g => g + 1,
        };
        f64::from(units) / self.scale()
    }
}

/// What [`patch`] changed.
#[derive(Default)]
struct Patched {
    /// `(buffer index, byte length)` of a zero-filled buffer added for accessors
    /// without data.
    zeros: Option<(usize, usize)>,
    /// `(buffer index, byte length)` of EXT_meshopt_compression fallback buffers,
    /// zero-filled, where their views are decoded into.
    fallbacks: Vec<(usize, usize)>,
    /// The compressed bufferViews.
    compressed: Vec<Compressed>,
    /// One line per change, for the report.
    notes: Vec<String>,
}

/// meshoptimizer's codecs (EXT_meshopt_compression's `mode`).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Mode {
    Attributes,
    Triangles,
    Indices,
}

/// One bufferView stored with EXT_meshopt_compression: where its encoded bytes are
/// and how to decode them into the view.
#[derive(Debug)]
struct Compressed {
    view: usize,
    /// The view's own buffer and byte range, decoded into.
    into: (usize, usize, usize),
    /// The encoded bytes: buffer, offset, length.
    from: (usize, usize, usize),
    stride: usize,
    count: usize,
    mode: Mode,
    filter: Option<String>,
}

impl Compressed {
    /// The view's `extensions.EXT_meshopt_compression`, checked for what the
    /// extension allows (modes, strides, filters, byteLength = count × byteStride).
    fn parse(view: usize, v: &Value) -> std::result::Result<Compressed, String> {
        let at = format!("bufferViews[{view}].extensions.{MESHOPT}");
        let e = &v["extensions"][MESHOPT];
        let int = |x: &Value, name: &str| {
            x[name].as_u64().map(|n| n as usize).ok_or_else(|| format!("{at}.{name}: missing or not an integer"))
        };
        let mode = match e["mode"].as_str() {
            Some("ATTRIBUTES") => Mode::Attributes,
            Some("TRIANGLES") => Mode::Triangles,
            Some("INDICES") => Mode::Indices,
            other => return Err(format!("{at}.mode: {other:?}, expected ATTRIBUTES, TRIANGLES or INDICES")),
        };
        let filter = match e["filter"].as_str() {
            None | Some("NONE") => None,
            Some(f @ ("OCTAHEDRAL" | "QUATERNION" | "EXPONENTIAL")) if mode == Mode::Attributes => Some(f.to_string()),
            Some(f) => return Err(format!("{at}.filter: `{f}` is not a filter of {mode:?} mode")),
        };
        let (stride, count) = (int(e, "byteStride")?, int(e, "count")?);
        let stride_ok = match (mode, filter.as_deref()) {
            (Mode::Attributes, Some("OCTAHEDRAL")) => stride == 4 || stride == 8,
            (Mode::Attributes, Some("QUATERNION")) => stride == 8,
            (Mode::Attributes, _) => stride > 0 && stride <= 256 && stride.is_multiple_of(4),
            _ => stride == 2 || stride == 4,
        };
        if !stride_ok {
            return Err(format!("{at}.byteStride: {stride} is not allowed for {mode:?} mode"));
        }
        if count == 0 || count > MAX_COUNT || (mode == Mode::Triangles && !count.is_multiple_of(3)) {
            return Err(format!("{at}.count: {count} outside 1..={MAX_COUNT} (a multiple of 3 for TRIANGLES)"));
        }
        let length = int(v, "byteLength")?;
        if count * stride != length {
            return Err(format!("{at}: count {count} × byteStride {stride} is not the view's byteLength {length}"));
        }
        Ok(Compressed {
            view,
            into: (int(v, "buffer")?, v["byteOffset"].as_u64().unwrap_or(0) as usize, length),
            from: (int(e, "buffer")?, e["byteOffset"].as_u64().unwrap_or(0) as usize, int(e, "byteLength")?),
            stride,
            count,
            mode,
            filter,
        })
    }

    /// Decodes the view into its place in `buffers`, with meshoptimizer's decoders
    /// (safe on untrusted input; their error codes are reported).
    fn decode(&self, buffers: &mut [Vec<u8>]) -> std::result::Result<(), String> {
        let at = format!("bufferViews[{}].extensions.{MESHOPT}", self.view);
        let range = |(b, offset, length): (usize, usize, usize), what: &str| {
            let end = offset.saturating_add(length);
            match buffers.get(b) {
                Some(buffer) if end <= buffer.len() => Ok(offset..end),
                _ => Err(format!("{at}: {what} bytes {offset}..{end} lie outside buffers[{b}]")),
            }
        };
        let (from, into) = (range(self.from, "the encoded")?, range(self.into, "the decoded")?);
        let source = buffers[self.from.0][from].to_vec();
        let mut out = vec![0u8; self.count * self.stride];
        // SAFETY: `out` holds count × stride bytes, what each decoder writes; the
        // decoders read only `source` and check it.
        let rc = unsafe {
            let (dst, src, len) = (out.as_mut_ptr().cast(), source.as_ptr(), source.len());
            match self.mode {
                Mode::Attributes => meshopt::ffi::meshopt_decodeVertexBuffer(dst, self.count, self.stride, src, len),
                Mode::Triangles => meshopt::ffi::meshopt_decodeIndexBuffer(dst, self.count, self.stride, src, len),
                Mode::Indices => meshopt::ffi::meshopt_decodeIndexSequence(dst, self.count, self.stride, src, len),
            }
        };
        if rc != 0 {
            return Err(format!(
                "{at}: meshoptimizer could not decode it ({:?} mode, error {rc}): damaged data",
                self.mode
            ));
        }
        // SAFETY: as above; each filter works in place on count elements of stride
        // bytes (strides checked in `parse`).
        unsafe {
            let (dst, n, stride) = (out.as_mut_ptr().cast(), self.count, self.stride);
            match self.filter.as_deref() {
                Some("OCTAHEDRAL") => meshopt::ffi::meshopt_decodeFilterOct(dst, n, stride),
                Some("QUATERNION") => meshopt::ffi::meshopt_decodeFilterQuat(dst, n, stride),
                Some("EXPONENTIAL") => meshopt::ffi::meshopt_decodeFilterExp(dst, n, stride),
                _ => {}
            }
        }
        buffers[self.into.0][into].copy_from_slice(&out);
        Ok(())
    }
}

/// `(buffer index, byte length)` of buffers made of zeros.
type ZeroBuffers = Vec<(usize, usize)>;

/// The EXT_meshopt_compression views and fallback buffers of `json`.
fn meshopt_views(json: &Value) -> std::result::Result<(Vec<Compressed>, ZeroBuffers), String> {
    let mut compressed = Vec::new();
    for (i, v) in json["bufferViews"].as_array().into_iter().flatten().enumerate() {
        if v["extensions"].get(MESHOPT).is_some() {
            compressed.push(Compressed::parse(i, v)?);
        }
    }
    let mut fallbacks = Vec::new();
    for (i, b) in json["buffers"].as_array().into_iter().flatten().enumerate() {
        if b["extensions"][MESHOPT]["fallback"].as_bool() == Some(true) && b.get("uri").is_none() {
            let length = b["byteLength"].as_u64().filter(|&l| l <= MAX_ZEROS).ok_or_else(|| {
                format!("buffers[{i}].byteLength: a fallback buffer of more than {MAX_ZEROS} bytes, or none")
            })?;
            fallbacks.push((i, length as usize));
        }
    }
    Ok((compressed, fallbacks))
}

/// Rewrites the parts of a spec-valid glTF that the `gltf` crate refuses or
/// panics on, before handing the JSON to it:
/// * animation channels whose `target.path` is not one of glTF 2.0's own (e.g.
///   `pointer` from KHR_animation_pointer) are removed, with a note: the crate
///   panics on them, and only `weights` is compared;
/// * EXT_meshopt_compression's views are listed to be decoded into their fallback
///   buffers (zero-filled when they have no data) after loading;
/// * required extensions the crate does not know are dropped (none of them changes
///   the positions and weights compared), except those that compress geometry,
///   which are refused by name;
/// * accessors with neither a bufferView nor sparse data are all zeros (glTF 2.0
///   section 3.6.2.3): they get a view of one shared zero-filled buffer.
fn patch(json: &mut Value) -> std::result::Result<Patched, String> {
    let mut notes = Vec::new();
    let (compressed, fallbacks) = meshopt_views(json)?;
    if !compressed.is_empty() {
        notes.push(format!("{MESHOPT}: {} bufferViews decoded with meshoptimizer", compressed.len()));
    }
    if let Some(required) = json.get_mut("extensionsRequired").and_then(Value::as_array_mut) {
        for (x, why) in UNREADABLE_EXTENSIONS {
            if required.iter().any(|r| r == x) {
                return Err(format!("extensionsRequired names `{x}`: {why}"));
            }
        }
        required.retain(|x| x != MESHOPT && x != QUANTIZATION);
        let supported = gltf::json::extensions::ENABLED_EXTENSIONS;
        let before = required.len();
        required.retain(|x| x.as_str().is_some_and(|x| supported.contains(&x)));
        if required.len() < before {
            notes.push(format!(
                "{} required extension(s) not needed for the comparison were ignored",
                before - required.len()
            ));
        }
    }
    if let Some(animations) = json.get_mut("animations").and_then(Value::as_array_mut) {
        for (ai, anim) in animations.iter_mut().enumerate() {
            let Some(channels) = anim.get_mut("channels").and_then(Value::as_array_mut) else { continue };
            let mut ci = 0;
            channels.retain(|c| {
                let path = c["target"]["path"].as_str().unwrap_or("");
                let keep = CHANNEL_PATHS.contains(&path);
                if !keep {
                    notes.push(format!(
                        "animations[{ai}].channels[{ci}]: target.path `{path}` is not compared; skipped"
                    ));
                }
                ci += 1;
                keep
            });
        }
    }
    let zeros = zero_views(json)?;
    Ok(Patched { zeros, fallbacks, compressed, notes })
}

/// Whether [`patch`] would change `root`: a required extension the crate does not
/// know or that compresses geometry, a channel path that is not glTF 2.0's own, an
/// accessor with neither bufferView nor sparse data.
fn needs_patch(root: &gltf::json::Root) -> bool {
    use gltf::json::validation::Checked;
    let supported = gltf::json::extensions::ENABLED_EXTENSIONS;
    root.extensions_required
        .iter()
        .any(|x| !supported.contains(&x.as_str()) || UNREADABLE_EXTENSIONS.iter().any(|(u, _)| u == x))
        || root.extensions_used.iter().any(|x| x == MESHOPT)
        || root.animations.iter().flat_map(|a| &a.channels).any(|c| matches!(c.target.path, Checked::Invalid))
        || root.accessors.iter().any(|a| a.buffer_view.is_none() && a.sparse.is_none())
}

/// Gives every accessor without bufferView and sparse a view of a new zero-filled
/// buffer; returns that buffer's index and length.
fn zero_views(json: &mut Value) -> std::result::Result<Option<(usize, usize)>, String> {
    let Some(accessors) = json.get("accessors").and_then(Value::as_array) else { return Ok(None) };
    let mut need = Vec::new();
    for (i, a) in accessors.iter().enumerate() {
        if a.get("bufferView").is_some() || a.get("sparse").is_some() {
            continue;
        }
        let count = a["count"].as_u64().filter(|&c| c <= MAX_COUNT as u64);
        let size = gltf_element_size(&a["type"]);
        let bytes = count.zip(size).map(|(c, s)| c * s).filter(|&b| b <= MAX_ZEROS);
        match bytes {
            Some(b) => need.push((i, b.max(1))),
            None => {
                return Err(format!(
                    "accessors[{i}]: no bufferView, and its count or type is invalid or needs more than {MAX_ZEROS} bytes of zeros"
                ))
            }
        }
    }
    let Some(length) = need.iter().map(|n| n.1).max() else { return Ok(None) };
    let buffers =
        json.as_object_mut().ok_or("the JSON is not an object")?.entry("buffers").or_insert(Value::Array(vec![]));
    let buffers = buffers.as_array_mut().ok_or("buffers is not an array")?;
    let buffer = buffers.len();
    buffers.push(serde_json::json!({ "byteLength": length }));
    let views = json.as_object_mut().expect("object").entry("bufferViews").or_insert(Value::Array(vec![]));
    let views = views.as_array_mut().ok_or("bufferViews is not an array")?;
    let first = views.len();
    views.extend(need.iter().map(|(_, bytes)| serde_json::json!({ "buffer": buffer, "byteLength": bytes })));
    for (k, (i, _)) in need.iter().enumerate() {
        json["accessors"][*i]["bufferView"] = Value::from(first + k);
    }
    Ok(Some((buffer, length as usize)))
}

/// An upper bound on the bytes of one element of an accessor's `type` (4 bytes
/// per component covers every componentType and the padding of matrix columns).
fn gltf_element_size(kind: &Value) -> Option<u64> {
    let n = match kind.as_str()? {
        "SCALAR" => 1,
        "VEC2" => 2,
        "VEC3" => 3,
        "VEC4" | "MAT2" => 4,
        "MAT3" => 12,
        "MAT4" => 16,
        _ => return None,
    };
    Some(n * 4)
}

/// Refuses files whose clips would take too long to compare: every stored clip
/// `duration` must be a positive number of seconds up to [`limits::MAX_SECONDS`],
/// and the samples of all clips (keys, their midpoints, and the validation grid)
/// times the vertices they are compared at ([`super::clip_vertices`]) within
/// [`limits::WORK_BUDGET`].
fn check_work(animations: &[Animation], vertices: usize) -> std::result::Result<(), String> {
    let mut budget = limits::Budget::default();
    for (i, a) in animations.iter().enumerate() {
        let at = format!("animation `{}` (animations[{i}])", a.name);
        if let Some(last) = a.sampler.times.last() {
            if f64::from(*last) > limits::MAX_SECONDS {
                return Err(format!("{at}: its last key is at {last} s, after the {} s limit", limits::MAX_SECONDS));
            }
        }
        let mut seconds = a.sampler.times.last().map_or(0.0, |t| f64::from(*t));
        if let Some(d) = a.extras.as_ref().and_then(|e| e.get("facebake")?.get("clip")?.get("duration")) {
            let d = d.as_f64().unwrap_or(f64::NAN);
            if !(d.is_finite() && d > 0.0 && d <= limits::MAX_SECONDS) {
                return Err(format!(
                    "{at}: extras.facebake.clip.duration = {}: a clip lasts more than 0 and at most {} s",
                    limits::show(d),
                    limits::MAX_SECONDS
                ));
            }
            seconds = seconds.max(d);
        }
        budget.add(at, seconds, super::SAMPLE_RATE, 2 * a.sampler.times.len(), super::clip_vertices(vertices));
    }
    budget.check("", "the file's clips are too long to compare").map_err(|e| e.message())
}

/// The first few of a long list of problems.
/// A triangle list's indices (0, 1, 2, … without an index accessor).
fn triangles<'a, 's, F>(
    prim: &gltf::Primitive,
    reader: &gltf::mesh::Reader<'a, 's, F>,
    count: usize,
) -> std::result::Result<Vec<[u32; 3]>, String>
where
    F: Clone + Fn(gltf::Buffer<'a>) -> Option<&'s [u8]>,
{
    if prim.mode() != gltf::mesh::Mode::Triangles {
        return Ok(Vec::new());
    }
    // The spec allows only unsigned byte, short and int scalars; the gltf crate
    // panics on any other type, so it is checked first.
    if let Some(a) = prim.indices() {
        use gltf::accessor::{DataType, Dimensions};
        let integer = matches!(a.data_type(), DataType::U8 | DataType::U16 | DataType::U32);
        if !integer || a.dimensions() != Dimensions::Scalar || a.normalized() {
            return Err(format!(
                "accessor {} is {:?} {:?}; indices must be unsigned integer scalars",
                a.index(),
                a.data_type(),
                a.dimensions()
            ));
        }
    }
    let indices: Vec<u32> = match reader.read_indices() {
        Some(i) => i.into_u32().collect(),
        None => (0..count as u32).collect(),
    };
    if let Some(bad) = indices.iter().find(|&&i| i as usize >= count) {
        return Err(format!("index {bad} is beyond the {count} vertices"));
    }
    Ok(indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect())
}

fn shorten(message: &str) -> String {
    let parts: Vec<&str> = message.split("; ").collect();
    if parts.len() <= 3 {
        return message.to_string();
    }
    format!("{}; and {} more", parts[..3].join("; "), parts.len() - 3)
}

/// A VEC3 accessor's values, `None` when the target has none (all zeros). Type
/// and count are checked before anything is read (a sparse accessor can claim
/// millions of elements in a few bytes); the values are read as they are walked,
/// never all at once.
fn read_vec3<I: Iterator<Item = [f32; 3]>>(
    accessor: Option<gltf::Accessor>,
    values: Option<I>,
    count: usize,
) -> std::result::Result<Option<I>, String> {
    float_vec3(accessor.as_ref())?;
    match (accessor, values) {
        (None, _) => Ok(None),
        (Some(a), _) if a.count() != count => Err(format!("{} elements for {count} vertices", a.count())),
        (Some(_), Some(v)) => Ok(Some(v)),
        (Some(_), None) => Err("data out of its buffer".into()),
    }
}

/// The `(element, value)` pairs of a VEC3 FLOAT accessor that has sparse data on
/// zeros (no bufferView, or one of zeros, as `bake` writes targets), read from the
/// buffers as stored; `None` for any other accessor, or sparse indices that do not
/// ascend strictly within the count (those are read by walking every element). The
/// accessor's type and every byte's place in its buffer were checked before
/// ([`float_vec3`], [`check_accessors`]).
fn sparse_vec3(accessor: &gltf::Accessor, buffers: &[Vec<u8>]) -> Option<Vec<(u32, [f32; 3])>> {
    let s = accessor.sparse()?;
    let bytes = |view: gltf::buffer::View, offset: usize| {
        &buffers[view.buffer().index()][view.offset() + offset..view.offset() + view.length()]
    };
    if let Some(view) = accessor.view() {
        let stride = view.stride().unwrap_or(12);
        let used = stride * (accessor.count() - 1) + 12;
        if bytes(view, accessor.offset())[..used].iter().any(|&b| b != 0) {
            return None;
        }
    }
    let (ib, vb) = (bytes(s.indices().view(), s.indices().offset()), bytes(s.values().view(), s.values().offset()));
    let width = s.indices().index_type().size();
    let mut out: Vec<(u32, [f32; 3])> = Vec::with_capacity(s.count());
    for (i, v) in ib.chunks_exact(width).zip(vb.chunks_exact(12)).take(s.count()) {
        let index = match *i {
            [a] => u32::from(a),
            [a, b] => u32::from(u16::from_le_bytes([a, b])),
            [a, b, c, d] => u32::from_le_bytes([a, b, c, d]),
            _ => return None,
        };
        if index as usize >= accessor.count() || out.last().is_some_and(|l| l.0 >= index) {
            return None;
        }
        out.push((
            index,
            std::array::from_fn(|k| f32::from_le_bytes([v[4 * k], v[4 * k + 1], v[4 * k + 2], v[4 * k + 3]])),
        ));
    }
    (out.len() == s.count()).then_some(out)
}

/// Positions and normals must be VEC3 FLOAT: the gltf crate reads them as such
/// whatever the accessor says, and panics when a smaller type sits in a narrow
/// byteStride.
fn float_vec3(accessor: Option<&gltf::Accessor>) -> std::result::Result<(), String> {
    match accessor {
        Some(a) if a.dimensions() != Dimensions::Vec3 || a.data_type() != DataType::F32 => {
            Err(format!("accessors[{}] is {:?} {:?}, expected VEC3 FLOAT", a.index(), a.dimensions(), a.data_type()))
        }
        _ => Ok(()),
    }
}

/// A GLB's header length must be the file's length: the gltf crate ignores bytes
/// past it (and underflows on lengths below the header's own 12 bytes).
fn check_glb_header(bytes: &[u8]) -> std::result::Result<(), String> {
    if !bytes.starts_with(b"glTF") {
        return Ok(());
    }
    if bytes.len() < 12 {
        return Err(format!("GLB header truncated: {} of its 12 bytes present", bytes.len()));
    }
    let length = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize;
    if length != bytes.len() {
        return Err(format!(
            "GLB header gives a length of {length} bytes but the file has {} (truncated or damaged)",
            bytes.len()
        ));
    }
    Ok(())
}

/// Every primitive's POSITION names an accessor that exists.
fn check_position_indices(root: &gltf::json::Root) -> std::result::Result<(), String> {
    for (mi, mesh) in root.meshes.iter().enumerate() {
        for (pi, prim) in mesh.primitives.iter().enumerate() {
            let position = gltf::json::validation::Checked::Valid(gltf::Semantic::Positions);
            if let Some(i) = prim.attributes.get(&position) {
                if i.value() >= root.accessors.len() {
                    return Err(format!(
                        "meshes[{mi}].primitives[{pi}].attributes.POSITION: accessor {} does not exist ({} accessors)",
                        i.value(),
                        root.accessors.len()
                    ));
                }
            }
        }
    }
    Ok(())
}

/// Buffer contents: the GLB blob (moved in, not copied), or files beside the glTF
/// (no absolute paths, no `..`, no URI schemes).
fn load_buffers(
    gltf: &Gltf,
    path: &Path,
    zeros: &[(usize, usize)],
    mut blob: Option<Vec<u8>>,
) -> std::result::Result<Vec<Vec<u8>>, String> {
    let dir = path.parent().unwrap_or(Path::new("."));
    gltf.buffers()
        .map(|b| {
            let data = match b.source() {
                _ if zeros.iter().any(|z| z.0 == b.index()) => {
                    vec![0; zeros.iter().find(|z| z.0 == b.index()).map_or(0, |z| z.1)]
                }
                gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => {
                    data_uri(uri).map_err(|m| format!("buffers[{}].uri: {m}", b.index()))?
                }
                gltf::buffer::Source::Bin => {
                    blob.take().ok_or("buffers[0] refers to a GLB BIN chunk the file does not have")?
                }
                gltf::buffer::Source::Uri(uri) => {
                    let rel = Path::new(uri);
                    let safe = !uri.contains(':')
                        && !rel.is_absolute()
                        && rel.components().all(|c| matches!(c, std::path::Component::Normal(_)));
                    if !safe {
                        return Err(format!(
                            "buffers[{}].uri `{uri}` points outside the file's folder; refused",
                            b.index()
                        ));
                    }
                    let full = dir.join(rel);
                    let meta = std::fs::symlink_metadata(&full)
                        .map_err(|e| format!("buffers[{}].uri `{uri}`: {e}", b.index()))?;
                    if !meta.is_file() {
                        return Err(format!(
                            "buffers[{}].uri `{uri}` is a link or not a regular file; refused",
                            b.index()
                        ));
                    }
                    let len = meta.len();
                    if len > MAX_FILE {
                        return Err(format!("buffers[{}] is too large", b.index()));
                    }
                    std::fs::read(&full).map_err(|e| format!("buffers[{}].uri `{uri}`: {e}", b.index()))?
                }
            };
            if data.len() < b.length() {
                return Err(format!(
                    "buffers[{}]: byteLength {} but only {} bytes present (truncated?)",
                    b.index(),
                    b.length(),
                    data.len()
                ));
            }
            Ok(data)
        })
        .collect()
}

/// The bytes of a `data:` URI (RFC 2397), which glTF writers use with base64.
fn data_uri(uri: &str) -> std::result::Result<Vec<u8>, String> {
    use base64::Engine as _;
    let (head, data) = uri.split_once(',').ok_or("a data: URI without a comma")?;
    if !head.ends_with(";base64") {
        return Err("a data: URI that is not base64; glTF embeds buffers as base64".into());
    }
    if data.len() as u64 > MAX_FILE / 3 * 4 {
        return Err("an embedded buffer larger than the file size limit".into());
    }
    base64::engine::general_purpose::STANDARD
        .decode(data.trim_end())
        .map_err(|e| format!("bad base64 in a data: URI: {e}"))
}

/// Every accessor and bufferView lies inside its buffer, with sane counts.
fn check_accessors(gltf: &Gltf, buffers: &[Vec<u8>]) -> std::result::Result<(), String> {
    for v in gltf.views() {
        let end = v
            .offset()
            .checked_add(v.length())
            .ok_or_else(|| format!("bufferViews[{}]: byteOffset + byteLength overflows", v.index()))?;
        if end > buffers[v.buffer().index()].len() {
            return Err(format!(
                "bufferViews[{}]: bytes {}..{end} lie outside buffers[{}]",
                v.index(),
                v.offset(),
                v.buffer().index()
            ));
        }
    }
    for a in gltf.accessors() {
        let at = format!("accessors[{}]", a.index());
        if a.count() == 0 || a.count() > MAX_COUNT {
            return Err(format!("{at}: count {} outside 1..={MAX_COUNT}", a.count()));
        }
        if let Some(v) = a.view() {
            let stride = v.stride().unwrap_or(a.size());
            let need = stride
                .checked_mul(a.count() - 1)
                .and_then(|n| n.checked_add(a.offset()))
                .and_then(|n| n.checked_add(a.size()))
                .unwrap_or(usize::MAX);
            if stride < a.size() || need > v.length() {
                return Err(format!(
                    "{at}: needs {need} bytes of bufferViews[{}], which has {}",
                    v.index(),
                    v.length()
                ));
            }
        }
        if let Some(s) = a.sparse() {
            if s.count() == 0 || s.count() > a.count() {
                return Err(format!("{at}.sparse: count {} outside 1..={}", s.count(), a.count()));
            }
            let iv = s.indices().view();
            let isize = s.indices().index_type().size();
            let vv = s.values().view();
            // The spec forbids byteStride here; the gltf crate would honour it and
            // panic on a stride narrower than an element.
            if iv.stride().is_some() || vv.stride().is_some() {
                return Err(format!("{at}.sparse: its bufferViews must not have a byteStride"));
            }
            let end = |offset: usize, size: usize| {
                size.checked_mul(s.count()).and_then(|n| n.checked_add(offset)).unwrap_or(usize::MAX)
            };
            if end(s.indices().offset(), isize) > iv.length() || end(s.values().offset(), a.size()) > vv.length() {
                return Err(format!("{at}.sparse: indices or values lie outside their bufferViews"));
            }
        }
    }
    Ok(())
}
