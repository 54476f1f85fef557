//! The muscle model on the built-in head: symmetry, linearity, and the six basic
//! expressions moving the vertices they should.

use facebake::input::facs::Facs;
use facebake::input::mesh::{fit_sphere, Mesh};
use facebake::input::rig::{self, RigFile};
use facebake::model::pose::{PoseBuilder, Sides};
use facebake::model::{FaceModel, Pose};
use glam::DVec3;

fn setup() -> (Mesh, Facs, FaceModel) {
    let mesh = Mesh::builtin_head();
    let facs = Facs::builtin();
    let model = rig::resolve(&RigFile::builtin(), "built-in rig", &mesh, &facs).unwrap();
    (mesh, facs, model)
}

/// hm08 index → head index.
fn head_index(mesh: &Mesh, hm08: u32) -> usize {
    mesh.hm08_index.as_ref().unwrap().iter().position(|&h| h == hm08).unwrap()
}

/// Resolves a rig of hm08-numbered `entries` on the built-in head.
fn resolve_on_head(entries: &str) -> facebake::error::Result<FaceModel> {
    let text = format!("format = \"facebake-rig-1\"\nname = \"test\"\nvertex_ids = \"hm08\"\n{entries}");
    rig::resolve(&RigFile::from_toml(&text, "test.toml")?, "test.toml", &Mesh::builtin_head(), &Facs::builtin())
}

fn mirror(d: DVec3) -> DVec3 {
    DVec3::new(-d.x, d.y, d.z)
}

#[test]
fn left_and_right_muscles_give_mirror_image_displacements() {
    let (mesh, _, model) = setup();
    let twin = mesh.mirror.clone().unwrap();
    for (i, m) in model.muscles.iter().enumerate() {
        let Some(stem) = m.name.strip_suffix("_L") else {
            continue;
        };
        let j = model.muscle_index(&format!("{stem}_R")).expect("right twin");
        let mut left = Pose::neutral(&model);
        left.contraction[i] = 0.3;
        let mut right = Pose::neutral(&model);
        right.contraction[j] = 0.3;
        let (dl, dr) = (model.displacements(&left), model.displacements(&right));
        let moved = dl.iter().filter(|d| d.length() > 0.0).count();
        assert!(moved > 5, "{} moves {moved} vertices", m.name);
        for v in 0..dl.len() {
            let err = (dr[twin[v] as usize] - mirror(dl[v])).length();
            assert!(err < 1e-9, "{}: vertex {v} differs from its twin by {err}", m.name);
        }
    }
}

#[test]
fn displacement_is_linear_in_contraction_for_every_muscle() {
    // Linear in k on each sign: k times the field at k = 1, or −k times the field at
    // k = −1, which is minus the first for every muscle odd in k (all but the lids).
    let (_, _, model) = setup();
    for i in 0..model.muscles.len() {
        let at = |k: f64| {
            let mut p = Pose::neutral(&model);
            p.contraction[i] = k;
            model.displacements(&p)
        };
        let (base, relax) = (at(1.0), at(-1.0));
        if model.muscles[i].is_odd() {
            assert!(base.iter().zip(&relax).all(|(a, b)| *a == -*b), "{}", model.muscles[i].name);
        }
        for k in [-0.48, -0.18, 0.19, 0.65] {
            let (unit, factor) = if k < 0.0 { (&relax, -k) } else { (&base, k) };
            for (a, b) in at(k).iter().zip(unit) {
                assert!((*a - factor * *b).length() < 1e-12);
            }
        }
    }
    // The lids are not: the upper-lid part relaxed slides up its circle.
    let upper = model.muscle_index("orbicularis_oculi_upper_L").unwrap();
    assert!(!model.muscles[upper].is_odd());
}

#[test]
fn displacements_of_muscles_sum() {
    let (_, facs, model) = setup();
    let smile = PoseBuilder::new(&model, &facs).expression("happiness", 1.0).unwrap().build();
    let total = model.displacements(&smile);
    let mut sum = vec![DVec3::ZERO; total.len()];
    for i in 0..model.muscles.len() {
        let mut p = Pose::neutral(&model);
        p.contraction[i] = smile.contraction[i];
        for (s, d) in sum.iter_mut().zip(model.displacements(&p)) {
            *s += d;
        }
    }
    let jaw = Pose { jaw_deg: smile.jaw_deg, ..Pose::neutral(&model) };
    for (s, d) in sum.iter_mut().zip(model.displacements(&jaw)) {
        *s += d;
    }
    for (a, b) in total.iter().zip(&sum) {
        assert!((*a - *b).length() < 1e-12);
    }
}

/// Displacement of hm08 vertex `v` (left side) under expression `e`, millimetres.
fn moved_mm(e: &str, v: u32) -> DVec3 {
    let (mesh, facs, model) = setup();
    let pose = PoseBuilder::new(&model, &facs).expression(e, 1.0).unwrap().build();
    model.displacements(&pose)[head_index(&mesh, v)] * mesh.unit_m * 1000.0
}

const MOUTH_CORNER: u32 = 7184;
const MEDIAL_BROW: u32 = 6983;
const LATERAL_BROW: u32 = 6999;
const CHIN: u32 = 11825;
const UPPER_LIP: u32 = 468;
const LOWER_LIP: u32 = 495;

#[test]
fn happiness_raises_and_widens_the_mouth_corners() {
    let d = moved_mm("happiness", MOUTH_CORNER);
    assert!(d.y > 2.0 && d.x > 1.0, "corner moves up and out: {d} mm");
}

#[test]
fn surprise_raises_the_brows_and_drops_the_jaw() {
    for brow in [MEDIAL_BROW, LATERAL_BROW] {
        let d = moved_mm("surprise", brow);
        assert!(d.y > 2.0, "brow {brow} up (MakeHuman's sculpted brow raises move 4-6 mm at full strength): {d} mm");
    }
    let chin = moved_mm("surprise", CHIN);
    assert!(chin.y < -5.0, "chin down: {chin} mm");
}

#[test]
fn sadness_turns_the_corners_down_and_lifts_the_inner_brow() {
    let corner = moved_mm("sadness", MOUTH_CORNER);
    assert!(corner.y < -1.0, "corner down: {corner} mm");
    let brow = moved_mm("sadness", MEDIAL_BROW);
    assert!(brow.x < 0.0, "corrugator pulls the inner brow towards the mid-line: {brow} mm");
}

#[test]
fn fear_and_anger_lower_and_draw_the_brows_or_press_the_lips() {
    let brow = moved_mm("fear", MEDIAL_BROW);
    assert!(brow.y < -1.0 && brow.x < 0.0, "fear: brow down and in: {brow} mm");
    let (mesh, facs, model) = setup();
    let anger = PoseBuilder::new(&model, &facs).expression("anger", 1.0).unwrap().build();
    let d = model.displacements(&anger);
    // Orbicularis oris presses the lips: the upper lip comes down, the lips close up.
    let (upper, lower) = (head_index(&mesh, UPPER_LIP), head_index(&mesh, LOWER_LIP));
    assert!(d[upper].y * mesh.unit_m < -0.0008, "anger: upper lip down: {}", d[upper]);
    // AU23 alone (anger also opens the jaw and depresses the lower lip): the lips close up.
    let au23 = PoseBuilder::new(&model, &facs).action_unit(23, Sides::Both, 1.0).unwrap().build();
    let d = model.displacements(&au23);
    let gap = |p: &dyn Fn(usize) -> DVec3| p(upper).y - p(lower).y;
    let rest = gap(&|v| mesh.positions[v]);
    let posed = gap(&|v| mesh.positions[v] + d[v]);
    assert!(posed < rest - 0.01, "lip gap {posed} < {rest}");
}

#[test]
fn disgust_raises_the_nose_wing_and_upper_lip() {
    let ala = moved_mm("disgust", 7086);
    assert!(ala.y > 1.0, "nasal ala up: {ala} mm");
}

