//! KHR_mesh_quantization for a built asset (as [`super::gltf::build`] made it):
//! integer attributes where they keep the shapes within validation's tolerances.
//!
//! * Target position deltas become SHORT integers in units of 2^-k m, the finest
//!   power of two whose range holds the largest delta, at most 2^-19 m
//!   ([`FINEST_UNIT_EXPONENT`]); the node's scale is 2^-k
//!   (the extension's dequantization transform). The rest positions stay float32,
//!   multiplied by 2^k: exact, so a reader's rest positions are the mesh's to the
//!   bit. A delta is rounded by at most half a unit a component.
//! * Rest normals, and target normal deltas whose components lie in [-1, 1],
//!   become normalized BYTE (steps of 1/127, gltfpack's default 8 bits for
//!   normals): a rounding of at most 1/254 a component, which `validate` adds to
//!   its normal tolerance as for any quantized file. Deltas beyond [-1, 1] (a normal turned past a right
//!   angle) stay float32, for EXT_meshopt_compression's exponential filter
//!   ([`super::meshopt`]).
//! * Sparse target entries that round to zero are left out: their vertices read
//!   the zero they round to.
//! * Texture coordinates in [0, 1] become normalized UNSIGNED_SHORT (steps of
//!   1/65535).
//! * Targets that move nothing on a primitive share one accessor there.
//!
//! * Morph weights of the animations become normalized UNSIGNED_SHORT (steps of
//!   1/65535) where they lie in [0, 1] (glTF 2.0 allows it without the extension),
//!   stored sparse (the non-zero weights and their places, on zeros): a clip drives
//!   a few of the targets, and scattered non-zero values cost the vertex codec a
//!   whole group of 16 each.
//!
//! Every other accessor is kept as it is. A reader places the mesh by the node's
//! whole transform; `validate` compares in the mesh's own frame, so it takes off
//! the translation `bake --origin` gave the node (`asset.extras.facebake.placement`).

use serde_json::{json, Value};

const EXTENSION: &str = "KHR_mesh_quantization";
const FLOAT: u64 = 5126;
const BYTE: i64 = 5120;
const SHORT: i64 = 5122;
const UNSIGNED_SHORT: i64 = 5123;
/// The finest unit of a position delta: 2^-19 m (1.9 µm). A delta is rounded by
/// at most 0.95 µm a component, 1.65 µm as a vector, inside validation's target
/// tolerance (1e-5 of the head's height: 2.9 µm on the built-in head).
const FINEST_UNIT_EXPONENT: f64 = 19.0;

/// How one view's float32 values are stored instead.
#[derive(Clone, Copy, PartialEq, Debug)]
enum Store {
    /// Multiplied by a power of two, still float32.
    Scaled(f32),
    /// VEC3 as SHORT, `round(x × scale)`; `padded` with two bytes an element (a
    /// vertex attribute's 4-byte alignment).
    Short { scale: f32, padded: bool },
    /// VEC3 in [-1, 1] as normalized BYTE; `padded` with one byte an element.
    UnitByte { padded: bool },
    /// Values in [0, 1] as normalized UNSIGNED_SHORT.
    UnitShort,
}

impl Store {
    fn apply(self, bytes: &[u8]) -> Vec<u8> {
        let floats = bytes.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]));
        match self {
            Store::Scaled(s) => floats.flat_map(|x| (x * s).to_le_bytes()).collect(),
            Store::Short { scale, padded } => {
                vec3_integers(floats.map(|x| (x * scale).round() as i16).map(i16::to_le_bytes), padded)
            }
            Store::UnitByte { padded } => vec3_integers(floats.map(|x| [unit_byte(x) as u8]), padded),
            Store::UnitShort => {
                floats.flat_map(|x| ((x.clamp(0.0, 1.0) * 65535.0).round() as u16).to_le_bytes()).collect()
            }
        }
    }

    /// Whether the float32 `element` is stored as zeros.
    fn rounds_to_zero(self, element: &[u8]) -> bool {
        self.apply(element).iter().all(|&b| b == 0)
    }
}

/// A component as a normalized signed byte: `round(x × 127)`.
fn unit_byte(x: f32) -> i8 {
    (x.clamp(-1.0, 1.0) * 127.0).round() as i8
}

