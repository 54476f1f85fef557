//! `facebake fit`: the built-in head fitted to itself gives the built-in rig's
//! shapes; bad landmark files are refused with exit 2 and nothing written.

use std::collections::BTreeMap;
use std::process::Command;

use facebake::bake::targets::{self, JawSteps, TargetSet};
use facebake::fit::landmarks::{LandmarkFile, Point, SET};
use facebake::input::facs::Facs;
use facebake::input::mesh::{Mesh, BUILTIN_OBJ};
use facebake::input::rig::{self, RigFile};
use glam::DVec3;

/// The built-in head read as a plain OBJ (no hm08 table, joints or weight maps).
fn plain_head() -> Mesh {
    Mesh::from_obj_text(BUILTIN_OBJ, "head.obj", 0.1).unwrap()
}

/// Every landmark of the set as its vertex of the built-in head.
fn own_landmarks() -> LandmarkFile {
    let head = Mesh::builtin_head();
    let ids = head.hm08_index.unwrap();
    let points: BTreeMap<String, Point> = SET
        .iter()
        .map(|l| (l.name.to_string(), Point::Vertex(ids.iter().position(|&i| i == l.hm08).unwrap() as u32)))
        .collect();
    LandmarkFile { format: "facebake-landmarks-1".into(), points, parts: BTreeMap::new() }
}

/// A correspondence given beforehand needs one position per template skin vertex.
#[test]
fn a_known_correspondence_of_the_wrong_length_is_refused() {
    let known = vec![None; 3];
    let fit =
        facebake::fit::fit_with(&plain_head(), &own_landmarks(), "landmarks", &Facs::builtin(), Some(&known), None);
    let message = fit.err().expect("refused").message();
    assert!(message.contains("has 3 positions"), "{message}");
}

/// Fitting the built-in head to itself reproduces every shape of the built-in rig
/// (every target set, the jaw's steps) within 1e-6 of the head's height.
#[test]
fn the_built_in_head_fitted_to_itself_gives_the_built_in_shapes() {
    let facs = Facs::builtin();
    let mut mesh = plain_head();
    let fit = facebake::fit::fit(&mesh, &own_landmarks(), "landmarks", &facs).unwrap();
    let file = RigFile::from_toml(&fit.rig, "fitted").unwrap();
    assert!(!fit.rig.contains("hm08 = ") && file.vertex_ids == rig::VertexIds::Mesh && !file.mirror);
    file.name_groups(&mut mesh, "fitted").unwrap();
    let fitted = rig::resolve(&file, "fitted", &mesh, &facs).unwrap();
    let head = Mesh::builtin_head();
    let builtin = rig::resolve(&RigFile::builtin(), "built-in", &head, &facs).unwrap();
    let names = |m: &facebake::model::FaceModel| m.muscles.iter().map(|m| m.name.clone()).collect::<Vec<_>>();
    assert_eq!(names(&fitted), names(&builtin));
    let jaw = JawSteps { max_deg: 20.0, count: 4 };
    let planned = targets::plan(&builtin, &facs, &TargetSet::ALL, jaw).unwrap();
    let again = targets::plan(&fitted, &facs, &TargetSet::ALL, jaw).unwrap();
    assert_eq!(planned.len(), again.len());
    let bound = 1e-6 * head.head_height();
    let mut largest = 0.0f64;
    for ((name, _, pose), (_, _, pose2)) in planned.iter().zip(&again) {
        let (a, b) = (builtin.displacements(pose), fitted.displacements(pose2));
        let worst = a.iter().zip(&b).map(|(p, q)| p.distance(*q)).fold(0.0, f64::max);
        largest = largest.max(a.iter().map(|d| d.length()).fold(0.0, f64::max));
        assert!(worst <= bound, "{name}: {worst} from the built-in shape (bound {bound})");
    }
    assert!(largest > 0.05, "the shapes move: {largest}");
    assert!(fit.report.surface_rms_mm < 1e-6 && fit.report.landmark_rms_mm < 1e-6);
}