#[test]
fn the_jaw_moves_lower_teeth_rigidly_and_leaves_the_upper_teeth() {
    let (mesh, _, model) = setup();
    let pose = Pose { jaw_deg: 14.4, ..Pose::neutral(&model) };
    let d = model.displacements(&pose);
    let lower = mesh.group("teeth_lower").unwrap().vertices.clone();
    let upper = mesh.group("teeth_upper").unwrap().vertices.clone();
    let p = |v: u32| mesh.positions[v as usize] + d[v as usize];
    let (a, b) = (lower.start, lower.end - 1);
    let before = mesh.positions[a as usize].distance(mesh.positions[b as usize]);
    assert!((p(a).distance(p(b)) - before).abs() < 1e-12);
    assert!(lower.clone().all(|v| d[v as usize].length() > 0.0));
    assert!(upper.clone().all(|v| d[v as usize] == DVec3::ZERO));
}

#[test]
fn one_sided_action_units_move_one_side() {
    let (mesh, facs, model) = setup();
    let left = PoseBuilder::new(&model, &facs).action_unit(12, Sides::Left, 1.0).unwrap().build();
    let d = model.displacements(&left);
    let corner_l = head_index(&mesh, MOUTH_CORNER);
    let corner_r = mesh.mirror.as_ref().unwrap()[corner_l] as usize;
    assert!(d[corner_l].length() > 0.0 && d[corner_r] == DVec3::ZERO);
}

#[test]
fn a_rigs_action_unit_additions_join_the_tables_recipe_on_the_same_side() {
    // Table 1's AU7 is the lower-eyelid part at 0.65; the default rig adds the
    // upper-eyelid part (assets/hm08.rig.toml), the seed rig adds nothing.
    let (mesh, facs, model) = setup();
    let seed = rig::resolve(&RigFile::seed(), "seed rig", &mesh, &facs).unwrap();
    let added = model.action_unit_additions[&7]["orbicularis_oculi_upper"];
    assert!(added > 0.0 && seed.action_unit_additions.is_empty());
    for (m, upper) in [(&model, added), (&seed, 0.0)] {
        let pose = PoseBuilder::new(m, &facs).action_unit(7, Sides::Left, 0.5).unwrap().build();
        let mut expected = Pose::neutral(m);
        expected.contraction[m.muscle_index("orbicularis_oculi_lower_L").unwrap()] = 0.65 * 0.5;
        expected.contraction[m.muscle_index("orbicularis_oculi_upper_L").unwrap()] = upper * 0.5;
        assert_eq!(pose, expected, "{}", m.name);
    }
}

#[test]
fn the_brow_lowerer_lowers_the_inner_brow_more_than_it_knits_it() {
    // AU4: Table 1's corrugator 0.33 and procerus 0.58 (the seed rig); the default rig
    // adds the depressor supercilii at 0.3 and takes half the corrugator
    // (assets/hm08.rig.toml, MODEL.md §6a). The corrugator pulls the inner brow
    // (hm08 6983) towards the nose, the depressor mostly down (17° off vertical).
    let (mesh, facs, model) = setup();
    let seed = rig::resolve(&RigFile::seed(), "seed rig", &mesh, &facs).unwrap();
    let au4 = |m: &FaceModel| PoseBuilder::new(m, &facs).action_unit(4, Sides::Left, 1.0).unwrap().build();
    let rate = |m: &FaceModel, name: &str| m.muscle_index(name).map(|i| au4(m).contraction[i]);
    assert_eq!(rate(&model, "corrugator_L"), Some(0.33 - 0.165));
    assert_eq!(rate(&model, "procerus_L"), Some(0.58));
    assert_eq!(rate(&model, "depressor_supercilii_L"), Some(0.3));
    assert_eq!((rate(&seed, "corrugator_L"), rate(&seed, "depressor_supercilii_L")), (Some(0.33), None));
    // Over the whole field, the share of the squared motion that is sideways (x):
    // about half for the paper's recipe, a fifth with the depressor.
    let sideways = |m: &FaceModel| {
        let d = m.displacements(&au4(m));
        d.iter().map(|d| d.x * d.x).sum::<f64>() / d.iter().map(|d| d.length_squared()).sum::<f64>()
    };
    let (ours, paper) = (sideways(&model), sideways(&seed));
    assert!(ours < 0.3 && paper > 0.45, "sideways share: default rig {ours}, seed rig {paper}");
    let brow = |m: &FaceModel| m.displacements(&au4(m))[head_index(&mesh, MEDIAL_BROW)] * 100.0; // mm
    let (ours, paper) = (brow(&model), brow(&seed));
    assert!(ours.y < -6.0 && ours.y.abs() > 2.0 * ours.x.abs(), "default rig: {ours} mm");
    assert!(paper.x < 0.0 && paper.x.abs() > paper.y.abs(), "seed rig: {paper} mm");
}

#[test]
fn the_cheek_raiser_lifts_the_cheek_towards_the_lower_lid_and_leaves_the_corners() {
    // AU6 with the orbital part's cheek portion (MODEL.md §2e): a lower half ellipse
    // centred 15 mm outside and 10 mm below the eye's joint, each point moving
    // straight up (`vertical`) by 2·k·s·smoothstep(1 − ρ), within 20 mm of its line
    // linearly less. Checked against that formula at a cheek vertex (hm08 11765, on
    // the cheekbone), and the lid corners stay (the core keeps the motion off them).
    let (mesh, facs, model) = setup();
    let k = model.muscle_index("orbicularis_oculi_malar_L").unwrap();
    let au6 = PoseBuilder::new(&model, &facs).action_unit(6, Sides::Left, 1.0).unwrap().build();
    assert_eq!(au6.contraction[k], 1.0);
    let mut alone = Pose::neutral(&model);
    alone.contraction[k] = 1.0;
    let d = model.displacements(&alone);
    let eye = mesh.joints["eye_L"];
    let centre = eye + DVec3::new(0.15, -0.1, 0.0);
    let (lx, ly, scale, core) = (0.35, 0.8, 0.09 * 0.8, 0.2);
    let cheek = head_index(&mesh, 11765);
    let op = mesh.positions[cheek] - centre;
    let t = 1.0 - ((op.x / lx).powi(2) + (op.y / ly).powi(2)).sqrt();
    assert!(op.y < -core && t > 0.0, "the vertex lies in the lower half, past the core: {op}");
    let expected = 2.0 * scale * t * t * (3.0 - 2.0 * t);
    let got = d[cheek];
    assert!((got - DVec3::new(0.0, expected, 0.0)).length() < 1e-12, "{got} against {expected} up");
    assert!(expected * mesh.unit_m * 1000.0 > 3.0, "the cheek rises {} mm", expected * mesh.unit_m * 1000.0);
    for corner in [7796, 7755] {
        let m = d[head_index(&mesh, corner)].length() * mesh.unit_m * 1000.0;
        assert!(m < 0.5, "corner {corner} moves {m} mm");
    }
    // Nothing above the line moves.
    for (p, d) in mesh.positions.iter().zip(&d) {
        assert!(p.y <= centre.y + 1e-12 || *d == DVec3::ZERO);
    }
}

#[test]
fn the_blink_closes_the_skin_in_front_of_the_inner_corner() {
    // The built-in rig's upper lid wraps round the eyeball on the inner corner's
    // side (`wrap = [0.8, 0.3]`: 0.8 there, MODEL.md §2c): the skin in front of the corner
    // (hm08 13364, medial of the corner vertex in x but at an angle inside it) comes
    // down with the lid, where the lid read in the plane left it; the corner
    // itself (7796) moves alike either way.
    let (mesh, facs, model) = setup();
    let mut plane = RigFile::builtin();
    for s in plane.sphincters.iter_mut().filter(|s| s.wrap != [0.0; 2]) {
        s.wrap = [0.0; 2];
    }
    let plane = rig::resolve(&plane, "built-in rig, lids in the plane", &mesh, &facs).unwrap();
    let moved = |m: &FaceModel, v: u32| {
        let pose = PoseBuilder::new(m, &facs).action_unit(45, Sides::Left, 1.0).unwrap().build();
        m.displacements(&pose)[head_index(&mesh, v)] * 100.0 // mm
    };
    let (wrapped, flat) = (moved(&model, 13364), moved(&plane, 13364));
    assert!(wrapped.y < -2.0 && flat.y > -1.0, "front of the inner corner: {wrapped} mm, in the plane {flat} mm");
    assert!((moved(&model, 7796) - moved(&plane, 7796)).length() < 0.05);
}

