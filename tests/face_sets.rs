//! `bake --sets arkit,visemes` read back with the `gltf` crate, as an engine reads
//! it: Apple's 52 names each once, and each ARKit shape moving what Apple says it
//! moves, checked at landmarks of the built-in head (assets/head.json, metres).

use std::collections::HashMap;
use std::process::Command;

/// Apple's ARFaceAnchor.BlendShapeLocation names, as Apple spells them.
const ARKIT: [&str; 52] = [
    "eyeBlinkLeft",
    "eyeLookDownLeft",
    "eyeLookInLeft",
    "eyeLookOutLeft",
    "eyeLookUpLeft",
    "eyeSquintLeft",
    "eyeWideLeft",
    "eyeBlinkRight",
    "eyeLookDownRight",
    "eyeLookInRight",
    "eyeLookOutRight",
    "eyeLookUpRight",
    "eyeSquintRight",
    "eyeWideRight",
    "jawForward",
    "jawLeft",
    "jawRight",
    "jawOpen",
    "mouthClose",
    "mouthFunnel",
    "mouthPucker",
    "mouthLeft",
    "mouthRight",
    "mouthSmileLeft",
    "mouthSmileRight",
    "mouthFrownLeft",
    "mouthFrownRight",
    "mouthDimpleLeft",
    "mouthDimpleRight",
    "mouthStretchLeft",
    "mouthStretchRight",
    "mouthRollLower",
    "mouthRollUpper",
    "mouthShrugLower",
    "mouthShrugUpper",
    "mouthPressLeft",
    "mouthPressRight",
    "mouthLowerDownLeft",
    "mouthLowerDownRight",
    "mouthUpperUpLeft",
    "mouthUpperUpRight",
    "browDownLeft",
    "browDownRight",
    "browInnerUp",
    "browOuterUpLeft",
    "browOuterUpRight",
    "cheekPuff",
    "cheekSquintLeft",
    "cheekSquintRight",
    "noseSneerLeft",
    "noseSneerRight",
    "tongueOut",
];

/// Every vertex of every primitive: rest position and per-target displacement.
struct Baked {
    names: Vec<String>,
    rest: Vec<[f32; 3]>,
    delta: HashMap<String, Vec<[f32; 3]>>,
}

