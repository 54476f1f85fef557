//! The mouth's interior as the default rig places it: the tongue behind and below
//! the lower incisors' edge at rest and as the jaw opens, the upper incisors behind
//! the lips at rest; and the seed rig leaving the mesh as it is.

use facebake::input::mesh::Mesh;
use facebake::input::mouth_interior::{lower_edge, upper_edge};
use facebake::input::{Inputs, Loaded};
use facebake::model::Pose;
use glam::{DMat3, DVec3};

fn load(rig: Option<&str>) -> Loaded {
    Inputs { rig: rig.map(Into::into), ..Inputs::default() }.load().unwrap()
}

fn group(mesh: &Mesh, name: &str) -> std::ops::Range<usize> {
    let g = mesh.group(name).unwrap();
    g.vertices.start as usize..g.vertices.end as usize
}

/// The tongue's highest point above the lower incisors' edge and its frontmost
/// point ahead of it, in the lower jaw's frame at `jaw_deg` (up and forward turned
/// with the jaw), mm.
fn tongue_against_edge(l: &Loaded, jaw_deg: f64) -> (f64, f64) {
    let (mesh, model) = (&l.mesh, &l.model);
    let at_rest = lower_edge(mesh, &model.rest).unwrap();
    let posed = model.positions(&Pose { jaw_deg, ..Pose::neutral(model) });
    let edge = lower_edge(mesh, &posed).unwrap();
    // The jaw's rotation, its sign read from where the edge went: one of the two
    // turns about the jaw's axis through the pivot must carry it there.
    let jaw = model.jaw.as_ref().unwrap();
    let turn = [1.0, -1.0]
        .map(|s: f64| DMat3::from_axis_angle(jaw.axis, s * jaw_deg.to_radians()))
        .into_iter()
        .find(|r| (jaw.pivot + *r * (at_rest - jaw.pivot)).distance(edge) < 1e-9)
        .expect("the lower incisors turn rigidly about the jaw's axis");
    let (up, forward) = (turn * DVec3::Y, turn * DVec3::Z);
    let tongue = &posed[group(mesh, "tongue")];
    let mm = mesh.unit_m * 1000.0;
    let top = tongue.iter().map(|p| (*p - edge).dot(up)).fold(f64::MIN, f64::max) * mm;
    let front = tongue.iter().map(|p| (*p - edge).dot(forward)).fold(f64::MIN, f64::max) * mm;
    (top, front)
}

#[test]
fn the_tongue_lies_behind_and_below_the_lower_incisors_as_the_jaw_opens() {
    let l = load(None);
    for jaw in [0.0, 8.0, 20.0] {
        let (top, front) = tongue_against_edge(&l, jaw);
        // The rig puts the top 6 mm under the edge and the tip 9 mm behind it.
        assert!((top + 6.0).abs() < 1e-6, "jaw {jaw}°: the tongue's top {top:.2} mm above the incisors' edge");
        assert!((front + 9.0).abs() < 1e-6, "jaw {jaw}°: the tongue's tip {front:.2} mm ahead of the edge");
    }
    // At rest in the world's frame too: under the edge, not above it.
    let edge = lower_edge(&l.mesh, &l.model.rest).unwrap();
    let top = l.model.rest[group(&l.mesh, "tongue")].iter().map(|p| p.y).fold(f64::MIN, f64::max);
    assert!(top < edge.y, "{top} {}", edge.y);
}

#[test]
fn the_upper_incisors_sit_behind_the_closed_lips() {
    let l = load(None);
    let mesh = &l.mesh;
    let hm08 = mesh.hm08_index.as_ref().unwrap();
    let at = |h: u32| mesh.positions[hm08.iter().position(|&i| i == h).unwrap()];
    let lips = (at(523) + at(474)) / 2.0;
    let upper = upper_edge(mesh).unwrap();
    // 4 mm below the lips' meeting point, behind the lips.
    assert!(((lips.y - upper.y) * mesh.unit_m * 1000.0 - 4.0).abs() < 1e-6, "{lips} {upper}");
    assert!(upper.z < lips.z);
    // The lower incisors behind the upper ones and above their edge: an overbite.
    let lower = lower_edge(mesh, &mesh.positions).unwrap();
    assert!(lower.z < upper.z && lower.y > upper.y, "{lower} {upper}");
}

#[test]
fn the_seed_rig_keeps_the_mesh_as_it_is() {
    let seed = load(Some("seed"));
    assert_eq!(seed.mesh.positions, Mesh::builtin_head().positions);
    // The default rig moves only the teeth and the tongue.
    let placed = load(None);
    let skin = group(&placed.mesh, "skin");
    assert_eq!(placed.mesh.positions[skin.clone()], seed.mesh.positions[skin]);
    let tongue = group(&placed.mesh, "tongue");
    assert_ne!(placed.mesh.positions[tongue.clone()], seed.mesh.positions[tongue]);
}