#[test]
fn the_blink_closes_with_the_upper_lid() {
    // Both sculpted blinks leave the lower lid where it is and bring the upper
    // margin down the opening (MODEL.md §2d). The built-in rig's upper lid aims at
    // the lower margin, and the lower lid rises three quarters of its way: the upper
    // margin's middle (hm08 6785) comes down at least four fifths of the rest opening
    // (to the lower margin's middle, 11479), three times as far as the lower margin
    // (6828) rises; before, the lids met on a line 2.2 mm above the lower margin
    // (6.6 against 2.8 mm).
    let (mesh, facs, model) = setup();
    let pose = PoseBuilder::new(&model, &facs).action_unit(45, Sides::Left, 1.0).unwrap().build();
    let d = model.displacements(&pose);
    let at = |v: u32| head_index(&mesh, v);
    let opening = mesh.positions[at(6785)].y - mesh.positions[at(11479)].y;
    let (upper, lower) = (-d[at(6785)].y, d[at(6828)].y);
    assert!(upper >= 0.8 * opening, "upper margin {upper} of an opening of {opening}");
    assert!(lower > 0.0 && lower <= upper / 3.0, "lower margin {lower}, upper {upper}");
}

#[test]
fn the_upper_lid_fades_out_over_edge_rings_past_its_outer_edge() {
    // `edge_rings = 5` on the built-in rig's upper-eyelid part and the levator
    // (MODEL.md §2d "The fade measured on the mesh"): on the outer corner's side
    // the lid's falloff is measured on the mesh. No weight falls below the
    // ellipse's own; a weight raised past the zone's edge lies on the outer
    // corner's side within 5 edges of the zone (counted by hand over the mesh's
    // edges); the inner corner's side keeps the ellipse's falloff; the levator
    // shares the surface.
    use facebake::model::Shape;
    let (mesh, facs, model) = setup();
    let mut sharp = RigFile::builtin();
    let faded: Vec<&str> = sharp.sphincters.iter().filter(|s| s.edge_rings > 0).map(|s| s.muscle.as_str()).collect();
    assert_eq!(faded, ["orbicularis_oculi_upper", "levator_palpebrae_superioris"]);
    for s in sharp.sphincters.iter_mut() {
        assert!(s.edge_rings == 0 || s.edge_rings == 5, "{}: {} rings", s.muscle, s.edge_rings);
        s.edge_rings = 0;
        s.margin_reach = 0.0;
    }
    let plain = rig::resolve(&sharp, "built-in rig, 0 edge rings", &mesh, &facs).unwrap();
    let muscle = |name: &str| &model.muscles[model.muscle_index(name).unwrap()];
    let (lid, levator) = (muscle("orbicularis_oculi_upper_L"), muscle("levator_palpebrae_superioris_L"));
    let Shape::Sphincter(s) = &lid.shape else { panic!("the upper lid is a sphincter") };
    assert_eq!(lid.weights.len(), lid.vertices.len());
    assert_eq!((&levator.vertices, &levator.weights), (&lid.vertices, &lid.weights));
    let own: Vec<f64> = mesh.positions.iter().map(|&p| s.weight(p)).collect();
    let mut ring = vec![u32::MAX; mesh.positions.len()];
    for &v in &lid.vertices {
        if own[v as usize] > 0.0 {
            ring[v as usize] = 0;
        }
    }
    let edges = mesh.triangles();
    for step in 1..=5 {
        for t in &edges {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                for (a, b) in [(a, b), (b, a)] {
                    if ring[a as usize] == step - 1 && ring[b as usize] == u32::MAX {
                        ring[b as usize] = step;
                    }
                }
            }
        }
    }
    let outer = (mesh.positions[head_index(&mesh, 7755)] - s.centre).dot(s.x_axis);
    let (mut past, mut raised) = (0, 0);
    for (&v, &w) in lid.vertices.iter().zip(&lid.weights) {
        let (p, own) = (mesh.positions[v as usize], own[v as usize]);
        assert!(w >= own && w <= 1.0, "vertex {v}: {w} against its own {own}");
        if w > own {
            assert!((p - s.centre).dot(s.x_axis) * outer > 0.0, "vertex {v} raised on the inner corner's side");
            raised += 1;
        }
        if own == 0.0 {
            assert!((1..=5).contains(&ring[v as usize]), "vertex {v} past the edge: ring {}", ring[v as usize]);
            past += 1;
        }
    }
    assert!(past > 20 && raised > past, "{past} vertices past the edge, {raised} raised");
    // Every skin vertex the ellipse reaches is in the zone (none left out by the fade).
    let zone: std::collections::BTreeSet<u32> = lid.vertices.iter().copied().collect();
    let skin = mesh.group("skin").unwrap().vertices.clone();
    assert!(skin.filter(|&v| own[v as usize] > 0.0).all(|v| zone.contains(&v)));
    // The right lid's weights are the left's at the mirror vertices.
    let twin = mesh.mirror.clone().unwrap();
    let right = muscle("orbicularis_oculi_upper_R");
    let right: std::collections::BTreeMap<u32, f64> =
        right.vertices.iter().copied().zip(right.weights.clone()).collect();
    for (&v, &w) in lid.vertices.iter().zip(&lid.weights) {
        let r = right.get(&twin[v as usize]).copied().unwrap_or(0.0);
        assert!((r - w).abs() < 1e-9, "vertex {v}: {w}, its twin {r}");
    }
    // The blink moves the skin past the edge: without the fade (0 rings) it keeps
    // still.
    let blink = |m: &FaceModel| model_blink(m, &facs);
    let (faded, sharp) = (blink(&model), blink(&plain));
    let beyond: Vec<u32> = lid.vertices.iter().copied().filter(|&v| own[v as usize] == 0.0).collect();
    assert!(beyond.iter().all(|&v| sharp[v as usize].length() == 0.0));
    assert!(beyond.iter().any(|&v| faded[v as usize].length() > 1e-3), "the fade moves nothing past the edge");
    assert!(plain.muscles.iter().all(|m| m.weights.is_empty()));
}

