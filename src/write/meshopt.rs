//! EXT_meshopt_compression for a built asset (meshoptimizer's codecs through the
//! `meshopt` crate): every vertex, index, sparse and animation bufferView is stored
//! encoded in buffer 0, and the views themselves point into a fallback buffer
//! without data (extensionsRequired), which a reader fills by decoding.
//!
//! First the asset is quantized ([`super::quantize`]: KHR_mesh_quantization,
//! position deltas, normals and normal deltas as integers). The codecs are
//! lossless; the float32 morph target deltas left go through the EXPONENTIAL filter (a shorter mantissa,
//! [`POSITION_FILTER`], [`NORMAL_FILTER`]), which keeps them within validation's
//! target tolerances. The rest positions stay exact float32, so `validate` still
//! matches every vertex to the mesh by its bits. Images are kept as they are (PNG
//! is compressed already).

use serde_json::{json, Value};

/// The EXPONENTIAL filter's settings for one view.
#[derive(Clone, Copy, PartialEq, Debug)]
pub struct Exponential {
    /// Mantissa bits.
    pub bits: i32,
    /// One exponent per component over the whole view (meshoptimizer's
    /// SharedComponent mode: an absolute step of 2^(1 - bits) of the largest
    /// value), else one per value (a relative step).
    pub shared: bool,
}

/// Position deltas left float32 (not quantized): a relative error of about 2^-15
/// of each component (1.2 µm on the built-in head's largest, the jaw's; the target
/// tolerance is 1e-5 of the head's height, 2.9 µm).
pub const POSITION_FILTER: Exponential = Exponential { bits: 15, shared: false };
/// Normal deltas: 13 bits over the largest component of any target (1.88 on the
/// built-in head: a step of 2^-11, a rounding of at most 2.4e-4 a component,
/// 0.024° on a normal, against validation's 0.05°). Small deltas get small
/// mantissas, which the vertex codec stores in few bits.
pub const NORMAL_FILTER: Exponential = Exponential { bits: 13, shared: true };

const EXTENSION: &str = "EXT_meshopt_compression";

/// How one bufferView is encoded.
#[derive(Clone, Copy, PartialEq, Debug)]
enum Use {
    /// Vertex data, `stride` bytes an element, optionally through the EXPONENTIAL
    /// filter.
    Attributes { stride: usize, exp: Option<Exponential> },
    /// A triangle list's indices, 2 or 4 bytes each.
    Triangles { size: usize },
    /// Any other index sequence (sparse indices), 2 or 4 bytes each.
    Indices { size: usize },
}

fn element_size(accessor: &Value) -> Option<usize> {
    let component = match accessor["componentType"].as_u64()? {
        5120 | 5121 => 1,
        5122 | 5123 => 2,
        5125 | 5126 => 4,
        _ => return None,
    };
    let n = match accessor["type"].as_str()? {
        "SCALAR" => 1,
        "VEC2" => 2,
        "VEC3" => 3,
        "VEC4" => 4,
        _ => return None,
    };
    Some(component * n)
}

fn index(v: &Value) -> Option<usize> {
    v.as_u64().map(|i| i as usize)
}

