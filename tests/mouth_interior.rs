//! The mouth's interior as the default rig places it: the tongue behind and below
//! the lower incisors' edge at rest and as the jaw opens, the upper incisors behind
//! the lips at rest; and the seed rig leaving the mesh as it is.

use facebake::bake::{targets::TargetSet, Settings};
use facebake::input::mesh::Mesh;
use facebake::input::mouth_interior::{lower_edge, upper_edge};
use facebake::input::{Inputs, Loaded};
use facebake::inspect::{self, sculpt::PairsFile, Gate, GateReport, InspectOptions};
use facebake::model::Pose;
use glam::DVec3;

fn load(rig: Option<&str>) -> Loaded {
    Inputs { rig: rig.map(Into::into), ..Inputs::default() }.load().unwrap()
}

fn group(mesh: &Mesh, name: &str) -> std::ops::Range<usize> {
    let g = mesh.group(name).unwrap();
    g.vertices.start as usize..g.vertices.end as usize
}

/// The tongue's highest point above the lower incisors' edge and its frontmost
/// point ahead of it at `jaw_deg` (up and forward of the world), mm, and the angle
/// (degrees, positive as the jaw opens) by which the tongue turned about the jaw's
/// axis, read from a chord between two of its vertices.
fn tongue_against_edge(l: &Loaded, jaw_deg: f64) -> (f64, f64, f64) {
    let (mesh, model) = (&l.mesh, &l.model);
    let posed = model.positions(&Pose { jaw_deg, ..Pose::neutral(model) });
    let edge = lower_edge(mesh, &posed).unwrap();
    let range = group(mesh, "tongue");
    let tongue = &posed[range.clone()];
    let mm = mesh.unit_m * 1000.0;
    let top = tongue.iter().map(|p| p.y - edge.y).fold(f64::MIN, f64::max) * mm;
    let front = tongue.iter().map(|p| p.z - edge.z).fold(f64::MIN, f64::max) * mm;
    // The chord from the tongue's first vertex to the one farthest from it, in the
    // plane across the jaw's axis (x): its turn from rest.
    let rest = &model.rest[range];
    let far = (0..rest.len()).max_by(|&a, &b| rest[a].distance(rest[0]).total_cmp(&rest[b].distance(rest[0]))).unwrap();
    let angle = |p: &[DVec3]| (p[far].y - p[0].y).atan2(p[far].z - p[0].z);
    // Opening the jaw (about +x) turns the front down: a negative turn in (z, y).
    let turned = -(angle(tongue) - angle(rest)).to_degrees();
    (top, front, (turned + 180.0).rem_euclid(360.0) - 180.0)
}

#[test]
fn the_tongue_lies_behind_and_below_the_lower_incisors_as_the_jaw_opens() {
    let l = load(None);
    let level = l.model.jaw.as_ref().unwrap().level.as_ref().expect("the default rig levels the tongue").share;
    // The rig puts the top 6 mm under the edge and the tip 9 mm behind it.
    let (top, front, _) = tongue_against_edge(&l, 0.0);
    assert!((top + 6.0).abs() < 1e-6 && (front + 9.0).abs() < 1e-6, "{top} {front}");
    // Up to the tables' widest opening (14.4°: AU26, AU27, surprise).
    for jaw in [4.0, 8.0, 14.4] {
        let (top, front, turned) = tongue_against_edge(&l, jaw);
        // The whole tongue stays under the edge's height and behind it.
        assert!(top < 0.0, "jaw {jaw}°: the tongue's top {top:.2} mm above the incisors' edge");
        assert!(front < -5.0, "jaw {jaw}°: the tongue's tip {front:.2} mm ahead of the edge");
        // It turns by the jaw's angle less its level share (the lower teeth by all of it).
        assert!((turned - (1.0 - level) * jaw).abs() < 1e-6, "jaw {jaw}°: the tongue turned {turned}°");
    }
    // A tongue turning rigidly with the jaw (no level) lifts its back above the edge.
    let mut rigid = load(None);
    rigid.model.jaw.as_mut().unwrap().level = None;
    let (top, _, turned) = tongue_against_edge(&rigid, 14.4);
    assert!(top > 0.0 && (turned - 14.4).abs() < 1e-6, "{top} {turned}");
    // At rest in the world's frame too: under the edge, not above it.
    let edge = lower_edge(&l.mesh, &l.model.rest).unwrap();
    let top = l.model.rest[group(&l.mesh, "tongue")].iter().map(|p| p.y).fold(f64::MIN, f64::max);
    assert!(top < edge.y, "{top} {}", edge.y);
}

/// The `mouth` gate on the AUs of `l`, and AU26's tongue top (mm above the lower
/// incisors' edge in the front view).
fn mouth_gate(l: &Loaded) -> (GateReport, Option<f64>) {
    let options = InspectOptions {
        settings: Settings { sets: vec![TargetSet::Facs], clips: vec![], timelines: vec![], ..Settings::default() },
        pairs: PairsFile::builtin(),
        gates: vec![Gate::Mouth],
    };
    let report = inspect::inspect(l, &options).unwrap();
    let au26 = report.shapes.iter().find(|s| s.name == "AU26_jaw_drop").unwrap();
    (report.gates[0].clone(), au26.figures.mouth.unwrap().interior.tongue_above_teeth_mm)
}

#[test]
fn the_mouth_gate_fails_when_the_tongue_is_lifted() {
    let mut l = load(None);
    let (gate, top) = mouth_gate(&l);
    assert_eq!(gate.status, "pass", "{gate:?}");
    assert!(top.is_none_or(|t| t <= 0.0), "{top:?}");
    // The tongue lifted 8 mm: its back shows over the lower incisors as the jaw opens.
    let lift = DVec3::Y * 0.008 / l.mesh.unit_m;
    for v in group(&l.mesh, "tongue") {
        l.mesh.positions[v] += lift;
        l.model.rest[v] += lift;
    }
    let (gate, top) = mouth_gate(&l);
    let top = top.expect("the lifted tongue shows");
    assert!(top > 0.0, "{top}");
    assert_eq!(gate.status, "fail");
    assert!(gate.failures.iter().any(|f| f.starts_with("AU26_jaw_drop: the tongue's top")), "{:?}", gate.failures);
}

#[test]
fn the_upper_lips_middle_rises_in_a_smile() {
    use facebake::model::pose::PoseBuilder;
    // The upper lip's middle (hm08 474) in Table 3's happiness, mm up.
    let rise = |l: &Loaded| {
        let pose = PoseBuilder::new(&l.model, &l.facs).expression("happiness", 1.0).unwrap().build();
        let hm08 = l.mesh.hm08_index.as_ref().unwrap();
        let v = hm08.iter().position(|&i| i == 474).unwrap();
        l.model.displacements(&pose)[v].y * l.mesh.unit_m * 1000.0
    };
    // Zygomaticus major recruits the levators of the upper lip (the default rig);
    // the seed rig's zygomaticus major moves only the corners.
    let (default, seed) = (rise(&load(None)), rise(&load(Some("seed"))));
    assert!(default > 0.8, "{default}");
    assert!(seed.abs() < 1e-9, "{seed}");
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