#[test]
fn a_margin_that_does_not_taper_into_the_inner_corner_still_closes() {
    // `margin_reach = 1.2` on the upper-eyelid part, as the built-in rig has it
    // (MODEL.md §2d "A margin that does not taper into the corner"). The built-in
    // head's own margin already
    // travels more than 1.2 times its way beside the inner corner: nothing changes.
    // With a shorter zone it falls short there: a margin vertex (hm08 MARGIN, at
    // 0.7 of the half-width from the centre) has its closing falloff raised to the
    // weight that reaches (the sphincter's own `weight_to_reach`) and comes down
    // further in the blink than without the reach; the raise fades over 2 rings
    // round the raised margin, on the inner corner's side only, and the falloff
    // the lid opens with stays.
    use facebake::model::Shape;
    let (mesh, facs, _) = setup();
    let reach = |rig: &RigFile, ly: f64| {
        let mut rig = rig.clone();
        for s in rig.sphincters.iter_mut().filter(|s| s.muscle == "orbicularis_oculi_upper") {
            (s.margin_reach, s.ly) = (1.2, ly);
        }
        rig
    };
    let builtin = RigFile::builtin();
    let upper: Vec<f64> =
        builtin.sphincters.iter().filter(|s| s.muscle == "orbicularis_oculi_upper").map(|s| s.margin_reach).collect();
    assert!(!upper.is_empty() && upper.iter().all(|&r| r == 1.2), "{upper:?}");
    let mut off = builtin.clone();
    off.sphincters.iter_mut().for_each(|s| s.margin_reach = 0.0);
    let name = "orbicularis_oculi_upper_L";
    let lid = |m: &FaceModel| m.muscles[m.muscle_index(name).unwrap()].clone();
    let plain = rig::resolve(&off, "built-in rig", &mesh, &facs).unwrap();
    let on = rig::resolve(&reach(&off, 1.5), "built-in rig with margin_reach", &mesh, &facs).unwrap();
    assert_eq!((lid(&on).vertices, lid(&on).weights), (lid(&plain).vertices, lid(&plain).weights));
    assert!(on.muscles.iter().all(|m| m.closing.is_empty()));
    // A shorter zone (ly 1.2 openings, not 1.5): the margin beside the inner
    // corner then falls short, as a remesh's that stands above the line does.
    let mut short = off.clone();
    short.sphincters.iter_mut().filter(|s| s.muscle == "orbicularis_oculi_upper").for_each(|s| s.ly = 1.2);
    let on = rig::resolve(&reach(&off, 1.2), "built-in rig, a short lid zone", &mesh, &facs).unwrap();
    let plain = rig::resolve(&short, "built-in rig, a short lid zone, no reach", &mesh, &facs).unwrap();
    let v = head_index(&mesh, MARGIN);
    let (on_lid, plain_lid) = (lid(&on), lid(&plain));
    let Shape::Sphincter(s) = &on_lid.shape else { panic!("the upper lid is a sphincter") };
    let falloff = |m: &facebake::model::Muscle, v: usize, closing: bool| {
        let w = if closing && !m.closing.is_empty() { &m.closing } else { &m.weights };
        m.vertices.iter().position(|&u| u as usize == v).map_or(0.0, |i| w[i])
    };
    let weight = |m: &facebake::model::Muscle, v: usize| falloff(m, v, true);
    assert!((0..mesh.positions.len()).all(|u| falloff(&on_lid, u, false) == falloff(&plain_lid, u, false)));
    let p = mesh.positions[v];
    let station = (p - s.centre).dot(s.x_axis) / s.lx;
    let outer = (mesh.positions[head_index(&mesh, 7755)] - s.centre).dot(s.x_axis);
    assert!(station * outer < 0.0 && (0.6..0.8).contains(&station.abs()), "station {station}");
    let (raised, own) = (weight(&on_lid, v), weight(&plain_lid, v));
    assert!(own < 0.9 * raised && raised == s.weight_to_reach(p, 1.2), "{own} raised to {raised}");
    let blink = |m: &FaceModel| model_blink(m, &facs)[v].y;
    assert!(blink(&on) < blink(&plain) - 0.002, "{} against {} dm", blink(&on), blink(&plain));
    // Raised only within 2 rings (counted by hand over the mesh's edges) of the
    // margin vertices raised to their reach, on the inner side, never lowered.
    let raised_to_reach = |u: usize| {
        weight(&on_lid, u) > weight(&plain_lid, u) && weight(&on_lid, u) == s.weight_to_reach(mesh.positions[u], 1.2)
    };
    let mut ring: Vec<u32> = (0..mesh.positions.len()).map(|u| if raised_to_reach(u) { 0 } else { u32::MAX }).collect();
    let edges = mesh.triangles();
    for step in 1..=2 {
        for t in &edges {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                for (a, b) in [(a, b), (b, a)] {
                    if ring[a as usize] == step - 1 && ring[b as usize] == u32::MAX {
                        ring[b as usize] = step;
                    }
                }
            }
        }
    }
    let mut changed = 0;
    for (u, &ring) in ring.iter().enumerate() {
        let (a, b) = (weight(&on_lid, u), weight(&plain_lid, u));
        assert!(a >= b, "vertex {u}: {a} below {b}");
        if a > b {
            assert!(ring <= 2, "vertex {u} raised {ring} rings away");
            assert!((mesh.positions[u] - s.centre).dot(s.x_axis) * outer < 0.0, "vertex {u} on the outer side");
            changed += 1;
        }
    }
    assert!(changed > 5, "{changed} weights raised");
}

/// An upper-margin vertex of the left eye beside its inner corner (hm08).
const MARGIN: u32 = 7792;

/// The left blink's displacement (AU45) on `model`.
fn model_blink(model: &FaceModel, facs: &Facs) -> Vec<DVec3> {
    model.displacements(&PoseBuilder::new(model, facs).action_unit(45, Sides::Left, 1.0).unwrap().build())
}

#[test]
fn the_chin_raiser_pushes_the_lower_lip_up_and_out() {
    // AU17: the mentalis pulls the chin's skin up towards its origin under the lower
    // lip, and the pad it bunches (a bulge along (0, 1, 1)/√2, MODEL.md §6a) pushes
    // the lower lip up and forward as much; the upper lip, beyond the pad's reach
    // but for its edge, hardly moves. Without the pad (the seed rig has none) the
    // lower lip stays.
    let (mesh, facs, model) = setup();
    let seed = rig::resolve(&RigFile::seed(), "seed rig", &mesh, &facs).unwrap();
    let lip = |m: &FaceModel, v: u32| {
        let pose = PoseBuilder::new(m, &facs).action_unit(17, Sides::Both, 1.0).unwrap().build();
        m.displacements(&pose)[head_index(&mesh, v)] * 100.0 // mm
    };
    let (lower, upper) = (lip(&model, 495), lip(&model, 455));
    assert!(lower.y > 3.0 && (lower.z - lower.y).abs() < 1e-9 && lower.x.abs() < 1e-9, "lower lip {lower}");
    assert!(upper.length() < 0.1 * lower.length(), "upper lip {upper} against {lower}");
    assert!(seed.muscles.iter().all(|m| m.kind != "mentalis_pad"));
    assert!(lip(&seed, 495).length() < 1e-9);
}

#[test]
fn a_user_rig_may_add_a_mid_plane_muscle_to_a_paired_au() {
    // AU12 (zygomaticus major, paired) with orbicularis oris added by a rig file:
    // accepted, each side's AU contracts it at half the rate. An AU with an empty
    // recipe is not paired: its addition is whole on its one target.
    let model = resolve_on_head(
        "[[sphincter]]\nmuscle = \"orbicularis_oris\"\nside = \"mid\"\ncentre = { vertex = 523 }\nx_axis = [1.0, 0.0, 0.0]\ny_axis = [0.0, 1.0, 0.0]\nlx = 0.3\nly = 0.15\ndepth = [-0.3, 0.3]\n\n[[linear]]\nmuscle = \"zygomaticus_major\"\nside = \"L\"\nv1 = { vertex = 11896 }\nv2 = { vertex = 7184 }\nhalf_angle_deg = 20.0\nrs = 0.5\nrf = 1.2\n\n[[action_unit]]\nau = 12\nadd = { orbicularis_oris = 0.3 }\n",
    )
    .unwrap();
    let mut facs = Facs::builtin();
    assert!(facs.shared_by_sides(facs.action_unit(12).unwrap(), "orbicularis_oris"));
    let rate = |facs: &Facs, sides| {
        let pose = PoseBuilder::new(&model, facs).action_unit(12, sides, 1.0).unwrap().build();
        pose.contraction[model.muscle_index("orbicularis_oris").unwrap()]
    };
    assert_eq!((rate(&facs, Sides::Left), rate(&facs, Sides::Both)), (0.15, 0.3));
    facs.action_units.iter_mut().find(|a| a.au == 12).unwrap().rates.clear();
    assert!(!facs.paired(facs.action_unit(12).unwrap()));
    assert_eq!(rate(&facs, Sides::Left), 0.3);
}

