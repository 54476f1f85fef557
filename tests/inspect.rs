//! `facebake inspect`: analytic cases for every surface figure, the sculpt
//! comparison against itself and scaled, gates that pass and fail as set, and the
//! command's exit codes.

use std::process::Command;

use facebake::bake::targets::TargetSet;
use facebake::bake::Settings;
use facebake::input::facs::Facs;
use facebake::input::mesh::Mesh;
use facebake::input::Inputs;
use facebake::inspect::sculpt::{self, PairsFile};
use facebake::inspect::surface::Surface;
use facebake::inspect::{self, Gate, Geometry, InspectOptions};
use facebake::model::pose::{PoseBuilder, Sides};
use facebake::model::Frame;
use glam::{DQuat, DVec3};

/// A grid of `nx` × `ny` unit quads in the plane z = 0, facing +z.
fn quads(nx: usize, ny: usize) -> Mesh {
    let mut obj = String::new();
    for j in 0..=ny {
        for i in 0..=nx {
            obj += &format!("v {i} {j} 0\n");
        }
    }
    obj += "o skin\n";
    let v = |i: usize, j: usize| j * (nx + 1) + i + 1;
    for j in 0..ny {
        for i in 0..nx {
            obj += &format!("f {} {} {} {}\n", v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1));
        }
    }
    Mesh::from_obj_text(&obj, "grid.obj", 1.0).unwrap()
}

/// A 3×3-vertex grid in the plane z = 0 (unit spacing), four quads facing +z.
fn grid() -> Mesh {
    quads(2, 2)
}

#[test]
fn a_vertex_pushed_through_a_flat_grid_inverts_two_triangles() {
    let mesh = grid();
    let surface = Surface::of_skin(&mesh);
    assert_eq!(surface.triangles.len(), 8);
    assert!(surface.inner.iter().all(|i| !i), "a flat sheet is seen from both sides");
    // 16 edges, 8 on the border: 4 grid edges at the centre + 4 quad diagonals.
    assert_eq!(surface.edges.len(), 8);
    let mut moved = mesh.positions.clone();
    // The centre (1, 1) pushed across the lines x = 2 and y = x − 1: of the six
    // triangles around it, [v11 v21 v22] and [v10 v21 v11] turn over (hand-derived).
    let centre = mesh.positions.iter().position(|p| *p == DVec3::new(1.0, 1.0, 0.0)).unwrap();
    moved[centre] = DVec3::new(2.5, 1.0, 0.0);
    let skin: Vec<u32> = (0..9).collect();
    let f = surface.figures(&mesh.positions, &moved, &skin);
    assert_eq!((f.inverted_visible, f.inverted_inner), (2, 0));
    // Flipped next to unflipped folds by 180°: edges v10–v21, v10–v11, v11–v22.
    // Between the two flipped triangles (v11–v21) and elsewhere: 0°.
    let creases = surface.creases(&moved);
    assert_eq!(creases.iter().filter(|c| (**c - 180.0).abs() < 1e-9).count(), 3, "{creases:?}");
    assert_eq!(creases.iter().filter(|c| c.abs() < 1e-9).count(), 5, "{creases:?}");
    assert!((f.crease_max_deg - 180.0).abs() < 1e-9);
    // 8 edges: the nearest-rank 99.9th percentile is the largest.
    assert!((f.crease_p999_deg - 180.0).abs() < 1e-9);
    assert!((f.max_displacement - 1.5).abs() < 1e-12 && f.max_vertex as usize == centre);
}

#[test]
fn lifting_a_quad_corner_creases_its_diagonal_by_the_normals_angle() {
    let mesh = Mesh::from_obj_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\no skin\nf 1 2 3 4\n", "quad.obj", 1.0).unwrap();
    let surface = Surface::of_skin(&mesh);
    let h = 0.3;
    let mut moved = mesh.positions.clone();
    moved[3].z = h;
    // Fan [0 1 2], [0 2 3]: normals +z and (h, −h, 1)/√(1 + 2h²).
    let expected = (1.0 / (1.0 + 2.0 * h * h).sqrt()).acos().to_degrees();
    let f = surface.figures(&mesh.positions, &moved, &[0, 1, 2, 3]);
    assert!((f.crease_max_deg - expected).abs() < 1e-9, "{} vs {expected}", f.crease_max_deg);
    assert_eq!(f.inverted_visible + f.inverted_inner, 0);
}

#[test]
fn a_rigid_motion_of_the_head_has_no_creases_and_no_inversions() {
    let mesh = Mesh::builtin_head();
    let geo = Geometry::of(&mesh);
    let q = DQuat::from_axis_angle(DVec3::new(1.0, 2.0, -0.5).normalize(), 0.6);
    let t = DVec3::new(0.3, -1.0, 2.0);
    let d: Vec<DVec3> = mesh.positions.iter().map(|p| q * *p + t - *p).collect();
    let f = geo.measure(&mesh.positions, &d);
    assert_eq!((f.surface.inverted_visible, f.surface.inverted_inner), (0, 0));
    assert!(f.surface.crease_max_deg < 1e-6, "{}", f.surface.crease_max_deg);
    // Pure translation: every vertex moves |t|.
    let shift = vec![t; mesh.positions.len()];
    let f = geo.measure(&mesh.positions, &shift);
    assert!(f.surface.crease_max_deg < 1e-9);
    assert!((f.max_displacement_mm - t.length() * mesh.unit_m * 1000.0).abs() < 1e-6);
}

#[test]
fn the_rest_pose_shows_open_eyes_and_no_figures() {
    let mesh = Mesh::builtin_head();
    let geo = Geometry::of(&mesh);
    assert_eq!(geo.eyes.len(), 2);
    let f = geo.measure(&mesh.positions, &vec![DVec3::ZERO; mesh.positions.len()]);
    assert_eq!(f.surface.inverted_visible + f.surface.inverted_inner, 0);
    assert_eq!(f.surface.crease_max_deg, 0.0);
    for (side, e) in &f.eyes {
        assert!(e.gap_max_mm.unwrap() > 3.0, "eye {side} open at rest: {e:?}");
        assert_eq!((e.inside, e.corner_motion_mm), (0, Some(0.0)));
    }
    let m = f.mouth.expect("the built-in head's mouth is found");
    assert_eq!((m.lip_crossings, m.teeth_in_front), (0, 0));
    // The eyes mirror each other: same opening on both sides.
    let (l, r) = (f.eyes["L"].gap_max_mm.unwrap(), f.eyes["R"].gap_max_mm.unwrap());
    assert!((l - r).abs() < 0.5, "{l} vs {r}");
}

