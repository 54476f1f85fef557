//! Opening a glTF 2.0 file as the specification says, whoever wrote it: the GLB
//! container, buffers and data URIs inside the file's folder, every accessor checked
//! against its buffer (so hostile files fail cleanly: truncated or garbage GLB,
//! accessors out of bounds, counts in the billions), EXT_meshopt_compression decoded
//! and KHR_mesh_quantization read as float32. `--mesh` and `validate` both read
//! files through [`open`].

use std::path::Path;

use gltf::accessor::{DataType, Dimensions};
use gltf::Gltf;
use serde_json::Value;

use crate::error::{Error, Result};
use crate::input::limits;

/// Animation channel paths of glTF 2.0 itself.
pub(crate) const CHANNEL_PATHS: [&str; 4] = ["translation", "rotation", "scale", "weights"];
/// Largest accessor element count accepted (far above any face mesh).
const MAX_COUNT: usize = 1 << 26;
/// Largest file accepted, bytes.
const MAX_FILE: u64 = limits::MAX_GLTF_BYTES;
/// Largest zero-filled buffer made for accessors without data, bytes.
const MAX_ZEROS: u64 = 1 << 28;
/// Required extensions that change how geometry is stored and that facebake does
/// not decode, with what to do instead.
const UNREADABLE_EXTENSIONS: [(&str, &str); 1] = [(
    "KHR_draco_mesh_compression",
    "Draco-compressed geometry, which facebake cannot decode; re-save it with meshopt compression (gltf-transform meshopt) or none",
)];
/// The extension whose bufferViews are decoded before reading.
const MESHOPT: &str = "EXT_meshopt_compression";
/// The extension whose integer attributes are converted to float32 after reading.
pub(crate) const QUANTIZATION: &str = "KHR_mesh_quantization";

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
pub(crate) type Opened = (Gltf, Vec<Vec<u8>>, Vec<String>, Quantization);

/// [`open`], and the rounding of the file's quantized attributes, which are read
/// as float32 (KHR_mesh_quantization; see [`dequantize`]).
pub(crate) fn load(path: &Path) -> Result<Opened> {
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

fn shorten(message: &str) -> String {
    let parts: Vec<&str> = message.split("; ").collect();
    if parts.len() <= 3 {
        return message.to_string();
    }
    format!("{}; and {} more", parts[..3].join("; "), parts.len() - 3)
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
