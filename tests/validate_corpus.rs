//! Hostile files for `facebake validate`: every file of `tests/corpus/` (written by
//! [`corpus`] below, deterministically, from a small baked file) must be refused with
//! exit code 2 and one message naming the file and the problem, without a panic and
//! quickly; every truncation of a baked GLB must be refused by the reader; and a baked
//! file tampered with in one float must fail validation (exit 1) naming what changed.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use facebake::bake::clips::TimeChoice;
use facebake::bake::keys::Interpolation;
use facebake::bake::targets::TargetSet;
use facebake::bake::{self, ClipSet, Format, Settings};
use facebake::input::Inputs;
use facebake::model::timing::Pattern;
use serde_json::{json, Value};

/// Longest `facebake validate` may take to refuse a hostile file.
const LIMIT: Duration = Duration::from_secs(10);
/// Longest a full validation of the baked file may take (unoptimised builds are
/// much slower).
const FULL_LIMIT: Duration = Duration::from_secs(if cfg!(debug_assertions) { 600 } else { 60 });

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("facebake-corpus-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A valid baked file (built-in head, muscle targets, onset clips).
struct Valid {
    path: PathBuf,
    bytes: Vec<u8>,
    /// Rest positions of the built-in head in metres, as f32 (what the file stores).
    mesh_positions: Vec<[f32; 3]>,
}

fn valid() -> &'static Valid {
    static VALID: OnceLock<Valid> = OnceLock::new();
    VALID.get_or_init(|| {
        let inputs = Inputs { unit: Some(1.0), ..Inputs::default() };
        let l = inputs.load().expect("built-in inputs load");
        let s = Settings {
            sets: vec![TargetSet::Muscles],
            clips: vec![ClipSet::Onsets],
            emotions: vec![],
            timelines: vec![],
            pattern: Pattern::default(),
            time: TimeChoice::default(),
            intensity: 1.0,
            hold: 1.0,
            interpolation: Interpolation::Linear,
            key_tolerance: 2e-3,
            jaw_tolerance: 2.5e-4,
            check_rate: facebake::validate::SAMPLE_RATE,
        };
        let baked = bake::bake(&l.model, &l.facs, &l.mesh, &s).expect("bake");
        let provenance = bake::provenance(&l, &baked, &s);
        let path = scratch("valid").join("valid.glb");
        let options = bake::WriteOptions {
            format: Format::Glb,
            interpolation: s.interpolation,
            dense: false,
            origin: bake::Origin::Keep,
            compress: None,
        };
        bake::write(&path, options, &l.mesh, &baked, provenance).expect("write");
        let mesh_positions = l.mesh.positions.iter().map(|p| (*p * l.mesh.unit_m).as_vec3().to_array()).collect();
        Valid { bytes: std::fs::read(&path).unwrap(), path, mesh_positions }
    })
}

/// A GLB split into its JSON and its BIN chunk, with the BIN chunk's file offset.
struct Glb {
    json: Value,
    bin: Vec<u8>,
    bin_at: usize,
}

fn u32_at(b: &[u8], at: usize) -> usize {
    u32::from_le_bytes(b[at..at + 4].try_into().unwrap()) as usize
}

fn split(bytes: &[u8]) -> Glb {
    assert_eq!(&bytes[..4], b"glTF");
    let json_len = u32_at(bytes, 12);
    let json = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
    let bin_at = 20 + json_len + 8;
    let bin_len = u32_at(bytes, 20 + json_len);
    Glb { json, bin: bytes[bin_at..bin_at + bin_len].to_vec(), bin_at }
}

fn glb(json: &Value, bin: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    facebake::write::gltf::write_glb(&mut out, json, bin).expect("writing to memory");
    out
}

fn f32s(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|f| f.to_le_bytes()).collect()
}

/// A miniature facebake file: one triangle, one sparse morph target, one clip, with
/// the provenance (`asset`) of the valid baked file. The hostile variants are each
/// one change to it, so each is a few kilobytes.
fn mini(asset: &Value) -> (Value, Vec<u8>) {
    let mut bin = Vec::new();
    bin.extend(f32s(&[0.0, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.01, 0.0])); // 0: positions @0
    bin.extend(f32s(&[0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0])); // 1: normals @36
    bin.extend([0, 0, 1, 0, 2, 0, 0, 0]); // 2: indices @72
    bin.extend([1, 0, 0, 0]); // 3: sparse indices @80
    bin.extend(f32s(&[0.0, 0.0, 0.001])); // 4: sparse values @84
    bin.extend(f32s(&[0.0, 0.5])); // 5: key times @96
    bin.extend(f32s(&[0.0, 1.0])); // 6: weights @104
    let view = |offset: usize, length: usize| json!({ "buffer": 0, "byteOffset": offset, "byteLength": length });
    let json = json!({
        "asset": asset,
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "name": "head", "mesh": 0 }],
        "meshes": [{ "name": "head", "weights": [0.0],
            "primitives": [{ "attributes": { "POSITION": 0, "NORMAL": 1 }, "indices": 2, "mode": 4,
                "targets": [{ "POSITION": 3 }], "extras": { "facebake": { "group": "skin" } } }],
            "extras": { "targetNames": ["t0"], "facebake": { "targets": [] } } }],
        "animations": [{ "name": "clip",
            "samplers": [{ "input": 4, "output": 5, "interpolation": "LINEAR" }],
            "channels": [{ "sampler": 0, "target": { "node": 0, "path": "weights" } }] }],
        "accessors": [
            { "bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0.0, 0.0, 0.0], "max": [0.01, 0.01, 0.0] },
            { "bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3" },
            { "bufferView": 2, "componentType": 5123, "count": 3, "type": "SCALAR" },
            { "componentType": 5126, "count": 3, "type": "VEC3",
              "sparse": { "count": 1, "indices": { "bufferView": 3, "componentType": 5123 }, "values": { "bufferView": 4 } } },
            { "bufferView": 5, "componentType": 5126, "count": 2, "type": "SCALAR", "min": [0.0], "max": [0.5] },
            { "bufferView": 6, "componentType": 5126, "count": 2, "type": "SCALAR" }
        ],
        "bufferViews": [view(0, 36), view(36, 36), view(72, 6), view(80, 2), view(84, 12), view(96, 8), view(104, 8)],
        "buffers": [{ "byteLength": bin.len() }],
    });
    (json, bin)
}

