//! Recognising MakeHuman hm08 by topology (src/input/hm08.rs): each layout, a
//! renumbered and shuffled copy, units, joints, missing parts, and refusals. The
//! test meshes are made here from the built-in head with known transforms, so the
//! expected positions and joints follow from the transforms alone.

use std::path::PathBuf;
use std::process::Command;

use facebake::input::hm08::{recognise, Layout, NOT_HM08};
use facebake::input::mesh::Mesh;
use glam::{DMat3, DVec3};

/// A deterministic permutation (LCG Fisher-Yates).
fn shuffle(n: usize, seed: u64) -> Vec<usize> {
    let mut p: Vec<usize> = (0..n).collect();
    let mut s = seed;
    for i in (1..n).rev() {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        p.swap(i, (s >> 33) as usize % (i + 1));
    }
    p
}

/// The built-in head as OBJ text: positions through `f`, vertices written in a
/// shuffled order, faces shuffled within each object, objects renamed, `skip`ped
/// groups left out.
fn head_obj(f: impl Fn(DVec3) -> DVec3, skip: &[&str]) -> String {
    let head = Mesh::builtin_head();
    let n = head.positions.len();
    let order = shuffle(n, 7); // file line i holds vertex order[i]
    let mut line_of = vec![0; n];
    for (line, &v) in order.iter().enumerate() {
        line_of[v] = line;
    }
    let mut out = String::new();
    for &v in &order {
        let p = f(head.positions[v]);
        out += &format!("v {:.7} {:.7} {:.7}\n", p.x, p.y, p.z);
    }
    for g in head.groups.iter().filter(|g| !skip.contains(&g.name.as_str())) {
        out += &format!("o Character_{}\n", g.name.to_uppercase());
        let faces: Vec<u32> = g.faces.clone().collect();
        for &i in &shuffle(faces.len(), 11) {
            let c = head.face(faces[i] as usize);
            out += "f";
            for &v in c {
                out += &format!(" {}", line_of[v as usize] + 1);
            }
            out += "\n";
        }
    }
    out
}

fn load(text: &str, name: &str) -> Mesh {
    Mesh::from_obj_text(text, name, 1.0).unwrap()
}

fn close(a: DVec3, b: DVec3, tol: f64) -> bool {
    (a - b).length() <= tol
}

#[test]
fn shuffled_head_in_centimetres_is_recognised_in_its_own_frame() {
    let head = Mesh::builtin_head();
    let shift = DVec3::new(3.0, -50.0, 7.0); // cm
    let text = head_obj(|p| p * 10.0 + shift, &[]); // dm -> cm, moved
    let (mesh, r) = recognise(&load(&text, "cm.obj"), None, false).unwrap();
    assert_eq!(r.layout, Layout::HeadOnly);
    assert_eq!(r.unit_m, 0.01, "{}", r.unit_from);
    assert!(r.missing.is_empty(), "{:?}", r.missing);
    assert_eq!(r.found.len(), 6);
    assert_eq!(mesh.positions.len(), head.positions.len());
    // Same layout as the built-in head, positions moved by the shift (now in dm).
    for (v, p) in head.positions.iter().enumerate() {
        assert!(close(mesh.positions[v], *p + shift / 10.0, 1e-6), "vertex {v}");
    }
    for (name, j) in &head.joints {
        assert!(close(mesh.joints[name], *j + shift / 10.0, 1e-6), "joint {name}");
    }
    assert_eq!(mesh.hm08_index, head.hm08_index);
    assert!(r.summary("cm.obj").contains("head-only"), "{}", r.summary("cm.obj"));
}

#[test]
fn unit_given_is_honoured() {
    let text = head_obj(|p| p * 0.1, &[]); // metres
    let (mesh, r) = recognise(&load(&text, "m.obj"), Some(1.0), false).unwrap();
    assert_eq!((r.unit_m, r.unit_from.as_str()), (1.0, "--unit"));
    let h = Mesh::builtin_head().head_height();
    assert!((mesh.head_height() - h).abs() < 1e-5, "{} dm vs {h}", mesh.head_height());
}

#[test]
fn joints_follow_an_affine_deformation_exactly_and_stay_in_the_eyeballs() {
    let head = Mesh::builtin_head();
    let a = DMat3::from_cols(DVec3::new(1.1, 0.05, 0.0), DVec3::new(0.1, 0.9, 0.0), DVec3::new(0.0, 0.02, 1.2));
    let t = DVec3::new(0.2, 0.1, -0.3);
    let (mesh, _) = recognise(&load(&head_obj(|p| a * p + t, &[]), "affine.obj"), Some(0.1), false).unwrap();
    // The least-squares affine map of affinely moved vertices is that map.
    for (name, j) in &head.joints {
        assert!(
            close(mesh.joints[name], a * *j + t, 1e-5),
            "joint {name}: {:?} vs {:?}",
            mesh.joints[name],
            a * *j + t
        );
    }
    // A non-linear deformation (a bend and a swelling): the eye joints stay inside
    // their eyeballs (within half the eyeball's radius of its centre).
    let bend =
        |p: DVec3| DVec3::new(p.x * (1.0 + 0.05 * p.y), p.y + 0.08 * p.x * p.x, p.z + 0.03 * (p.y - 7.0).powi(2));
    let (mesh, _) = recognise(&load(&head_obj(bend, &[]), "bent.obj"), Some(0.1), false).unwrap();
    for eye in ["eye_L", "eye_R"] {
        let g = mesh.group(eye).unwrap();
        let pts = &mesh.positions[g.vertices.start as usize..g.vertices.end as usize];
        let centre = pts.iter().sum::<DVec3>() / pts.len() as f64;
        let radius = pts.iter().map(|p| p.distance(centre)).fold(0.0, f64::max);
        let d = mesh.joints[eye].distance(centre);
        assert!(d < 0.5 * radius, "{eye}: joint {d:.4} dm from the eyeball centre, radius {radius:.4}");
    }
}

