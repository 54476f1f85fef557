//! `decide` and `solve`: the paper's parameter decision (section 3).
//!
//! * `decide` on synthetic subjects generated around Tables 3 and 4 gives the tables
//!   back within their printed precision, though two of six subjects exaggerate every
//!   slider (the one-standard-deviation rule must drop them) and one gives a time far
//!   off (the medians must ignore it); patterns marked unnatural are set aside; the
//!   decided file bakes and validates.
//! * `solve` recovers known rates from shapes facebake made itself, and reports an
//!   honest residual on a sculpt.

use std::path::{Path, PathBuf};
use std::process::Command;

use facebake::decide::solve::{self, Problem};
use facebake::input::facs::Facs;
use facebake::input::Inputs;
use facebake::model::pose::PoseBuilder;
use facebake::model::Pose;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("facebake-decide-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn facebake(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_facebake")).args(args).output().unwrap()
}

/// Subject `s` of six: four spread symmetrically around each table value
/// (±d, ±d/2) and two who triple it and add a margin away from zero.
fn slider(value: f64, s: usize, jaw: bool) -> f64 {
    let d = if jaw { 1.0 } else { 0.04 };
    match s {
        0 => value - d,
        1 => value - d / 2.0,
        2 => value + d / 2.0,
        3 => value + d,
        _ => 3.0 * value + value.signum() * if jaw { 10.0 } else { 0.5 },
    }
}

/// Subject `s`'s bound for a table time `t`: the median of the six is `t` (two
/// below, two above, `t` itself twice), one of them far off.
fn bound(t: f64, s: usize) -> f64 {
    [t * 0.8, t * 0.9, t, t, t * 1.3, t * 6.0][s]
}

fn write_subjects(dir: &Path, facs: &Facs) -> Vec<String> {
    let unnatural = [vec!["I", "V"], vec!["II"], vec![], vec![], vec!["V"], vec![]];
    (0..6)
        .map(|s| {
            let expressions: Vec<_> = facs
                .expressions
                .iter()
                .map(|e| {
                    let rates: serde_json::Map<String, serde_json::Value> = e
                        .rates
                        .iter()
                        .map(|(k, &v)| (k.clone(), serde_json::json!(slider(v, s, k == "jaw"))))
                        .chain([("risorius".to_string(), serde_json::json!(0.0))].into_iter().filter(|_| e.id != "anger"))
                        .collect();
                    serde_json::json!({ "id": e.id, "rates": rates })
                })
                .collect();
            let mut transitions: Vec<_> = facs
                .expressions
                .iter()
                .map(|e| {
                    let a = e.appearance_s;
                    serde_json::json!({ "from": "neutral", "to": e.id, "unnatural": unnatural[s],
                        "shortest_s": bound(a.shortest, s), "longest_s": bound(a.longest, s) })
                })
                .collect();
            // The way back, which Table 4 leaves out: 0.5 to 1.2 s for every expression.
            transitions.extend(facs.expressions.iter().map(|e| {
                serde_json::json!({ "from": e.id, "to": "neutral", "shortest_s": bound(0.5, s), "longest_s": bound(1.2, s) })
            }));
            let json = serde_json::json!({ "format": "facebake-subject-1", "subject": format!("S{}", s + 1),
                "date": "2026-12-24", "protocol": "paper", "expressions": expressions, "transitions": transitions });
            let path = dir.join(format!("s{}.json", s + 1));
            std::fs::write(&path, serde_json::to_string_pretty(&json).unwrap()).unwrap();
            path.display().to_string()
        })
        .collect()
}

