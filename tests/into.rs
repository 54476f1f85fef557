//! `bake --into`: a skinned character made here (a body on a 17-joint skeleton, the
//! built-in head split into two primitives under the head joint, in centimetres,
//! Z-up inside a rotated node, materials, a texture, a hat mesh, a skeletal
//! animation, extras, an extension) gets the shapes on its head and keeps the rest;
//! the same as a VRM 1.0 and a VRM 0.x avatar gets its presets bound. The files are
//! left in target/into-check/ for tools/into_check.mjs (three.js, three-vrm,
//! Khronos validator) and tools/blender_into_check.py.

use std::path::{Path, PathBuf};
use std::process::Command;

use facebake::input::mesh::Mesh;
use glam::{DMat4, DQuat, DVec3};
use serde_json::{json, Value};

fn facebake() -> Command {
    Command::new(env!("CARGO_BIN_EXE_facebake"))
}

/// The 17 joints: name, parent, translation (cm).
const JOINTS: [(&str, Option<usize>, [f64; 3]); 17] = [
    ("hips", None, [0.0, 95.0, 0.0]),
    ("spine", Some(0), [0.0, 10.0, 0.0]),
    ("chest", Some(1), [0.0, 15.0, 0.0]),
    ("neck", Some(2), [0.0, 20.0, 0.0]),
    ("head", Some(3), [0.0, 8.0, 0.0]),
    ("leftUpperArm", Some(2), [18.0, 15.0, 0.0]),
    ("leftLowerArm", Some(5), [28.0, 0.0, 0.0]),
    ("leftHand", Some(6), [25.0, 0.0, 0.0]),
    ("rightUpperArm", Some(2), [-18.0, 15.0, 0.0]),
    ("rightLowerArm", Some(8), [-28.0, 0.0, 0.0]),
    ("rightHand", Some(9), [-25.0, 0.0, 0.0]),
    ("leftUpperLeg", Some(0), [9.0, -5.0, 0.0]),
    ("leftLowerLeg", Some(11), [0.0, -42.0, 0.0]),
    ("leftFoot", Some(12), [0.0, -42.0, 0.0]),
    ("rightUpperLeg", Some(0), [-9.0, -5.0, 0.0]),
    ("rightLowerLeg", Some(14), [0.0, -42.0, 0.0]),
    ("rightFoot", Some(15), [0.0, -42.0, 0.0]),
];
/// Node indices: 0 the armature (cm → m), 1..=17 the joints, then these.
const BODY_NODE: usize = 18;
const HEAD_NODE: usize = 19;
const HAT_NODE: usize = 20;

struct Bin(Vec<u8>, Vec<Value>, Vec<Value>);

impl Bin {
    fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        while !self.0.len().is_multiple_of(4) {
            self.0.push(0);
        }
        let mut v = json!({ "buffer": 0, "byteOffset": self.0.len(), "byteLength": bytes.len() });
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        self.0.extend_from_slice(bytes);
        self.1.push(v);
        self.1.len() - 1
    }
    fn floats(&mut self, data: &[f32], kind: &str, width: usize, bounds: bool, target: Option<u32>) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|f| f.to_le_bytes()).collect();
        let view = self.view(&bytes, target);
        let mut a = json!({ "bufferView": view, "componentType": 5126, "count": data.len() / width, "type": kind });
        if bounds {
            let col = |i: usize| data.iter().skip(i).step_by(width).copied();
            a["min"] = json!((0..width).map(|i| col(i).fold(f32::INFINITY, f32::min)).collect::<Vec<_>>());
            a["max"] = json!((0..width).map(|i| col(i).fold(f32::NEG_INFINITY, f32::max)).collect::<Vec<_>>());
        }
        self.2.push(a);
        self.2.len() - 1
    }
    fn indices(&mut self, data: &[u32]) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|i| i.to_le_bytes()).collect();
        let view = self.view(&bytes, Some(34963));
        self.2.push(json!({ "bufferView": view, "componentType": 5125, "count": data.len(), "type": "SCALAR" }));
        self.2.len() - 1
    }
}