/// Integer VEC3 components, each `N` bytes, three an element; `padded` to a
/// multiple of 4 bytes an element (a vertex attribute's alignment).
fn vec3_integers<const N: usize>(components: impl Iterator<Item = [u8; N]>, padded: bool) -> Vec<u8> {
    let components: Vec<[u8; N]> = components.collect();
    let mut out = Vec::with_capacity(components.len() * (N + 1));
    for v in components.chunks_exact(3) {
        v.iter().for_each(|c| out.extend_from_slice(c));
        if padded {
            out.resize(out.len().next_multiple_of(4), 0);
        }
    }
    out
}

fn index(v: &Value) -> Option<usize> {
    v.as_u64().map(|i| i as usize)
}

/// The float32 values of accessor `a`'s own data: its view (dense) or its sparse
/// values; `None` when it has neither or they are not float32.
fn values<'b>(json: &Value, a: &Value, bin: &'b [u8]) -> Option<(usize, &'b [u8])> {
    if a["componentType"].as_u64() != Some(FLOAT) {
        return None;
    }
    let view = match a.get("sparse") {
        Some(s) => index(&s["values"]["bufferView"])?,
        None => index(&a["bufferView"])?,
    };
    let v = &json["bufferViews"][view];
    let (offset, length) = (index(&v["byteOffset"]).unwrap_or(0), index(&v["byteLength"])?);
    Some((view, bin.get(offset..offset + length)?))
}

/// Rewrites each component of accessor `a`'s `min` and `max` through `f`.
fn map_bounds(a: &mut Value, f: impl Fn(f64) -> Value) {
    for key in ["min", "max"] {
        a[key] = Value::Array(a[key].as_array().into_iter().flatten().filter_map(Value::as_f64).map(&f).collect());
    }
}

/// Whether every float32 value of accessor `a`'s own data lies in `range`.
fn all_within(json: &Value, a: &Value, bin: &[u8], range: std::ops::RangeInclusive<f32>) -> bool {
    values(json, a, bin)
        .is_some_and(|(_, b)| b.chunks_exact(4).all(|c| range.contains(&f32::from_le_bytes([c[0], c[1], c[2], c[3]]))))
}

