//! Re-import through the `gltf` crate (a reader independent of our writer) of a
//! file opened and checked by [`crate::input::gltf_file`]: its targets, clips and
//! records as `validate`, `render --from` and `solve` compare them.

use std::path::Path;

use glam::{DMat3, DMat4, DVec3};
use gltf::accessor::{DataType, Dimensions};
use gltf::Gltf;
use rayon::prelude::*;
use serde_json::Value;

use super::interp::{Interpolation, Sampler};
use crate::error::{Error, Result};
use crate::input::gltf_file::{load, QUANTIZATION};
pub use crate::input::gltf_file::{open, Quantization};
use crate::input::limits;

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