#[test]
fn a_sculpted_unit_compared_with_itself_and_scaled() {
    let mesh = Mesh::builtin_head();
    let units = sculpt::units_on(&mesh, &PairsFile::builtin()).expect("the built-in head takes the units");
    assert_eq!(units.len(), 34);
    for u in &units {
        let s = sculpt::compare(&u.displacement, &u.displacement);
        assert!((s.cosine - 1.0).abs() < 1e-12 && (s.ratio - 1.0).abs() < 1e-12, "{}: {s:?}", u.name);
        assert!((s.overlap - 1.0).abs() < 1e-12 && (s.direction - 1.0).abs() < 1e-12);
        let scaled: Vec<DVec3> = u.displacement.iter().map(|d| *d * 0.6).collect();
        let s = sculpt::compare(&scaled, &u.displacement);
        assert!((s.ratio - 0.6).abs() < 1e-12 && (s.cosine - 1.0).abs() < 1e-12, "{}: {s:?}", u.name);
        let reversed: Vec<DVec3> = u.displacement.iter().map(|d| -*d).collect();
        assert!((sculpt::compare(&reversed, &u.displacement).cosine + 1.0).abs() < 1e-12);
    }
    // Another mesh (the grid) does not take them.
    assert!(sculpt::units_on(&grid(), &PairsFile::builtin()).is_none());
}

#[test]
fn a_smooth_tube_passes_the_neck_gate_and_a_zigzag_fails_it() {
    let n = 16;
    let tube = |zigzag: f64, tilt: f64| {
        let mut obj = String::new();
        for ring in 0..2 {
            for i in 0..n {
                let a = std::f64::consts::TAU * i as f64 / n as f64;
                let y = ring as f64 + if ring == 0 && i % 2 == 1 { zigzag } else { 0.0 } + tilt * a.cos();
                obj += &format!("v {} {y} {}\n", a.cos(), a.sin());
            }
        }
        obj += "o skin\n";
        for i in 0..n {
            let j = (i + 1) % n;
            obj += &format!("f {} {} {} {}\n", i + 1, n + i + 1, n + j + 1, j + 1);
        }
        Mesh::from_obj_text(&obj, "tube.obj", 1.0).unwrap()
    };
    let smooth = tube(0.0, 0.0);
    let neck = Geometry::of(&smooth).neck(&smooth.positions);
    assert_eq!((neck.loops, neck.vertices), (2, 2 * n));
    // A regular n-gon turns 360°/n at every vertex (OBJ coordinates are read as f32).
    assert!((neck.max_turn_deg - 360.0 / n as f64).abs() < 1e-4, "{neck:?}");
    assert!(neck.max_step_mm < 1e-4);
    // A level ring tilted into the plane y = 0.3·x: no step out of its plane, though
    // its heights have second differences of 0.3·cos a·(1 − cos(360°/n)).
    let tilted = tube(0.0, 0.3);
    let neck = Geometry::of(&tilted).neck(&tilted.positions);
    assert!(neck.max_step_mm < 1e-3, "{neck:?}");
    let zig = tube(0.002, 0.0);
    let neck = Geometry::of(&zig).neck(&zig.positions);
    // |y_i − (y_{i−1} + y_{i+1})/2| = 2 mm at every vertex of the bottom ring.
    assert!((neck.max_step_mm - 2.0).abs() < 1e-4, "{neck:?}");
    assert!(neck.max_step_mm > inspect::limits::NECK_STEP_MM);
}

fn options(pairs: PairsFile, gates: Vec<Gate>) -> InspectOptions {
    InspectOptions {
        settings: Settings { sets: vec![TargetSet::Facs], clips: vec![], timelines: vec![], ..Settings::default() },
        pairs,
        gates,
    }
}

fn only_pair(au: u32, unit: &str) -> PairsFile {
    let text = format!(
        "format = \"facebake-sculpt-pairs-1\"\n[regions]\nmouth = [\"mouth-\"]\nbrows = [\"eyebrows-\"]\n[[pair]]\naus = [{au}]\nunit = \"{unit}\"\nregion = \"mouth\"\n"
    );
    PairsFile::from_toml(&text, "pairs.toml").unwrap()
}

/// Cosine and ratio of AU `au` on both sides against `unit`, computed here from the
/// model and the JSON directly.
fn direct_similarity(au: u32, unit: &str) -> (f64, f64) {
    let l = Inputs::default().load().unwrap();
    let pose = PoseBuilder::new(&l.model, &l.facs).action_unit(au, Sides::Both, 1.0).unwrap().build();
    let ours = l.model.displacements(&pose);
    let raw: std::collections::BTreeMap<String, Vec<(usize, f64, f64, f64)>> =
        serde_json::from_str(include_str!("../assets/makehuman_units.json")).unwrap();
    let mut theirs = vec![DVec3::ZERO; ours.len()];
    for &(i, x, y, z) in &raw[unit] {
        theirs[i] = DVec3::new(x, y, z); // decimetres, like the built-in head
    }
    let dot: f64 = ours.iter().zip(&theirs).map(|(a, b)| a.dot(*b)).sum();
    let (na, nb) = (
        ours.iter().map(|a| a.length_squared()).sum::<f64>().sqrt(),
        theirs.iter().map(|b| b.length_squared()).sum::<f64>().sqrt(),
    );
    (dot / (na * nb), na / nb)
}

#[test]
fn the_sculpt_gate_passes_and_fails_as_the_figures_say() {
    let l = Inputs::default().load().unwrap();
    for (au, unit) in [(12, "mouth-corner-puller"), (12, "mouth-compression"), (23, "mouth-compression")] {
        let report = inspect::inspect(&l, &options(only_pair(au, unit), vec![Gate::Sculpt])).unwrap();
        let (cos, ratio) = direct_similarity(au, unit);
        assert_eq!(report.pairs.len(), 1);
        assert!((report.pairs[0].similarity.cosine - cos).abs() < 1e-9);
        assert!((report.pairs[0].similarity.ratio - ratio).abs() < 1e-9);
        let pass = cos >= 0.7 && (0.67..=1.5).contains(&ratio);
        assert_eq!(report.gates[0].status, if pass { "pass" } else { "fail" }, "AU{au} ~ {unit}: {cos} {ratio}");
        assert_eq!(report.failed().is_empty(), pass);
    }
}

/// A sculpt of a built-in pack (`{name: [[vertex, dx, dy, dz], …]}`), the sum of
/// the `+`-joined names, dense on the built-in head's vertices.
fn sculpt_field(json: &str, names: &str) -> Vec<DVec3> {
    let raw: std::collections::BTreeMap<String, Vec<(usize, f64, f64, f64)>> = serde_json::from_str(json).unwrap();
    let mut d = vec![DVec3::ZERO; Mesh::builtin_head().positions.len()];
    for name in names.split('+') {
        for &(i, x, y, z) in &raw[name] {
            d[i] += DVec3::new(x, y, z);
        }
    }
    d
}

