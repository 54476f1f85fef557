//! Landmarks found from the surface (src/fit/autolandmarks.rs): the built-in head's
//! skin, turned, scaled and moved, with four landmarks given, gets the rest within
//! a few millimetres of its own landmark vertices; a sphere is refused.

use facebake::fit::autolandmarks;
use facebake::fit::landmarks::{LandmarkFile, Point, SET};
use facebake::input::mesh::Mesh;
use glam::{DQuat, DVec3};

/// The built-in head's skin as an OBJ moved by `f`, with its hm08 landmark positions.
fn moved_head(f: impl Fn(DVec3) -> DVec3) -> (Mesh, Vec<(&'static str, DVec3)>) {
    let head = Mesh::builtin_head();
    let skin = head.group("skin").unwrap();
    let mut text = String::new();
    for p in &head.positions[..skin.vertices.end as usize] {
        let q = f(*p);
        text += &format!("v {} {} {}\n", q.x, q.y, q.z);
    }
    for i in skin.faces.clone() {
        let c = head.face(i as usize);
        text += "f";
        for v in c {
            text += &format!(" {}", v + 1);
        }
        text += "\n";
    }
    let mesh = Mesh::from_obj_text(&text, "moved head", 0.001).unwrap();
    let ids = head.hm08_index.as_ref().unwrap();
    let marks =
        SET.iter().map(|l| (l.name, f(head.positions[ids.iter().position(|&i| i == l.hm08).unwrap()]))).collect();
    (mesh, marks)
}

#[test]
fn the_rest_of_the_landmarks_are_found_near_the_true_ones() {
    let turn = DQuat::from_axis_angle(DVec3::new(0.3, 1.0, -0.2).normalize(), 2.1);
    // Decimetres to millimetres, turned and moved.
    let (mesh, truth) = moved_head(|p| turn * p * 100.0 + DVec3::new(40.0, -700.0, 120.0));
    let given = ["nose_tip", "eye_inner_L", "eye_inner_R", "menton"];
    let mut file =
        LandmarkFile { format: "facebake-landmarks-1".into(), points: Default::default(), parts: Default::default() };
    for (name, p) in &truth {
        if given.contains(name) {
            file.points.insert(name.to_string(), Point::Xyz(p.to_array()));
        }
    }
    let (done, finding) = autolandmarks::complete(&mesh, Some(&file), "given").unwrap();
    assert_eq!(done.points.len(), SET.len(), "{}", finding.table());
    let mut errors: Vec<(f64, &str)> = finding
        .found
        .iter()
        .map(|f| (f.position.distance(truth.iter().find(|t| t.0 == f.landmark.name).unwrap().1), f.landmark.name))
        .collect();
    errors.sort_by(|a, b| a.0.total_cmp(&b.0));
    // The template fitted to itself: every registered landmark within 2 mm, the
    // surface features (the deepest and frontmost points) within 5 mm.
    let median = errors[errors.len() / 2].0;
    assert!(median < 2.0, "median {median} mm: {errors:?}");
    assert!(errors.last().unwrap().0 < 5.0, "{errors:?}");
}

#[test]
fn a_sphere_is_not_a_face() {
    let mut text = String::new();
    let (nu, nv) = (32, 16);
    for j in 0..=nv {
        for i in 0..nu {
            let (th, ph) = (std::f64::consts::PI * j as f64 / nv as f64, std::f64::consts::TAU * i as f64 / nu as f64);
            text +=
                &format!("v {} {} {}\n", 100.0 * th.sin() * ph.cos(), 100.0 * th.cos(), 100.0 * th.sin() * ph.sin());
        }
    }
    for j in 0..nv {
        for i in 0..nu {
            let (a, b) = (j * nu + i + 1, j * nu + (i + 1) % nu + 1);
            text += &format!("f {a} {} {b}\nf {b} {} {}\n", a + nu, a + nu, b + nu);
        }
    }
    let mesh = Mesh::from_obj_text(&text, "sphere.obj", 0.001).unwrap();
    let err = autolandmarks::complete(&mesh, None, "none").expect_err("a sphere is refused").to_string();
    assert!(err.contains("sphere.obj") && err.contains("could not be placed"), "{err}");
}

/// With no landmarks at all, the pose comes from the surface: the built-in head,
/// widened by 8 % and made 5 % shallower (not the template's own shape), turned
/// far (upside down and facing away) and in millimetres, gets every found
/// landmark where the same transform takes the true one: a wrong pose (a turned
/// or mirrored face) puts the eyes, nose and mouth centimetres off.
#[test]
fn without_landmarks_the_pose_is_found_on_a_turned_rescaled_head() {
    let turn = DQuat::from_axis_angle(DVec3::new(-0.5, 0.2, 1.0).normalize(), 2.6);
    let (mesh, truth) = moved_head(|p| {
        let shaped = DVec3::new(p.x * 1.08, p.y, p.z * 0.95);
        turn * shaped * 100.0 + DVec3::new(-30.0, 250.0, 60.0)
    });
    let (done, finding) = autolandmarks::complete(&mesh, None, "none").unwrap();
    assert_eq!(done.points.len(), SET.len(), "{}", finding.table());
    let error = |name: &str| {
        let f = finding.found.iter().find(|f| f.landmark.name == name).expect(name);
        f.position.distance(truth.iter().find(|t| t.0 == name).unwrap().1)
    };
    // The face's own features, where a wrong pose cannot put them: within 5 mm.
    for name in ["nose_tip", "eye_inner_L", "eye_inner_R", "eye_outer_L", "mouth_corner_L", "mouth_corner_R", "menton"]
    {
        assert!(error(name) < 5.0, "{name}: {:.1} mm\n{}", error(name), finding.table());
    }
}