/// Rewrites `json` and `bin` with KHR_mesh_quantization as the module says;
/// returns the new buffer (the input's when nothing is quantized).
pub fn quantize(json: &mut Value, bin: &[u8]) -> Vec<u8> {
    let accessors = json["accessors"].as_array().cloned().unwrap_or_default();
    let prims: Vec<Value> = json["meshes"]
        .as_array()
        .into_iter()
        .flatten()
        .flat_map(|m| m["primitives"].as_array())
        .flatten()
        .cloned()
        .collect();
    let of = |prim: &Value, key: &str| index(&prim["attributes"][key]);
    let rest: Vec<usize> = prims.iter().filter_map(|p| of(p, "POSITION")).collect();
    let targets = |key: &'static str| {
        prims
            .iter()
            .flat_map(|p| p["targets"].as_array().cloned().unwrap_or_default())
            .filter_map(move |t| index(&t[key]))
            .collect::<Vec<usize>>()
    };
    let deltas = targets("POSITION");
    // The largest delta component, from the accessors' bounds.
    let largest = deltas
        .iter()
        .flat_map(|&i| ["min", "max"].map(|k| accessors.get(i).map(|a| a[k].clone())))
        .flatten()
        .flat_map(|b| b.as_array().cloned().unwrap_or_default())
        .filter_map(|x| x.as_f64())
        .fold(0.0f64, |m, x| m.max(x.abs()));
    // Every mesh drawn by one node (the bake's single head node).
    let nodes = json["nodes"].as_array().map_or(0, Vec::len);
    if deltas.is_empty()
        || !largest.is_finite()
        || largest > 1.0
        || nodes != 1
        || json["nodes"][0].get("scale").is_some()
    {
        return bin.to_vec();
    }
    let k =
        (f64::from(i16::MAX) / largest.max(f64::MIN_POSITIVE)).log2().floor().clamp(0.0, FINEST_UNIT_EXPONENT) as i32;
    let unit = 2f32.powi(k);
    let mut stores: Vec<Option<Store>> = vec![None; json["bufferViews"].as_array().map_or(0, Vec::len)];
    let mut users = vec![0usize; stores.len()];
    for a in &accessors {
        for v in [&a["bufferView"], &a["sparse"]["values"]["bufferView"], &a["sparse"]["indices"]["bufferView"]] {
            if let Some(u) = index(v).and_then(|v| users.get_mut(v)) {
                *u += 1;
            }
        }
    }
    for img in json["images"].as_array().into_iter().flatten() {
        if let Some(u) = index(&img["bufferView"]).and_then(|v| users.get_mut(v)) {
            *u += 1;
        }
    }
    let mut changed: Vec<(usize, Value)> = Vec::new();
    let mut plan = |i: usize, store: Store, a: Value, stores: &mut Vec<Option<Store>>| {
        let Some((view, _)) = values(json, &accessors[i], bin) else { return };
        if users[view] != 1
            || index(&a["byteOffset"]).unwrap_or(0) != 0
            || a.get("sparse").and_then(|s| s["values"].get("byteOffset")).is_some()
        {
            return;
        }
        stores[view] = Some(store);
        changed.push((i, a));
    };
    for &i in &rest {
        let mut a = accessors[i].clone();
        map_bounds(&mut a, |x| json!(x as f32 * unit));
        plan(i, Store::Scaled(unit), a, &mut stores);
    }
    for i in prims.iter().flat_map(|p| {
        p["attributes"]
            .as_object()
            .into_iter()
            .flatten()
            .filter(|(k, _)| k.starts_with("TEXCOORD_"))
            .filter_map(|(_, v)| index(v))
    }) {
        let mut a = accessors[i].clone();
        let within = all_within(json, &a, bin, 0.0..=1.0);
        if within && a.get("sparse").is_none() {
            a["componentType"] = json!(UNSIGNED_SHORT);
            a["normalized"] = json!(true);
            plan(i, Store::UnitShort, a, &mut stores);
        }
    }
    for &i in &deltas {
        let mut a = accessors[i].clone();
        let dense = a.get("sparse").is_none();
        map_bounds(&mut a, |x| json!((x as f32 * unit).round() as i64));
        a["componentType"] = json!(SHORT);
        plan(i, Store::Short { scale: unit, padded: dense }, a, &mut stores);
    }
    // Rest normals and normal deltas.
    for i in prims.iter().filter_map(|p| of(p, "NORMAL")).chain(targets("NORMAL")) {
        let mut a = accessors[i].clone();
        if all_within(json, &a, bin, -1.0..=1.0) {
            let dense = a.get("sparse").is_none();
            a["componentType"] = json!(BYTE);
            a["normalized"] = json!(true);
            plan(i, Store::UnitByte { padded: dense }, a, &mut stores);
        }
    }
    let weights: Vec<usize> = json["animations"]
        .as_array()
        .into_iter()
        .flatten()
        .flat_map(|anim| {
            let samplers = anim["samplers"].clone();
            anim["channels"]
                .as_array()
                .cloned()
                .unwrap_or_default()
                .into_iter()
                .filter(|c| c["target"]["path"] == "weights")
                .filter_map(move |c| index(&samplers[index(&c["sampler"])?]["output"]))
        })
        .collect();
    for &i in &weights {
        let mut a = accessors[i].clone();
        let within = all_within(json, &a, bin, 0.0..=1.0);
        if within && a["type"] == "SCALAR" && a.get("sparse").is_none() {
            a["componentType"] = json!(UNSIGNED_SHORT);
            a["normalized"] = json!(true);
            plan(i, Store::UnitShort, a, &mut stores);
        }
    }
    if changed.is_empty() {
        return bin.to_vec();
    }
    for (i, a) in changed {
        json["accessors"][i] = a;
    }
    let replaced = drop_zero_entries(json, bin, &stores, &users);
    // The buffer again, view by view, each changed one as it is now stored.
    let mut out = Vec::with_capacity(bin.len());
    for (i, (view, store)) in json["bufferViews"].as_array_mut().into_iter().flatten().zip(&stores).enumerate() {
        while !out.len().is_multiple_of(4) {
            out.push(0);
        }
        let (offset, length) = (index(&view["byteOffset"]).unwrap_or(0), index(&view["byteLength"]).unwrap_or(0));
        let bytes = replaced[i].as_deref().unwrap_or(&bin[offset..offset + length]);
        let stored = store.map_or_else(|| bytes.to_vec(), |s| s.apply(bytes));
        match store {
            Some(Store::Short { padded: true, .. }) => view["byteStride"] = json!(8),
            Some(Store::UnitByte { padded: true }) => view["byteStride"] = json!(4),
            _ => {}
        }
        view["byteOffset"] = json!(out.len());
        view["byteLength"] = json!(stored.len());
        out.extend_from_slice(&stored);
    }
    sparse_weights(json, &mut out, &weights);
    json["buffers"][0]["byteLength"] = json!(out.len());
    share_empty(json, &out);
    prune(json);
    json["nodes"][0]["scale"] = json!(vec![1.0 / f64::from(unit); 3]);
    for list in ["extensionsUsed", "extensionsRequired"] {
        let l = json.as_object_mut().expect("object").entry(list).or_insert(json!([]));
        if let Some(a) = l.as_array_mut() {
            a.push(json!(EXTENSION));
        }
    }
    out
}