#[test]
fn a_pair_reports_how_far_two_sculptors_agree() {
    // `sculptors`: the unit's cosine with the Face Units pack's sculpt of the same
    // action, computed here from the two JSON files; a sided pair takes the
    // sculpt of its side, a bilateral one the sum; a pair without `face_unit`
    // reports none.
    let l = Inputs::default().load().unwrap();
    let pairs = PairsFile::from_toml(
        "format = \"facebake-sculpt-pairs-1\"\n[regions]\nmouth = [\"mouth-\"]\nbrows = [\"eyebrows-\"]\neyes = [\"eye-\"]\n\
         [[pair]]\naus = [4]\nunit = \"eyebrows-{side}-down\"\nregion = \"brows\"\nface_unit = \"browDown{Side}\"\n\
         [[pair]]\naus = [6]\nunit = \"eye-{side}-slit\"\nregion = \"eyes\"\nface_unit = \"cheekSquint{Side}\"\n\
         [[pair]]\naus = [12]\nunit = \"mouth-corner-puller\"\nregion = \"mouth\"\nface_unit = \"mouthSmileLeft+mouthSmileRight\"\n\
         [[pair]]\naus = [23]\nunit = \"mouth-compression\"\nregion = \"mouth\"\n",
        "pairs.toml",
    )
    .unwrap();
    let report = inspect::inspect(&l, &options(pairs, vec![Gate::Sculpt])).unwrap();
    let units = include_str!("../assets/makehuman_units.json");
    let face_units = include_str!("../assets/makehuman_faceunits.json");
    let cosine = |a: &[DVec3], b: &[DVec3]| {
        let dot: f64 = a.iter().zip(b).map(|(a, b)| a.dot(*b)).sum();
        dot / (a.iter().map(|a| a.length_squared()).sum::<f64>() * b.iter().map(|b| b.length_squared()).sum::<f64>())
            .sqrt()
    };
    for (shape, unit, sculpt) in [
        ("AU04_brow_lowerer_L", "eyebrows-left-down", "browDownLeft"),
        ("AU04_brow_lowerer_R", "eyebrows-right-down", "browDownRight"),
        ("AU06_cheek_raiser_L", "eye-left-slit", "cheekSquintLeft"),
        ("AU12_lip_corner_puller_LR", "mouth-corner-puller", "mouthSmileLeft+mouthSmileRight"),
    ] {
        let p = report.pairs.iter().find(|p| p.shape == shape).unwrap();
        let (name, agree) = p.sculptors.clone().unwrap();
        let expected = cosine(&sculpt_field(units, unit), &sculpt_field(face_units, sculpt));
        assert_eq!(name, sculpt);
        assert!((agree - expected).abs() < 1e-9, "{shape}: {agree} against {expected}");
    }
    let tightener = report.pairs.iter().find(|p| p.unit == "mouth-compression").unwrap();
    assert!(tightener.sculptors.is_none());
    // The failure line of a pair that has one names it (AU6, which raises the cheek,
    // against MakeHuman's eye-slit, which closes the lids: MODEL.md §2b).
    let line = report.gates[0].failures.iter().find(|f| f.contains("AU06_cheek_raiser_L")).unwrap();
    assert!(line.contains("cheekSquintLeft"), "{line}");
}

#[test]
fn a_pair_can_be_another_action_take_its_own_cosine_or_name_a_face_unit() {
    let l = Inputs::default().load().unwrap();
    let gate = |pairs: &str| {
        let text = format!(
            "format = \"facebake-sculpt-pairs-1\"\n[regions]\nmouth = [\"mouth-\"]\neyes = [\"eye-\", \"cheekSquint\"]\n{pairs}"
        );
        inspect::inspect(&l, &options(PairsFile::from_toml(&text, "pairs.toml").unwrap(), vec![Gate::Sculpt])).unwrap()
    };
    // Another action: reported, not gated (AU23 against the pressed smile, below 0.7).
    let (cos, _) = direct_similarity(23, "mouth-compression");
    assert!(cos < 0.7);
    let r = gate("[[pair]]\naus = [23]\nunit = \"mouth-compression\"\nregion = \"mouth\"\nanother_action = true\n");
    assert_eq!(r.pairs.len(), 1);
    assert!(r.pairs[0].another_action && (r.pairs[0].similarity.cosine - cos).abs() < 1e-9);
    assert_eq!((r.gates[0].status.as_str(), r.gates[0].checked), ("n/a", 0));
    // The pair's own cosine: just above the figure fails, just below passes.
    let (cos, ratio) = direct_similarity(12, "mouth-corner-puller");
    assert!((0.67..=1.5).contains(&ratio));
    for (limit, status) in [(cos + 0.01, "fail"), (cos - 0.01, "pass")] {
        let r = gate(&format!(
            "[[pair]]\naus = [12]\nunit = \"mouth-corner-puller\"\nregion = \"mouth\"\ncosine = {limit}\n"
        ));
        assert_eq!((r.gates[0].status.as_str(), r.pairs[0].min_cosine), (status, limit));
    }
    assert!(PairsFile::from_toml(
        "format = \"facebake-sculpt-pairs-1\"\n[regions]\nmouth = []\n[[pair]]\naus = [12]\nunit = \"x\"\nregion = \"mouth\"\ncosine = 2\n",
        "pairs.toml"
    )
    .unwrap_err()
    .to_string()
    .contains("cosine 2"));
    // A Face Units sculpt as the unit, `{Side}` per side: the cosine computed here.
    let r = gate("[[pair]]\naus = [6]\nunit = \"cheekSquint{Side}\"\nregion = \"eyes\"\n");
    let ours =
        l.model.displacements(&PoseBuilder::new(&l.model, &l.facs).action_unit(6, Sides::Left, 1.0).unwrap().build());
    let theirs = sculpt_field(include_str!("../assets/makehuman_faceunits.json"), "cheekSquintLeft");
    let dot: f64 = ours.iter().zip(&theirs).map(|(a, b)| a.dot(*b)).sum();
    let norms = (ours.iter().map(|a| a.length_squared()).sum::<f64>()
        * theirs.iter().map(|b| b.length_squared()).sum::<f64>())
    .sqrt();
    let p = r.pairs.iter().find(|p| p.unit == "cheekSquintLeft").unwrap();
    assert_eq!(p.shape, "AU06_cheek_raiser_L");
    assert!((p.similarity.cosine - dot / norms).abs() < 1e-9, "{} against {}", p.similarity.cosine, dot / norms);
    assert!(r.pairs.iter().any(|p| p.unit == "cheekSquintRight"));
}