/// World matrices of the armature and joints (metres).
fn joint_worlds() -> Vec<DMat4> {
    let root = DMat4::from_scale(DVec3::splat(0.01));
    let mut out: Vec<DMat4> = Vec::new();
    for (_, parent, t) in JOINTS {
        let local = DMat4::from_translation(DVec3::from(t));
        out.push(parent.map_or(root, |p| out[p]) * local);
    }
    out
}

fn head_local() -> DMat4 {
    DMat4::from_rotation_translation(DQuat::from_rotation_x(-std::f64::consts::FRAC_PI_2), DVec3::new(0.0, 4.0, 1.0))
}

/// A box's 8 corners and 12 triangles.
fn boxed(lo: DVec3, hi: DVec3) -> (Vec<DVec3>, Vec<u32>) {
    let p = (0..8).map(|i| DVec3::new([lo.x, hi.x][i & 1], [lo.y, hi.y][(i >> 1) & 1], [lo.z, hi.z][i >> 2])).collect();
    let t = vec![
        0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4, 2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4, 6, 1, 3, 5, 3, 7, 5,
    ];
    (p, t)
}

fn png() -> Vec<u8> {
    let mut out = Vec::new();
    let rgb = vec![200, 150, 120, 180, 130, 100, 180, 130, 100, 200, 150, 120];
    facebake::render::Image { width: 2, height: 2, rgb }.write_png(&mut out).unwrap();
    out
}

