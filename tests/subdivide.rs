//! `--subdivide N` (src/input/subdivide.rs): Catmull–Clark vertex counts (V + E + F
//! of the input, edges counted here), a cube's positions after one level worked out
//! by hand from the Catmull–Clark rules, hm08 ids and groups carried, the mirror
//! table an involution on mirror-image positions, and the command line.

use std::collections::BTreeSet;
use std::process::Command;

use facebake::input::hm08::NOT_HM08;
use facebake::input::mesh::Mesh;
use facebake::input::subdivide::subdivide;
use glam::DVec3;

/// The undirected edges of `mesh`, counted from its faces.
fn edge_count(mesh: &Mesh) -> usize {
    let mut edges = BTreeSet::new();
    for f in 0..mesh.face_count() {
        let c = mesh.face(f);
        for i in 0..c.len() {
            let (a, b) = (c[i], c[(i + 1) % c.len()]);
            edges.insert((a.min(b), a.max(b)));
        }
    }
    edges.len()
}

#[test]
fn each_level_has_v_plus_e_plus_f_vertices_and_contiguous_groups() {
    let mut mesh = Mesh::builtin_head();
    for level in 1..=2 {
        let expected = mesh.positions.len() + edge_count(&mesh) + mesh.face_count();
        let corners = mesh.corner_vertex.len();
        mesh = subdivide(&mesh, 1).unwrap();
        assert_eq!(mesh.positions.len(), expected, "level {level}");
        assert_eq!(mesh.face_count(), corners, "level {level}: one quad per corner");
        for g in &mesh.groups {
            for f in g.faces.clone() {
                assert!(mesh.face(f as usize).iter().all(|v| g.vertices.contains(v)), "{} face {f}", g.name);
            }
        }
        assert_eq!(mesh.groups.last().unwrap().vertices.end as usize, mesh.positions.len());
        assert_eq!(mesh.corner_uv.len(), mesh.corner_vertex.len());
        assert!(mesh.weight_maps.values().all(|w| w.len() == mesh.positions.len()));
    }
    let twice = subdivide(&Mesh::builtin_head(), 2).unwrap();
    assert_eq!(twice.positions, mesh.positions);
}

#[test]
fn a_cube_moves_to_the_hand_computed_points() {
    let mut obj = String::new();
    for i in 0..8 {
        let c = |b: i32| if i >> b & 1 == 1 { 1 } else { -1 };
        obj += &format!("v {} {} {}\n", c(0), c(1), c(2));
    }
    // Faces listed counter-clockwise seen from outside; vertex i = (x bit 0, y bit 1, z bit 2).
    obj += "o skin\nf 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n";
    let cube = Mesh::from_obj_text(&obj, "cube.obj", 1.0).unwrap();
    let s = subdivide(&cube, 1).unwrap();
    assert_eq!(s.positions.len(), 8 + 12 + 6);
    // A corner: n = 3, Q = (1/3, 1/3, 1/3), R = (2/3, 2/3, 2/3), (Q + 2R)/3 = 5/9 each.
    for (i, p) in s.positions[..8].iter().enumerate() {
        assert!((p.abs() - DVec3::splat(5.0 / 9.0)).length() < 1e-12, "corner {i}: {p}");
        assert_eq!(p.signum(), cube.positions[i].signum(), "corner {i} keeps its index");
    }
    // Face points: the face centres, e.g. (1, 0, 0); edge points: ((1,1,1) + (1,1,−1)
    // + (1,0,0) + (0,1,0))/4 = (3/4, 3/4, 0) and its images.
    let mut face_points = 0;
    let mut edge_points = 0;
    for p in &s.positions[8..] {
        let mut a = p.abs().to_array();
        a.sort_by(f64::total_cmp);
        if a == [0.0, 0.0, 1.0] {
            face_points += 1;
        } else if a == [0.0, 0.75, 0.75] {
            edge_points += 1;
        }
    }
    assert_eq!((face_points, edge_points), (6, 12));
    // Orientation kept: every new quad's normal points away from the centre.
    for f in 0..s.face_count() {
        let c = s.face(f);
        let [a, b, d] = [c[0], c[1], c[3]].map(|v| s.positions[v as usize]);
        assert!((b - a).cross(d - a).dot(a) > 0.0, "face {f}");
    }
}