#[test]
fn a_mid_plane_muscle_added_to_a_paired_au_is_shared_by_its_sides() {
    // The default rig adds the upper lip's marginal part (a mid-plane muscle) to the
    // paired AU16: each side's AU relaxes it at half the rate, so left + right is
    // the AU on both sides, in contractions and in displacements.
    let (_, facs, model) = setup();
    let added = model.action_unit_additions[&16]["orbicularis_oris_marginal_upper"];
    assert!(added < 0.0);
    let au16 = |sides| PoseBuilder::new(&model, &facs).action_unit(16, sides, 0.7).unwrap().build();
    let (left, right, both) = (au16(Sides::Left), au16(Sides::Right), au16(Sides::Both));
    let marginal = model.muscle_index("orbicularis_oris_marginal_upper").unwrap();
    assert_eq!(left.contraction[marginal], added * 0.7 / 2.0);
    assert_eq!(right.contraction[marginal], added * 0.7 / 2.0);
    assert_eq!(both.contraction[marginal], added * 0.7);
    let depressor = model.muscle_index("depressor_labii_inferioris_L").unwrap();
    assert_eq!((left.contraction[depressor], right.contraction[depressor]), (0.23 * 0.7, 0.0));
    let (dl, dr, db) = (model.displacements(&left), model.displacements(&right), model.displacements(&both));
    let worst = dl.iter().zip(&dr).zip(&db).map(|((l, r), b)| (*l + *r - *b).length()).fold(0.0, f64::max);
    assert!(worst < 1e-12, "left + right differs from both by {worst}");
}

#[test]
fn additions_to_an_au_the_tables_lack_are_skipped_and_unpaired_aus_take_paired_ones() {
    // The built-in rig adds to AU4, AU6, AU7, AU16, AU17, AU43 and AU45; tables
    // without them (`--facs`) still resolve it.
    let mut facs = Facs::builtin();
    facs.action_units.retain(|a| ![4, 6, 7, 16, 17, 43, 45].contains(&a.au));
    let model = rig::resolve(&RigFile::builtin(), "built-in rig", &Mesh::builtin_head(), &facs).unwrap();
    assert!(model.action_unit_additions.is_empty());
    // AU23 (orbicularis oris, a mid-plane muscle) may take a paired muscle: on both
    // sides it contracts both instances.
    let model = resolve_on_head(
        "[[linear]]\nmuscle = \"risorius\"\nside = \"L\"\nv1 = { vertex = 11896 }\nv2 = { vertex = 7184 }\nhalf_angle_deg = 20.0\nrs = 0.5\nrf = 1.2\n\n[[action_unit]]\nau = 23\nadd = { risorius = 0.1 }\n",
    )
    .unwrap();
    let facs = Facs::builtin();
    let pose = PoseBuilder::new(&model, &facs).action_unit(23, Sides::Both, 1.0).unwrap().build();
    for name in ["risorius_L", "risorius_R"] {
        assert_eq!(pose.contraction[model.muscle_index(name).unwrap()], 0.1, "{name}");
    }
}

#[test]
fn emotion_regions_take_only_their_muscles() {
    let (_, facs, model) = setup();
    // Determination (Table 2 row 33): sadness brows and lids, anger mouth.
    let p = PoseBuilder::new(&model, &facs).emotion("determination", 1.0).unwrap().build();
    let rate = |name: &str| p.contraction[model.muscle_index(name).unwrap()];
    assert_eq!(rate("frontalis_medial_L"), 0.29);
    assert_eq!(rate("orbicularis_oculi_lower_L"), 0.38);
    assert_eq!(rate("orbicularis_oris"), 0.46);
    assert_eq!(rate("depressor_anguli_oris_L"), 0.0, "sadness's mouth is not used");
    assert_eq!(p.jaw_deg, 3.5, "the jaw belongs to the lower region: anger's angle");
}

#[test]
fn jaw_height_band_limits_a_plain_obj_to_the_lower_face() {
    // The built-in head loaded as a plain OBJ: no hm08 table, weight maps or joints.
    let mesh = Mesh::from_obj_text(facebake::input::mesh::BUILTIN_OBJ, "head.obj", 0.1).unwrap();
    let rig = r#"
format = "facebake-rig-1"
name = "plain"
vertex_ids = "mesh"
[jaw]
pivot = { xyz = [0.0, 6.885, 0.641] }
l = 0.5
L = 0.85
height_band = [6.50, 6.61]
"#;
    let facs = Facs::builtin();
    let model = rig::resolve(&RigFile::from_toml(rig, "plain.toml").unwrap(), "plain.toml", &mesh, &facs).unwrap();
    let d = model.displacements(&Pose { jaw_deg: 10.0, ..Pose::neutral(&model) });
    let skin = mesh.group("skin").unwrap().vertices.clone();
    for v in skin {
        let p = mesh.positions[v as usize];
        if p.y >= 6.61 {
            assert_eq!(d[v as usize], DVec3::ZERO, "vertex {v} above the band moved");
        }
    }
    let chin =
        (0..mesh.positions.len()).find(|&v| (mesh.positions[v] - DVec3::new(0.0, 6.2, 1.43)).length() < 0.05).unwrap();
    let jaw = model.jaw.as_ref().unwrap();
    let full = jaw.skin_displacement(mesh.positions[chin], 1.0, 10.0);
    assert!((d[chin] - full).length() < 1e-12, "below the band: full weight");
    // d measured from a point: at that point α = θ, so the chin turns fully even
    // with a small l.
    let from_chin = rig.replace("l = 0.5\n", "l = 0.05\nd_origin = { xyz = [0.0, 6.2, 1.43] }\n");
    let m2 = rig::resolve(&RigFile::from_toml(&from_chin, "c.toml").unwrap(), "c.toml", &mesh, &facs).unwrap();
    let j2 = m2.jaw.as_ref().unwrap();
    assert!(j2.distance(mesh.positions[chin]) < 0.05);
    let far = mesh.positions[chin] + DVec3::new(0.3, 0.0, 0.0);
    assert!((j2.distance(far) - (far - DVec3::new(0.0, 6.2, 1.43)).length()).abs() < 1e-12);
    let bad = rig.replace("[6.50, 6.61]", "[6.61, 6.50]");
    let err = rig::resolve(&RigFile::from_toml(&bad, "bad.toml").unwrap(), "bad.toml", &mesh, &facs).unwrap_err();
    assert!(err.to_string().contains("height_band"), "{err}");
}

#[test]
fn seed_rig_orbital_part_is_the_lower_half_ellipse_of_eq4() {
    // --rig seed: orbicularis oculi orbital part, centre the eye joint, lx = 0.45,
    // ly = 0.36, lower half, s = 0.16·ly, moving towards O within the frontal plane.
    let mesh = Mesh::builtin_head();
    let facs = Facs::builtin();
    let model = rig::resolve(&RigFile::seed(), "seed rig", &mesh, &facs).unwrap();
    let o = mesh.joints["eye_L"];
    let i = model.muscle_index("orbicularis_oculi_orbital_L").unwrap();
    let k = 0.31;
    let mut pose = Pose::neutral(&model);
    pose.contraction[i] = k;
    let d = model.displacements(&pose);
    let (mut below, mut above) = (0, 0);
    for v in mesh.group("skin").unwrap().vertices.clone() {
        let p = mesh.positions[v as usize];
        let (px, py, depth) = (p.x - o.x, p.y - o.y, p.z - o.z);
        let rho = ((px / 0.45).powi(2) + (py / 0.36).powi(2)).sqrt();
        if rho >= 0.99 || !(-0.04..=0.49).contains(&depth) || (px * px + py * py).sqrt() < 1e-6 {
            continue;
        }
        // By hand: 2·k·s·(1 − ρ) towards O within the plane z = const.
        let expected = if py <= 0.0 {
            below += 1;
            -2.0 * k * 0.16 * 0.36 * (1.0 - rho) * DVec3::new(px, py, 0.0).normalize()
        } else {
            above += 1;
            DVec3::ZERO
        };
        assert!((d[v as usize] - expected).length() < 1e-12, "vertex {v}: {} vs {expected}", d[v as usize]);
    }
    assert!(below > 50 && above > 50, "{below} below, {above} above");
}