/// The character as glTF JSON and binary chunk; `vrm`: 0 none, 1 VRM 1.0, 2 VRM 0.x.
fn character(vrm: u8) -> (Value, Vec<u8>) {
    let mut b = Bin(Vec::new(), Vec::new(), Vec::new());
    let worlds = joint_worlds();
    let head_world = worlds[4] * head_local();
    let to_local = head_world.inverse();
    let head = Mesh::builtin_head();
    let normals = head.vertex_normals(&head.positions);
    let lift = DVec3::new(0.0, 1.5, 0.0);
    let world_of = |v: u32| head.positions[v as usize] * head.unit_m + lift;
    let skin = head.group("skin").unwrap().faces.clone();
    let mut primitives = Vec::new();
    for (p, faces) in [skin.start..skin.end, skin.end..head.face_count() as u32].into_iter().enumerate() {
        let mut local_index = std::collections::HashMap::new();
        let (mut pos, mut nrm, mut uv, mut tris) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for f in faces {
            let corners: Vec<u32> = (head.face_start[f as usize]..head.face_start[f as usize + 1])
                .map(|c| {
                    let v = head.corner_vertex[c as usize];
                    *local_index.entry(v).or_insert_with(|| {
                        let l = to_local.transform_point3(world_of(v));
                        pos.extend(l.to_array().map(|x| x as f32));
                        let n = to_local.transform_vector3(normals[v as usize]).normalize();
                        nrm.extend(n.to_array().map(|x| x as f32));
                        let t = head.uvs.get(head.corner_uv.get(c as usize).copied().unwrap_or(0) as usize);
                        let [s, t] = t.copied().unwrap_or([0.5, 0.5]);
                        uv.extend([s, 1.0 - t]);
                        (pos.len() / 3 - 1) as u32
                    })
                })
                .collect();
            for i in 1..corners.len() - 1 {
                tris.extend([corners[0], corners[i], corners[i + 1]]);
            }
        }
        let attributes = json!({
            "POSITION": b.floats(&pos, "VEC3", 3, true, Some(34962)),
            "NORMAL": b.floats(&nrm, "VEC3", 3, false, Some(34962)),
            "TEXCOORD_0": b.floats(&uv, "VEC2", 2, false, Some(34962)),
        });
        primitives.push(json!({ "attributes": attributes, "indices": b.indices(&tris), "material": p,
            "extras": { "part": if p == 0 { "face" } else { "inner" } } }));
    }
    // The body: one box per limb and the torso, each skinned to its joint.
    let (mut pos, mut joints, mut weights, mut tris) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (j, w) in worlds.iter().enumerate().filter(|(j, _)| *j != 4) {
        let c = w.transform_point3(DVec3::ZERO);
        let (p, t) = boxed(c - DVec3::splat(0.04), c + DVec3::splat(0.04));
        let base = (pos.len() / 3) as u32;
        tris.extend(t.iter().map(|i| i + base));
        for q in p {
            pos.extend(q.to_array().map(|x| x as f32));
            joints.extend([j as u8, 0, 0, 0]);
            weights.extend([1.0f32, 0.0, 0.0, 0.0]);
        }
    }
    let body_pos = b.floats(&pos, "VEC3", 3, true, Some(34962));
    let jv = b.view(&joints, Some(34962));
    b.2.push(json!({ "bufferView": jv, "componentType": 5121, "count": joints.len() / 4, "type": "VEC4" }));
    let body_joints = b.2.len() - 1;
    let body_weights = b.floats(&weights, "VEC4", 4, false, Some(34962));
    let body_indices = b.indices(&tris);
    let ibm: Vec<f32> = worlds.iter().flat_map(|w| w.inverse().to_cols_array().map(|x| x as f32)).collect();
    let ibm = b.floats(&ibm, "MAT4", 16, false, None);
    let (hat, hat_tris) = boxed(DVec3::new(-12.0, -12.0, 14.0), DVec3::new(12.0, 12.0, 20.0));
    let hat: Vec<f32> = hat.iter().flat_map(|p| p.to_array().map(|x| x as f32)).collect();
    let hat_pos = b.floats(&hat, "VEC3", 3, true, Some(34962));
    let hat_indices = b.indices(&hat_tris);
    // A nod of the neck: a skeletal animation of the user's own.
    let times = b.floats(&[0.0, 0.5, 1.0], "SCALAR", 1, true, None);
    let s = (0.1f32).sin();
    let c = (0.1f32).cos();
    let nod = b.floats(&[0.0, 0.0, 0.0, 1.0, s, 0.0, 0.0, c, 0.0, 0.0, 0.0, 1.0], "VEC4", 4, false, None);
    let image_view = b.view(&png(), None);

    let mut nodes = vec![json!({ "name": "Armature", "scale": [0.01, 0.01, 0.01], "children": [1],
        "extras": { "rig": "test armature", "joints": 17 } })];
    for (i, (name, _, t)) in JOINTS.iter().enumerate() {
        let children: Vec<usize> =
            JOINTS.iter().enumerate().filter(|(_, j)| j.1 == Some(i)).map(|(k, _)| k + 1).collect();
        let mut n = json!({ "name": name, "translation": t });
        if !children.is_empty() {
            n["children"] = json!(children);
        }
        nodes.push(n);
    }
    nodes[5]["children"] = json!([HEAD_NODE, HAT_NODE]);
    let q = DQuat::from_mat4(&head_local());
    nodes.push(json!({ "name": "Body", "mesh": 0, "skin": 0 }));
    nodes.push(json!({ "name": "Head", "mesh": 1, "translation": [0.0, 4.0, 1.0],
        "rotation": [q.x, q.y, q.z, q.w], "extras": { "note": "the face" } }));
    nodes.push(json!({ "name": "Hat", "mesh": 2, "translation": [0.0, 0.0, 0.0] }));
    let mut root = json!({
        "asset": { "version": "2.0", "generator": "facebake tests/into.rs", "extras": { "title": "test character" } },
        "scene": 0,
        "scenes": [{ "name": "Scene", "nodes": [0, BODY_NODE], "extras": { "layer": 1 } }],
        "nodes": nodes,
        "skins": [{ "name": "Skeleton", "joints": (1..=17).collect::<Vec<_>>(), "skeleton": 1, "inverseBindMatrices": ibm }],
        "meshes": [
            { "name": "BodyMesh", "primitives": [{ "attributes": { "POSITION": body_pos, "JOINTS_0": body_joints, "WEIGHTS_0": body_weights }, "indices": body_indices, "material": 2 }] },
            { "name": "HeadMesh", "primitives": primitives, "extras": { "source": "hm08 split in two" } },
            { "name": "HatMesh", "primitives": [{ "attributes": { "POSITION": hat_pos }, "indices": hat_indices, "material": 3 }] },
        ],
        "materials": [
            { "name": "Face", "pbrMetallicRoughness": { "baseColorTexture": { "index": 0 }, "metallicFactor": 0.0 }, "extras": { "shader": "skin" } },
            { "name": "Inner", "pbrMetallicRoughness": { "baseColorFactor": [0.9, 0.9, 0.9, 1.0] } },
            { "name": "Cloth", "pbrMetallicRoughness": { "baseColorFactor": [0.2, 0.3, 0.6, 1.0] }, "doubleSided": true },
            { "name": "Felt", "emissiveFactor": [1.0, 0.5, 0.0], "extensions": { "KHR_materials_emissive_strength": { "emissiveStrength": 2.0 } } },
        ],
        "textures": [{ "name": "FaceTexture", "sampler": 0, "source": 0 }],
        "samplers": [{ "magFilter": 9729, "minFilter": 9729, "wrapS": 10497, "wrapT": 10497 }],
        "images": [{ "name": "face.png", "bufferView": image_view, "mimeType": "image/png" }],
        "animations": [{ "name": "Nod", "samplers": [{ "input": times, "output": nod, "interpolation": "LINEAR" }],
            "channels": [{ "sampler": 0, "target": { "node": 4, "path": "rotation" } }], "extras": { "take": 3 } }],
        "extensionsUsed": ["KHR_materials_emissive_strength"],
    });
    let bones: serde_json::Map<String, Value> =
        JOINTS.iter().enumerate().map(|(i, (n, _, _))| (n.to_string(), json!({ "node": i + 1 }))).collect();
    match vrm {
        1 => {
            root["extensionsUsed"].as_array_mut().unwrap().push(json!("VRMC_vrm"));
            root["extensions"] = json!({ "VRMC_vrm": {
                "specVersion": "1.0",
                "meta": { "name": "facebake test", "version": "1", "authors": ["facebake tests"], "licenseUrl": "https://vrm.dev/licenses/1.0/",
                    "avatarPermission": "onlyAuthor", "commercialUsage": "personalNonProfit", "allowExcessivelyViolentUsage": false,
                    "allowExcessivelySexualUsage": false, "allowPoliticalOrReligiousUsage": false, "allowAntisocialOrHateUsage": false,
                    "creditNotation": "required", "allowRedistribution": false, "modification": "prohibited" },
                "humanoid": { "humanBones": bones },
                "expressions": { "preset": { "happy": { "isBinary": false, "overrideBlink": "block", "morphTargetBinds": [] } } },
            } });
        }
        2 => {
            root["extensionsUsed"].as_array_mut().unwrap().push(json!("VRM"));
            let bones: Vec<Value> =
                JOINTS.iter().enumerate().map(|(i, (n, _, _))| json!({ "bone": n, "node": i + 1 })).collect();
            root["extensions"] = json!({ "VRM": { "specVersion": "0.0", "meta": { "title": "facebake test" },
                "humanoid": { "humanBones": bones },
                "blendShapeMaster": { "blendShapeGroups": [{ "name": "Joy", "presetName": "joy", "binds": [], "materialValues": [] }] } } });
        }
        _ => {}
    }
    root["accessors"] = Value::Array(b.2);
    root["bufferViews"] = Value::Array(b.1);
    root["buffers"] = json!([{ "byteLength": b.0.len() }]);
    (root, b.0)
}