#[test]
fn decide_gives_tables_3_and_4_back_and_the_file_bakes() {
    let dir = scratch("tables");
    let facs = Facs::builtin();
    let files = write_subjects(&dir, &facs);
    let out = dir.join("decided.facs.toml");
    let mut args = vec!["decide", "-o", out.to_str().unwrap()];
    args.extend(files.iter().map(String::as_str));
    let run = facebake(&args);
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "{}\n{stdout}", String::from_utf8_lossy(&run.stderr));
    let decided = Facs::from_toml(&std::fs::read_to_string(&out).unwrap(), "decided").unwrap();
    for e in &facs.expressions {
        let d = decided.expression(&e.id).unwrap();
        for (kind, &v) in &e.rates {
            let got = d.rates.get(kind).copied().unwrap_or(0.0);
            let tolerance = if kind == "jaw" { 0.05 } else { 0.005 };
            assert!((got - v).abs() < tolerance, "{} {kind}: decided {got}, Table 3 {v}", e.id);
        }
        assert!(!d.rates.contains_key("risorius") || e.id == "anger", "{}: a slider left at 0 stays blank", e.id);
        let (a, b) = (d.appearance_s, e.appearance_s);
        for (got, want) in [(a.shortest, b.shortest), (a.representative, b.representative), (a.longest, b.longest)] {
            assert!((got - want).abs() < 0.005, "{}: Table 4 {want}, decided {got}", e.id);
        }
        let back = d.disappearance_s.expect("the way back is decided");
        assert!((back.shortest - 0.5).abs() < 1e-9 && (back.longest - 1.2).abs() < 1e-9);
        assert!((back.representative - (0.5f64 * 1.2).sqrt()).abs() < 1e-4, "logarithmic mean");
    }
    // I, II and V were each unnatural to someone: III and IV remain, III adopted.
    let p = decided.provenance.expect("provenance");
    let natural: Vec<&str> = p["natural_patterns"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
    assert_eq!(natural, ["III", "IV"]);
    assert_eq!(p["pattern"].as_str(), Some("III"));
    assert_eq!(p["subjects"].as_array().unwrap().len(), 6);
    // The exaggerating subjects were dropped: 4 of 6 kept.
    assert!(stdout.contains("(4/6)"), "{stdout}");
    // With plain means the exaggerators pull every rate up: the rule matters.
    let mean_out = dir.join("mean.facs.toml");
    let mut args = vec!["decide", "--rates", "mean", "-o", mean_out.to_str().unwrap()];
    args.extend(files.iter().map(String::as_str));
    assert!(facebake(&args).status.success());
    let mean = Facs::from_toml(&std::fs::read_to_string(&mean_out).unwrap(), "mean").unwrap();
    let z = mean.expression("happiness").unwrap().rates["zygomaticus_major"];
    assert!((z - (4.0 * 0.19 + 2.0 * (3.0 * 0.19 + 0.5)) / 6.0).abs() < 1e-4, "{z}");
    // The decided tables bake and validate, and the way back takes its decided time.
    let bake_dir = dir.join("bake");
    let run = facebake(&[
        "bake",
        "--facs",
        out.to_str().unwrap(),
        "--sets",
        "muscles,expressions",
        "--clips",
        "onsets",
        "--out-dir",
        bake_dir.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    assert!(String::from_utf8_lossy(&run.stdout).contains("validation passed"));
}

#[test]
fn bad_subject_files_name_the_file_and_the_field() {
    let dir = scratch("bad");
    let facs = Facs::builtin();
    let files = write_subjects(&dir, &facs);
    let cases = [
        ("\"zygomaticus_major\": 0.15", "\"zygomaticus_major\": 15.0", "rates.zygomaticus_major = 15"),
        ("\"zygomaticus_major\": 0.15", "\"zygomaticus_majr\": 0.15", "unknown muscle kind `zygomaticus_majr`"),
        ("\"shortest_s\": 0.288", "\"shortest_s\": 99.0", "shortest_s = 99 is above longest_s"),
        ("\"unnatural\": [\n        \"I\",", "\"unnatural\": [\n        \"VI\",", "`VI`: expected a pattern"),
        ("\"format\": \"facebake-subject-1\"", "\"format\": \"other\"", "format `other`"),
    ];
    for (from, to, expect) in cases {
        let text = std::fs::read_to_string(&files[0]).unwrap();
        assert!(text.contains(from), "fixture has `{from}`");
        let bad = dir.join("bad.json");
        std::fs::write(&bad, text.replacen(from, to, 1)).unwrap();
        let out = dir.join("never.facs.toml");
        let run = facebake(&["decide", "-o", out.to_str().unwrap(), bad.to_str().unwrap(), &files[1]]);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{expect}: {stderr}");
        assert!(stderr.contains("bad.json") && stderr.contains(expect), "want `{expect}`: {stderr}");
        assert!(!out.exists(), "nothing written");
    }
    // A slider one subject recorded and another did not.
    let text = std::fs::read_to_string(&files[0]).unwrap();
    let missing = dir.join("missing.json");
    std::fs::write(
        &missing,
        text.replacen("\"risorius\": 0.0,", "", 1).replacen(",\n          \"risorius\": 0.0", "", 1),
    )
    .unwrap();
    let run = facebake(&["decide", "-o", dir.join("x.toml").to_str().unwrap(), missing.to_str().unwrap(), &files[1]]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("missing.json") && stderr.contains("has no `risorius`"), "{stderr}");
}

/// Table 3's muscle kinds: the unknowns the expressions can be recovered in.
fn table_3_muscles(facs: &Facs, model: &facebake::model::FaceModel) -> Vec<usize> {
    let kinds: Vec<&String> = facs.expressions.iter().flat_map(|e| e.rates.keys()).collect();
    (0..model.muscles.len()).filter(|&i| kinds.contains(&&model.muscles[i].kind)).collect()
}

#[test]
fn solve_recovers_every_expression_and_random_mixes() {
    let l = Inputs::default().load().unwrap();
    let model = &l.model;
    let muscles = table_3_muscles(&l.facs, model);
    let ranges = facebake::bake::targets::rate_ranges(&l.facs, model);
    // The tables' ranges: the upper lid's from −0.48 (surprise relaxes it, fear
    // by −0.18), solved on its field at k = −1.
    let bounds: Vec<(f64, f64)> = muscles
        .iter()
        .map(|&i| {
            let (hi, lo) = ranges[&model.muscles[i].kind];
            (lo, hi)
        })
        .collect();
    let upper = muscles.iter().position(|&i| model.muscles[i].name == "orbicularis_oculi_upper_L").unwrap();
    assert_eq!(bounds[upper].0, -0.48);
    let jaw_max = ranges["jaw"].0;
    let unknowns: Vec<Vec<usize>> = muscles.iter().map(|&i| vec![i]).collect();
    let problem = Problem { unknowns, bounds: bounds.clone(), jaw: Some((0.0, jaw_max)), gaze: [false; 2] };
    let check = |pose: &Pose, what: &str| {
        let target = model.displacements(pose);
        let s = solve::solve(model, &target, &problem).unwrap();
        for (&i, &k) in muscles.iter().zip(&s.rates) {
            assert!(
                (k - pose.contraction[i]).abs() < 1e-9,
                "{what}: {} {k} vs {}",
                model.muscles[i].name,
                pose.contraction[i]
            );
        }
        assert!((s.jaw_deg - pose.jaw_deg).abs() < 1e-9, "{what}: jaw {} vs {}", s.jaw_deg, pose.jaw_deg);
    };
    let mut relaxing = Vec::new();
    for e in &l.facs.expressions {
        let pose = PoseBuilder::new(model, &l.facs).expression(&e.id, 1.0).unwrap().build();
        if muscles.iter().any(|&i| pose.contraction[i] < 0.0 && !model.muscles[i].is_odd()) {
            relaxing.push(e.id.as_str());
        }
        check(&pose, &e.id);
    }
    // The two that relax a lid part are among those recovered.
    assert_eq!(relaxing, ["surprise", "fear"]);
    // Random mixes inside the bounds (a fixed linear congruential sequence).
    let mut seed: u64 = 12345;
    let mut next = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for n in 0..5 {
        let mut pose = Pose::neutral(model);
        for (&i, &(lo, hi)) in muscles.iter().zip(&bounds) {
            pose.contraction[i] = lo + (hi - lo) * next();
        }
        pose.jaw_deg = jaw_max * next();
        check(&pose, &format!("mix {n}"));
    }
}

#[test]
fn solve_recovers_gaze_with_the_lids_and_the_jaw() {
    let l = Inputs::default().load().unwrap();
    let model = &l.model;
    let lid = |name: &str| model.muscle_index(name).unwrap();
    let muscles = [
        lid("orbicularis_oculi_upper_L"),
        lid("orbicularis_oculi_upper_R"),
        lid("orbicularis_oculi_lower_L"),
        lid("zygomaticus_major_R"),
    ];
    let problem = Problem {
        unknowns: muscles.iter().map(|&i| vec![i]).collect(),
        bounds: vec![(0.0, 0.5), (0.0, 0.5), (0.0, 0.5), (-0.5, 0.5)],
        jaw: Some((0.0, 14.4)),
        gaze: [true, true],
    };
    // Known gaze, off the scan's 10° grid, each eye its own way (a vergence too).
    for (n, (gaze, rates, jaw)) in [
        ([[17.3, -8.2], [-3.7, 21.9]], [0.21, 0.13, 0.07, 0.16], 5.3),
        ([[-24.0, 0.0], [-19.5, -25.0]], [0.3, 0.3, 0.0, 0.0], 0.0),
        ([[0.4, 0.6], [-0.3, -0.2]], [0.2, 0.1, 0.45, -0.05], 11.1),
    ]
    .into_iter()
    .enumerate()
    {
        let mut pose = Pose::neutral(model);
        for (&i, k) in muscles.iter().zip(rates) {
            pose.contraction[i] = k;
        }
        pose.jaw_deg = jaw;
        pose.motion.eye_yaw_deg = [gaze[0][0], gaze[1][0]];
        pose.motion.eye_pitch_deg = [gaze[0][1], gaze[1][1]];
        let target = model.displacements(&pose);
        let s = solve::solve(model, &target, &problem).unwrap();
        let worst = (0..4).map(|a| (s.gaze_deg[a / 2][a % 2] - gaze[a / 2][a % 2]).abs()).fold(0.0, f64::max);
        eprintln!("case {n}: gaze recovered to {worst:.1e} degrees");
        assert!(worst < 1e-6, "case {n}: gaze {:?} vs {gaze:?}", s.gaze_deg);
        for (k, want) in s.rates.iter().zip(rates) {
            assert!((k - want).abs() < 1e-6, "case {n}: rates {:?} vs {rates:?}", s.rates);
        }
        assert!((s.jaw_deg - jaw).abs() < 1e-6, "case {n}: jaw {} vs {jaw}", s.jaw_deg);
        let left = s.residual.iter().map(|r| r.length()).fold(0.0, f64::max);
        assert!(left < 1e-9, "case {n}: residual {left}");
    }
    // An eye not solved for stays ahead, and its turn is left in the residual.
    let mut pose = Pose::neutral(model);
    pose.motion.eye_yaw_deg = [10.0, 10.0];
    let target = model.displacements(&pose);
    let s = solve::solve(model, &target, &Problem { gaze: [true, false], ..problem.clone() }).unwrap();
    assert!((s.gaze_deg[0][0] - 10.0).abs() < 1e-6 && s.gaze_deg[1] == [0.0, 0.0], "{:?}", s.gaze_deg);
    let eye_r = model.eyes[1].as_ref().unwrap();
    let moved: f64 = eye_r.vertices.iter().map(|&v| s.residual[v as usize].length()).fold(0.0, f64::max);
    assert!(moved > 1e-3, "the right eye's turn is the residual: {moved}");
}

#[test]
fn solve_from_files_and_sculpts() {
    let dir = scratch("solve");
    let obj = dir.join("anger.obj");
    assert!(facebake(&["eval", "--expression", "anger", "-o", obj.to_str().unwrap()]).status.success());
    let json = dir.join("anger.json");
    let recipe = dir.join("anger.set.toml");
    let kinds = "orbicularis_oculi_upper,depressor_labii_inferioris,risorius,orbicularis_oris,zygomaticus_major";
    let run = facebake(&[
        "solve",
        obj.to_str().unwrap(),
        "--muscles",
        kinds,
        "--json",
        json.to_str().unwrap(),
        "--recipe",
        recipe.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    // The OBJ holds 6 decimals of metres: the rates come back to about 1e-4.
    let facs = Facs::builtin();
    for (kind, v) in &facs.expression("anger").unwrap().rates {
        if kind == "jaw" {
            assert!((report["jaw_deg"].as_f64().unwrap() - v).abs() < 0.01);
            continue;
        }
        let name = if kind == "orbicularis_oris" { kind.clone() } else { format!("{kind}_L") };
        let got = report["rates"][&name].as_f64().unwrap();
        assert!((got - v).abs() < 1e-3, "{name}: {got} vs {v}");
    }
    assert!(report["rates"]["zygomaticus_major_L"].as_f64().unwrap().abs() < 1e-3);
    assert!(report["cosine"].as_f64().unwrap() > 0.99999);
    assert!(std::fs::read_to_string(&recipe).unwrap().contains("format = \"facebake-set-1\""));
    // A sculpt is no mix of muscles: a residual is left, and said.
    let json = dir.join("closure.json");
    let run = facebake(&["solve", "makehuman:eye-left-closure", "--muscles", "AU45", "--json", json.to_str().unwrap()]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let cos = report["cosine"].as_f64().unwrap();
    let rms = report["residual"]["all"]["rms_mm"].as_f64().unwrap();
    assert!(cos > 0.3 && cos < 0.99 && rms > 0.1, "cosine {cos}, residual {rms} mm");
    // The pack's eyeLookUpLeft turns the left eye up, the right one stays ahead.
    let json = dir.join("look.json");
    let run = facebake(&[
        "solve",
        "faceunits:eyeLookUpLeft",
        "--muscles",
        "orbicularis_oculi_upper_L,orbicularis_oculi_lower_L",
        "--gaze",
        "L",
        "--no-jaw",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let (pitch, yaw) =
        (report["gaze_deg"]["eye_pitch_L"].as_f64().unwrap(), report["gaze_deg"]["eye_yaw_L"].as_f64().unwrap());
    assert!(pitch > 5.0 && pitch < 25.0 && yaw.abs() < 2.0, "pitch {pitch}, yaw {yaw}");
    assert!(report["gaze_deg"].get("eye_pitch_R").is_none());
    let ratio = report["ratio"].as_f64().unwrap();
    assert!(ratio > 0.0 && ratio <= 1.0 + 1e-9, "least squares never overshoots: {ratio}");
    // Bad targets: exit 2 with the reason.
    for (args, expect) in [
        (vec!["solve", "makehuman:no-such-unit"], "no such shape"),
        (vec!["solve", obj.to_str().unwrap(), "--muscles", "AU12,bogus"], "`bogus` is no muscle"),
        (vec!["solve", obj.to_str().unwrap(), "--gaze", "L,X"], "--gaze: `X` is no eye"),
    ] {
        let run = facebake(&args);
        assert_eq!(run.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&run.stderr).contains(expect), "{}", String::from_utf8_lossy(&run.stderr));
    }
}

#[test]
fn solve_relaxes_a_lid_unless_its_levator_moves_the_same() {
    let dir = scratch("relaxed-lid");
    let obj = dir.join("relaxed.obj");
    let eval = facebake(&["eval", "--muscle", "orbicularis_oculi_upper_L=-0.3", "-o", obj.to_str().unwrap()]);
    assert!(eval.status.success(), "{}", String::from_utf8_lossy(&eval.stderr));
    let solved = |rig: &str| -> serde_json::Value {
        let json = dir.join("relaxed.json");
        let muscles = "orbicularis_oculi_upper_L,levator_palpebrae_superioris_L";
        let run = facebake(&[
            "solve",
            obj.to_str().unwrap(),
            "--rig",
            rig,
            "--muscles",
            muscles,
            "--no-jaw",
            "--json",
            json.to_str().unwrap(),
        ]);
        assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap()
    };
    // The built-in rig's levator pushes out of the face three times as far as the
    // relaxed lid: the lid's negative rate comes back (the OBJ's 6 decimals: 1e-3).
    let r = solved("default");
    let rate = |r: &serde_json::Value, m: &str| r["rates"][m].as_f64().unwrap();
    assert!((rate(&r, "orbicularis_oculi_upper_L") + 0.3).abs() < 1e-3, "{r}");
    assert!(rate(&r, "levator_palpebrae_superioris_L").abs() < 1e-3, "{r}");
    assert!(r["dependent"].as_array().unwrap().is_empty(), "{r}");
    // With the levator's push the lid's, the relaxed lid's field is the levator's at
    // k = 0.3: the lid keeps rates ≥ 0, named, and the levator lifts it.
    let rig = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/hm08.rig.toml")).unwrap();
    let twin = dir.join("twin.rig.toml");
    assert_eq!(rig.matches("protrude = 0.15 ").count(), 1, "the levator's push");
    std::fs::write(&twin, rig.replacen("protrude = 0.15 ", "protrude = 0.05 ", 1)).unwrap();
    let r = solved(twin.to_str().unwrap());
    assert!(rate(&r, "orbicularis_oculi_upper_L").abs() < 1e-9, "{r}");
    assert!((rate(&r, "levator_palpebrae_superioris_L") - 0.3).abs() < 1e-3, "{r}");
    assert_eq!(r["dependent"], serde_json::json!(["orbicularis_oculi_upper_L at k < 0"]));
}

#[test]
fn solve_as_an_expression_writes_tables_that_bake() {
    let dir = scratch("as-expression");
    // Disgust at other rates within the tables' bounds, solved back into Table 3's disgust row.
    let obj = dir.join("pose.obj");
    let run = facebake(&[
        "eval",
        "--muscle",
        "orbicularis_oculi_lower=0.3",
        "--muscle",
        "levator_labii_superioris=0.05",
        "--jaw",
        "2",
        "-o",
        obj.to_str().unwrap(),
    ]);
    assert!(run.status.success());
    let facs_out = dir.join("disgust.facs.toml");
    let run = facebake(&[
        "solve",
        obj.to_str().unwrap(),
        "--muscles",
        "orbicularis_oculi_upper,orbicularis_oculi_lower,levator_labii_superioris_alaeque_nasi,levator_labii_superioris",
        "--as-expression",
        "disgust",
        "--facs-out",
        facs_out.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let facs = Facs::from_toml(&std::fs::read_to_string(&facs_out).unwrap(), "out").unwrap();
    let rates = &facs.expression("disgust").unwrap().rates;
    assert!((rates["orbicularis_oculi_lower"] - 0.3).abs() < 1e-3, "{rates:?}");
    assert!((rates["levator_labii_superioris"] - 0.05).abs() < 1e-3, "{rates:?}");
    assert!((rates["jaw"] - 2.0).abs() < 1e-2, "{rates:?}");
    assert!(!rates.contains_key("orbicularis_oculi_upper"), "{rates:?}");
    // The other expressions keep Table 3's rows.
    assert_eq!(facs.expression("anger").unwrap().rates, Facs::builtin().expression("anger").unwrap().rates);
    let run = facebake(&[
        "bake",
        "--facs",
        facs_out.to_str().unwrap(),
        "--sets",
        "expressions",
        "--clips",
        "none",
        "--out-dir",
        dir.join("bake").to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
}

#[test]
fn protocols_take_their_defaults_and_refuse_bad_fields() {
    use facebake::decide::protocol::Protocol;
    let dir = scratch("protocol");
    let facs = Facs::builtin();
    let paper = Protocol::paper(&facs, "rig");
    assert_eq!((paper.expressions.len(), paper.transitions.len(), paper.patterns.len()), (6, 12, 5));
    // Every Table 3 kind has a slider; the upper lid's reaches below 0 (surprise relaxes it).
    let upper = paper.muscles.iter().find(|m| m.kind == "orbicularis_oculi_upper").unwrap();
    assert!(upper.min < 0.0 && upper.max > 0.36);
    assert_eq!(paper.muscles.len(), 15);
    let toml = r#"format = "facebake-protocol-1"
name = "smiles"
expressions = [{ id = "happiness" }]
muscles = [{ kind = "zygomaticus_major", min = 0, max = 1 }]
transitions = [{ from = "neutral", to = "happiness" }]
"#;
    let path = dir.join("smiles.toml");
    std::fs::write(&path, toml).unwrap();
    let p = Protocol::read(&path, &facs, "rig").unwrap();
    assert_eq!(p.expressions[0].rates, facs.expression("happiness").unwrap().rates, "Table 3's row by default");
    assert_eq!(p.muscles[0].label, facs.muscle("zygomaticus_major").unwrap().name);
    assert!(p.jaw.is_none() && p.patterns.len() == 5);
    for (from, to, expect) in [
        ("min = 0, max = 1", "min = 1, max = 0", "expected min < max"),
        ("zygomaticus_major", "zygomatic", "unknown muscle kind `zygomatic`"),
        ("from = \"neutral\"", "from = \"fear\"", "must be `neutral`"),
    ] {
        std::fs::write(&path, toml.replacen(from, to, 1)).unwrap();
        let err = Protocol::read(&path, &facs, "rig").unwrap_err().to_string();
        assert!(err.starts_with(&path.display().to_string()) && err.contains(expect), "{expect}: {err}");
    }
}

#[test]
fn solve_reads_a_morph_target_of_a_baked_file() {
    let dir = scratch("glb");
    let run = facebake(&["bake", "--sets", "expressions", "--clips", "none", "--out-dir", dir.to_str().unwrap()]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let json = dir.join("anger.json");
    let glb = dir.join("facebake_head.glb");
    let kinds = "orbicularis_oculi_upper,depressor_labii_inferioris,risorius,orbicularis_oris";
    let run = facebake(&[
        "solve",
        glb.to_str().unwrap(),
        "--shape",
        "EXPR_anger",
        "--muscles",
        kinds,
        "--symmetric",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    // The file's float32 deltas hold Table 3's anger row to about 1e-5.
    for (kind, v) in &Facs::builtin().expression("anger").unwrap().rates {
        let got =
            if kind == "jaw" { report["jaw_deg"].as_f64().unwrap() } else { report["rates"][kind].as_f64().unwrap() };
        assert!((got - v).abs() < 1e-4, "{kind}: {got} vs {v}");
    }
}