#[test]
fn default_rig_closes_the_eye_at_au43_and_keeps_its_corners() {
    let (mesh, facs, model) = setup();
    let pose = PoseBuilder::new(&model, &facs).action_unit(43, Sides::Left, 1.0).unwrap().build();
    let p = model.positions(&pose);
    let mm = |a: DVec3, b: DVec3| a.distance(b) * mesh.unit_m * 1000.0;
    // Upper and lower lid margins in the middle of the left eye (hm08 6785 / 11479,
    // 9.8 mm apart at rest, where MakeHuman's sculpted closure brings them together).
    // They are 0.6 mm apart across the eye, so the lids meet when their heights do.
    // The lids press (MODEL.md §2d): the upper margin lands where the lower one lay
    // and the lower lid rises past it, so they overlap by about 1 mm in height.
    let (upper, lower) = (head_index(&mesh, 6785), head_index(&mesh, 11479));
    let height = |a: DVec3, b: DVec3| (a.y - b.y) * mesh.unit_m * 1000.0;
    assert!(height(mesh.positions[upper], mesh.positions[lower]) > 9.0);
    let closed = height(p[upper], p[lower]);
    assert!(closed.abs() < 1.1, "lids meet: {closed} mm apart in height");
    // The eye's corners (hm08 7796 inner, 7755 outer, which MakeHuman's sculpted
    // closure leaves still) stay within 1 mm; the lid skin in front of the inner
    // corner (6886), which both sculpts of the closure bring 2.5–3.6 mm down, comes
    // down with the lid; the right eye is still.
    for corner in [7796, 7755] {
        let c = head_index(&mesh, corner);
        assert!(mm(p[c], mesh.positions[c]) < 1.0, "corner {corner} moved {} mm", mm(p[c], mesh.positions[c]));
    }
    let front = head_index(&mesh, 6886);
    let moved = mm(p[front], mesh.positions[front]);
    assert!((1.5..4.0).contains(&moved), "in front of the inner corner: {moved} mm");
    let right = head_index(&mesh, 6785);
    let twin = mesh.mirror.as_ref().unwrap()[right] as usize;
    assert_eq!(p[twin], mesh.positions[twin]);
}

#[test]
fn the_raised_upper_lid_slides_on_the_eyeball() {
    // AU5 (levator 0.48) lifts the upper lid's margin over the eyeball, and so does
    // the upper-lid part relaxed (−0.48: the relax target and Table 3's surprise;
    // −0.18: fear's): each margin vertex (in front of the eyeball's centre, 0–1.2 mm
    // off its sphere at rest, moved ≥ 0.3 mm) keeps its offset from the sphere within
    // 0.2 mm lifted by the levator, 0.45 mm relaxed (the part's smaller `protrude`
    // leaves its chord's middle inside the circle; the margin is where the part's
    // ellipse reaches: the skin past its edge, which the fade over `edge_rings`
    // adds, lies under the brow, and surprise's frontalis lifts it off the
    // eyeball's sphere with the brow), and no lid vertex off the sphere
    // at rest goes inside it. Its closing chord reversed, −(its displacement at
    // +0.48), would leave the circle: it lifts some margin vertex more than 1 mm off
    // the eyeball (a shelf, MODEL.md §2d).
    let (mesh, facs, model) = setup();
    let g = mesh.group("eye_L").unwrap();
    let (centre, radius) = fit_sphere(&mesh.positions[g.vertices.start as usize..g.vertices.end as usize]).unwrap();
    let mm = mesh.unit_m * 1000.0;
    let lid = |name: &str| &model.muscles[model.muscle_index(name).unwrap()];
    let (levator, upper) = (lid("levator_palpebrae_superioris_L"), lid("orbicularis_oculi_upper_L"));
    let facebake::model::Shape::Sphincter(ellipse) = &upper.shape else { panic!("the upper lid is a sphincter") };
    let off = |q: DVec3| (q.distance(centre) - radius) * mm;
    let margin_shift = |p: &[DVec3]| {
        let shifts: Vec<f64> = levator
            .vertices
            .iter()
            .map(|&v| (mesh.positions[v as usize], p[v as usize]))
            .filter(|(q, l)| q.z > centre.z && (0.0..1.2).contains(&off(*q)) && q.distance(*l) * mm >= 0.3)
            .filter(|(q, _)| ellipse.weight(*q) > 0.0)
            .map(|(q, l)| off(l) - off(q))
            .collect();
        assert!(shifts.len() >= 8, "{} margin vertices", shifts.len());
        shifts.iter().fold(0.0f64, |m, s| m.max(s.abs()))
    };
    let inside = |p: &[DVec3]| {
        let lids = levator.vertices.iter().chain(&upper.vertices);
        lids.filter(|&&v| off(mesh.positions[v as usize]) >= 0.0 && off(p[v as usize]) < 0.0).count()
    };
    let au5 = PoseBuilder::new(&model, &facs).action_unit(5, Sides::Left, 1.0).unwrap().build();
    let relaxed = PoseBuilder::new(&model, &facs).muscle("orbicularis_oculi_upper_L", -0.48).unwrap().build();
    let surprise = PoseBuilder::new(&model, &facs).expression("surprise", 1.0).unwrap().build();
    let fears = PoseBuilder::new(&model, &facs).muscle("orbicularis_oculi_upper_L", -0.18).unwrap().build();
    for (name, pose) in [("AU5", &au5), ("relax", &relaxed), ("surprise", &surprise), ("fear's", &fears)] {
        let p = model.positions(pose);
        let slid = margin_shift(&p);
        let within = if name == "AU5" { 0.2 } else { 0.45 };
        assert!(slid < within, "{name}: a margin vertex leaves its rest offset from the eyeball by {slid} mm");
        assert_eq!(inside(&p), 0, "{name}: lid vertices inside the eyeball");
    }
    let mut reversed = model.positions(&Pose::neutral(&model));
    for (i, &v) in upper.vertices.iter().enumerate() {
        reversed[v as usize] -= upper.displacement(i, mesh.positions[v as usize], 0.48);
    }
    let shelf = margin_shift(&reversed);
    assert!(shelf > 1.0, "the upper lid's closing chord reversed: {shelf} mm");
    // It still opens the eye: the margin's middle (hm08 6785) rises 3-6 mm, as
    // much relaxed as lifted by the levator at the same rate (the same slide).
    let mid = head_index(&mesh, 6785);
    let rise = |pose: &Pose| (model.positions(pose)[mid].y - mesh.positions[mid].y) * mm;
    assert!((3.0..6.0).contains(&rise(&au5)), "AU5 raises the margin's middle {} mm", rise(&au5));
    assert!((3.0..6.0).contains(&rise(&relaxed)), "relaxed, the margin's middle rises {} mm", rise(&relaxed));
    // The seed rig's upper part (the plane direction) is one linear field: at −k it
    // moves exactly as minus its motion at +k.
    let seed = rig::resolve(&RigFile::seed(), "seed rig", &mesh, &facs).unwrap();
    let seed_upper = &seed.muscles[seed.muscle_index("orbicularis_oculi_upper_L").unwrap()];
    assert!(seed_upper.is_odd());
    for (i, &v) in seed_upper.vertices.iter().enumerate() {
        let q = mesh.positions[v as usize];
        assert_eq!(seed_upper.displacement(i, q, -0.48), -seed_upper.displacement(i, q, 0.48));
    }
}