/// Leaves out of every sparse target accessor stored as integers (`stores`, per
/// view) the entries whose value rounds to zero, keeping one when all do (a
/// sparse accessor has at least one); returns, per view, the bytes of the entries
/// kept (indices, and float32 values still to be stored), for views that lose any.
fn drop_zero_entries(json: &mut Value, bin: &[u8], stores: &[Option<Store>], users: &[usize]) -> Vec<Option<Vec<u8>>> {
    let mut replaced = vec![None; stores.len()];
    let views = json["bufferViews"].clone();
    let bytes = |v: usize| {
        let view = &views[v];
        let (offset, length) = (index(&view["byteOffset"]).unwrap_or(0), index(&view["byteLength"])?);
        bin.get(offset..offset + length)
    };
    for a in json["accessors"].as_array_mut().into_iter().flatten() {
        let Some(s) = a.get("sparse") else { continue };
        let (Some(iv), Some(vv)) = (index(&s["indices"]["bufferView"]), index(&s["values"]["bufferView"])) else {
            continue;
        };
        let Some(store @ (Store::Short { .. } | Store::UnitByte { .. })) = stores.get(vv).copied().flatten() else {
            continue;
        };
        let size = match s["indices"]["componentType"].as_i64() {
            Some(UNSIGNED_SHORT) => 2,
            Some(5125) => 4,
            _ => continue,
        };
        let count = index(&s["count"]).unwrap_or(0);
        let (Some(ib), Some(vb)) = (bytes(iv), bytes(vv)) else { continue };
        if users.get(iv) != Some(&1)
            || s["indices"].get("byteOffset").is_some()
            || ib.len() != count * size
            || vb.len() != count * 12
        {
            continue;
        }
        let mut keep: Vec<usize> = (0..count).filter(|&e| !store.rounds_to_zero(&vb[12 * e..12 * e + 12])).collect();
        if keep.len() == count {
            continue;
        }
        if keep.is_empty() {
            keep.push(0);
        }
        replaced[iv] = Some(keep.iter().flat_map(|&e| &ib[size * e..size * (e + 1)]).copied().collect());
        replaced[vv] = Some(keep.iter().flat_map(|&e| &vb[12 * e..12 * (e + 1)]).copied().collect());
        a["sparse"]["count"] = json!(keep.len());
    }
    replaced
}