#[test]
fn gates_none_checks_nothing_and_blink_is_na_without_a_blink_au() {
    let l = Inputs::default().load().unwrap();
    let report = inspect::inspect(&l, &options(PairsFile::builtin(), vec![])).unwrap();
    assert!(report.gates.is_empty() && report.failed().is_empty());
    // The 34 sculpted units, and one left + right sum per unit with a `-left` and a
    // `-right` twin (9: eyes 3, brows 4, nose 2).
    let units: serde_json::Map<String, serde_json::Value> =
        serde_json::from_str(include_str!("../assets/makehuman_units.json")).unwrap();
    let twins =
        units.keys().filter(|n| n.contains("-left") && units.contains_key(&n.replacen("-left", "-right", 1))).count();
    assert_eq!((units.len(), twins), (34, 9));
    assert!(!report.shapes.is_empty() && report.references.len() == 34 + 9);
    let closure = report.references.iter().find(|u| u.name == "eye-closure (left + right)").unwrap();
    assert_eq!(closure.kind, inspect::BOTH_SIDES);
    assert!(closure.figures.bilateral);
    let left = report.references.iter().find(|u| u.name == "eye-left-closure").unwrap();
    assert!(!left.figures.bilateral, "one eye's closure moves one side");
    // The same largest crease and displacement as one eye (the sides are mirrored),
    // twice the folded edges: a higher 99.9th percentile.
    assert_eq!(closure.figures.surface.crease_max_deg, left.figures.surface.crease_max_deg);
    assert!(closure.figures.surface.crease_p999_deg > left.figures.surface.crease_p999_deg);
    // Every emotion and basic expression is measured whatever the sets.
    let facs = Facs::builtin();
    for e in &facs.emotions {
        assert!(report.shapes.iter().any(|s| s.name == format!("EMO_{}", e.id)), "{}", e.id);
    }
    for e in &facs.expressions {
        assert!(report.shapes.iter().any(|s| s.name == format!("EXPR_{}", e.id)), "{}", e.id);
    }
    let report = inspect::inspect(&l, &options(PairsFile::builtin(), vec![Gate::Blink])).unwrap();
    let has_blink = [43, 45].iter().any(|au| l.facs.action_unit(*au).is_ok());
    assert_eq!(report.gates[0].status == "n/a", !has_blink, "{:?}", report.gates[0]);
}

fn run(args: &[&str]) -> (Option<i32>, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_facebake")).args(args).output().unwrap();
    (out.status.code(), String::from_utf8_lossy(&out.stdout).into(), String::from_utf8_lossy(&out.stderr).into())
}

