//! The prototypes of the basic emotions (assets/sets/prototypes.toml) on the built-in
//! head: each shows the cues a person reads it by, measured at landmarks of the
//! character's left side (+x; towards the mid-line is −x) and mirrored on the right.

use facebake::bake::targets::{self, JawSteps, TargetSet};
use facebake::input::facs::Facs;
use facebake::input::mesh::Mesh;
use facebake::input::rig::{self, RigFile};
use glam::DVec3;

/// Inner end of the brow (the corrugator's and the depressor's insertion).
const INNER_BROW: u32 = 6983;
/// The forehead 20 mm above it, over the frontalis medial part.
const FOREHEAD: u32 = 10416;
const MOUTH_CORNER: u32 = 7184;
const UPPER_LIP: u32 = 468;
/// Middle of the upper and of the lower lid margin.
const UPPER_LID: u32 = 6785;
const LOWER_LID: u32 = 11479;

/// From an hm08 vertex of the left side to its motion in mm, and its twin's on the
/// right mirrored to the left.
type Motion = Box<dyn Fn(u32) -> [DVec3; 2]>;

/// Per prototype (name without `PROTO_`), its [`Motion`].
fn prototypes() -> Vec<(String, Motion)> {
    let mesh = Mesh::builtin_head();
    let facs = Facs::builtin();
    let model = rig::resolve(&RigFile::builtin(), "built-in rig", &mesh, &facs).unwrap();
    let planned = targets::plan(&model, &facs, &[TargetSet::Prototypes], JawSteps { max_deg: 0.0, count: 0 }).unwrap();
    let hm08 = mesh.hm08_index.clone().unwrap();
    let twin = mesh.mirror.clone().unwrap();
    let mm = mesh.unit_m * 1000.0;
    planned
        .into_iter()
        .map(|(name, set, pose)| {
            assert_eq!(set, TargetSet::Prototypes);
            let d = model.displacements(&pose);
            let (hm08, twin) = (hm08.clone(), twin.clone());
            let at = move |v: u32| {
                let i = hm08.iter().position(|&h| h == v).unwrap();
                let r = d[twin[i] as usize] * mm;
                [d[i] * mm, DVec3::new(-r.x, r.y, r.z)]
            };
            (name.trim_start_matches("PROTO_").to_string(), Box::new(at) as Motion)
        })
        .collect()
}

#[test]
fn every_prototype_shows_its_defining_cues() {
    let all = prototypes();
    let names: Vec<&str> = all.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["happiness", "surprise", "fear", "sadness", "disgust", "anger", "anger_open"]);
    for (name, at) in &all {
        for side in 0..2 {
            let m = |v: u32| at(v)[side];
            let opening = m(UPPER_LID).y - m(LOWER_LID).y;
            let mut cues: Vec<(&str, bool, String)> = Vec::new();
            if matches!(name.as_str(), "anger" | "anger_open" | "fear") {
                let b = m(INNER_BROW);
                cues.push(("brows lowered and drawn together", b.y <= -2.0 && b.x <= -1.5, format!("{b} mm")));
            }
            if matches!(name.as_str(), "sadness" | "fear") {
                let f = m(FOREHEAD);
                cues.push(("forehead over the inner brow raised", f.y >= 1.0, format!("{f} mm")));
            }
            if name == "sadness" {
                let b = m(INNER_BROW);
                cues.push(("inner brow raised", b.y >= 1.0, format!("{b} mm")));
                let c = m(MOUTH_CORNER);
                cues.push(("corners down", c.y <= -2.0, format!("{c} mm")));
            }
            if name == "happiness" {
                let l = m(LOWER_LID);
                cues.push((
                    "eye narrowed from below",
                    l.y >= 0.5 && opening <= -1.0,
                    format!("lower lid {l} mm, opening {opening:.2} mm"),
                ));
                let c = m(MOUTH_CORNER);
                cues.push(("corners up", c.y >= 2.0, format!("{c} mm")));
            }
            if name == "disgust" {
                let u = m(UPPER_LIP);
                cues.push(("upper lip raised", u.y >= 2.0, format!("{u} mm")));
            }
            if matches!(name.as_str(), "surprise" | "fear") {
                cues.push(("eye opened", opening >= 2.0, format!("opening {opening:.2} mm")));
            }
            assert!(!cues.is_empty(), "{name}: no cue");
            for (cue, ok, figure) in cues {
                assert!(ok, "{name} ({}): {cue}: {figure}", ["left", "right"][side]);
            }
        }
    }
}