/// A rotated, scaled and moved copy of the built-in head, fitted from its
/// landmarks, moves as the built-in head moves, turned the same way: every shape
/// (the jaw's thrust and sideways turn and gaze included) is the built-in shape
/// rotated and scaled, within 1e-6 of the head's height.
#[test]
fn a_rotated_head_gives_the_rotated_shapes() {
    let facs = Facs::builtin();
    let turn = glam::DQuat::from_euler(glam::EulerRot::YXZ, 2.1, -0.7, 0.4);
    let (scale, shift) = (10.0, DVec3::new(3.0, -40.0, 12.0));
    let moved = |p: DVec3| turn * p * scale + shift;
    let text: String = BUILTIN_OBJ
        .lines()
        .map(|l| match l.strip_prefix("v ") {
            Some(xyz) => {
                let c: Vec<f64> = xyz.split_whitespace().map(|x| x.parse().unwrap()).collect();
                let q = moved(DVec3::new(c[0], c[1], c[2]));
                format!("v {:?} {:?} {:?}\n", q.x, q.y, q.z)
            }
            None => format!("{l}\n"),
        })
        .collect();
    let mut mesh = Mesh::from_obj_text(&text, "turned.obj", 0.01).unwrap();
    let fit = facebake::fit::fit(&mesh, &own_landmarks(), "landmarks", &facs).unwrap();
    let file = RigFile::from_toml(&fit.rig, "fitted").unwrap();
    file.name_groups(&mut mesh, "fitted").unwrap();
    let fitted = rig::resolve(&file, "fitted", &mesh, &facs).unwrap();
    let head = Mesh::builtin_head();
    let builtin = rig::resolve(&RigFile::builtin(), "built-in", &head, &facs).unwrap();
    let jaw = JawSteps { max_deg: 20.0, count: 4 };
    let planned = targets::plan(&builtin, &facs, &TargetSet::ALL, jaw).unwrap();
    let again = targets::plan(&fitted, &facs, &TargetSet::ALL, jaw).unwrap();
    assert_eq!(planned.len(), again.len());
    let bound = 1e-6 * head.head_height() * scale;
    for ((name, _, pose), (_, _, pose2)) in planned.iter().zip(&again) {
        let (a, b) = (builtin.displacements(pose), fitted.displacements(pose2));
        let worst = a.iter().zip(&b).map(|(p, q)| (turn * *p * scale).distance(*q)).fold(0.0, f64::max);
        assert!(worst <= bound, "{name}: {worst} from the built-in shape turned (bound {bound})");
    }
    assert!(
        planned.iter().any(|(n, _, _)| n == "AU29_jaw_thrust") && planned.iter().any(|(n, _, _)| n == "eyeLookUpLeft")
    );
}

/// The built-in head's own landmarks as (name, vertex id) lines of a landmark file.
fn own_landmark_vertices() -> Vec<(&'static str, String)> {
    let own = own_landmarks();
    SET.iter()
        .map(|l| match own.points[l.name] {
            Point::Vertex(v) => (l.name, v.to_string()),
            Point::Xyz(_) => unreachable!(),
        })
        .collect()
}

fn landmark_text(points: &[(&str, String)]) -> String {
    let mut s = String::from("format = \"facebake-landmarks-1\"\n[points]\n");
    for (n, p) in points {
        s += &format!("{n} = {p}\n");
    }
    s
}