#[test]
fn uvs_are_carried_per_corner() {
    let quad = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\no a\nf 1/1 2/2 3/3 4/4\n";
    let s = subdivide(&Mesh::from_obj_text(quad, "quad.obj", 1.0).unwrap(), 1).unwrap();
    assert_eq!(s.uvs.len(), 4 + 1 + 4);
    for f in 0..4 {
        let c = s.face_start[f] as usize;
        let uv = |k: usize| s.uvs[s.corner_uv[c + k] as usize];
        assert_eq!(uv(0), [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]][f], "corner UV kept");
        assert_eq!(uv(2), [0.5, 0.5], "face UV is the centre");
        for k in [1, 3] {
            let d = [(uv(k)[0] - uv(0)[0]).abs(), (uv(k)[1] - uv(0)[1]).abs()];
            assert!(d == [0.5, 0.0] || d == [0.0, 0.5], "edge UV halfway: {:?}", uv(k));
        }
    }
}

#[test]
fn original_vertices_keep_their_hm08_ids() {
    let head = Mesh::builtin_head();
    let s = subdivide(&head, 1).unwrap();
    let old = head.hm08_index.as_ref().unwrap();
    let new = s.hm08_index.as_ref().unwrap();
    let kept: Vec<u32> = new.iter().copied().filter(|&h| h != NOT_HM08).collect();
    assert_eq!(&kept, old);
    assert_eq!(new.len() - kept.len(), edge_count(&head) + head.face_count());
    for (g, og) in s.groups.iter().zip(&head.groups) {
        assert_eq!(g.name, og.name);
        let first = g.vertices.start as usize;
        assert_eq!(new[first..first + og.vertices.len()], old[og.vertices.start as usize..og.vertices.end as usize]);
    }
    assert_eq!(s.joints, head.joints);
}

#[test]
fn the_subdivided_mirror_is_an_involution_on_mirror_images() {
    let s = subdivide(&Mesh::builtin_head(), 2).unwrap();
    let m = s.mirror.as_ref().expect("the head's topology is symmetric");
    for (i, p) in s.positions.iter().enumerate() {
        assert_eq!(m[m[i] as usize] as usize, i, "vertex {i}");
        let q = s.positions[m[i] as usize];
        assert!((q - DVec3::new(-p.x, p.y, p.z)).length() < 2e-3, "vertex {i}: {p} vs {q}");
    }
}

#[test]
fn a_subdivided_head_bakes_and_validates() {
    let dir = std::env::temp_dir().join(format!("facebake-subdivide-{}", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_facebake"))
        .args(["bake", "--subdivide", "1", "--out-dir"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("facebake_head.report.json")).unwrap()).unwrap();
    let text = report.to_string();
    assert!(!text.contains("\"passed\":false"), "{text:.2000}");
    assert!(text.contains("\"passed\":true"));
    let glb = gltf::Gltf::open(dir.join("facebake_head.glb")).unwrap();
    let positions: usize = glb
        .meshes()
        .flat_map(|m| m.primitives().collect::<Vec<_>>())
        .map(|p| p.get(&gltf::Semantic::Positions).unwrap().count())
        .sum();
    let head = Mesh::builtin_head();
    assert!(positions >= head.positions.len() + edge_count(&head) + head.face_count(), "{positions}");
    let validated = Command::new(env!("CARGO_BIN_EXE_facebake"))
        .arg("validate")
        .arg(dir.join("facebake_head.glb"))
        .args(["--subdivide", "1", "--json"])
        .arg(dir.join("validation.json"))
        .output()
        .unwrap();
    assert!(validated.status.success(), "{}", String::from_utf8_lossy(&validated.stdout));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn five_levels_are_refused() {
    let out = Command::new(env!("CARGO_BIN_EXE_facebake")).args(["list", "--subdivide", "5"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--subdivide"));
}