#[test]
fn missing_eyes_are_fitted_in_and_reported() {
    let head = Mesh::builtin_head();
    let text = head_obj(|p| p, &["eye_L", "eye_R", "tongue"]);
    let (mesh, r) = recognise(&load(&text, "noeyes.obj"), Some(0.1), false).unwrap();
    assert_eq!(r.missing, ["eye_L", "eye_R", "tongue"]);
    assert_eq!(r.found, ["skin", "teeth_upper", "teeth_lower"]);
    // Untransformed: the fitted-in eyes sit exactly where the built-in head has them.
    let eye = head.group("eye_L").unwrap().vertices.clone();
    for v in eye.start as usize..eye.end as usize {
        assert!(close(mesh.positions[v], head.positions[v], 1e-6), "vertex {v}");
    }
    assert!(r.summary("noeyes.obj").contains("missing eye_L, eye_R, tongue"));
}

#[test]
fn whole_mesh_keeps_every_vertex_with_the_head_first() {
    let mut text = head_obj(|p| p, &[]);
    // A separate "rest of the body": a 3 x 3 quad grid under the neck.
    let base = Mesh::builtin_head().positions.len() + 1;
    for j in 0..4 {
        for i in 0..4 {
            text += &format!("v {} {} 0\n", i as f64 * 0.5, 2.0 + j as f64 * 0.5);
        }
    }
    text += "o Legs\n";
    for j in 0..3 {
        for i in 0..3 {
            let v = base + j * 4 + i;
            text += &format!("f {} {} {} {}\n", v, v + 1, v + 5, v + 4);
        }
    }
    let (mesh, r) = recognise(&load(&text, "whole.obj"), Some(0.1), true).unwrap();
    let n = Mesh::builtin_head().positions.len();
    assert_eq!(mesh.positions.len(), n + 16);
    assert_eq!(r.vertices, n + 16);
    let body = mesh.group("body").unwrap();
    assert_eq!((body.vertices.len(), body.faces.len()), (16, 9));
    assert!(mesh.hm08_index.as_ref().unwrap()[n..].iter().all(|&h| h == NOT_HM08));
    assert!(mesh.weight_maps.values().all(|w| w.len() == n + 16));
}

#[test]
fn non_hm08_meshes_are_refused_naming_the_file() {
    // A quad grid: not a head.
    let mut grid = String::new();
    for j in 0..20 {
        for i in 0..20 {
            grid += &format!("v {i} {j} 0\n");
        }
    }
    for j in 0..19 {
        for i in 0..19 {
            let v = j * 20 + i + 1;
            grid += &format!("f {} {} {} {}\n", v, v + 1, v + 21, v + 20);
        }
    }
    let e = recognise(&load(&grid, "grid.obj"), None, false).unwrap_err();
    assert_eq!(e.exit_code(), 2);
    let msg = e.to_string();
    assert!(msg.starts_with("grid.obj: not recognised as a MakeHuman (hm08) character"), "{msg}");
    assert!(msg.contains("--rig"), "{msg}");
    // The head with one face of the cheek removed: edited topology.
    let text = head_obj(|p| p, &[]);
    let cut: Vec<&str> = text.lines().collect();
    let f = cut.iter().position(|l| l.starts_with("f ")).unwrap() + 1000;
    let edited: String = cut.iter().enumerate().filter(|(i, _)| *i != f).map(|(_, l)| format!("{l}\n")).collect();
    let e = recognise(&load(&edited, "edited.obj"), None, false).unwrap_err();
    assert!(e.to_string().contains("smaller than facebake's, or edited topology"), "{e}");
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_facebake"))
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("facebake-hm08-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn a_recognised_character_bakes_validates_and_round_trips_through_gltf() {
    let dir = temp("bake");
    let obj = dir.join("shuffled.obj");
    std::fs::write(&obj, head_obj(|p| p * 10.0, &[])).unwrap(); // centimetres
    let out =
        bin().args(["bake", "--clips", "none", "--sets", "expressions", "-o"]).arg(&dir).arg(&obj).output().unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{stderr}");
    assert!(stdout.contains("validation passed"), "{stdout}");
    assert!(stderr.contains("shuffled.obj: recognised hm08 head-only cut"), "{stderr}");
    // The baked glTF (triangles, split at UV seams, metres) is itself recognised.
    let glb = dir.join("shuffled.glb");
    let mesh = facebake::input::load_mesh(&glb, 1.0).unwrap();
    let (again, r) = recognise(&mesh, None, false).unwrap();
    assert_eq!((r.layout, r.unit_m), (Layout::HeadOnly, 1.0));
    // The built-in head as the built-in rig loads it: its teeth and tongue placed.
    let head = facebake::input::Inputs::default().load().unwrap().mesh;
    for (v, p) in head.positions.iter().enumerate() {
        assert!(close(again.positions[v], *p, 1e-5), "vertex {v}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn refusal_is_printed_once_and_exits_2() {
    let dir = temp("refuse");
    let obj = dir.join("cube.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\nf 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n").unwrap();
    for args in [vec!["bake", "--mesh"], vec!["render", "--mesh"]] {
        let out = bin().args(&args).arg(&obj).arg("-o").arg(&dir).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{stderr}");
        assert_eq!(stderr.matches("not recognised as a MakeHuman").count(), 1, "{stderr}");
        assert!(stderr.contains("cube.obj"), "{stderr}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