#[test]
fn lid_corners_and_opening_fit_the_ellipse_to_the_eye() {
    // A lid sphincter with `corners`: O slides along x̂ to the corners' midpoint, lx is
    // `lx` half-distances between them, the lid line is measured from their height;
    // with `opening`, ly and s are `ly` and `scale` opening heights (between the two
    // margin vertices, along ŷ). On the right side the vertices are mirrored. Computed here from them.
    let mesh = Mesh::builtin_head();
    let rig = r#"
[[sphincter]]
muscle = "orbicularis_oculi_upper"
side = "L"
centre = { joint = "eye_L" }
x_axis = [0.8, 0.6, 0.0]
y_axis = [-0.6, 0.8, 0.0]
corners = [7796, 7755]
opening = [6785, 11479]
scale = 0.5
lx = 1.25
ly = 0.2
part = "upper"
direction = "lid"
lid_line = -0.01
depth = [0.0, 0.5]
"#;
    let model = resolve_on_head(rig).unwrap();
    for (name, sign) in [("orbicularis_oculi_upper_L", 1.0), ("orbicularis_oculi_upper_R", -1.0)] {
        let m = &model.muscles[model.muscle_index(name).unwrap()];
        let facebake::model::Shape::Sphincter(s) = &m.shape else { panic!("{name} is not a sphincter") };
        let side = |v: u32| {
            let i = head_index(&mesh, v);
            if sign < 0.0 {
                mesh.mirror.as_ref().unwrap()[i] as usize
            } else {
                i
            }
        };
        let [a, b] = [7796, 7755].map(|v| mesh.positions[side(v)]);
        let [upper, lower] = [6785, 11479].map(|v| mesh.positions[side(v)]);
        let x = DVec3::new(0.8, sign * 0.6, 0.0);
        let y = DVec3::new(-sign * 0.6, 0.8, 0.0);
        let joint = mesh.joints[if sign > 0.0 { "eye_L" } else { "eye_R" }];
        let half = (b - a).dot(x).abs() / 2.0;
        let centre = joint + ((a + b) / 2.0 - joint).dot(x) * x;
        assert!((s.x_axis - x).length() < 1e-12 && (s.y_axis - y).length() < 1e-12, "{name}: axes");
        assert!((s.centre - centre).length() < 1e-12, "{name}: centre {} vs {centre}", s.centre);
        assert!((s.lx - 1.25 * half).abs() < 1e-12, "{name}: lx {} vs {}", s.lx, 1.25 * half);
        let height = ((a + b) / 2.0 - joint).dot(y);
        assert!((s.lid_line - (height - 0.01)).abs() < 1e-12, "{name}: lid line");
        let open = (upper - lower).dot(y);
        assert!(open > 0.05 && (s.scale - 0.5 * open).abs() < 1e-12, "{name}: scale {} vs {}", s.scale, 0.5 * open);
        assert!((s.ly - 0.2 * open).abs() < 1e-12, "{name}: ly {} vs {}", s.ly, 0.2 * open);
        // The corners sit at ±lx/1.25 of the fitted centre, symmetric.
        let (pa, pb) = ((a - s.centre).dot(s.x_axis), (b - s.centre).dot(s.x_axis));
        assert!((pa + pb).abs() < 1e-12 && (pb.abs() - half).abs() < 1e-12);
    }
    // corners needs a lid; coinciding corners are refused.
    for (edit, says) in [
        (rig.replace("direction = \"lid\"\n", "").replace("lid_line = -0.01\n", ""), "corners needs direction"),
        (
            rig.replace("direction = \"lid\"\n", "")
                .replace("lid_line = -0.01\n", "")
                .replace("corners = [7796, 7755]\n", ""),
            "opening needs direction",
        ),
        (rig.replace("[6785, 11479]", "[6785, 6785]"), "not open"),
        (rig.replace("[7796, 7755]", "[7796, 7796]"), "not apart"),
    ] {
        let err = resolve_on_head(&edit).unwrap_err();
        assert!(err.to_string().contains(says), "{err}");
    }
}

#[test]
fn corner_tilt_runs_the_lid_line_through_both_corners() {
    // With `corner_tilt`, x̂ turns about n̂ (here ẑ: the axes as written lie in the
    // xy plane, 36.9° off the eye's line) until it runs along the corners' line in
    // the plane: x̂ is then ±(b − a) without its ẑ part, normalised, and both corners lie
    // at the lid line's height along the turned ŷ (less `lid_line`). Left and right.
    let mesh = Mesh::builtin_head();
    let rig = r#"
[[sphincter]]
muscle = "orbicularis_oculi_upper"
side = "L"
centre = { joint = "eye_L" }
x_axis = [0.8, 0.6, 0.0]
y_axis = [-0.6, 0.8, 0.0]
corners = [7796, 7755]
corner_tilt = true
lx = 1.25
ly = 0.2
part = "upper"
direction = "lid"
lid_line = -0.01
depth = [0.0, 0.5]
"#;
    let model = resolve_on_head(rig).unwrap();
    for (name, mirrored) in [("orbicularis_oculi_upper_L", false), ("orbicularis_oculi_upper_R", true)] {
        let m = &model.muscles[model.muscle_index(name).unwrap()];
        let facebake::model::Shape::Sphincter(s) = &m.shape else { panic!("{name} is not a sphincter") };
        let side = |v: u32| {
            let i = head_index(&mesh, v);
            if mirrored {
                mesh.mirror.as_ref().unwrap()[i] as usize
            } else {
                i
            }
        };
        let [a, b] = [7796, 7755].map(|v| mesh.positions[side(v)]);
        // On the right the written x̂ is mirrored and flipped (so x̂ × ŷ points out of
        // the face): it runs from the outer corner to the inner one.
        let along = DVec3::new((b - a).x, (b - a).y, 0.0).normalize() * if mirrored { -1.0 } else { 1.0 };
        assert!((s.normal() - DVec3::Z).length() < 1e-12, "{name}: normal {}", s.normal());
        assert!((s.x_axis - along).length() < 1e-12, "{name}: x̂ {} against {along}", s.x_axis);
        let (ha, hb) = ((a - s.centre).dot(s.y_axis), (b - s.centre).dot(s.y_axis));
        assert!((ha - hb).abs() < 1e-12, "{name}: corners at {ha} and {hb}");
        assert!((s.lid_line - (ha - 0.01)).abs() < 1e-12, "{name}: lid line {} against {}", s.lid_line, ha - 0.01);
    }
    let err = resolve_on_head(&rig.replace("corners = [7796, 7755]\n", "")).unwrap_err();
    assert!(err.to_string().contains("corner_tilt needs corners"), "{err}");
}

#[test]
fn jaw_smoothing_fills_dips_and_never_lowers_a_weight() {
    // The built-in rig's `smooth = 40` against its raw `jaw_region` weights: no weight
    // falls, the core (weight 1) stays, and the sculpt's dips are filled — beyond
    // 8 mm of the still box above the lips, within which `still_above.feather`
    // fades the weights (it lowers some there).
    let (mesh, _, model) = setup();
    let raw = &mesh.weight_maps["jaw_region"];
    let region = &model.jaw.as_ref().unwrap().region;
    let at = |v: u32| mesh.positions[head_index(&mesh, v)];
    let lips = (at(523) + at(474)) / 2.0;
    let from_box = |p: DVec3| ((p.x - lips.x).abs() - 0.2).max(0.0).hypot((0.054 - (p.y - lips.y)).max(0.0));
    let (mut raised, mut feathered) = (0, 0);
    for &(v, w) in region {
        let given = raw[v as usize];
        if from_box(mesh.positions[v as usize]) < 0.08 {
            feathered += usize::from(w < given - 0.01);
            continue;
        }
        assert!(w >= given - 1e-15, "vertex {v}: {w} < given {given}");
        if given >= 1.0 {
            assert_eq!(w, 1.0, "vertex {v}: the core moved");
        }
        raised += usize::from(w > given + 0.05);
    }
    assert!(raised > 20, "only {raised} weights raised by more than 0.05");
    assert!(feathered > 10, "only {feathered} weights faded beside the still box");
    // The under-chin slope beside the core keeps its sculpted weights (hm08 920, 913).
    for v in [920, 913] {
        let i = head_index(&mesh, v) as u32;
        let w = region.iter().find(|r| r.0 == i).unwrap().1;
        assert!((w - raw[i as usize]).abs() < 0.02, "hm08 {v}: {w} against {}", raw[i as usize]);
    }
}