#[test]
fn the_command_exits_0_1_2() {
    let dir = std::env::temp_dir().join(format!("facebake-inspect-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let json = dir.join("report.json");
    let quick = ["inspect", "--clips", "none", "--sets", "facs"];
    let (code, out, err) = run(&[&quick[..], &["--gates", "none", "--json", json.to_str().unwrap()]].concat());
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("Against the sculpted units") && out.contains("AU12"), "{out}");
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert!(report["shapes"].as_array().unwrap().len() > 40);
    // 34 units and 9 left + right sums (counted in the test above).
    assert_eq!(report["references"].as_array().unwrap().len(), 34 + 9);

    // A pair that cannot match (lip corners against the brows) fails the sculpt gate.
    let pairs = dir.join("pairs.toml");
    std::fs::write(
        &pairs,
        "format = \"facebake-sculpt-pairs-1\"\n[regions]\nbrows = [\"eyebrows-\"]\n[[pair]]\naus = [12]\nunit = \"eyebrows-{side}-down\"\nregion = \"brows\"\n",
    )
    .unwrap();
    let (code, _, err) = run(&[&quick[..], &["--gates", "sculpt", "--pairs", pairs.to_str().unwrap()]].concat());
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("sculpt"), "{err}");

    // A --json path under a regular file cannot be written: exit 2.
    let file = dir.join("plain");
    std::fs::write(&file, "x").unwrap();
    let bad = file.join("report.json");
    let (code, _, err) = run(&[&quick[..], &["--gates", "none", "--json", bad.to_str().unwrap()]].concat());
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("plain") && !err.contains("panicked"), "{err}");
    let (code, _, err) = run(&[&quick[..], &["--gates", "wobble"]].concat());
    assert_eq!(code, Some(2), "{err}");
    let (code, _, err) = run(&[&quick[..], &["--gates", "none,sculpt"]].concat());
    assert_eq!(code, Some(2), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn on_a_mesh_without_eyes_teeth_or_hm08_order_those_figures_are_na() {
    // The built-in head's skin alone, as a plain OBJ, with a jaw-only rig.
    let mut obj = String::new();
    let mut keep = true;
    for line in facebake::input::mesh::BUILTIN_OBJ.lines() {
        if let Some(name) = line.strip_prefix("o ") {
            keep = name == "skin";
        }
        if keep || !line.starts_with("f ") {
            obj += line;
            obj += "\n";
        }
    }
    let dir = std::env::temp_dir().join(format!("facebake-inspect-plain-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mesh = dir.join("skin.obj");
    std::fs::write(&mesh, obj).unwrap();
    let rig = "format = \"facebake-rig-1\"\nname = \"plain\"\nvertex_ids = \"mesh\"\n[jaw]\npivot = { xyz = [0.0, 6.885, 0.641] }\nl = 0.5\nL = 0.85\nheight_band = [6.50, 6.61]\n";
    let inputs = Inputs { mesh: Some(mesh), unit: Some(0.1), ..Inputs::default() };
    let l = inputs.load_with_rig_text(Some(("plain.toml".into(), rig.into()))).unwrap();
    let report = inspect::inspect(&l, &options(PairsFile::builtin(), Gate::ALL.to_vec())).unwrap();
    assert!(report.anatomy.eyes.is_empty() && !report.anatomy.mouth && !report.anatomy.sculpt);
    assert!(report.pairs.is_empty() && report.references.is_empty());
    for g in &report.gates {
        let na = matches!(
            g.gate,
            Gate::Inner | Gate::Crease | Gate::Sculpt | Gate::Blink | Gate::Corners | Gate::FaceUnits | Gate::Mouth
        );
        assert_eq!(g.status == "n/a", na, "{g:?}");
    }
    let jaw = report.shapes.iter().find(|s| s.name == "AU26_jaw_drop").unwrap();
    assert!(jaw.figures.eyes.is_empty() && jaw.figures.mouth.is_none() && jaw.figures.max_vertex_hm08.is_none());
    assert!(jaw.figures.max_displacement_mm > 1.0);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_surface_enclosed_by_the_skin_is_hidden_and_the_outside_is_seen() {
    // Two cubes in the skin group: the inner one (a cavity) cannot be seen from outside.
    let mut obj = String::new();
    for s in [1.0, 0.3] {
        for k in 0..8 {
            let c = |bit: usize| if k & bit != 0 { s } else { -s };
            obj += &format!("v {} {} {}\n", c(1), c(2), c(4));
        }
    }
    obj += "o skin\n";
    // Faces of a cube on vertices 1..8 (x = bit 1, y = bit 2, z = bit 4), outward.
    let faces = [[1, 3, 4, 2], [5, 6, 8, 7], [1, 2, 6, 5], [3, 7, 8, 4], [1, 5, 7, 3], [2, 4, 8, 6]];
    for base in [0, 8] {
        for f in faces {
            obj += &format!("f {} {} {} {}\n", f[0] + base, f[1] + base, f[2] + base, f[3] + base);
        }
    }
    let mesh = Mesh::from_obj_text(&obj, "cubes.obj", 1.0).unwrap();
    let surface = Surface::of_skin(&mesh);
    assert_eq!(surface.triangles.len(), 24);
    for (t, inner) in surface.triangles.iter().zip(&surface.inner) {
        let outer = t.iter().all(|&v| mesh.positions[v as usize].abs().max_element() > 0.5);
        assert_eq!(*inner, !outer, "triangle {t:?}");
    }
}

#[test]
fn skin_seen_only_from_behind_through_an_opening_is_hidden() {
    // A cube open at the bottom (y = −1), and inside it a floor facing up (+y) at
    // y = −0.5: from below, through the opening, the floor shows only its back (as
    // the mouth's floor does through the open neck), so it is not visible skin; the
    // box's walls and top are seen from outside.
    let mut obj = String::new();
    for k in 0..8 {
        let c = |bit: usize| if k & bit != 0 { 1.0 } else { -1.0 };
        obj += &format!("v {} {} {}\n", c(1), c(2), c(4));
    }
    obj += "v -0.5 -0.5 -0.5\nv -0.5 -0.5 0.5\nv 0.5 -0.5 0.5\nv 0.5 -0.5 -0.5\n";
    obj += "o skin\n";
    // The cube's faces but the bottom one ([1, 2, 6, 5], y = −1), outward; the floor.
    for f in [[1, 3, 4, 2], [5, 6, 8, 7], [3, 7, 8, 4], [1, 5, 7, 3], [2, 4, 8, 6], [9, 10, 11, 12]] {
        obj += &format!("f {} {} {} {}\n", f[0], f[1], f[2], f[3]);
    }
    // Wound the other way round (every face reversed), the same triangles are hidden.
    let reversed: String = obj
        .lines()
        .map(|l| match l.strip_prefix("f ") {
            Some(f) => format!("f {}\n", f.split(' ').rev().collect::<Vec<_>>().join(" ")),
            None => format!("{l}\n"),
        })
        .collect();
    for (name, text) in [("open_box.obj", &obj), ("open_box_reversed.obj", &reversed)] {
        let mesh = Mesh::from_obj_text(text, name, 1.0).unwrap();
        let surface = Surface::of_skin(&mesh);
        assert_eq!(surface.triangles.len(), 12);
        for (t, hidden) in surface.triangles.iter().zip(&surface.hidden) {
            let floor = t.iter().all(|&v| v >= 8);
            assert_eq!(*hidden, floor, "{name}: triangle {t:?}");
        }
    }
}

#[test]
fn creases_are_split_by_region_and_every_vertex_gets_the_nearest_region() {
    // A strip of 4 × 1 quads (x = 0…4, y = 0…1).
    let mesh = quads(4, 1);
    let mut geo = Geometry::of(&mesh);
    // Only the end columns have a region: x = 0 is a, x = 4 is b. Breadth-first, x = 1
    // joins a and x = 3 joins b (x = 2 is a tie).
    let named: Vec<Option<String>> = mesh
        .positions
        .iter()
        .map(|p| match p.x as i32 {
            0 => Some("a".to_string()),
            4 => Some("b".to_string()),
            _ => None,
        })
        .collect();
    geo.set_regions(&named);
    let lift = |x: f64| {
        let v = mesh.positions.iter().position(|p| *p == DVec3::new(x, 0.0, 0.0)).unwrap();
        let mut d = vec![DVec3::ZERO; mesh.positions.len()];
        d[v].z = 0.4;
        geo.measure(&mesh.positions, &d)
    };
    // Lifting (0, 0) creases only edges among x ≤ 1: region a alone.
    let f = lift(0.0);
    assert!(f.surface.crease_max_deg > 1.0);
    assert!((f.crease_by_region["a"].max_deg - f.surface.crease_max_deg).abs() < 1e-12, "{f:?}");
    assert_eq!(f.crease_by_region["b"].max_deg, 0.0, "{f:?}");
    // Lifting (4, 0): region b alone.
    let f = lift(4.0);
    assert!((f.crease_by_region["b"].max_deg - f.surface.crease_max_deg).abs() < 1e-12, "{f:?}");
    assert_eq!(f.crease_by_region["a"].max_deg, 0.0, "{f:?}");
}

/// The built-in head's neck cut, read from `assets/head.obj` itself (its `skin` object),
/// independently of the loader and of inspect: one closed loop of open edges, each on
/// exactly one skin quad, every loop vertex on exactly two skin quads (the cut runs
/// along an edge loop; a saw-tooth cut has corners on one or three), turning no more
/// than the neck gate allows; inspect's figures agree with these.
#[test]
fn the_built_in_heads_neck_cut_is_one_smooth_edge_loop() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/head.obj")).expect("head.obj");
    let (mut positions, mut skin, mut object) = (Vec::new(), Vec::new(), String::new());
    for line in text.lines() {
        let mut w = line.split_whitespace();
        match w.next() {
            Some("v") => positions.push(DVec3::from_array([0, 1, 2].map(|_| w.next().unwrap().parse().unwrap()))),
            Some("o") => object = w.next().unwrap().to_string(),
            Some("f") if object == "skin" => {
                skin.push(w.map(|c| c.split('/').next().unwrap().parse::<usize>().unwrap() - 1).collect::<Vec<_>>())
            }
            _ => {}
        }
    }
    assert!(!skin.is_empty() && skin.iter().all(|f| f.len() == 4), "the skin is quads");
    let mut quads_of_edge: std::collections::BTreeMap<(usize, usize), usize> = Default::default();
    for f in &skin {
        for i in 0..4 {
            let (a, b) = (f[i], f[(i + 1) % 4]);
            *quads_of_edge.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    assert!(quads_of_edge.values().all(|&n| n <= 2), "the skin is manifold");
    let open: Vec<(usize, usize)> = quads_of_edge.iter().filter(|(_, &n)| n == 1).map(|(&e, _)| e).collect();
    let mut next: std::collections::BTreeMap<usize, Vec<usize>> = Default::default();
    for &(a, b) in &open {
        next.entry(a).or_default().push(b);
        next.entry(b).or_default().push(a);
    }
    assert!(next.values().all(|n| n.len() == 2), "open edges meet in pairs");
    // Walk the loop from its smallest vertex: it must visit every open vertex once.
    let start = *next.keys().next().expect("the skin has a neck cut");
    let (mut cycle, mut prev, mut cur) = (vec![start], start, next[&start][0]);
    while cur != start {
        cycle.push(cur);
        let step = if next[&cur][0] == prev { next[&cur][1] } else { next[&cur][0] };
        (prev, cur) = (cur, step);
        assert!(cycle.len() <= next.len(), "the open edges close into one loop");
    }
    assert_eq!(cycle.len(), next.len(), "one loop holds every open edge");
    for v in &cycle {
        assert_eq!(skin.iter().filter(|f| f.contains(v)).count(), 2, "loop vertex {v} lies on two skin quads");
    }
    let n = cycle.len();
    // The loop's plane from its area vector about the centroid (Σ (p_i − c) × (p_{i+1} − c)).
    let centre = cycle.iter().map(|&v| positions[v]).sum::<DVec3>() / n as f64;
    let area: DVec3 =
        (0..n).map(|i| (positions[cycle[i]] - centre).cross(positions[cycle[(i + 1) % n]] - centre)).sum();
    let normal = area.normalize();
    let (mut turn, mut step) = (0.0f64, 0.0f64);
    for i in 0..n {
        let [a, b, c] = [n - 1, 0, 1].map(|k| positions[cycle[(i + k) % n]]);
        turn = turn.max((b - a).angle_between(c - b).to_degrees());
        step = step.max((b - 0.5 * (a + c)).dot(normal).abs() * 100.0); // decimetres → mm
    }
    assert!(turn <= inspect::limits::NECK_TURN_DEG, "the neck cut turns {turn}°");
    assert!(step <= inspect::limits::NECK_STEP_MM, "the neck cut steps {step} mm out of its plane");
    let mesh = Mesh::builtin_head();
    let neck = Geometry::of(&mesh).neck(&mesh.positions);
    assert_eq!((neck.loops, neck.vertices), (1, n));
    // The loader keeps positions as f32: agreement to that precision.
    assert!((neck.max_turn_deg - turn).abs() < 1e-3 && (neck.max_step_mm - step).abs() < 1e-3, "{neck:?}");
}

/// The crease gate as docs/INSPECT.md states it, recomputed from the report's figures: a
/// paired shape against its unit, any other shape against the largest crease of its
/// region's units (whole skin). Every edge lies in a region, so a shape's largest
/// regional crease (a figure of the report) is its whole-skin crease.
#[test]
fn the_crease_gate_follows_its_rule_and_regional_creases_cover_the_skin() {
    let l = Inputs::default().load().unwrap();
    let report = inspect::inspect(&l, &options(PairsFile::builtin(), vec![Gate::Crease])).unwrap();
    let mut failing = Vec::new();
    // The open smiles planned for the mouth gate alone are not the crease gate's.
    let judged: Vec<_> = report.shapes.iter().filter(|s| s.kind != inspect::MOUTH_ONLY).collect();
    for s in &judged {
        let by_region = &s.figures.crease_by_region;
        assert!(!by_region.is_empty(), "{}", s.name);
        let largest = by_region.values().map(|c| c.max_deg).fold(0.0, f64::max);
        assert_eq!(largest, s.figures.surface.crease_max_deg, "{}", s.name);
        // Its own unit: the first pair of the same action whose unit is measured.
        let own = report
            .pairs
            .iter()
            .filter(|p| p.shape == s.name && !p.another_action)
            .find_map(|p| report.references.iter().find(|u| u.name == p.unit));
        let refs: Vec<_> = match own {
            Some(u) => vec![u],
            None => report
                .references
                .iter()
                .filter(|u| s.region.is_none() || u.region == s.region)
                .filter(|u| u.kind == "sculpt" || s.figures.bilateral)
                .collect(),
        };
        let max = refs.iter().map(|u| u.figures.surface.crease_max_deg).fold(0.0, f64::max);
        let p999 = refs.iter().map(|u| u.figures.surface.crease_p999_deg).fold(0.0, f64::max);
        if s.figures.surface.crease_max_deg > max || s.figures.surface.crease_p999_deg > p999 {
            failing.push(s.name.clone());
        }
    }
    let gate = &report.gates[0];
    assert_eq!(gate.checked, judged.len());
    assert_eq!(gate.failures.len(), failing.len(), "{:?} vs {failing:?}", gate.failures);
    for name in &failing {
        assert!(gate.failures.iter().any(|f| f.starts_with(&format!("{name}:"))), "{name} not reported");
    }
}

#[test]
fn arkit_targets_pair_with_the_face_units_of_their_name() {
    let l = Inputs::default().load().unwrap();
    let gates = vec![Gate::Sculpt, Gate::FaceUnits];
    let mut o = options(PairsFile::builtin(), gates.clone());
    o.settings.sets = vec![TargetSet::Arkit];
    let report = inspect::inspect(&l, &o).unwrap();
    let raw: std::collections::BTreeMap<String, Vec<(usize, f64, f64, f64)>> =
        serde_json::from_str(include_str!("../assets/makehuman_faceunits.json")).unwrap();
    let field = |name: &str| {
        let mut d = vec![DVec3::ZERO; l.mesh.positions.len()];
        for &(i, x, y, z) in &raw[name] {
            d[i] = DVec3::new(x, y, z); // decimetres, like the built-in head
        }
        d
    };
    // Every ARKit name has its sculpt; each target pairs with its own, the corrective
    // (mouthClose, used on top of jawOpen) with the sum of both.
    let face: Vec<_> = report.pairs.iter().filter(|p| p.face_unit).collect();
    assert_eq!((raw.len(), face.len()), (52, 52));
    for p in &face {
        let expected = if p.shape == "mouthClose" { "mouthClose + jawOpen".to_string() } else { p.shape.clone() };
        assert_eq!(p.unit, expected);
    }
    let sum = report.references.iter().find(|u| u.name == "mouthClose + jawOpen").unwrap();
    assert_eq!(sum.kind, inspect::FACE_UNITS);
    let (close, open) = (field("mouthClose"), field("jawOpen"));
    let largest = close.iter().zip(&open).map(|(a, b)| (*a + *b).length()).fold(0.0, f64::max) * 100.0;
    assert!(
        (sum.figures.max_displacement_mm - largest).abs() < 1e-9,
        "{} vs {largest}",
        sum.figures.max_displacement_mm
    );
    // A cosine recomputed here: eyeWideLeft is AU5 on the left eye (assets/sets/arkit.toml).
    let pose = PoseBuilder::new(&l.model, &l.facs).action_unit(5, Sides::Left, 1.0).unwrap().build();
    let ours = l.model.displacements(&pose);
    let theirs = field("eyeWideLeft");
    let dot: f64 = ours.iter().zip(&theirs).map(|(a, b)| a.dot(*b)).sum();
    let norm = |f: &[DVec3]| f.iter().map(|a| a.length_squared()).sum::<f64>().sqrt();
    let wide = face.iter().find(|p| p.shape == "eyeWideLeft").unwrap();
    assert!((wide.similarity.cosine - dot / (norm(&ours) * norm(&theirs))).abs() < 1e-9);
    // `faceunits` applies its rule to the report's own figures; `sculpt` still checks
    // the AU pairs only, and `faceunits` is n/a without ARKit targets.
    let failing = face
        .iter()
        .filter(|p| {
            let f = &report.shapes.iter().find(|s| s.name == p.shape).unwrap().figures.surface;
            let u = &report.references.iter().find(|u| u.name == p.unit).unwrap().figures.surface;
            let s = &p.similarity;
            s.cosine < 0.7
                || !(0.67..=1.5).contains(&s.ratio)
                || f.inverted_inner > u.inverted_inner
                || f.crease_max_deg > u.crease_max_deg
                || f.crease_p999_deg > u.crease_p999_deg
        })
        .count();
    assert_eq!((report.gates[1].checked, report.gates[1].failures.len()), (52, failing));
    let dissimilar = face.iter().filter(|p| p.similarity.cosine < 0.7 || !(0.67..=1.5).contains(&p.similarity.ratio));
    let note = &report.gates[1].note;
    assert!(note.contains(&format!("similarity by {}", dissimilar.count())), "{note}");
    let without = inspect::inspect(&l, &options(PairsFile::builtin(), gates)).unwrap();
    assert_eq!(report.gates[0].checked, without.gates[0].checked);
    assert!(without.pairs.iter().all(|p| !p.face_unit));
    assert_eq!(without.gates[1].status, "n/a");
    // The Face Units give no shape its region and no other gate its references: with
    // the regions of the expression units alone (no camelCase prefixes), every shape
    // keeps its region and `inner` and `crease` judge the ARKit targets the same.
    let mut text = sculpt::PAIRS_TOML.to_string();
    for (with, alone) in [
        (r#"brows = ["eyebrows-", "brow"]"#, r#"brows = ["eyebrows-"]"#),
        (r#"eyes = ["eye-", "eye", "cheekSquint"]"#, r#"eyes = ["eye-"]"#),
        (r#"nose = ["nose-", "nose"]"#, r#"nose = ["nose-"]"#),
        (r#"mouth = ["mouth-", "mouth", "cheekPuff"]"#, r#"mouth = ["mouth-"]"#),
        (r#"jaw = ["mouth-open", "neck-", "jaw", "mouthClose", "tongue"]"#, r#"jaw = ["mouth-open", "neck-"]"#),
    ] {
        assert!(text.contains(with), "{with}");
        text = text.replace(with, alone);
    }
    let run = |pairs: PairsFile| {
        let mut o = options(pairs, vec![Gate::Inner, Gate::Crease]);
        o.settings.sets = vec![TargetSet::Arkit];
        inspect::inspect(&l, &o).unwrap()
    };
    let (with, alone) = (run(PairsFile::builtin()), run(PairsFile::from_toml(&text, "alone.toml").unwrap()));
    let regions = |r: &inspect::Report| r.shapes.iter().map(|s| (s.name.clone(), s.region.clone())).collect::<Vec<_>>();
    assert_eq!(regions(&with), regions(&alone));
    for (a, b) in with.gates.iter().zip(&alone.gates) {
        assert_eq!((a.checked, &a.failures), (b.checked, &b.failures), "{:?}", a.gate);
    }
}

/// Where the synthetic eye's centre is: on the +x side, as a left eye is.
const EYE_X: f64 = 30.0;

/// A synthetic eye (mm): an eyeball of radius 15 about (EYE_X, 0, 0) (`eye_L`) in a box
/// of skin (x − EYE_X, y within ±17, z from −17 to 20) whose front has a lens-shaped
/// opening, |x − EYE_X| < 7, |y| < 2·(1 − ((x − EYE_X)/7)²), and a fin standing 6 mm
/// out of the front at x − EYE_X = 1 (|y| ≤ 10): edge-on from the front, it hides
/// the opening's inner part (x − EYE_X < 1) from a camera turned towards +x, the
/// left eye's outer side.
fn boxed_eye() -> Mesh {
    let lens = |x: f64| (1.0 - (x / 7.0).powi(2)).max(0.0);
    let mut obj = String::new();
    let mut faces = String::new();
    let mut count = 0;
    // A face of the box: a grid of 1 mm quads from `origin` along `u` and `v` (its
    // normal u × v out of the box); on the front, rows 15–19 bound the opening.
    let mut face = |origin: DVec3, u: DVec3, v: DVec3, nu: usize, nv: usize, front: bool| {
        for j in 0..=nv {
            for i in 0..=nu {
                let mut p = origin + u * i as f64 + v * j as f64;
                if front && (15..=19).contains(&j) {
                    p.y *= lens(p.x);
                }
                obj += &format!("v {} {} {}\n", p.x + EYE_X, p.y, p.z);
            }
        }
        let at = |i: usize, j: usize| count + j * (nu + 1) + i + 1;
        for j in 0..nv {
            for i in 0..nu {
                if front && (10..24).contains(&i) && (15..19).contains(&j) {
                    continue; // the opening
                }
                faces += &format!("f {} {} {} {}\n", at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            }
        }
        count += (nu + 1) * (nv + 1);
    };
    let (x, y, z) = (DVec3::X, DVec3::Y, DVec3::Z);
    face(DVec3::new(-17.0, -17.0, 20.0), x, y, 34, 34, true);
    face(DVec3::new(17.0, -17.0, -17.0), -x, y, 34, 34, false); // back
    face(DVec3::new(17.0, -17.0, 20.0), -z, y, 37, 34, false); // +x side
    face(DVec3::new(-17.0, -17.0, -17.0), z, y, 37, 34, false); // −x side
    face(DVec3::new(-17.0, 17.0, 20.0), x, -z, 34, 37, false); // top
    face(DVec3::new(-17.0, -17.0, -17.0), x, z, 34, 37, false); // bottom
    face(DVec3::new(1.0, -10.0, 20.0), y, z, 20, 6, false); // the fin
    obj += "o skin\n";
    obj += &faces;
    let (rings, segments) = (24, 48);
    for a in 0..=rings {
        for b in 0..segments {
            let theta = std::f64::consts::PI * a as f64 / rings as f64;
            let phi = std::f64::consts::TAU * b as f64 / segments as f64;
            let p = 15.0 * DVec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin());
            obj += &format!("v {} {} {}\n", p.x + EYE_X, p.y, p.z);
        }
    }
    obj += "o eye_L\n";
    let s = |a: usize, b: usize| count + a * segments + b % segments + 1;
    for a in 0..rings {
        for b in 0..segments {
            obj += &format!("f {} {} {} {}\n", s(a, b), s(a, b + 1), s(a + 1, b + 1), s(a + 1, b));
        }
    }
    Mesh::from_obj_text(&obj, "boxed_eye.obj", 0.001).unwrap()
}

#[test]
fn the_lid_gap_is_read_in_front_and_from_the_eyes_outer_side() {
    let mesh = boxed_eye();
    let geo = Geometry::of(&mesh);
    assert_eq!(geo.eyes.len(), 1);
    // The views' pixel, mm.
    let pixel = 2.0 * 1.3 * geo.eyes[0].radius / 200.0;
    // The lids close onto y = 0, the upper lid's margin `back` mm behind the lower
    // one's where x is on the side `outer` says (its ends stay at the corners).
    let gaps = |closed: bool, back: f64, outer: bool| {
        let d: Vec<DVec3> = mesh
            .positions
            .iter()
            .map(|p| {
                let x = p.x - EYE_X;
                // On the opening's edge (OBJ coordinates are read as f32).
                let edge = 2.0 * (1.0 - (x / 7.0).powi(2));
                let margin = closed && p.z == 20.0 && x.abs() < 7.0 && p.y != 0.0 && (p.y.abs() - edge).abs() < 1e-5;
                let deeper = p.y > 0.0 && (x > 0.0) == outer;
                let behind = if deeper { back * (1.0 - (x / 7.0).powi(2)) } else { 0.0 };
                if margin {
                    DVec3::new(0.0, -p.y, -behind)
                } else {
                    DVec3::ZERO
                }
            })
            .collect();
        let e = geo.measure(&mesh.positions, &d).eyes["L"];
        (e.gap_max_mm.unwrap(), e.gap_three_quarter_mm)
    };
    // Open: the opening's 4 mm in the middle in front; an open eye is not read from
    // the side.
    let (front, side) = gaps(false, 0.0, true);
    assert!((front - 4.0).abs() <= 1.5 * pixel, "front {front}");
    assert_eq!(side, None);
    // Closed flush, the margins on one line: nothing shows from either side.
    assert_eq!(gaps(true, 0.0, true), (0.0, Some(0.0)));
    // The upper margin closed 4 mm behind the lower one on the outer half: shut in
    // front, but the camera turned 35° towards it and raised 10° sees between them —
    // about as much as between two straight margins 4 mm apart in depth,
    // 4·sin 10°/cos 35° = 0.85 mm (a pixel either way).
    let (front, side) = gaps(true, 4.0, true);
    assert_eq!(front, 0.0);
    let side = side.unwrap();
    let straight = 4.0 * 10f64.to_radians().sin() / 35f64.to_radians().cos();
    assert!(side > 0.3 && side <= straight + 1.5 * pixel, "three-quarter {side} (straight margins: {straight})");
    // The same on the inner half: the fin hides it from the outer side.
    assert_eq!(gaps(true, 4.0, false), (0.0, Some(0.0)));
}

/// A head turned and moved is measured in its rig's frame (a fitted rig's `frame`)
/// as the upright head is: the eyes' front and three-quarter views find the same
/// openings, and a shape of the face's left alone is one-sided. Measured as if it
/// were upright, its eye views miss the openings.
#[test]
fn a_turned_head_is_measured_in_its_frame() {
    let mesh = Mesh::builtin_head();
    let upright = Geometry::of(&mesh);
    let q = DQuat::from_axis_angle(DVec3::new(0.3, 1.0, -0.4).normalize(), 2.2);
    let t = DVec3::new(5.0, -3.0, 2.0);
    let mut turned = mesh.clone();
    turned.positions.iter_mut().for_each(|p| *p = q * *p + t);
    let frame = Frame { left: q * DVec3::X, up: q * DVec3::Y, front: q * DVec3::Z };
    let geo = Geometry::in_frame(&turned, &frame, t);
    assert_eq!(geo.eyes.len(), 2);
    let zero = vec![DVec3::ZERO; mesh.positions.len()];
    let (a, b) = (upright.measure(&mesh.positions, &zero), geo.measure(&turned.positions, &zero));
    for side in ["L", "R"] {
        let (a, b) = (a.eyes[side], b.eyes[side]);
        assert!(a.gap_max_mm.unwrap() > 3.0, "{a:?}");
        // (The three-quarter gap is read only when the front one is nearly shut.)
        for (x, y) in [(a.gap_max_mm, b.gap_max_mm), (a.gap_three_quarter_mm, b.gap_three_quarter_mm)] {
            let same = match (x, y) {
                (Some(x), Some(y)) => (x - y).abs() < 1e-9,
                (x, y) => x == y,
            };
            assert!(same, "eye {side}: upright {x:?}, turned {y:?}");
        }
        assert_eq!(a.corner_motion_mm, b.corner_motion_mm, "eye {side}: the corners are found alike");
    }
    // The face's left (upright +x) pushed forward: one-sided in both.
    let left: Vec<DVec3> =
        mesh.positions.iter().map(|p| if p.x > 0.01 { DVec3::Z * 0.05 } else { DVec3::ZERO }).collect();
    let left_turned: Vec<DVec3> = left.iter().map(|d| q * *d).collect();
    assert!(!upright.measure(&mesh.positions, &left).bilateral);
    assert!(!geo.measure(&turned.positions, &left_turned).bilateral);
    let naive = Geometry::of(&turned).measure(&turned.positions, &zero);
    assert!(
        ["L", "R"].iter().any(|s| naive.eyes.get(*s).is_none_or(|e| e.gap_max_mm != a.eyes[*s].gap_max_mm)),
        "measured as if upright, the turned head's eyes read as the upright's: {:?}",
        naive.eyes
    );
}