/// One hostile file: its name, its bytes, and words the error message must contain.
struct Case {
    name: &'static str,
    bytes: Vec<u8>,
    expect: &'static str,
}

/// Deterministic pseudo-random bytes.
fn garbage(n: usize, mut seed: u64) -> Vec<u8> {
    (0..n)
        .map(|_| {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 33) as u8
        })
        .collect()
}

/// The hostile corpus, derived from the valid baked file and its miniature.
fn corpus() -> Vec<Case> {
    let v = valid();
    let full = split(&v.bytes);
    let (mj, mb) = mini(&full.json["asset"]);
    let mini_glb = glb(&mj, &mb);
    let json_len = u32_at(&mini_glb, 12);
    let mut cases = Vec::new();
    let mut add = |name: &'static str, bytes: Vec<u8>, expect: &'static str| cases.push(Case { name, bytes, expect });
    // A variant of the miniature with one change to its JSON.
    let edit = |f: &dyn Fn(&mut Value)| {
        let mut j = mj.clone();
        f(&mut j);
        glb(&j, &mb)
    };
    // A variant of the miniature with one change to its bytes.
    let patch = |at: usize, value: u32| {
        let mut b = mini_glb.clone();
        b[at..at + 4].copy_from_slice(&value.to_le_bytes());
        b
    };
    let gltf_uri = |uri: &str| {
        let mut j = mj.clone();
        j["buffers"][0]["uri"] = json!(uri);
        serde_json::to_vec_pretty(&j).unwrap()
    };

    add("empty.glb", vec![], "not a valid glTF");
    add("garbage.glb", garbage(4096, 1), "not a valid glTF");
    let mut magic = garbage(4096, 2);
    magic[..4].copy_from_slice(b"glTF");
    magic[4..8].copy_from_slice(&2u32.to_le_bytes());
    magic[8..12].copy_from_slice(&4096u32.to_le_bytes());
    add("garbage_after_magic.glb", magic, "not a valid glTF");
    add("truncated_in_header.glb", v.bytes[..7].to_vec(), "GLB header");
    add("truncated_after_header.glb", v.bytes[..12].to_vec(), "GLB header");
    add("truncated_mid_json.glb", v.bytes[..20 + 4000].to_vec(), "GLB header");
    add("truncated_mid_bin.glb", mini_glb[..mini_glb.len() - 40].to_vec(), "GLB header");
    add("truncated_mid_bin_of_baked.glb", v.bytes[..full.bin_at + 4096].to_vec(), "GLB header");
    add("not_gltf.gltf", br#"{"hello": 1}"#.to_vec(), "not a valid glTF");
    let mut no_asset = mj.clone();
    no_asset.as_object_mut().unwrap().remove("asset");
    add("missing_asset.gltf", serde_json::to_vec_pretty(&no_asset).unwrap(), "asset");
    let deep = format!("{}{}", "[".repeat(100_000), "]".repeat(100_000));
    add("deep_nesting.gltf", deep.into_bytes(), "not a valid glTF");
    add("uri_parent.gltf", gltf_uri("../../etc/passwd"), "outside the file's folder");
    add("uri_absolute.gltf", gltf_uri("/etc/passwd"), "outside the file's folder");
    add("uri_http.gltf", gltf_uri("http://example.com/x.bin"), "outside the file's folder");
    add("uri_missing.gltf", gltf_uri("missing.bin"), "missing.bin");
    let mut no_bin = mini_glb[..12 + 8 + json_len].to_vec();
    let total = no_bin.len() as u32;
    no_bin[8..12].copy_from_slice(&total.to_le_bytes());
    add("no_bin_chunk.glb", no_bin, "BIN chunk");
    add("accessor_offset_past_view.glb", edit(&|j| j["accessors"][0]["byteOffset"] = json!(24)), "accessors[0]");
    add("accessor_count_past_view.glb", edit(&|j| j["accessors"][1]["count"] = json!(100)), "accessors[1]");
    add("accessor_offset_huge.glb", edit(&|j| j["accessors"][0]["byteOffset"] = json!(u64::MAX - 7)), "accessors[0]");
    add("accessor_count_4000000000.glb", edit(&|j| j["accessors"][1]["count"] = json!(4_000_000_000u64)), "4000000000");
    add("sparse_only_count_huge.glb", edit(&|j| j["accessors"][3]["count"] = json!(1u64 << 26)), "targets[0].POSITION");
    add("view_past_buffer.glb", edit(&|j| j["bufferViews"][1]["byteOffset"] = json!(100)), "bufferViews[1]");
    add("view_offset_huge.glb", edit(&|j| j["bufferViews"][1]["byteOffset"] = json!(u64::MAX - 7)), "bufferViews[1]");
    add("buffer_length_huge.glb", edit(&|j| j["buffers"][0]["byteLength"] = json!(1u64 << 40)), "byteLength");
    add("sparse_count_past_accessor_count.glb", edit(&|j| j["accessors"][3]["sparse"]["count"] = json!(5)), "sparse");
    add(
        "sparse_values_past_view.glb",
        edit(&|j| j["accessors"][3]["sparse"]["values"]["byteOffset"] = json!(8)),
        "sparse",
    );
    add("sparse_values_with_stride.glb", edit(&|j| j["bufferViews"][4]["byteStride"] = json!(4)), "sparse");
    add(
        "normal_scalar_with_stride.glb",
        edit(&|j| {
            j["accessors"][1]["type"] = json!("SCALAR");
            j["bufferViews"][1]["byteStride"] = json!(4);
        }),
        "NORMAL",
    );
    add(
        "position_index_out_of_range.glb",
        edit(&|j| j["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(99)),
        "POSITION",
    );
    add(
        "target_position_index_out_of_range.glb",
        edit(&|j| j["meshes"][0]["primitives"][0]["targets"][0]["POSITION"] = json!(99)),
        "not a valid glTF",
    );
    add("target_position_scalar.glb", edit(&|j| j["accessors"][3]["type"] = json!("SCALAR")), "expected VEC3 FLOAT");
    add(
        "animation_output_index_out_of_range.glb",
        edit(&|j| j["animations"][0]["samplers"][0]["output"] = json!(99)),
        "not a valid glTF",
    );
    add(
        "channel_node_out_of_range.glb",
        edit(&|j| j["animations"][0]["channels"][0]["target"]["node"] = json!(99)),
        "target.node",
    );
    add(
        "target_counts_differ.glb",
        edit(&|j| {
            let mut second = j["meshes"][0]["primitives"][0].clone();
            second.as_object_mut().unwrap().remove("targets");
            j["meshes"][0]["primitives"].as_array_mut().unwrap().push(second);
        }),
        "different target counts",
    );
    add("weights_unsigned_int.glb", edit(&|j| j["accessors"][5]["componentType"] = json!(5125)), "animations[0]");
    let mut stuck = mb.clone();
    stuck[96..104].copy_from_slice(&f32s(&[0.5, 0.5]));
    add("key_times_not_increasing.glb", glb(&mj, &stuck), "not strictly increasing");
    add(
        "missing_extras.glb",
        edit(&|j| {
            j["asset"].as_object_mut().unwrap().remove("extras");
        }),
        "not a facebake file",
    );
    add("glb_length_too_large.glb", patch(8, mini_glb.len() as u32 + 1000), "GLB header");
    add("glb_length_too_small.glb", patch(8, mini_glb.len() as u32 - 40), "GLB header");
    add("glb_length_below_header.glb", patch(8, 4), "GLB header");
    add("json_chunk_past_end.glb", patch(12, 0x7fff_fff0), "JSON chunk length");
    add("bin_chunk_past_end.glb", patch(12 + 8 + json_len, mb.len() as u32 + 64), "BIN");
    cases
}

fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus")
}

/// Writes the corpus into `tests/corpus/`, leaving files with the same bytes alone.
fn write_corpus() -> Vec<Case> {
    let dir = corpus_dir();
    std::fs::create_dir_all(&dir).unwrap();
    let cases = corpus();
    for c in &cases {
        assert!(c.bytes.len() < 340_000, "{}: {} bytes", c.name, c.bytes.len());
        let path = dir.join(c.name);
        if std::fs::read(&path).ok().as_deref() != Some(&c.bytes[..]) {
            std::fs::write(&path, &c.bytes).unwrap();
        }
    }
    cases
}

struct Run {
    code: Option<i32>,
    stdout: String,
    stderr: String,
    took: Duration,
}

/// `facebake validate FILE`, killed after `limit`; the report goes to a scratch
/// folder so the corpus stays clean.
fn validate(file: &Path, limit: Duration) -> Run {
    let json = scratch("runs").join(format!("{}.validation.json", file.file_name().unwrap().to_string_lossy()));
    validate_with(file, &["--json".as_ref(), json.as_os_str()], limit)
}

/// `facebake validate FILE ARGS`, killed after `limit`.
fn validate_with(file: &Path, args: &[&std::ffi::OsStr], limit: Duration) -> Run {
    let dir = scratch("runs");
    let stem = file.file_name().unwrap().to_string_lossy().to_string();
    let (out, err) = (dir.join(format!("{stem}.out")), dir.join(format!("{stem}.err")));
    let start = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_facebake"))
        .arg("validate")
        .arg(file)
        .args(args)
        .current_dir(&dir)
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out).unwrap())
        .stderr(std::fs::File::create(&err).unwrap())
        .spawn()
        .unwrap();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > limit {
            child.kill().unwrap();
            child.wait().unwrap();
            panic!("{}: still running after {limit:?}", file.display());
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    Run {
        code: status.code(),
        stdout: std::fs::read_to_string(&out).unwrap(),
        stderr: std::fs::read_to_string(&err).unwrap(),
        took: start.elapsed(),
    }
}

#[test]
fn corpus_files_are_refused_cleanly() {
    let cases = write_corpus();
    // Every file in the folder, including any added by hand.
    let mut files: Vec<PathBuf> =
        std::fs::read_dir(corpus_dir()).unwrap().map(|e| e.unwrap().path()).filter(|p| p.is_file()).collect();
    files.sort();
    let mut failures = Vec::new();
    for file in &files {
        let name = file.file_name().unwrap().to_string_lossy().to_string();
        let r = validate(file, LIMIT);
        let expect = cases.iter().find(|c| c.name == name).map_or("", |c| c.expect);
        let error_lines: Vec<&str> = r.stderr.lines().filter(|l| l.starts_with("facebake: error: ")).collect();
        let ok = r.code == Some(2)
            && !r.stderr.contains("panicked")
            && error_lines.len() == 1
            && error_lines[0].contains(&name)
            && r.stderr.contains(expect)
            && r.took < LIMIT;
        eprintln!("{name}: exit {:?} in {:.0} ms: {}", r.code, r.took.as_secs_f64() * 1e3, r.stderr.trim());
        if !ok {
            failures.push(format!(
                "{name}: exit {:?}, expected `{expect}`, stderr: {}, stdout: {}",
                r.code,
                r.stderr.trim(),
                r.stdout.trim()
            ));
        }
    }
    assert!(files.len() >= cases.len());
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn the_miniature_itself_reads() {
    let (j, b) = mini(&split(&valid().bytes).json["asset"]);
    let path = scratch("mini").join("mini.glb");
    std::fs::write(&path, glb(&j, &b)).unwrap();
    let imported = facebake::validate::read::read(&path).expect("the miniature reads");
    assert_eq!(imported.primitives[0].targets[0].dense(imported.primitives[0].base.len()).0[1], [0.0, 0.0, 0.001]);
    assert_eq!(imported.animations.len(), 1);
}

/// Every prefix of the miniature, and many of the baked file (every length in the
/// headers and around chunk boundaries, and a spread through the JSON and BIN).
#[test]
fn every_truncation_is_refused() {
    let v = valid();
    let (j, b) = mini(&split(&v.bytes).json["asset"]);
    let mini = glb(&j, &b);
    let dir = scratch("truncations");
    let full = &v.bytes;
    let json_end = 20 + u32_at(full, 12);
    let mut cuts: Vec<(&[u8], usize)> = (0..mini.len()).map(|n| (&mini[..], n)).collect();
    let mut lengths: Vec<usize> = (0..64).collect();
    for edge in [json_end, json_end + 8, full.len()] {
        lengths.extend(edge.saturating_sub(16)..edge.min(full.len()));
    }
    lengths.extend((0..200).map(|i| i * full.len() / 200));
    lengths.sort();
    lengths.dedup();
    cuts.extend(lengths.into_iter().map(|n| (&full[..], n)));
    for (k, (bytes, n)) in cuts.into_iter().enumerate() {
        let path = dir.join(format!("cut{}.glb", k % 8));
        std::fs::write(&path, &bytes[..n]).unwrap();
        match std::panic::catch_unwind(|| facebake::validate::read::read(&path)) {
            Ok(Ok(_)) => panic!("a {n}-byte prefix of a {}-byte GLB was accepted", bytes.len()),
            Ok(Err(e)) => assert!(e.to_string().contains("cut"), "{e}"),
            Err(_) => panic!("reading a {n}-byte prefix of a {}-byte GLB panicked", bytes.len()),
        }
    }
}

#[test]
fn untampered_file_passes() {
    let r = validate(&valid().path, FULL_LIMIT);
    assert_eq!(r.code, Some(0), "stdout: {}\nstderr: {}", r.stdout, r.stderr);
    assert!(r.stdout.contains("PASSED"), "{}", r.stdout);
}

fn read_index(bin: &[u8], at: usize, component: u64) -> usize {
    match component {
        5121 => bin[at] as usize,
        5123 => u16::from_le_bytes([bin[at], bin[at + 1]]) as usize,
        _ => u32_at(bin, at),
    }
}

fn at(v: &Value, key: &str) -> usize {
    v[key].as_u64().unwrap_or(0) as usize
}

/// `add` added to the x of one sparse `attribute` delta (POSITION or NORMAL) of
/// primitive 0, written as `file`: the path, the mesh vertex and the target's name.
fn tampered_target(attribute: &str, add: f32, file: &str) -> (PathBuf, usize, String) {
    let v = valid();
    let Glb { json, mut bin, bin_at: _ } = split(&v.bytes);
    let prim = 0;
    let targets = json["meshes"][0]["primitives"][prim]["targets"].as_array().unwrap();
    let (t, accessor) = targets
        .iter()
        .enumerate()
        .map(|(t, tg)| (t, &json["accessors"][at(tg, attribute)]))
        .find(|(_, a)| a["sparse"]["count"].as_u64().unwrap_or(0) >= 16)
        .expect("a sparse target");
    let sparse = &accessor["sparse"];
    let k = at(sparse, "count") / 2;
    let iv = &json["bufferViews"][at(&sparse["indices"], "bufferView")];
    let component = sparse["indices"]["componentType"].as_u64().unwrap();
    let isize = match component {
        5121 => 1,
        5123 => 2,
        _ => 4,
    };
    let gltf_vertex =
        read_index(&bin, at(iv, "byteOffset") + at(&sparse["indices"], "byteOffset") + k * isize, component);
    let vv = &json["bufferViews"][at(&sparse["values"], "bufferView")];
    let value_at = at(vv, "byteOffset") + at(&sparse["values"], "byteOffset") + k * 12;
    let x = f32::from_le_bytes(bin[value_at..value_at + 4].try_into().unwrap()) + add;
    bin[value_at..value_at + 4].copy_from_slice(&x.to_le_bytes());
    let path = scratch("tampered").join(file);
    std::fs::write(&path, glb(&json, &bin)).unwrap();

    // Which mesh vertex that glTF vertex is, by its rest position.
    let imported = facebake::validate::read::read(&v.path).unwrap();
    let base = imported.primitives[prim].base[gltf_vertex];
    let mesh_vertex = v
        .mesh_positions
        .iter()
        .position(|p| p.map(f32::to_bits) == base.map(f32::to_bits))
        .expect("the vertex is on the mesh");
    let name = json["meshes"][0]["extras"]["targetNames"][t].as_str().unwrap().to_string();
    (path, mesh_vertex, name)
}

/// One millimetre added to one sparse POSITION delta: the muscle row fails at that
/// vertex, under that target's name, and the message says it is the position.
#[test]
fn tampered_target_delta_names_the_vertex() {
    let (path, mesh_vertex, name) = tampered_target("POSITION", 1e-3, "tampered_target.glb");
    let r = validate(&path, FULL_LIMIT);
    assert_eq!(r.code, Some(1), "stdout: {}\nstderr: {}", r.stdout, r.stderr);
    assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
    let row = r
        .stdout
        .lines()
        .find(|l| l.starts_with("targets: muscles"))
        .unwrap_or_else(|| panic!("no muscle row in {}", r.stdout));
    assert!(row.contains(" NO "), "{row}");
    assert!(row.contains(&format!("vertex {mesh_vertex} ")), "expected vertex {mesh_vertex}: {row}");
    assert!(row.contains(&name), "expected target {name}: {row}");
    // 1 mm on x, less the small error the vertex had.
    assert!(r.stderr.contains("targets: muscles: position off by 1.00"), "{}", r.stderr);
    assert!(r.stderr.contains(&format!("at vertex {mesh_vertex},")), "{}", r.stderr);
    assert!(r.stderr.contains(&name) && !r.stderr.contains("normal off"), "{}", r.stderr);
}

/// One sparse NORMAL delta turned by adding 1 to its x: the positions are right,
/// the message names the normal, in degrees, at that vertex and target.
#[test]
fn tampered_normal_delta_names_the_normal() {
    let (path, mesh_vertex, name) = tampered_target("NORMAL", 1.0, "tampered_normal.glb");
    let r = validate(&path, FULL_LIMIT);
    assert_eq!(r.code, Some(1), "stdout: {}\nstderr: {}", r.stdout, r.stderr);
    let line = r.stderr.lines().find(|l| l.contains("outside tolerance")).unwrap_or_else(|| panic!("{}", r.stderr));
    assert!(line.contains("targets: muscles: normal off by "), "{line}");
    assert!(line.contains("° (limit 0.05°)"), "{line}");
    assert!(line.contains(&format!("at vertex {mesh_vertex},")) && line.contains(&name), "{line}");
    assert!(!line.contains("position off"), "{line}");
}

/// One weight key of one clip raised by 1: that clip fails, the others pass.
#[test]
fn tampered_weight_key_names_the_clip() {
    let v = valid();
    let Glb { json, mut bin, bin_at: _ } = split(&v.bytes);
    let width = json["meshes"][0]["extras"]["targetNames"].as_array().unwrap().len();
    let anims = json["animations"].as_array().unwrap();
    let a = anims.len() / 2;
    let anim = &anims[a];
    let sampler = &anim["samplers"][0];
    assert_eq!(sampler["interpolation"], "LINEAR");
    let output = &json["accessors"][at(sampler, "output")];
    let view = &json["bufferViews"][at(output, "bufferView")];
    let start = at(view, "byteOffset") + at(output, "byteOffset");
    let weight = |bin: &[u8], i: usize| f32::from_le_bytes(bin[start + 4 * i..start + 4 * i + 4].try_into().unwrap());
    let keys = at(output, "count") / width;
    // The key and target with the largest weight.
    let i = (0..keys * width).max_by(|&i, &j| weight(&bin, i).total_cmp(&weight(&bin, j))).unwrap();
    assert!(weight(&bin, i) > 0.1, "clip {} barely moves", anim["name"]);
    let w = weight(&bin, i) + 1.0;
    bin[start + 4 * i..start + 4 * i + 4].copy_from_slice(&w.to_le_bytes());
    let path = scratch("tampered").join("tampered_clip.glb");
    std::fs::write(&path, glb(&json, &bin)).unwrap();

    let r = validate(&path, FULL_LIMIT);
    assert_eq!(r.code, Some(1), "stdout: {}\nstderr: {}", r.stdout, r.stderr);
    assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
    let name = anim["name"].as_str().unwrap();
    let rows: Vec<&str> = r.stdout.lines().filter(|l| l.starts_with("clip: ")).collect();
    assert_eq!(rows.len(), anims.len(), "{}", r.stdout);
    for line in rows {
        assert_eq!(
            line.contains(" NO "),
            line.starts_with(&format!("clip: {name} ")),
            "only clip {name} should fail: {line}"
        );
    }
    assert!(r.stderr.contains(&format!("clip: {name}: position off by ")), "{}", r.stderr);
    assert!(r.stderr.contains(" t = "), "the sample time: {}", r.stderr);
}

// ---- issue 8: files from other tools, read per the spec -------------------------

/// The valid baked file with one change to its JSON, written as `name`.
fn variant(name: &str, f: &dyn Fn(&mut Value, &mut Vec<u8>)) -> PathBuf {
    let Glb { mut json, mut bin, .. } = split(&valid().bytes);
    f(&mut json, &mut bin);
    let path = scratch("variants").join(name);
    std::fs::write(&path, glb(&json, &bin)).unwrap();
    path
}

fn passes(r: &Run) {
    assert_eq!(r.code, Some(0), "stdout: {}\nstderr: {}", r.stdout, r.stderr);
    assert!(r.stdout.contains("PASSED"), "{}", r.stdout);
}

/// Exit 2 (or `code`), one error line naming the file and containing `expect`.
fn refused(r: &Run, code: i32, file: &str, expect: &[&str]) {
    assert_eq!(r.code, Some(code), "stdout: {}\nstderr: {}", r.stdout, r.stderr);
    assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
    let line = r.stderr.lines().find(|l| l.starts_with("facebake: error")).unwrap_or("");
    assert!(line.contains(file), "names {file}: {line}");
    for e in expect {
        assert!(line.contains(e), "expected `{e}` in: {line}");
    }
}

#[test]
fn unknown_channel_paths_and_extensions_are_skipped_with_a_note() {
    let pointer = variant("pointer.glb", &|j, _| {
        let sampler = j["animations"][0]["channels"][0]["sampler"].clone();
        j["animations"][0]["channels"].as_array_mut().unwrap().push(json!({ "sampler": sampler,
            "target": { "path": "pointer", "extensions": { "KHR_animation_pointer": { "pointer": "/nodes/0/weights" } } } }));
        j["animations"][1]["channels"].as_array_mut().unwrap().push(json!({ "sampler": 0,
            "target": { "node": 0, "path": "anything" } }));
        j["extensionsUsed"] = json!(["KHR_animation_pointer", "KHR_materials_variants"]);
        j["extensionsRequired"] = json!(["KHR_materials_variants"]);
    });
    let r = validate(&pointer, FULL_LIMIT);
    passes(&r);
    for note in
        ["animations[0].channels[1]: target.path `pointer`", "animations[1].channels[1]: target.path `anything`"]
    {
        assert!(r.stdout.contains(&format!("note: {note}")), "{note}: {}", r.stdout);
    }
    assert!(r.stdout.contains("required extension(s) not needed"), "{}", r.stdout);
    let draco = variant("draco.glb", &|j, _| j["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]));
    refused(&validate(&draco, LIMIT), 2, "draco.glb", &["KHR_draco_mesh_compression"]);
}

#[test]
fn data_uris_are_read() {
    use base64::Engine as _;
    let Glb { mut json, bin, .. } = split(&valid().bytes);
    json["buffers"][0]["uri"] = json!(format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&bin)
    ));
    let path = scratch("data-uri").join("embedded.gltf");
    std::fs::write(&path, serde_json::to_vec(&json).unwrap()).unwrap();
    passes(&validate(&path, FULL_LIMIT));
    json["buffers"][0]["uri"] = json!("data:application/octet-stream;base64,@@@");
    std::fs::write(&path, serde_json::to_vec(&json).unwrap()).unwrap();
    refused(&validate(&path, LIMIT), 2, "embedded.gltf", &["buffers[0].uri", "base64"]);
}

#[test]
fn accessors_without_data_are_zeros() {
    let (mut j, b) = mini(&split(&valid().bytes).json["asset"]);
    j["accessors"][1].as_object_mut().unwrap().remove("bufferView");
    // A whole extra accessor without data, used by nothing.
    j["accessors"].as_array_mut().unwrap().push(json!({ "componentType": 5126, "count": 1000, "type": "MAT4" }));
    let path = scratch("zeros").join("zeros.glb");
    std::fs::write(&path, glb(&j, &b)).unwrap();
    let imported = facebake::validate::read::read(&path).expect("a spec-valid file reads");
    assert_eq!(imported.primitives[0].normals, vec![[0.0; 3]; 3]);
    assert_eq!(imported.primitives[0].base[1], [0.01, 0.0, 0.0], "other accessors keep their data");
}

#[test]
fn target_names_must_match_the_records() {
    let names = |j: &Value| j["meshes"][0]["extras"]["targetNames"].as_array().unwrap().clone();
    let swapped = variant("swapped.glb", &|j, _| {
        let mut n = names(j);
        let (l, r) = (
            n.iter().position(|x| x == "M_zygomaticus_major_L").unwrap(),
            n.iter().position(|x| x == "M_zygomaticus_major_R").unwrap(),
        );
        n.swap(l, r);
        j["meshes"][0]["extras"]["targetNames"] = json!(n);
    });
    refused(
        &validate(&swapped, FULL_LIMIT),
        1,
        "swapped.glb",
        &["targetNames[", "M_zygomaticus_major_R", "wrong label"],
    );
    let twice = variant("twice.glb", &|j, _| {
        let mut n = names(j);
        n[1] = json!("foo");
        n[2] = json!("foo");
        j["meshes"][0]["extras"]["targetNames"] = json!(n);
        j["meshes"][0]["extras"]["facebake"]["targets"][1]["name"] = json!("foo");
        j["meshes"][0]["extras"]["facebake"]["targets"][2]["name"] = json!("foo");
    });
    refused(&validate(&twice, FULL_LIMIT), 1, "twice.glb", &["targetNames[2] `foo` names two targets"]);
}

#[test]
fn stored_clip_durations_are_bounded() {
    for (name, d, expect) in [
        ("d0.glb", json!(0.0), "duration = 0"),
        ("dneg.glb", json!(-1.0), "duration = -1"),
        ("d1e4.glb", json!(1e4), "duration = 10000"),
        ("d1e9.glb", json!(1e9), "duration = 1e9"),
        ("d1e300.glb", json!(1e300), "duration = 1e300"),
        ("dnull.glb", Value::Null, "duration = NaN"),
    ] {
        let path = variant(name, &|j, _| j["animations"][0]["extras"]["facebake"]["clip"]["duration"] = d.clone());
        refused(&validate(&path, LIMIT), 2, name, &["extras.facebake.clip.duration", expect]);
    }
    // A key far in time makes `--reference` sample for hours: refused quickly.
    let late = variant("late_key.glb", &|j, bin| {
        let index = at(&j["animations"][0]["samplers"][0], "input");
        let input = &j["accessors"][index];
        let view = &j["bufferViews"][at(input, "bufferView")];
        let last = at(view, "byteOffset") + at(input, "byteOffset") + 4 * (at(input, "count") - 1);
        bin[last..last + 4].copy_from_slice(&1e4f32.to_le_bytes());
        j["accessors"][index]["max"] = json!([1e4]);
    });
    let r = validate_with(&valid().path, &["--reference".as_ref(), late.as_os_str()], LIMIT);
    refused(&r, 2, "late_key.glb", &["last key is at 10000 s"]);
}

#[test]
fn files_without_extras_are_compared_with_the_given_rig() {
    let stripped = variant("stripped.glb", &|j, _| {
        j["asset"].as_object_mut().unwrap().remove("extras");
        j["meshes"][0]["extras"].as_object_mut().unwrap().remove("facebake");
        for a in j["animations"].as_array_mut().unwrap() {
            a.as_object_mut().unwrap().remove("extras");
        }
    });
    refused(&validate(&stripped, LIMIT), 2, "stripped.glb", &["asset.extras.facebake is missing", "--rig"]);
    let rig = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/hm08.rig.toml");
    let r = validate_with(&stripped, &["--rig".as_ref(), rig.as_os_str()], FULL_LIMIT);
    passes(&r);
    assert!(r.stdout.contains("note: asset.extras.facebake is missing"), "{}", r.stdout);
}

#[test]
fn the_json_report_never_overwrites_an_input() {
    let dir = scratch("json-input");
    let file = dir.join("in.glb");
    std::fs::copy(&valid().path, &file).unwrap();
    let r = validate_with(&file, &["--json".as_ref(), file.as_os_str()], LIMIT);
    refused(&r, 2, "command line", &["--json", "is an input"]);
    assert_eq!(std::fs::read(&file).unwrap(), valid().bytes, "the input is untouched");
    // The default place cannot be written (a folder is in the way): the report goes
    // to the current folder instead.
    std::fs::create_dir_all(dir.join("in.validation.json")).unwrap();
    let r = validate_with(&file, &[], FULL_LIMIT);
    passes(&r);
    assert!(r.stdout.contains("could not write beside the input"), "{}", r.stdout);
    assert!(scratch("runs").join("in.validation.json").is_file());
}

/// Files that once crashed a reader (kept as regression files): they must be read
/// (accepted or refused) without a panic, an abort or a hang.
#[test]
fn regression_files_never_crash() {
    let dir = corpus_dir().join("regressions");
    let (mj, mb) = mini(&split(&valid().bytes).json["asset"]);
    let with_channel = |path: &str, node: bool| {
        let mut j = mj.clone();
        let target = if node { json!({ "node": 0, "path": path }) } else { json!({ "path": path }) };
        j["animations"][0]["channels"].as_array_mut().unwrap().push(json!({ "sampler": 0, "target": target }));
        glb(&j, &mb)
    };
    std::fs::create_dir_all(&dir).unwrap();
    for (name, bytes) in [
        ("channel_path_pointer.glb", with_channel("pointer", false)),
        ("channel_path_unknown.glb", with_channel("fizz", true)),
        ("channel_path_number.glb", with_channel("", true)),
    ] {
        if std::fs::read(dir.join(name)).ok().as_deref() != Some(&bytes[..]) {
            std::fs::write(dir.join(name), bytes).unwrap();
        }
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    assert!(files.len() >= 3);
    for f in files {
        let r = validate(&f, LIMIT);
        assert!(
            matches!(r.code, Some(0..=2)) && !r.stderr.contains("panicked"),
            "{}: {:?} {}",
            f.display(),
            r.code,
            r.stderr
        );
    }
}

/// A deterministic pseudo-random stream (fixed seed: the same cases every run).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        self.0 >> 33
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Values that break readers: huge, negative, wrong types, unknown names.
fn hostile_value(rng: &mut Rng) -> Value {
    let pool = [
        json!(-1),
        json!(0),
        json!(1),
        json!(4_294_967_296u64),
        json!(u64::MAX),
        json!(1e300),
        json!(-1e300),
        json!(0.5),
        json!(null),
        json!("pointer"),
        json!("VEC3"),
        json!("MAT4"),
        json!("CUBICSPLINE"),
        json!(""),
        json!([]),
        json!([0]),
        json!({}),
        json!(true),
        json!(5125),
        json!(5120),
        json!("data:application/octet-stream;base64,AAAA"),
    ];
    pool[rng.below(pool.len())].clone()
}

/// One random change somewhere in `v`: a value replaced, a key removed, or an
/// array element duplicated.
fn mutate(v: &mut Value, rng: &mut Rng) {
    let len = match v {
        Value::Object(o) => o.len(),
        Value::Array(a) => a.len(),
        _ => 0,
    };
    if len == 0 || rng.below(6) == 0 {
        *v = hostile_value(rng);
        return;
    }
    let i = rng.below(len);
    match v {
        Value::Object(o) => {
            let key = o.keys().nth(i).unwrap().clone();
            if rng.below(8) == 0 {
                o.remove(&key);
            } else {
                mutate(o.get_mut(&key).unwrap(), rng);
            }
        }
        Value::Array(a) => {
            if rng.below(8) == 0 {
                let copy = a[i].clone();
                a.push(copy);
            } else {
                mutate(&mut a[i], rng);
            }
        }
        _ => unreachable!("containers only"),
    }
}

/// Fuzzing the glTF reader: mutated JSON and flipped bytes of the miniature (fixed
/// seed), each read in-process and then compared with the model. None may panic;
/// an input that does is kept in tests/corpus/regressions/ (then replayed by
/// `regression_files_never_crash`).
#[test]
fn fuzzed_gltf_never_crashes_the_reader() {
    let (mj, mb) = mini(&split(&valid().bytes).json["asset"]);
    let l = Inputs { unit: Some(1.0), ..Inputs::default() }.load().unwrap();
    let dir = scratch("fuzz");
    let mut rng = Rng(8);
    let start = Instant::now();
    let mut crashed = Vec::new();
    for case in 0..3000 {
        let bytes = if case % 4 == 3 {
            let mut b = glb(&mj, &mb);
            for _ in 0..1 + rng.below(4) {
                let i = rng.below(b.len());
                b[i] ^= 1 << rng.below(8);
            }
            b
        } else {
            let mut j = mj.clone();
            for _ in 0..1 + rng.below(3) {
                mutate(&mut j, &mut rng);
            }
            glb(&j, &mb)
        };
        let path = dir.join("case.glb");
        std::fs::write(&path, &bytes).unwrap();
        // What validate, render --from, and inspect/bake --mesh (every 8th case:
        // loading the rig is the slow part) do with it.
        let outcome = std::panic::catch_unwind(|| {
            if let Ok(imported) = facebake::validate::read::read(&path) {
                let _ = facebake::validate::validate_imported(&imported, &path, &l);
                let face = facebake::render::from_gltf::BlendFace::from_imported(&imported);
                let _ = face.render(&vec![1.0; face.names.len()], facebake::render::View::Front, 32);
            }
            if case % 8 == 0 {
                let _ = Inputs { mesh: Some(path.clone()), ..Inputs::default() }.load();
            }
        });
        if outcome.is_err() {
            let keep = corpus_dir().join("regressions").join(format!("fuzz_{case}.glb"));
            std::fs::create_dir_all(keep.parent().unwrap()).unwrap();
            std::fs::write(&keep, &bytes).unwrap();
            crashed.push(keep.display().to_string());
        }
    }
    assert!(crashed.is_empty(), "inputs that crashed the reader (kept): {crashed:?}");
    assert!(start.elapsed() < Duration::from_secs(120), "took {:?}", start.elapsed());
}

/// Targets read sparse (straight from the sparse accessors) are what the gltf
/// crate's own dense reader gives, and what the same bake written densely (every
/// target a bufferView, read by walking it) gives.
#[test]
fn sparse_targets_read_as_the_gltf_crate_and_the_dense_file_give_them() {
    let v = valid();
    let imported = facebake::validate::read::read(&v.path).expect("reads");
    let doc = gltf::Gltf::from_slice(&v.bytes).unwrap();
    let blob = doc.blob.clone().unwrap();
    let mesh = doc.meshes().next().unwrap();
    let mut moved = 0;
    for (p, prim) in imported.primitives.iter().zip(mesh.primitives()) {
        let reader = prim.reader(|_| Some(&blob[..]));
        for (t, (pos, nrm, _)) in p.targets.iter().zip(reader.read_morph_targets()) {
            let n = p.base.len();
            let crate_pos: Vec<[f32; 3]> = pos.map_or(vec![[0.0; 3]; n], |i| i.collect());
            let crate_nrm: Vec<[f32; 3]> = nrm.map_or(vec![[0.0; 3]; n], |i| i.collect());
            assert_eq!(t.dense(n), (crate_pos, crate_nrm), "{}", p.group);
            assert!(t.vertices.windows(2).all(|w| w[0] < w[1]));
            assert!(t.positions.iter().zip(&t.normals).all(|(a, b)| *a != [0.0; 3] || *b != [0.0; 3]));
            moved += t.vertices.len();
        }
    }
    assert!(moved > 0);
    let (json, mut bin) = {
        let g = split(&v.bytes);
        (g.json, g.bin)
    };
    // The same asset with every target dense: each sparse accessor replaced by a
    // bufferView of its values on every vertex.
    let mut dense_json = json.clone();
    let accessors = dense_json["accessors"].as_array_mut().unwrap();
    let views = json["bufferViews"].as_array().unwrap().len();
    let mut new_views = Vec::new();
    for a in accessors.iter_mut().filter(|a| a.get("sparse").is_some()) {
        let count = a["count"].as_u64().unwrap() as usize;
        let s = a["sparse"].clone();
        let view = |v: &Value| &json["bufferViews"][v["bufferView"].as_u64().unwrap() as usize];
        let (iv, vv) = (view(&s["indices"]), view(&s["values"]));
        let width = if s["indices"]["componentType"] == 5123 { 2 } else { 4 };
        let mut values = vec![0f32; count * 3];
        for k in 0..s["count"].as_u64().unwrap() as usize {
            let i = read_index(&bin, at(iv, "byteOffset") + k * width, s["indices"]["componentType"].as_u64().unwrap());
            for c in 0..3 {
                let o = at(vv, "byteOffset") + (k * 3 + c) * 4;
                values[i * 3 + c] = f32::from_le_bytes(bin[o..o + 4].try_into().unwrap());
            }
        }
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        new_views.push(serde_json::json!({ "buffer": 0, "byteOffset": bin.len(), "byteLength": count * 12 }));
        bin.extend(f32s(&values));
        a.as_object_mut().unwrap().remove("sparse");
        a["bufferView"] = serde_json::json!(views + new_views.len() - 1);
    }
    dense_json["bufferViews"].as_array_mut().unwrap().extend(new_views);
    dense_json["buffers"][0]["byteLength"] = serde_json::json!(bin.len());
    let path = scratch("dense").join("dense.glb");
    std::fs::write(&path, glb(&dense_json, &bin)).unwrap();
    let walked = facebake::validate::read::read(&path).expect("dense file reads");
    for (a, b) in imported.primitives.iter().zip(&walked.primitives) {
        assert_eq!(a.targets, b.targets, "{}", a.group);
    }
}

// ---- compressed files: EXT_meshopt_compression with KHR_mesh_quantization ------

/// The valid baked file as `bake --compress meshopt` stores it, with one change
/// to its JSON or buffer, written as `name`.
fn compressed_variant(name: &str, f: &dyn Fn(&mut Value, &mut Vec<u8>)) -> PathBuf {
    let Glb { mut json, bin, .. } = split(&valid().bytes);
    let mut bin = facebake::write::meshopt::compress(&mut json, &bin);
    f(&mut json, &mut bin);
    let path = scratch("compressed").join(name);
    std::fs::write(&path, glb(&json, &bin)).unwrap();
    path
}

/// The first bufferView whose EXT_meshopt_compression is in `mode`.
fn meshopt_view(json: &Value, mode: &str) -> usize {
    json["bufferViews"]
        .as_array()
        .unwrap()
        .iter()
        .position(|v| v["extensions"]["EXT_meshopt_compression"]["mode"] == mode)
        .unwrap_or_else(|| panic!("a {mode} view"))
}

/// A change to a file's JSON and buffer.
type Change = dyn Fn(&mut Value, &mut Vec<u8>);

#[test]
fn compressed_and_quantized_files_read_or_fail_naming_the_field() {
    let ok = compressed_variant("compressed.glb", &|_, _| {});
    let r = validate(&ok, FULL_LIMIT);
    passes(&r);
    assert!(r.stdout.contains("note: KHR_mesh_quantization:"), "{}", r.stdout);
    assert!(r.stdout.contains("note: EXT_meshopt_compression:"), "{}", r.stdout);
    let ext = "EXT_meshopt_compression";
    let cases: Vec<(&str, Box<Change>, Vec<&str>)> = vec![
        (
            "meshopt_count.glb",
            Box::new(move |j, _| {
                let v = meshopt_view(j, "ATTRIBUTES");
                let c = j["bufferViews"][v]["extensions"][ext]["count"].as_u64().unwrap();
                j["bufferViews"][v]["extensions"][ext]["count"] = json!(c + 1);
            }),
            vec!["count", "is not the view's byteLength"],
        ),
        (
            "meshopt_filter.glb",
            Box::new(move |j, _| {
                let v = meshopt_view(j, "ATTRIBUTES");
                j["bufferViews"][v]["extensions"][ext]["filter"] = json!("SPHERICAL");
            }),
            vec![".filter", "SPHERICAL"],
        ),
        (
            "meshopt_filter_stride.glb",
            Box::new(move |j, _| {
                let v = meshopt_view(j, "ATTRIBUTES");
                j["bufferViews"][v]["extensions"][ext]["filter"] = json!("QUATERNION");
            }),
            vec![".byteStride", "not allowed"],
        ),
        (
            "meshopt_stride.glb",
            Box::new(move |j, _| {
                let v = meshopt_view(j, "TRIANGLES");
                j["bufferViews"][v]["extensions"][ext]["byteStride"] = json!(3);
            }),
            vec![".byteStride: 3"],
        ),
        (
            "meshopt_truncated.glb",
            Box::new(move |j, b| {
                let v = meshopt_view(j, "ATTRIBUTES");
                let e = &j["bufferViews"][v]["extensions"][ext];
                let end = (e["byteOffset"].as_u64().unwrap() + e["byteLength"].as_u64().unwrap()) as usize;
                b.truncate(end - 1);
                j["buffers"][0]["byteLength"] = json!(b.len());
            }),
            vec!["lie outside buffers[0]"],
        ),
        (
            "meshopt_damaged.glb",
            Box::new(move |j, b| {
                let v = meshopt_view(j, "ATTRIBUTES");
                let e = &j["bufferViews"][v]["extensions"][ext];
                let at = e["byteOffset"].as_u64().unwrap() as usize;
                b[at] = 0;
            }),
            vec!["could not decode", "damaged"],
        ),
        (
            "quantized_type.glb",
            Box::new(|j, _| {
                let t = j["meshes"][0]["primitives"][0]["targets"][0]["POSITION"].as_u64().unwrap() as usize;
                j["accessors"][t]["componentType"] = json!(5125);
            }),
            vec!["accessors[", "KHR_mesh_quantization allows"],
        ),
        (
            "quantized_view_stride.glb",
            Box::new(|j, _| {
                let n = j["meshes"][0]["primitives"][0]["attributes"]["POSITION"].as_u64().unwrap() as usize;
                let v = j["accessors"][n]["bufferView"].as_u64().unwrap() as usize;
                j["bufferViews"][v]["byteStride"] = json!(4);
            }),
            vec!["bufferViews["],
        ),
    ];
    for (name, f, expect) in &cases {
        let path = compressed_variant(name, f.as_ref());
        refused(&validate(&path, LIMIT), 2, name, expect);
    }
}