/// What each bufferView holds, from the accessors and meshes that use it; `None`
/// for views used in ways that disagree, or not by accessors (images).
fn uses(json: &Value) -> Vec<Option<Use>> {
    let views = json["bufferViews"].as_array().map_or(0, Vec::len);
    let mut uses: Vec<Option<Option<Use>>> = vec![None; views];
    let mut offer = |view: Option<usize>, u: Option<Use>| {
        if let Some(slot) = view.and_then(|v| uses.get_mut(v)) {
            *slot = match *slot {
                None => Some(u),
                Some(old) if old == u => Some(u),
                Some(_) => Some(None),
            };
        }
    };
    let accessors = json["accessors"].as_array().cloned().unwrap_or_default();
    // The accessors of morph target deltas, with their filter's mantissa bits.
    let mut filtered = vec![None; accessors.len()];
    let mut triangles = vec![false; accessors.len()];
    for prim in json["meshes"].as_array().into_iter().flatten().flat_map(|m| m["primitives"].as_array()).flatten() {
        if prim["mode"].as_u64().unwrap_or(4) == 4 {
            if let Some(i) = index(&prim["indices"]).filter(|&i| i < triangles.len()) {
                triangles[i] = true;
            }
        }
        for target in prim["targets"].as_array().into_iter().flatten() {
            for (attribute, bits) in [("POSITION", POSITION_FILTER), ("NORMAL", NORMAL_FILTER)] {
                if let Some(i) = index(&target[attribute]).filter(|&i| i < filtered.len()) {
                    filtered[i] = Some(bits);
                }
            }
        }
    }
    for (i, a) in accessors.iter().enumerate() {
        let float = a["componentType"].as_u64() == Some(5126);
        let size = element_size(a);
        if let Some(size) = size {
            let stride = index(&json["bufferViews"][index(&a["bufferView"]).unwrap_or(usize::MAX)]["byteStride"]);
            let u = if triangles[i] {
                Use::Triangles { size }
            } else {
                let stride = stride.unwrap_or(size);
                // A sparse target's base (zeros) needs no filter: it is shared.
                let bits = filtered[i].filter(|_| float && a.get("sparse").is_none());
                Use::Attributes { stride, exp: bits }
            };
            offer(index(&a["bufferView"]), Some(u));
        }
        if let Some(s) = a.get("sparse") {
            let isize = match s["indices"]["componentType"].as_u64() {
                Some(5123) => Some(2),
                Some(5125) => Some(4),
                _ => None,
            };
            offer(index(&s["indices"]["bufferView"]), isize.map(|size| Use::Indices { size }));
            let bits = filtered[i].filter(|_| float);
            offer(index(&s["values"]["bufferView"]), size.map(|stride| Use::Attributes { stride, exp: bits }));
        }
    }
    uses.into_iter().map(Option::flatten).collect()
}

/// The EXPONENTIAL filter's encoding of the float32 `bytes` (`stride` bytes a
/// vector), and the float32 values a reader decodes from it.
fn exp_filter(bytes: &[u8], stride: usize, exp: Exponential) -> (Vec<u8>, Vec<u8>) {
    let floats: Vec<f32> = bytes.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
    let count = bytes.len() / stride;
    let mut encoded = vec![0u8; bytes.len()];
    // SAFETY: `encoded` holds count × stride bytes and `floats` count × stride / 4
    // floats, what meshopt_encodeFilterExp writes and reads (stride checked by the
    // caller: a multiple of 4 up to 256).
    unsafe {
        meshopt::ffi::meshopt_encodeFilterExp(
            encoded.as_mut_ptr().cast(),
            count,
            stride,
            exp.bits,
            floats.as_ptr(),
            if exp.shared {
                meshopt::ffi::meshopt_EncodeExpMode_meshopt_EncodeExpSharedComponent
            } else {
                meshopt::ffi::meshopt_EncodeExpMode_meshopt_EncodeExpSeparate
            },
        );
    }
    let mut decoded = encoded.clone();
    // SAFETY: the same count × stride bytes, decoded in place.
    unsafe { meshopt::ffi::meshopt_decodeFilterExp(decoded.as_mut_ptr().cast(), count, stride) };
    (encoded, decoded)
}

/// The stride the vertex codec encodes elements of `stride` bytes with: the least
/// multiple of 4 (a view of them is padded to a multiple of it, see [`merge`]).
fn codec_stride(stride: usize) -> Option<usize> {
    (stride > 0).then(|| (1..=4).map(|n| n * stride).find(|s| s.is_multiple_of(4)).expect("4 × stride is"))
}