fn bake_sets() -> Baked {
    let dir = std::env::temp_dir().join(format!("facebake-sets-{}", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_facebake"))
        .args(["bake", "--sets", "arkit,visemes", "--clips", "none", "--out-dir"])
        .arg(&dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && stdout.contains("validation passed"),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(dir.join("facebake_head.glb")).unwrap();
    let doc = gltf::Gltf::from_slice(&bytes).unwrap();
    let blob = doc.blob.clone().unwrap();
    let mesh = doc.meshes().next().unwrap();
    let extras: serde_json::Value = serde_json::from_str(mesh.extras().as_ref().unwrap().get()).unwrap();
    let names: Vec<String> = serde_json::from_value(extras["targetNames"].clone()).unwrap();
    let mut baked = Baked { names: names.clone(), rest: Vec::new(), delta: HashMap::new() };
    for prim in mesh.primitives() {
        let reader = prim.reader(|_| Some(&blob[..]));
        baked.rest.extend(reader.read_positions().unwrap());
        for (name, (dp, _, _)) in names.iter().zip(reader.read_morph_targets()) {
            baked.delta.entry(name.clone()).or_default().extend(dp.unwrap());
        }
    }
    std::fs::remove_dir_all(dir).unwrap();
    baked
}

type V = [f32; 3];

fn dist(a: V, b: V) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn len(a: V) -> f32 {
    dist(a, [0.0; 3])
}

/// A landmark of the built-in head, metres: hm08 decimetres × 0.1.
fn landmark(dm: [f32; 3]) -> V {
    dm.map(|c| c * 0.1)
}

impl Baked {
    fn nearest(&self, p: V) -> usize {
        (0..self.rest.len()).min_by(|&a, &b| dist(self.rest[a], p).total_cmp(&dist(self.rest[b], p))).unwrap()
    }

    fn d(&self, name: &str, v: usize) -> V {
        self.delta[name][v]
    }

    /// The largest displacement of `name` over vertices with `keep`.
    fn largest(&self, name: &str, keep: impl Fn(V) -> bool) -> f32 {
        (0..self.rest.len()).filter(|&v| keep(self.rest[v])).map(|v| len(self.d(name, v))).fold(0.0, f32::max)
    }

    /// The front of an eyeball (the cornea's apex): the frontmost vertex within the
    /// eyeball's radius of its centre, on its axis.
    fn cornea(&self, centre: V) -> usize {
        (0..self.rest.len())
            .filter(|&v| {
                let p = self.rest[v];
                dist(p, centre) < 0.0150 && (p[0] - centre[0]).abs() < 0.003 && (p[1] - centre[1]).abs() < 0.003
            })
            .max_by(|&a, &b| self.rest[a][2].total_cmp(&self.rest[b][2]))
            .unwrap()
    }
}

#[test]
fn arkit_shapes_move_what_apple_says() {
    let b = bake_sets();
    for name in ARKIT {
        assert_eq!(b.names.iter().filter(|n| *n == name).count(), 1, "{name} once");
    }
    assert_eq!(b.names.iter().filter(|n| n.starts_with("viseme_")).count(), 15);
    let (eye_l, eye_r) = (landmark([0.30775, 7.28415, 1.24535]), landmark([-0.30775, 7.28415, 1.24535]));
    let near = |c: V, r: f32| move |p: V| dist(p, c) < r;
    // eyeBlinkLeft closes the character's left eye (+X) and leaves the right still.
    assert!(b.largest("eyeBlinkLeft", near(eye_l, 0.03)) > 0.004);
    assert_eq!(b.largest("eyeBlinkLeft", |p| p[0] < 0.0), 0.0);
    assert!(b.largest("eyeBlinkRight", near(eye_r, 0.03)) > 0.004);
    assert_eq!(b.largest("eyeBlinkRight", |p| p[0] > 0.0), 0.0);
    // Gaze: the left cornea up, down, out (to +X) and in; the right one still.
    let (cl, cr) = (b.cornea(eye_l), b.cornea(eye_r));
    assert!(b.d("eyeLookUpLeft", cl)[1] > 0.002 && len(b.d("eyeLookUpLeft", cr)) == 0.0);
    assert!(b.d("eyeLookDownLeft", cl)[1] < -0.002);
    assert!(b.d("eyeLookOutLeft", cl)[0] > 0.002 && b.d("eyeLookInLeft", cl)[0] < -0.002);
    assert!(b.d("eyeLookOutRight", cr)[0] < -0.002 && b.d("eyeLookInRight", cr)[0] > 0.002);
    // The left mouth corner rises and widens with mouthSmileLeft; the right stays.
    let (corner_l, corner_r) =
        (b.nearest(landmark([0.254, 6.621, 1.437])), b.nearest(landmark([-0.254, 6.621, 1.437])));
    let smile = b.d("mouthSmileLeft", corner_l);
    assert!(smile[1] > 0.001 && smile[0] > 0.0, "{smile:?}");
    assert_eq!(len(b.d("mouthSmileLeft", corner_r)), 0.0);
    assert!(b.d("mouthFrownLeft", corner_l)[1] < -0.001);
    // jawOpen lowers the chin; jawLeft moves it to +X; jawForward to +Z.
    let chin = b.nearest(landmark([0.0, 6.19075, 1.42485]));
    assert!(b.d("jawOpen", chin)[1] < -0.01);
    assert!(b.d("jawLeft", chin)[0] > 0.002 && b.d("jawRight", chin)[0] < -0.002);
    assert!(b.d("jawForward", chin)[2] > 0.002);
    // jawOpen + mouthClose: the lips together again (the lower lip's midline back
    // within 0.5 mm of rest, from over 10 mm with jawOpen alone).
    let lower_lip = b.nearest(landmark([0.0, 6.606, 1.527]));
    let open = b.d("jawOpen", lower_lip);
    let closed = b.d("mouthClose", lower_lip);
    let sum = [open[0] + closed[0], open[1] + closed[1], open[2] + closed[2]];
    assert!(len(open) > 0.01 && len(sum) < 0.0005, "open {open:?}, open + close {sum:?}");
    // tongueOut: the tongue's tip forward past the lips (their frontmost point).
    let tip = b.nearest(landmark([-0.0415, 6.5842, 1.3938]));
    let lips_front =
        b.rest.iter().filter(|p| p[0].abs() < 0.01 && (0.064..0.068).contains(&p[1])).map(|p| p[2]).fold(0.0, f32::max);
    assert!(b.rest[tip][2] + b.d("tongueOut", tip)[2] > lips_front, "tip does not pass the lips at z = {lips_front}");
    // browInnerUp raises the inner brows on both sides alike.
    let (brow_l, brow_r) = (b.nearest(landmark([0.162, 7.457, 1.489])), b.nearest(landmark([-0.162, 7.457, 1.489])));
    let (up_l, up_r) = (b.d("browInnerUp", brow_l), b.d("browInnerUp", brow_r));
    assert!(up_l[1] > 0.001 && (up_l[1] - up_r[1]).abs() < 1e-6 && (up_l[0] + up_r[0]).abs() < 1e-6);
    // cheekPuff pushes the cheeks outwards (away from the mid-plane).
    let cheek = b.nearest(landmark([0.45, 6.65, 1.3]));
    assert!(b.d("cheekPuff", cheek)[0] > 0.001);
    // Visemes: silence is the rest face; aa opens the jaw.
    assert_eq!(b.largest("viseme_sil", |_| true), 0.0);
    assert!(b.d("viseme_aa", chin)[1] < -0.005);
}

/// A GLB's JSON chunk replaced (padded with spaces, lengths rewritten).
fn with_json(glb: &[u8], edit: impl Fn(&mut serde_json::Value)) -> Vec<u8> {
    let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let mut json: serde_json::Value = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
    edit(&mut json);
    let mut text = serde_json::to_vec(&json).unwrap();
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    let rest = &glb[20 + json_len..];
    let mut out = Vec::new();
    out.extend_from_slice(&glb[..8]);
    out.extend_from_slice(&((20 + text.len() + rest.len()) as u32).to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&text);
    out.extend_from_slice(rest);
    out
}

#[test]
fn validate_replans_every_recipe() {
    let dir = std::env::temp_dir().join(format!("facebake-sets-tamper-{}", std::process::id()));
    let run = |args: &[&std::ffi::OsStr]| Command::new(env!("CARGO_BIN_EXE_facebake")).args(args).output().unwrap();
    let out = run(&[
        "bake".as_ref(),
        "--sets".as_ref(),
        "arkit".as_ref(),
        "--clips".as_ref(),
        "none".as_ref(),
        "--out-dir".as_ref(),
        dir.as_os_str(),
    ]);
    assert!(out.status.success());
    let glb = std::fs::read(dir.join("facebake_head.glb")).unwrap();
    // The record of eyeLookUpLeft says 10° more than its recipe's pitch.
    let arkit = facebake::input::face_sets::FaceSet::builtin("arkit");
    let pitch = arkit.shapes.iter().find(|s| s.name == "eyeLookUpLeft").unwrap().recipe["eye_pitch_L"];
    let tampered = with_json(&glb, |j| {
        let targets = j["meshes"][0]["extras"]["facebake"]["targets"].as_array_mut().unwrap();
        let up = targets.iter_mut().find(|t| t["name"] == "eyeLookUpLeft").unwrap();
        assert_eq!(up["pose"]["motion"]["eye_pitch_deg"][0].as_f64(), Some(pitch));
        up["pose"]["motion"]["eye_pitch_deg"][0] = (pitch + 10.0).into();
    });
    let path = dir.join("tampered.glb");
    std::fs::write(&path, tampered).unwrap();
    let out = run(&["validate".as_ref(), path.as_os_str()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("target `eyeLookUpLeft` (arkit set) does not hold the pose its recipe gives"), "{err}");
    let clean = run(&["validate".as_ref(), dir.join("facebake_head.glb").as_os_str()]);
    let report = String::from_utf8_lossy(&clean.stdout);
    assert!(clean.status.success(), "{report}");
    // The face-set targets are compared and reported, not only re-planned.
    assert!(report.lines().any(|l| l.starts_with("targets: arkit") && l.contains(" 52 ")), "{report}");
    std::fs::remove_dir_all(dir).unwrap();
}

/// AU5 through the levator palpebrae superioris is exactly the seed's reading, the
/// upper-lid part relaxed to −0.48 (Table 3's surprise), on the seed rig; the
/// default rig's levator slides the lid up over the eyeball instead (MODEL.md §2d),
/// so there it moves the lid and differs from the relaxed part.
#[test]
fn au5_by_the_levator_is_the_seeds_relaxed_upper_lid() {
    for rig in ["default", "seed"] {
        let eval = |args: &[&str], name: &str| {
            let path = std::env::temp_dir().join(format!("facebake-au5-{}-{rig}-{name}.obj", std::process::id()));
            let out = Command::new(env!("CARGO_BIN_EXE_facebake"))
                .args(["eval", "--rig", rig, "-o"])
                .arg(&path)
                .args(args)
                .output()
                .unwrap();
            assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
            let text = std::fs::read_to_string(&path).unwrap();
            std::fs::remove_file(&path).unwrap();
            text.lines().filter(|l| l.starts_with("v ")).map(String::from).collect::<Vec<_>>()
        };
        let au5 = eval(&["--au", "5"], "au5");
        let relaxed = eval(&["--muscle", "orbicularis_oculi_upper=-0.48"], "relaxed");
        let rest = eval(&[], "rest");
        if rig == "seed" {
            assert_eq!(au5, relaxed, "{rig}: AU5 differs from the upper-lid part at -0.48");
        } else {
            assert_ne!(au5, relaxed, "{rig}: AU5 is the upper-lid part's reversed chord");
        }
        assert_ne!(au5, rest, "{rig}: AU5 moves nothing");
    }
}

#[test]
fn the_arkit_set_is_what_its_spec_solves_to() {
    use facebake::input::face_sets::FaceSet;
    let dir = std::env::temp_dir().join(format!("facebake-derive-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("arkit.toml");
    let spec = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/sets/arkit.solve.toml");
    let run = Command::new(env!("CARGO_BIN_EXE_facebake"))
        .args(["solve", "--derive", spec, "--recipe", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let derived = FaceSet::from_toml(&std::fs::read_to_string(&out).unwrap(), "derived").unwrap();
    let committed = FaceSet::builtin("arkit");
    assert_eq!(derived.shapes.len(), committed.shapes.len());
    for (d, c) in derived.shapes.iter().zip(&committed.shapes) {
        assert_eq!((&d.name, &d.with), (&c.name, &c.with), "run tools/derive_arkit.sh");
        let keys = |s: &facebake::input::face_sets::SetShape| s.recipe.keys().cloned().collect::<Vec<_>>();
        assert_eq!(keys(d), keys(c), "{}: the committed recipe is stale: run tools/derive_arkit.sh", d.name);
        for (term, v) in &d.recipe {
            let w = c.recipe[term];
            assert!(
                (v - w).abs() <= 1e-5,
                "{} {term}: solves to {v}, committed {w}: run tools/derive_arkit.sh",
                d.name
            );
        }
    }
    // A spec giving a shape both muscles to solve and a recipe is refused, naming it.
    let bad = dir.join("bad.solve.toml");
    let text = std::fs::read_to_string(spec).unwrap().replacen(
        "recipe = { AU45L = 1.0 }",
        "recipe = { AU45L = 1.0 }\nmuscles = [\"procerus\"]",
        1,
    );
    std::fs::write(&bad, text).unwrap();
    let run = Command::new(env!("CARGO_BIN_EXE_facebake"))
        .args(["solve", "--derive", bad.to_str().unwrap(), "--recipe", dir.join("never.toml").to_str().unwrap()])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("bad.solve.toml") && stderr.contains("eyeBlinkLeft"), "{stderr}");
    assert!(!dir.join("never.toml").exists());
}