fn write_glb(path: &Path, json: &Value, bin: &[u8]) {
    let mut f = Vec::new();
    facebake::write::gltf::write_glb(&mut f, json, bin).unwrap();
    std::fs::write(path, f).unwrap();
}

fn read_glb(path: &Path) -> (Value, Vec<u8>) {
    let bytes = std::fs::read(path).unwrap();
    let glb = gltf::Glb::from_slice(&bytes).unwrap();
    (serde_json::from_slice(&glb.json).unwrap(), glb.bin.unwrap().into_owned())
}

fn check_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).parent().unwrap().join("into-check");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn bake_into(input: &Path, out: &Path, extra: &[&str]) -> (String, String) {
    let o = facebake()
        .args(["bake", "--sets", "muscles,expressions,visemes", "--clips", "onsets", "--into"])
        .arg(input)
        .arg("-o")
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    let (stdout, stderr) =
        (String::from_utf8_lossy(&o.stdout).to_string(), String::from_utf8_lossy(&o.stderr).to_string());
    assert!(o.status.success(), "{stderr}\n{stdout}");
    assert!(stdout.contains("validation passed"), "{stdout}");
    (stdout, stderr)
}

/// Everything of `before` but the head mesh's targets, weights and names, the new
/// views, accessors and animations, the provenance and the presets is in `after`.
fn assert_kept(before: &Value, after: &Value, bin_before: &[u8], bin_after: &[u8]) {
    for key in ["scene", "scenes", "nodes", "skins", "materials", "textures", "samplers", "images", "extensionsUsed"] {
        assert_eq!(before[key], after[key], "{key}");
    }
    assert_eq!(before["meshes"][0], after["meshes"][0], "body mesh");
    assert_eq!(before["meshes"][2], after["meshes"][2], "hat mesh");
    let n = before["accessors"].as_array().unwrap().len();
    assert_eq!(before["accessors"].as_array().unwrap()[..], after["accessors"].as_array().unwrap()[..n]);
    let n = before["bufferViews"].as_array().unwrap().len();
    assert_eq!(before["bufferViews"].as_array().unwrap()[..], after["bufferViews"].as_array().unwrap()[..n]);
    assert_eq!(before["animations"][0], after["animations"][0], "the user's own animation");
    assert_eq!(&bin_after[..bin_before.len()], bin_before, "the binary chunk's bytes");
    assert_eq!(after["asset"]["extras"]["title"], "test character");
    assert_eq!(before["asset"]["generator"], after["asset"]["generator"]);
    let (h0, h1) = (&before["meshes"][1], &after["meshes"][1]);
    assert_eq!(h0["name"], h1["name"]);
    assert_eq!(h1["extras"]["source"], "hm08 split in two");
    for (p0, p1) in h0["primitives"].as_array().unwrap().iter().zip(h1["primitives"].as_array().unwrap()) {
        for key in ["attributes", "indices", "material", "extras"] {
            assert_eq!(p0[key], p1[key], "head primitive {key}");
        }
    }
}