/// Rewrites each UNSIGNED_SHORT accessor of `weights` as a sparse accessor on
/// zeros (no bufferView): its non-zero values and their indices (ascending, one
/// zero entry when all are zero), in two new views appended to `bin`.
fn sparse_weights(json: &mut Value, bin: &mut Vec<u8>, weights: &[usize]) {
    for &i in weights {
        let a = &json["accessors"][i];
        if a["componentType"].as_i64() != Some(UNSIGNED_SHORT) || a.get("sparse").is_some() {
            continue;
        }
        let Some(view) = index(&a["bufferView"]) else { continue };
        let v = &json["bufferViews"][view];
        let (offset, count) = (
            index(&v["byteOffset"]).unwrap_or(0) + index(&a["byteOffset"]).unwrap_or(0),
            index(&a["count"]).unwrap_or(0),
        );
        let Some(bytes) = bin.get(offset..offset + 2 * count) else { continue };
        let mut entries: Vec<(u32, [u8; 2])> = bytes
            .chunks_exact(2)
            .enumerate()
            .filter(|(_, b)| b != &[0, 0])
            .map(|(k, b)| (k as u32, [b[0], b[1]]))
            .collect();
        if entries.is_empty() {
            entries.push((0, [0, 0]));
        }
        let wide = count > usize::from(u16::MAX);
        let mut put = |bin: &mut Vec<u8>, bytes: Vec<u8>| {
            while !bin.len().is_multiple_of(4) {
                bin.push(0);
            }
            let views = json["bufferViews"].as_array_mut().expect("views");
            views.push(json!({ "buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len() }));
            bin.extend_from_slice(&bytes);
            views.len() - 1
        };
        let indices: Vec<u8> = entries
            .iter()
            .flat_map(|(k, _)| if wide { k.to_le_bytes().to_vec() } else { (*k as u16).to_le_bytes().to_vec() })
            .collect();
        let iv = put(bin, indices);
        let vv = put(bin, entries.iter().flat_map(|(_, b)| *b).collect());
        let a = &mut json["accessors"][i];
        a.as_object_mut().map(|o| o.remove("bufferView"));
        a.as_object_mut().map(|o| o.remove("byteOffset"));
        a["sparse"] = json!({ "count": entries.len(),
            "indices": { "bufferView": iv, "componentType": if wide { 5125 } else { UNSIGNED_SHORT } },
            "values": { "bufferView": vv } });
    }
}

/// Points every target attribute that is zero everywhere (a sparse accessor with
/// one zero entry) at the first such accessor of its primitive with the same type.
fn share_empty(json: &mut Value, bin: &[u8]) {
    let views = json["bufferViews"].clone();
    let zero = |a: &Value| {
        let s = &a["sparse"];
        let v = &views[index(&s["values"]["bufferView"]).unwrap_or(usize::MAX)];
        let at = index(&v["byteOffset"]).unwrap_or(0) + index(&s["values"]["byteOffset"]).unwrap_or(0);
        let size = match a["componentType"].as_i64() {
            Some(BYTE) => 3,
            Some(SHORT) => 6,
            _ => 12,
        };
        s["count"].as_u64() == Some(1) && bin.get(at..at + size).is_some_and(|b| b.iter().all(|&x| x == 0))
    };
    let accessors = json["accessors"].clone();
    let mut meshes = json["meshes"].take();
    for prim in meshes.as_array_mut().into_iter().flatten().flat_map(|m| m["primitives"].as_array_mut()).flatten() {
        let mut first: Vec<(Value, usize)> = Vec::new();
        for t in prim["targets"].as_array_mut().into_iter().flatten() {
            for (_, r) in t.as_object_mut().into_iter().flatten() {
                let Some(a) = index(r).and_then(|i| accessors.get(i)) else { continue };
                if !zero(a) {
                    continue;
                }
                let kind = json!([a["componentType"], a["normalized"], a["count"], a["bufferView"]]);
                match first.iter().find(|(k, _)| *k == kind) {
                    Some(&(_, shared)) => *r = json!(shared),
                    None => first.push((kind, index(r).expect("checked"))),
                }
            }
        }
    }
    json["meshes"] = meshes;
}

/// Removes the accessors nothing refers to, then the bufferViews nothing refers
/// to, renumbering the references.
fn prune(json: &mut Value) {
    fn refs(json: &mut Value) -> Vec<&mut Value> {
        let mut out = Vec::new();
        let Value::Object(root) = json else { return out };
        for (key, value) in root.iter_mut() {
            match key.as_str() {
                "meshes" => {
                    for p in value
                        .as_array_mut()
                        .into_iter()
                        .flatten()
                        .flat_map(|m| m["primitives"].as_array_mut())
                        .flatten()
                    {
                        let Value::Object(p) = p else { continue };
                        for (k, v) in p.iter_mut() {
                            match k.as_str() {
                                "indices" => out.push(v),
                                "attributes" => out.extend(v.as_object_mut().into_iter().flat_map(|o| o.values_mut())),
                                "targets" => out.extend(
                                    v.as_array_mut()
                                        .into_iter()
                                        .flatten()
                                        .flat_map(|t| t.as_object_mut())
                                        .flat_map(|o| o.values_mut()),
                                ),
                                _ => {}
                            }
                        }
                    }
                }
                "animations" => {
                    for s in
                        value.as_array_mut().into_iter().flatten().flat_map(|a| a["samplers"].as_array_mut()).flatten()
                    {
                        let Value::Object(s) = s else { continue };
                        out.extend(s.iter_mut().filter(|(k, _)| *k == "input" || *k == "output").map(|(_, v)| v));
                    }
                }
                _ => {}
            }
        }
        out
    }
    let count = json["accessors"].as_array().map_or(0, Vec::len);
    let mut used = vec![false; count];
    for r in refs(json) {
        if let Some(u) = index(r).and_then(|i| used.get_mut(i)) {
            *u = true;
        }
    }
    let renumber = renumbering(&used);
    for r in refs(json) {
        if let Some(&n) = index(r).and_then(|i| renumber.get(i)) {
            *r = json!(n);
        }
    }
    keep_used(&mut json["accessors"], &used);
    // The views of the accessors kept, and of the images.
    let views = json["bufferViews"].as_array().map_or(0, Vec::len);
    let mut used = vec![false; views];
    let view_refs = |json: &mut Value, f: &mut dyn FnMut(&mut Value)| {
        for a in json["accessors"].as_array_mut().into_iter().flatten() {
            if a.get("bufferView").is_some() {
                f(&mut a["bufferView"]);
            }
            if a.get("sparse").is_some() {
                f(&mut a["sparse"]["indices"]["bufferView"]);
                f(&mut a["sparse"]["values"]["bufferView"]);
            }
        }
        for img in json["images"].as_array_mut().into_iter().flatten() {
            if img.get("bufferView").is_some() {
                f(&mut img["bufferView"]);
            }
        }
    };
    view_refs(json, &mut |v| {
        if let Some(u) = index(v).and_then(|i| used.get_mut(i)) {
            *u = true;
        }
    });
    let renumber = renumbering(&used);
    view_refs(json, &mut |v| {
        if let Some(&n) = index(v).and_then(|i| renumber.get(i)) {
            *v = json!(n);
        }
    });
    keep_used(&mut json["bufferViews"], &used);
}

/// The new index of each kept entry of a list, given which are kept (`used`):
/// kept entries keep their order.
fn renumbering(used: &[bool]) -> Vec<usize> {
    used.iter()
        .scan(0, |n, &u| {
            *n += usize::from(u);
            Some(n.saturating_sub(1))
        })
        .collect()
}

/// Drops the entries of the JSON array `list` that `used` does not keep.
fn keep_used(list: &mut Value, used: &[bool]) {
    if let Some(items) = list.as_array_mut() {
        let mut i = 0;
        items.retain(|_| {
            i += 1;
            used[i - 1]
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A delta read back as a reader does (SHORT × the node's scale) is within half
    /// a unit of 2^-k a component, and the rest position times the scale is the
    /// written float32 to the bit.
    #[test]
    fn deltas_round_within_half_a_unit() {
        let rest = [0.0123f32, -0.3, 1.75];
        let delta = [0.004_56f32, -0.000_123, 0.0];
        let floats = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let mut bin = floats(&rest);
        bin.extend(floats(&delta));
        let mut json = json!({
            "nodes": [{ "mesh": 0 }],
            "meshes": [{ "primitives": [{ "attributes": { "POSITION": 0 }, "targets": [{ "POSITION": 1 }] }] }],
            "accessors": [
                { "bufferView": 0, "componentType": 5126, "count": 1, "type": "VEC3", "min": rest, "max": rest },
                { "bufferView": 1, "componentType": 5126, "count": 1, "type": "VEC3", "min": delta, "max": delta }],
            "bufferViews": [{ "buffer": 0, "byteOffset": 0, "byteLength": 12 }, { "buffer": 0, "byteOffset": 12, "byteLength": 12 }],
            "buffers": [{ "byteLength": 24 }] });
        let out = quantize(&mut json, &bin);
        let scale = json["nodes"][0]["scale"][0].as_f64().unwrap();
        // 0.00456 m × 2^22 ≤ 32767 would fit; the unit is at most 2^-19 m.
        assert_eq!(scale, 2f64.powi(-19));
        let view = |i: usize| {
            let v = &json["bufferViews"][i];
            let o = v["byteOffset"].as_u64().unwrap() as usize;
            &out[o..o + v["byteLength"].as_u64().unwrap() as usize]
        };
        for (k, x) in rest.iter().enumerate() {
            let b = &view(0)[4 * k..4 * k + 4];
            assert_eq!((f64::from(f32::from_le_bytes(b.try_into().unwrap())) * scale) as f32, *x);
        }
        assert_eq!(json["accessors"][1]["componentType"], 5122);
        assert_eq!(json["bufferViews"][1]["byteStride"], 8);
        for (k, x) in delta.iter().enumerate() {
            let q = i16::from_le_bytes(view(1)[2 * k..2 * k + 2].try_into().unwrap());
            assert!((f64::from(q) * scale - f64::from(*x)).abs() <= 0.5 * scale, "{x} -> {q}");
        }
        assert_eq!(json["accessors"][1]["max"][0], (0.00456f32 * 524288.0).round() as i64);
        assert!(json["extensionsRequired"].as_array().unwrap().iter().any(|x| x == EXTENSION));
    }

    /// Sparse normal deltas in [-1, 1] become normalized bytes, `round(x × 127)` by
    /// hand, and an entry that rounds to zero is left out with its index; a
    /// target whose normal delta leaves [-1, 1] keeps float32.
    #[test]
    fn normal_deltas_become_bytes_and_zeros_leave() {
        let floats = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let rest = [0.0f32, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0, 0.1, 0.0];
        let position = [0.001f32, 0.0, 0.0];
        // Vertex 0: (0.5, -0.25, 1.0); vertex 2: a delta of 0.003 a component, under
        // half of 1/127.
        let small = [0.5f32, -0.25, 1.0, 0.003, -0.003, 0.0];
        let large = [1.5f32, -0.5, 0.0];
        let mut bin = floats(&rest);
        for part in [floats(&position), [0u8, 0, 2, 0].to_vec(), floats(&small), [1u8, 0].to_vec(), floats(&large)] {
            bin.resize(bin.len().next_multiple_of(4), 0);
            bin.extend(part);
        }
        let view = |o: usize, l: usize| json!({ "buffer": 0, "byteOffset": o, "byteLength": l });
        let sparse = |n: usize, iv: usize, vv: usize| {
            json!({ "count": n,
            "indices": { "bufferView": iv, "componentType": 5123 }, "values": { "bufferView": vv } })
        };
        let mut json = json!({
            "nodes": [{ "mesh": 0 }],
            "meshes": [{ "primitives": [{ "attributes": { "POSITION": 0 },
                "targets": [{ "POSITION": 1, "NORMAL": 2 }, { "POSITION": 1, "NORMAL": 3 }] }] }],
            "accessors": [
                { "bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0.0, 0.0, 0.0], "max": [0.1, 0.1, 0.0] },
                { "bufferView": 1, "componentType": 5126, "count": 1, "type": "VEC3", "min": position, "max": position },
                { "componentType": 5126, "count": 3, "type": "VEC3", "sparse": sparse(2, 2, 3) },
                { "componentType": 5126, "count": 3, "type": "VEC3", "sparse": sparse(1, 4, 5) }],
            "bufferViews": [view(0, 36), view(36, 12), view(48, 4), view(52, 24), view(76, 2), view(80, 12)],
            "buffers": [{ "byteLength": bin.len() }] });
        let out = quantize(&mut json, &bin);
        let bytes_of = |json: &Value, v: &Value| {
            let v = &json["bufferViews"][v.as_u64().unwrap() as usize];
            let o = v["byteOffset"].as_u64().unwrap() as usize;
            out[o..o + v["byteLength"].as_u64().unwrap() as usize].to_vec()
        };
        let normal = json["meshes"][0]["primitives"][0]["targets"][0]["NORMAL"].clone();
        let a = json["accessors"][normal.as_u64().unwrap() as usize].clone();
        assert_eq!((a["componentType"].as_i64(), a["normalized"].as_bool()), (Some(BYTE), Some(true)));
        assert_eq!(a["sparse"]["count"], 1, "the entry that rounds to zero is left out");
        assert_eq!(bytes_of(&json, &a["sparse"]["indices"]["bufferView"]), [0, 0]);
        let by_hand = [64i8, -32, 127].map(|b| b as u8);
        assert_eq!(bytes_of(&json, &a["sparse"]["values"]["bufferView"]), by_hand);
        let normal = json["meshes"][0]["primitives"][0]["targets"][1]["NORMAL"].clone();
        let b = &json["accessors"][normal.as_u64().unwrap() as usize];
        assert_eq!(b["componentType"].as_u64(), Some(FLOAT), "a delta beyond [-1, 1] stays float32");
        assert_eq!(b["sparse"]["count"], 1);
    }
}