#[test]
fn the_jaw_region_spreads_three_rings_into_the_skin_below_the_lips() {
    // The built-in rig's `spread`: weights 0 below the lips' meeting point within 3
    // edges of the given region join the smoothing, so the falloff under the chin is
    // longer; above the lips the region keeps the given edge.
    let (mesh, _, model) = setup();
    let raw = &mesh.weight_maps["jaw_region"];
    let region = &model.jaw.as_ref().unwrap().region;
    let at = |v: u32| mesh.positions[head_index(&mesh, v)];
    let lips = (at(523) + at(474)) / 2.0;
    // Rings of the given region, counted by hand over the mesh's edges.
    let edges = mesh.triangles();
    let mut ring = vec![u32::MAX; mesh.positions.len()];
    for (v, r) in ring.iter_mut().enumerate() {
        if raw[v] > 0.0 {
            *r = 0;
        }
    }
    for step in 1..=4 {
        for t in &edges {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                for (a, b) in [(a, b), (b, a)] {
                    if ring[a as usize] == step - 1 && ring[b as usize] == u32::MAX {
                        ring[b as usize] = step;
                    }
                }
            }
        }
    }
    let mut spread = 0;
    for &(v, w) in region {
        if raw[v as usize] == 0.0 {
            let p = mesh.positions[v as usize];
            assert!(p.y < lips.y, "vertex {v} above the lips joined the region ({w})");
            assert!((1..=3).contains(&ring[v as usize]), "vertex {v}: ring {}", ring[v as usize]);
            spread += 1;
        }
    }
    assert!(spread > 60, "only {spread} vertices spread into");
    // Under the chin (hm08 790 has weight 0 in the map, beside 789 at 0.05) the
    // region now reaches on, and the weights still fall away from the chin.
    let weight = |hm: u32| {
        let i = head_index(&mesh, hm) as u32;
        region.iter().find(|r| r.0 == i).map_or(0.0, |r| r.1)
    };
    assert!(raw[head_index(&mesh, 790)] == 0.0 && weight(790) > 0.0, "hm08 790: {}", weight(790));
    assert!(weight(786) > weight(789) && weight(789) > weight(790), "{} {} {}", weight(786), weight(789), weight(790));
}

#[test]
fn the_skin_above_the_lips_keeps_still_as_the_jaw_opens() {
    // The built-in rig's `still_above`: MakeHuman's map gives the upper lip's lining
    // (hm08 588) and the skin under the nose (hm08 307) jaw weights; within 20 mm
    // across of the lips' meeting point and more than 5.4 mm above it no vertex is in
    // the region, so at Table 3's 14.4° they stay where they rest, while the lower
    // lip (hm08 523) and the corners' lining (hm08 407, 2 mm above, 26 mm out) move.
    let (mesh, _, model) = setup();
    let at = |v: u32| mesh.positions[head_index(&mesh, v)];
    let lips = (at(523) + at(474)) / 2.0;
    let raw = &mesh.weight_maps["jaw_region"];
    let region = &model.jaw.as_ref().unwrap().region;
    for &(v, _) in region {
        let p = mesh.positions[v as usize];
        assert!((p.x - lips.x).abs() >= 0.2 || p.y - lips.y <= 0.054, "vertex {v} at {p} follows the jaw");
    }
    let posed = model.positions(&Pose { jaw_deg: 14.4, ..Pose::neutral(&model) });
    let moved = |v: u32| posed[head_index(&mesh, v)].distance(at(v)) * mesh.unit_m * 1000.0;
    for v in [588, 307] {
        assert!(raw[head_index(&mesh, v)] > 0.05, "hm08 {v}: the map moves it");
        assert_eq!(moved(v), 0.0, "hm08 {v} moved");
    }
    assert!(moved(523) > 5.0 && moved(407) > 0.5, "{} {}", moved(523), moved(407));
}

#[test]
fn the_jaw_turned_sideways_shears_the_skin_beside_the_still_upper_lip_gently() {
    // AU30 turns the lower lip with the jaw (8°) while the upper lip keeps still
    // (`still_above`). With the box's edge sharp, a vertex 2 mm below it moved 2 mm
    // sideways beside a still one and turned a thin triangle over on two girls of the
    // crowd (hm08 377); the built-in head moved a vertex 0.50 of its edge's length
    // beside a still one. `feather` fades the weights to 0 over 8 mm towards the box:
    // no vertex moves more than 0.35 of the length of an edge to a still vertex.
    let (mesh, _, model) = setup();
    let mut pose = Pose::neutral(&model);
    pose.motion.jaw_sideways_deg = 8.0;
    let posed = model.positions(&pose);
    let moved = |v: u32| posed[v as usize].distance(mesh.positions[v as usize]);
    let mut worst = (0.0, 0, 0);
    for t in mesh.triangles() {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            let (still, moving) = if moved(a) == 0.0 { (a, b) } else { (b, a) };
            if moved(still) == 0.0 && moved(moving) > 0.0 {
                let ratio = moved(moving) / mesh.positions[a as usize].distance(mesh.positions[b as usize]);
                if ratio > worst.0 {
                    worst = (ratio, still, moving);
                }
            }
        }
    }
    assert!(worst.0 > 0.0, "the turn moves the region");
    assert!(worst.0 <= 0.35, "vertex {} moves {:.2} of its edge to still vertex {}", worst.2, worst.0, worst.1);
}

#[test]
fn a_sphere_point_is_the_centre_of_its_group() {
    // `centre = { sphere = "eye_L" }`: the least-squares sphere of the group's
    // vertices, `eye_R` on the mirrored side; on the built-in head that is the eye
    // joint (MakeHuman's joint cube) to 0.01 mm.
    let mesh = Mesh::builtin_head();
    let rig = r#"
[[sphincter]]
muscle = "orbicularis_oculi_orbital"
side = "L"
centre = { sphere = "eye_L", offset = [0.01, 0.0, 0.0] }
x_axis = [1.0, 0.0, 0.0]
y_axis = [0.0, 1.0, 0.0]
lx = 0.45
ly = 0.36
depth = [-0.05, 0.5]
"#;
    let model = resolve_on_head(rig).unwrap();
    for (side, sign) in [("L", 1.0), ("R", -1.0)] {
        let g = mesh.group(&format!("eye_{side}")).unwrap();
        let pts = &mesh.positions[g.vertices.start as usize..g.vertices.end as usize];
        // The sphere through the eyeball's vertices, fitted here by its own normal
        // equations: the centre minimising Σ (|p − c|² − r²)², from the mean.
        let n = pts.len() as f64;
        let mean = pts.iter().sum::<DVec3>() / n;
        let q: Vec<DVec3> = pts.iter().map(|p| *p - mean).collect();
        let s2 = q.iter().map(|p| p.length_squared()).sum::<f64>() / n;
        let (mut m, mut b) = (glam::DMat3::ZERO, DVec3::ZERO);
        for p in &q {
            m += glam::DMat3::from_cols(*p * p.x, *p * p.y, *p * p.z);
            b += *p * (p.length_squared() - s2);
        }
        let centre = mean + (m * 2.0 / n).inverse() * (b / n);
        let muscle = &model.muscles[model.muscle_index(&format!("orbicularis_oculi_orbital_{side}")).unwrap()];
        let facebake::model::Shape::Sphincter(s) = &muscle.shape else { panic!("not a sphincter") };
        let want = centre + DVec3::new(sign * 0.01, 0.0, 0.0);
        assert!((s.centre - want).length() < 1e-9, "{side}: {} vs {want}", s.centre);
        let joint = mesh.joints[&format!("eye_{side}")];
        assert!((centre - joint).length() * mesh.unit_m < 1e-5, "{side}: the eye joint is off its eyeball");
    }
    let err = resolve_on_head(&rig.replace("eye_L", "eyeball")).unwrap_err();
    assert!(err.to_string().contains("no group `eyeball`"), "{err}");
}