/// Off the mesh, swapped sides, a mesh that is not a face: exit 2, one message
/// naming the file, no rig written.
#[test]
fn bad_landmarks_are_refused_and_nothing_is_written() {
    let dir = std::env::temp_dir().join(format!("facebake-fit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let head = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/head.obj");
    let own = own_landmarks();
    let index = |n: &str| match own.points[n] {
        Point::Vertex(v) => v,
        Point::Xyz(_) => unreachable!(),
    };
    let mesh = plain_head();
    let all: Vec<(&str, String)> = SET.iter().map(|l| (l.name, index(l.name).to_string())).collect();
    let swapped: Vec<(&str, String)> = SET
        .iter()
        .map(|l| {
            let twin = facebake::fit::landmarks::mirror_name(l.name).unwrap_or(l.name.to_string());
            (l.name, index(&twin).to_string())
        })
        .collect();
    let mut off = all.clone();
    let tip = mesh.positions[index("nose_tip") as usize] + DVec3::new(0.0, 0.0, 0.3);
    off[2].1 = format!("[{}, {}, {}]", tip.x, tip.y, tip.z);
    // A sphere the size of a head: a surface, but no face on it.
    let mut sphere = String::new();
    let (rings, segs) = (24, 48);
    for i in 0..=rings {
        for j in 0..segs {
            let (t, p) =
                (std::f64::consts::PI * i as f64 / rings as f64, 2.0 * std::f64::consts::PI * j as f64 / segs as f64);
            sphere += &format!("v {} {} {}\n", 1.5 * t.sin() * p.cos(), 7.0 + 1.5 * t.cos(), 1.5 * t.sin() * p.sin());
        }
    }
    sphere += "o skin\n";
    for i in 0..rings {
        for j in 0..segs {
            let a = i * segs + j + 1;
            let b = i * segs + (j + 1) % segs + 1;
            sphere += &format!("f {a} {} {} {b}\n", a + segs, b + segs);
        }
    }
    std::fs::write(dir.join("sphere.obj"), sphere).unwrap();
    let ball: Vec<(&str, String)> =
        all.iter().enumerate().map(|(i, (n, _))| (*n, ((i * 97) % 1200).to_string())).collect();
    type Case<'a> = (&'a str, &'a std::path::Path, &'a [(&'a str, String)], &'a str);
    let cases: [Case; 4] = [
        ("off", &head, &off, "off the mesh"),
        ("swapped", &head, &swapped, "left and right are swapped"),
        ("few", &dir.join("sphere.obj"), &ball[..5], "could not be placed"),
        ("ball", &dir.join("sphere.obj"), &ball, "do not make a face"),
    ];
    for (name, mesh_path, points, expect) in cases {
        let lm = dir.join(format!("{name}.toml"));
        std::fs::write(&lm, landmark_text(points)).unwrap();
        let out = dir.join(format!("{name}.rig.toml"));
        let run = Command::new(env!("CARGO_BIN_EXE_facebake"))
            .args(["fit", mesh_path.to_str().unwrap(), "--unit", "0.1", "--landmarks", lm.to_str().unwrap(), "-o"])
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(expect) && err.lines().count() == 1, "{name}: {err}");
        assert!(!out.exists() && !dir.join(format!("{name}.fit.json")).exists(), "{name}: wrote a file");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn mesh_node_is_for_gltf_heads_only() {
    // `fit --mesh-node` chooses a glTF node; on an OBJ it is refused before any work,
    // naming the file, and nothing is written.
    let dir = std::env::temp_dir().join(format!("facebake-fit-node-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let head = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/head.obj");
    let lm = dir.join("all.toml");
    let points = own_landmark_vertices();
    std::fs::write(&lm, landmark_text(&points)).unwrap();
    let out = dir.join("head.rig.toml");
    let run = Command::new(env!("CARGO_BIN_EXE_facebake"))
        .args(["fit", head.to_str().unwrap(), "--mesh-node", "Head", "--landmarks", lm.to_str().unwrap(), "-o"])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{err}");
    assert!(err.contains("head.obj") && err.contains("--mesh-node"), "{err}");
    assert!(!out.exists(), "wrote a rig");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The built-in head reshaped along the shape prior's own directions: fitted with
/// the prior, the registration finds each skin vertex where it went (the shape is
/// one the prior knows); without it, farther off. The command runs either way.
#[test]
fn the_shape_prior_finds_a_reshaped_head() {
    let facs = Facs::builtin();
    let prior = facebake::fit::prior::ShapePrior::builtin().unwrap();
    let c: Vec<f64> = (0..prior.components()).map(|k| if k < 4 { [2.0, -1.5, 1.5, -1.0][k] } else { 0.0 }).collect();
    let mut mesh = plain_head();
    let skin = mesh.group("skin").unwrap().vertices.clone();
    for i in skin.clone() {
        mesh.positions[i as usize] += prior.displacement(i as usize, &c);
    }
    let truth = mesh.positions[..skin.end as usize].to_vec();
    let height = mesh.head_height();
    let off = |registered: &[DVec3]| {
        registered.iter().zip(&truth).map(|(p, q)| p.distance(*q)).sum::<f64>() / truth.len() as f64 / height
    };
    let with = facebake::fit::fit_with(&mesh, &own_landmarks(), "landmarks", &facs, None, Some(&prior)).unwrap();
    let without = facebake::fit::fit_with(&mesh, &own_landmarks(), "landmarks", &facs, None, None).unwrap();
    let (a, b) = (off(&with.registered), off(&without.registered));
    assert!(a < 1e-3 && a < 0.5 * b, "mean correspondence error with the prior {a}, without {b} (head heights)");

    let dir = std::env::temp_dir().join(format!("facebake-fit-prior-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut text = String::new();
    let mut v = 0;
    for line in BUILTIN_OBJ.lines() {
        if line.starts_with("v ") {
            let p = mesh.positions[v];
            text += &format!("v {} {} {}\n", p.x, p.y, p.z);
            v += 1;
        } else {
            text += line;
            text.push('\n');
        }
    }
    let head = dir.join("reshaped.obj");
    std::fs::write(&head, text).unwrap();
    let points = own_landmark_vertices();
    let lm = dir.join("all.toml");
    std::fs::write(&lm, landmark_text(&points)).unwrap();
    for (choice, code) in [("human", 0), ("none", 0), ("sculpted", 2)] {
        let out = dir.join(format!("{choice}.rig.toml"));
        let run = Command::new(env!("CARGO_BIN_EXE_facebake"))
            .args(["fit", head.to_str().unwrap(), "--unit", "0.1", "--landmarks", lm.to_str().unwrap()])
            .args(["--shape-prior", choice, "-o"])
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(code), "{choice}: {err}");
        assert_eq!(out.exists(), code == 0, "{choice}: {err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