/// A view's encoded bytes, element count, byte stride, mode and filter.
type Encoded = (Vec<u8>, usize, usize, &'static str, Option<&'static str>);

/// Encodes `bytes` as `u` says; `None` when the codec cannot take them (a stride
/// outside 4..=256 or not a multiple of 4, a count that does not divide).
fn encode(bytes: &[u8], u: Use) -> Option<Encoded> {
    match u {
        Use::Attributes { stride, exp } => {
            // Elements of 2 or 6 bytes (quantized scalars, VEC3s in sparse values)
            // are encoded two or four at a time: the codec takes multiples of 4.
            let stride = codec_stride(stride)?;
            if stride > 256 || !bytes.len().is_multiple_of(stride) {
                return None;
            }
            let count = bytes.len() / stride;
            let filtered = exp.map(|e| exp_filter(bytes, stride, e));
            let filter = filtered.as_ref().map(|_| "EXPONENTIAL");
            let data = filtered.as_ref().map_or(bytes, |(f, _)| f.as_slice());
            // SAFETY: the bound is meshoptimizer's for count elements of stride
            // bytes; the encoder writes at most that many.
            let encoded = unsafe {
                let bound = meshopt::ffi::meshopt_encodeVertexBufferBound(count, stride);
                let mut out = vec![0u8; bound];
                // Version 0: the bitstream EXT_meshopt_compression defines.
                let n = meshopt::ffi::meshopt_encodeVertexBufferLevel(
                    out.as_mut_ptr(),
                    out.len(),
                    data.as_ptr().cast(),
                    count,
                    stride,
                    3,
                    0,
                );
                out.truncate(n);
                out
            };
            (!encoded.is_empty()).then_some((encoded, count, stride, "ATTRIBUTES", filter))
        }
        Use::Triangles { size } | Use::Indices { size } => {
            let indices: Vec<u32> = match size {
                2 => bytes.chunks_exact(2).map(|b| u32::from(u16::from_le_bytes([b[0], b[1]]))).collect(),
                4 => bytes.chunks_exact(4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect(),
                _ => return None,
            };
            let vertices = indices.iter().max().map_or(0, |m| *m as usize + 1);
            let triangles = matches!(u, Use::Triangles { .. });
            if bytes.len() != indices.len() * size || (triangles && !indices.len().is_multiple_of(3)) {
                return None;
            }
            let encoded = if triangles {
                meshopt::encoding::encode_index_buffer(&indices, vertices).ok()?
            } else {
                meshopt::encoding::encode_index_sequence(&indices, vertices).ok()?
            };
            Some((encoded, indices.len(), size, if triangles { "TRIANGLES" } else { "INDICES" }, None))
        }
    }
}

/// Rewrites `json` and `bin` (as [`super::gltf::build`] made them) with
/// EXT_meshopt_compression: the encoded views in buffer 0, the decoded layout in a
/// fallback buffer 1 without data. Returns the new buffer 0.
pub fn compress(json: &mut Value, bin: &[u8]) -> Vec<u8> {
    let bin = &super::quantize::quantize(json, bin)[..];
    let uses = uses(json);
    // The filtered views hold what readers will decode: the bounds of the
    // accessors on them are those values' (a shared exponent is the joined view's,
    // known after `merge`; those views, normal deltas, have no bounds).
    let mut decoded = bin.to_vec();
    for (view, u) in json["bufferViews"].as_array().into_iter().flatten().zip(&uses) {
        if let Some(Use::Attributes { stride, exp: Some(bits) }) = *u {
            if bits.shared {
                continue;
            }
            let (offset, length) = (index(&view["byteOffset"]).unwrap_or(0), index(&view["byteLength"]).unwrap_or(0));
            if stride <= 256 && stride.is_multiple_of(4) && length.is_multiple_of(stride) {
                let (_, d) = exp_filter(&bin[offset..offset + length], stride, bits);
                decoded[offset..offset + length].copy_from_slice(&d);
            }
        }
    }
    rebound(json, &decoded);
    let (merged, uses) = merge(json, &decoded, uses);
    let bin = &merged[..];
    let mut out = Vec::with_capacity(bin.len() / 4);
    let Some(views) = json["bufferViews"].as_array_mut() else { return bin.to_vec() };
    let mut compressed = 0;
    for (view, u) in views.iter_mut().zip(uses) {
        while !out.len().is_multiple_of(4) {
            out.push(0);
        }
        let (offset, length) = (index(&view["byteOffset"]).unwrap_or(0), index(&view["byteLength"]).unwrap_or(0));
        let bytes = &bin[offset..offset + length];
        match u.and_then(|u| encode(bytes, u)) {
            Some((encoded, count, stride, mode, filter)) => {
                let mut ext = json!({ "buffer": 0, "byteOffset": out.len(), "byteLength": encoded.len(), "byteStride": stride,
                        "count": count, "mode": mode });
                if let Some(f) = filter {
                    ext["filter"] = json!(f);
                }
                out.extend_from_slice(&encoded);
                view["buffer"] = json!(1);
                view["extensions"] = json!({ EXTENSION: ext });
                compressed += 1;
            }
            None => {
                // Kept as it is, moved into buffer 0.
                view["byteOffset"] = json!(out.len());
                out.extend_from_slice(bytes);
            }
        }
    }
    if compressed == 0 {
        return bin.to_vec();
    }
    json["buffers"] = json!([
        { "byteLength": out.len() },
        { "byteLength": bin.len(), "extensions": { EXTENSION: { "fallback": true } } }
    ]);
    for list in ["extensionsUsed", "extensionsRequired"] {
        let l = json.as_object_mut().expect("object").entry(list).or_insert(json!([]));
        if let Some(a) = l.as_array_mut() {
            a.push(json!(EXTENSION));
        }
    }
    out
}

/// Joins the views that hold the same kind of data and are read only through
/// accessor offsets (sparse indices and values, animation keys: those without a
/// `target` or `byteStride`) into one view per kind, as glTF allows: hundreds of
/// small views would cost more JSON than their encoded bytes. Rewrites the
/// accessors' and images' references; returns the new buffer and each new view's
/// use.
fn merge(json: &mut Value, bin: &[u8], uses: Vec<Option<Use>>) -> (Vec<u8>, Vec<Option<Use>>) {
    let old: Vec<Value> = json["bufferViews"].as_array().cloned().unwrap_or_default();
    let mut views: Vec<Value> = Vec::new();
    let mut new_uses: Vec<Option<Use>> = Vec::new();
    let mut pieces: Vec<Vec<u8>> = Vec::new();
    // Per old view: its new view and its offset there.
    let mut moved: Vec<(usize, usize)> = Vec::with_capacity(old.len());
    let mut kinds: Vec<(Use, usize)> = Vec::new();
    for (v, u) in old.iter().zip(&uses) {
        let (offset, length) = (index(&v["byteOffset"]).unwrap_or(0), index(&v["byteLength"]).unwrap_or(0));
        let bytes = &bin[offset..offset + length];
        let joinable = v.get("target").is_none()
            && v.get("byteStride").is_none()
            && matches!(u, Some(Use::Attributes { .. } | Use::Indices { .. }));
        let kind = u.filter(|_| joinable).and_then(|u| kinds.iter().find(|(k, _)| *k == u).map(|(_, n)| *n));
        match kind {
            Some(n) => {
                moved.push((n, pieces[n].len()));
                pieces[n].extend_from_slice(bytes);
            }
            None => {
                let n = views.len();
                if joinable {
                    kinds.push((u.expect("joinable views have a use"), n));
                }
                moved.push((n, 0));
                let mut view = v.clone();
                view.as_object_mut().map(|o| o.remove("byteOffset"));
                views.push(view);
                new_uses.push(*u);
                pieces.push(bytes.to_vec());
            }
        }
    }
    let mut out = Vec::with_capacity(bin.len());
    for ((view, piece), u) in views.iter_mut().zip(&mut pieces).zip(&new_uses) {
        while !out.len().is_multiple_of(4) {
            out.push(0);
        }
        if let Some(Use::Attributes { stride, .. }) = u {
            if let Some(s) = codec_stride(*stride) {
                piece.resize(piece.len().next_multiple_of(s), 0);
            }
        }
        view["byteOffset"] = json!(out.len());
        view["byteLength"] = json!(piece.len());
        out.extend_from_slice(piece);
    }
    let rewrite = |at: &mut Value| {
        if let Some((n, extra)) = index(&at["bufferView"]).and_then(|v| moved.get(v).copied()) {
            at["bufferView"] = json!(n);
            if extra > 0 {
                at["byteOffset"] = json!(index(&at["byteOffset"]).unwrap_or(0) + extra);
            }
        }
    };
    for a in json["accessors"].as_array_mut().into_iter().flatten() {
        rewrite(a);
        if a.get("sparse").is_some() {
            rewrite(&mut a["sparse"]["indices"]);
            rewrite(&mut a["sparse"]["values"]);
        }
    }
    for image in json["images"].as_array_mut().into_iter().flatten() {
        rewrite(image);
    }
    json["bufferViews"] = Value::Array(views);
    (out, new_uses)
}

/// Recomputes `min` and `max` of every FLOAT accessor that has them from `bin`
/// (sparse values over the zeros they start from).
fn rebound(json: &mut Value, bin: &[u8]) {
    let views = json["bufferViews"].clone();
    let float_at = |view: &Value, offset: usize, i: usize, stride: usize| {
        let at = index(&view["byteOffset"]).unwrap_or(0) + offset + i * stride;
        f32::from_le_bytes([bin[at], bin[at + 1], bin[at + 2], bin[at + 3]])
    };
    for a in json["accessors"].as_array_mut().into_iter().flatten() {
        let (Some(min), Some(size)) = (a.get("min").and_then(Value::as_array).map(Vec::len), element_size(a)) else {
            continue;
        };
        if a["componentType"].as_u64() != Some(5126) || size != 4 * min {
            continue;
        }
        let count = index(&a["count"]).unwrap_or(0);
        let (mut lo, mut hi) = (vec![f32::INFINITY; min], vec![f32::NEG_INFINITY; min]);
        let mut offer = |k: usize, x: f32| {
            lo[k] = lo[k].min(x);
            hi[k] = hi[k].max(x);
        };
        match a.get("sparse") {
            Some(s) => {
                let n = index(&s["count"]).unwrap_or(0);
                let view = &views[index(&s["values"]["bufferView"]).unwrap_or(usize::MAX)];
                let offset = index(&s["values"]["byteOffset"]).unwrap_or(0);
                for i in 0..n {
                    for k in 0..min {
                        offer(k, float_at(view, offset + 4 * k, i, size));
                    }
                }
                if n < count {
                    (0..min).for_each(|k| offer(k, 0.0));
                }
            }
            None => {
                let Some(view) = index(&a["bufferView"]).map(|v| &views[v]) else { continue };
                let stride = index(&view["byteStride"]).unwrap_or(size);
                let offset = index(&a["byteOffset"]).unwrap_or(0);
                for i in 0..count {
                    for k in 0..min {
                        offer(k, float_at(view, offset + 4 * k, i, stride));
                    }
                }
            }
        }
        a["min"] = json!(lo);
        a["max"] = json!(hi);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The EXPONENTIAL filter's 32 bits by hand (EXT_meshopt_compression: a signed
    /// 8-bit exponent over a signed 24-bit mantissa, value = m × 2^e) give what the
    /// decoder gives, within 2^-bits of the value (of the largest value of its
    /// component with a shared exponent).
    #[test]
    fn exponential_filter_decodes_by_hand() {
        let values: [f32; 6] = [0.0123, -0.0004567, 0.0, 0.021_97, 1.0e-7, -0.5];
        let bytes: Vec<u8> = values.iter().flat_map(|x| x.to_le_bytes()).collect();
        for filter in [POSITION_FILTER, NORMAL_FILTER] {
            let bits = filter.bits;
            let (encoded, decoded) = exp_filter(&bytes, 12, filter);
            for (i, x) in values.iter().enumerate() {
                let word = u32::from_le_bytes(encoded[4 * i..4 * i + 4].try_into().unwrap());
                let e = (word as i32) >> 24;
                let m = ((word << 8) as i32) >> 8;
                let by_hand = m as f64 * 2f64.powi(e);
                let reader = f32::from_le_bytes(decoded[4 * i..4 * i + 4].try_into().unwrap());
                assert_eq!(by_hand as f32, reader, "value {x}, {bits} bits");
                assert!(m.unsigned_abs() < 1 << bits, "mantissa {m} within {bits} bits");
                let of = if filter.shared { values[i % 3].abs().max(values[i % 3 + 3].abs()) } else { x.abs() };
                assert!((by_hand - *x as f64).abs() <= of as f64 * 2f64.powi(1 - bits), "{x} -> {by_hand}");
            }
        }
    }

    /// Joined views keep every accessor's bytes at its new offset, and encoding
    /// them decodes (meshoptimizer's decoder) to the same bytes.
    #[test]
    fn joined_views_round_trip() {
        let bin: Vec<u8> = (0u16..16).flat_map(|i| i.to_le_bytes()).collect();
        let mut json = json!({
            "bufferViews": [{ "buffer": 0, "byteOffset": 0, "byteLength": 4 },
                { "buffer": 0, "byteOffset": 4, "byteLength": 24 }, { "buffer": 0, "byteOffset": 28, "byteLength": 4 }],
            "accessors": [
                { "componentType": 5126, "count": 3, "type": "VEC3", "sparse": { "count": 1,
                    "indices": { "bufferView": 0, "componentType": 5123 }, "values": { "bufferView": 1 } } },
                { "componentType": 5126, "count": 3, "type": "VEC3", "sparse": { "count": 1,
                    "indices": { "bufferView": 2, "componentType": 5123 }, "values": { "bufferView": 1, "byteOffset": 12 } } }
            ] });
        let uses = uses(&json);
        assert_eq!(uses[0], Some(Use::Indices { size: 2 }));
        let (out, joined) = merge(&mut json, &bin, uses);
        assert_eq!(joined.len(), 2, "the two index views are one: {joined:?}");
        let second = &json["accessors"][1]["sparse"];
        assert_eq!(
            (second["indices"]["bufferView"].as_u64(), second["indices"]["byteOffset"].as_u64()),
            (Some(0), Some(4))
        );
        let at = |v: &Value| v["byteOffset"].as_u64().unwrap() as usize;
        let indices_view = &json["bufferViews"][0];
        assert_eq!(out[at(indices_view)..at(indices_view) + 4], bin[..4]);
        assert_eq!(out[at(indices_view) + 4..at(indices_view) + 8], bin[28..32]);
        let values_view = &json["bufferViews"][second["values"]["bufferView"].as_u64().unwrap() as usize];
        let values = &out[at(values_view)..at(values_view) + 24];
        assert_eq!(values, &bin[4..28]);
        let (encoded, count, stride, mode, _) = encode(values, joined[1].unwrap()).unwrap();
        assert_eq!((count, stride, mode), (2, 12, "ATTRIBUTES"));
        let decoded: Vec<[u8; 12]> = meshopt::encoding::decode_vertex_buffer(&encoded, count).unwrap();
        assert_eq!(decoded.concat(), values);
    }
}