#[test]
fn a_skinned_character_gets_the_shapes_on_its_head_and_keeps_the_rest() {
    let dir = check_dir();
    let input = dir.join("character.glb");
    let (json, bin) = character(0);
    write_glb(&input, &json, &bin);
    let out = dir.join("out");
    let (stdout, stderr) = bake_into(&input, &out, &[]);
    assert!(stderr.contains("recognised hm08"), "{stderr}");
    let (after, bin_after) = read_glb(&out.join("character.glb"));
    assert_kept(&json, &after, &bin, &bin_after);
    let names: Vec<String> = serde_json::from_value(after["meshes"][1]["extras"]["targetNames"].clone()).unwrap();
    assert!(names.contains(&"EXPR_happiness".to_string()) && names.contains(&"happy".to_string()), "{names:?}");
    for p in after["meshes"][1]["primitives"].as_array().unwrap() {
        assert_eq!(p["targets"].as_array().unwrap().len(), names.len(), "every primitive has every target");
    }
    assert_eq!(after["meshes"][1]["weights"].as_array().unwrap().len(), names.len());
    let clips: Vec<&Value> = after["animations"].as_array().unwrap()[1..].iter().collect();
    assert_eq!(clips.len(), 12, "{stdout}");
    assert!(clips.iter().all(|c| c["channels"][0]["target"]["node"] == HEAD_NODE));
    // The references for tools/into_check.mjs: `facebake eval` of the same file, in
    // its scene space (metres: the file's unit).
    for (name, pose) in [
        ("rest", vec![]),
        ("EXPR_happiness", vec!["--expression", "happiness"]),
        ("happy", vec!["--expression", "happiness"]),
        ("blink", vec!["--au", "45=1"]),
        ("aa", vec!["--jaw", "14", "--au", "25=0.3"]),
    ] {
        let o = facebake()
            .args(["eval", "--keep-interior", "--mesh"])
            .arg(&input)
            .args(&pose)
            .arg("-o")
            .arg(dir.join(format!("eval_{name}.obj")))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
}

#[test]
fn a_gltf_with_its_files_beside_it_is_written_with_them() {
    let dir = check_dir().join("gltf");
    std::fs::create_dir_all(&dir).unwrap();
    let (mut json, bin) = character(0);
    json["buffers"][0]["uri"] = json!("character_data.bin");
    std::fs::write(dir.join("character_data.bin"), &bin).unwrap();
    let input = dir.join("character.gltf");
    std::fs::write(&input, serde_json::to_vec(&json).unwrap()).unwrap();
    let out = dir.join("out");
    bake_into(&input, &out, &["--clips", "none"]);
    let after: Value = serde_json::from_slice(&std::fs::read(out.join("character.gltf")).unwrap()).unwrap();
    assert_eq!(std::fs::read(out.join("character_data.bin")).unwrap(), bin, "the user's buffer copied as it is");
    assert_eq!(after["buffers"][0], json["buffers"][0]);
    assert_eq!(after["buffers"][1]["uri"], "character.facebake.bin");
    assert!(out.join("character.facebake.bin").exists());
}

#[test]
fn a_vrm_gets_its_presets_bound_to_the_baked_shapes() {
    let dir = check_dir();
    for (version, file) in [(1, "avatar.vrm"), (2, "avatar0.vrm")] {
        let input = dir.join(file);
        let (json, bin) = character(version);
        write_glb(&input, &json, &bin);
        let out = dir.join("out");
        bake_into(&input, &out, &["--clips", "none", "--sets", "expressions"]);
        let (after, bin_after) = read_glb(&out.join(file));
        assert_eq!(&bin_after[..bin.len()], &bin[..]);
        let names: Vec<String> = serde_json::from_value(after["meshes"][1]["extras"]["targetNames"].clone()).unwrap();
        let index = |n: &str| names.iter().position(|x| x == n).unwrap();
        if version == 1 {
            let vrm = &after["extensions"]["VRMC_vrm"];
            assert_eq!(vrm["humanoid"], json["extensions"]["VRMC_vrm"]["humanoid"]);
            assert_eq!(vrm["meta"], json["extensions"]["VRMC_vrm"]["meta"]);
            let preset = vrm["expressions"]["preset"].as_object().unwrap();
            assert_eq!(preset.len(), 18);
            for (name, e) in preset {
                assert_eq!(e["morphTargetBinds"], json!([{ "node": HEAD_NODE, "index": index(name), "weight": 1.0 }]));
            }
            assert_eq!(preset["happy"]["overrideBlink"], "block", "the preset's own fields kept");
        } else {
            let groups = after["extensions"]["VRM"]["blendShapeMaster"]["blendShapeGroups"].as_array().unwrap();
            assert_eq!(groups.len(), 18);
            let joy = groups.iter().find(|g| g["presetName"] == "joy").unwrap();
            assert_eq!(joy["name"], "Joy");
            assert_eq!(joy["binds"], json!([{ "mesh": 1, "index": index("happy"), "weight": 100.0 }]));
        }
    }
}

#[test]
fn mesh_node_chooses_and_a_wrong_name_lists_the_nodes() {
    let dir = check_dir().join("node");
    std::fs::create_dir_all(&dir).unwrap();
    let input = dir.join("character.glb");
    let (json, bin) = character(0);
    write_glb(&input, &json, &bin);
    let o = facebake()
        .args(["bake", "--clips", "none", "--sets", "expressions", "--mesh-node", "Face", "--into"])
        .arg(&input)
        .arg("-o")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    for name in ["`Body`", "`Head`", "`HeadMesh`", "`Hat`"] {
        assert!(stderr.contains(name), "{name}: {stderr}");
    }
    let o = facebake()
        .args(["eval", "--keep-interior", "--mesh-node", "HeadMesh", "--mesh"])
        .arg(&input)
        .arg("-o")
        .arg(dir.join("x.obj"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Two nodes of one name: ambiguous, both listed.
    let mut twice = json.clone();
    twice["nodes"][HAT_NODE]["name"] = json!("Head");
    let ambiguous = dir.join("twice.glb");
    write_glb(&ambiguous, &twice, &bin);
    let o = facebake()
        .args(["eval", "--keep-interior", "--mesh-node", "Head", "--mesh"])
        .arg(&ambiguous)
        .arg("-o")
        .arg(dir.join("y.obj"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("ambiguous") && stderr.contains("mesh 1 `HeadMesh`") && stderr.contains("mesh 2 `HatMesh`"),
        "{stderr}"
    );
    // Writing over the input is refused, and nothing is written.
    let o = facebake().args(["bake", "--clips", "none", "--into"]).arg(&input).arg("-o").arg(&dir).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("write over the file itself"));
    assert_eq!(std::fs::read(&input).unwrap().len(), {
        let mut f = Vec::new();
        facebake::write::gltf::write_glb(&mut f, &json, &bin).unwrap();
        f.len()
    });
}

#[test]
fn hostile_fields_are_named() {
    let dir = check_dir().join("hostile");
    std::fs::create_dir_all(&dir).unwrap();
    let (json, bin) = character(0);
    for (name, edit, want) in [
        (
            "index",
            json!({ "path": ["meshes", 1, "primitives", 0, "attributes", "POSITION"], "value": 9999 }),
            "POSITION",
        ),
        ("offset", json!({ "path": ["bufferViews", 0, "byteOffset"], "value": 1u64 << 40 }), "bufferView"),
        ("count", json!({ "path": ["accessors", 0, "count"], "value": 1u64 << 33 }), "accessor"),
        ("node", json!({ "path": ["scenes", 0, "nodes", 0], "value": 77 }), "node"),
    ] {
        let mut j = json.clone();
        let path = edit["path"].as_array().unwrap();
        let mut at = &mut j;
        for p in path {
            at = match p {
                Value::String(s) => &mut at[s.as_str()],
                n => &mut at[n.as_u64().unwrap() as usize],
            };
        }
        *at = edit["value"].clone();
        let input = dir.join(format!("{name}.glb"));
        write_glb(&input, &j, &bin);
        let out = dir.join(format!("out-{name}"));
        let o =
            facebake().args(["bake", "--clips", "none", "--into"]).arg(&input).arg("-o").arg(&out).output().unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {stderr}");
        assert!(
            stderr.contains(&format!("{name}.glb")) && stderr.to_lowercase().contains(&want.to_lowercase()),
            "{name}: {stderr}"
        );
        assert!(!out.join(format!("{name}.glb")).exists(), "{name}: nothing written");
    }
}

#[test]
fn validate_compares_in_the_files_space_and_catches_a_moved_head() {
    let dir = check_dir().join("validate");
    std::fs::create_dir_all(&dir).unwrap();
    let input = dir.join("character.glb");
    let (json, bin) = character(0);
    write_glb(&input, &json, &bin);
    let out = dir.join("out");
    bake_into(&input, &out, &["--clips", "onsets", "--emotion", "1"]);
    let baked = out.join("character.glb");
    let validate = |file: &Path| {
        facebake()
            .args(["validate"])
            .arg(file)
            .arg("--mesh")
            .arg(&input)
            .arg("--json")
            .arg(dir.join("v.json"))
            .output()
            .unwrap()
    };
    let o = validate(&baked);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("PASSED"));
    // The head's targets written for another node transform: the head nodded by
    // 0.05 rad, its targets now point the wrong way by that much.
    let (mut after, bin_after) = read_glb(&baked);
    let q = DQuat::from_rotation_x(-std::f64::consts::FRAC_PI_2 + 0.05);
    after["nodes"][HEAD_NODE]["rotation"] = json!([q.x, q.y, q.z, q.w]);
    let tampered = dir.join("tampered.glb");
    write_glb(&tampered, &after, &bin_after);
    let o = validate(&tampered);
    let (stdout, stderr) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert_eq!(o.status.code(), Some(1), "{stdout}\n{stderr}");
    assert!(stderr.contains("validation failed") && stdout.contains("NO"), "{stdout}\n{stderr}");
}
