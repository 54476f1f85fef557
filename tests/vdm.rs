//! `facebake vdm` end to end: the EXR is read back (exr crate), sampled bilinearly
//! at every skin face corner's UV, and compared with that vertex's displacement
//! evaluated directly by the model.
//!
//! Tolerance: a bilinear fetch at a vertex blends the four texels around it, whose
//! centres lie within √2 texels of it; each holds the displacement interpolated at
//! its centre (or, outside the island, dilated from neighbours a texel further).
//! So the error is bounded by the displacement's gradient in UV around the vertex
//! (the largest |Δd| / |Δuv| over the edges of it and its neighbours) times 3 texels, plus the sample
//! type's rounding (half: 2⁻¹¹ relative), plus 1 µm where another island's texels
//! fall inside the fetch; at most 0.2 % of the corners (seams) may exceed that
//! bound, by at most 20 µm.

use std::path::Path;
use std::process::Command;

use facebake::input::facs::Facs;
use facebake::input::mesh::Mesh;
use facebake::input::rig;
use facebake::write::vdm;
use glam::DVec3;

/// Where another UV island lies within a vertex's bilinear footprint, its texels
/// (or their dilation) take part in the fetch: allowed up to 1 µm everywhere...
const NEIGHBOUR_ISLAND: f64 = 1e-6;
/// ...and up to 20 µm more at no more than 0.2 % of the corners (seams where a
/// moving island abuts a still one within a texel or two).
const SEAM: f64 = 20e-6;

fn run_vdm(args: &[&str], name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("facebake-vdm-{}-{name}", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_facebake")).arg("vdm").args(args).arg("-o").arg(&dir).output().unwrap();
    assert!(out.status.success(), "vdm {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    dir
}

/// Displacement of the target in metres, per vertex, from direct evaluation.
fn expected(target: &str) -> (Mesh, Vec<DVec3>) {
    let mesh = Mesh::builtin_head();
    let facs = Facs::builtin();
    let model = rig::resolve(&rig::RigFile::builtin(), "built-in rig", &mesh, &facs).unwrap();
    let builder = facebake::model::pose::PoseBuilder::new(&model, &facs);
    let pose = match target {
        "EXPR_happiness" => builder.expression("happiness", 1.0).unwrap().build(),
        _ => panic!("the test knows EXPR_happiness only"),
    };
    let d = model.displacements(&pose).iter().map(|d| *d * mesh.unit_m).collect();
    (mesh, d)
}

fn check(dir: &Path, target: &str, half: bool, tangent: bool) {
    let map = vdm::read(&dir.join(format!("{target}.vdm.exr"))).unwrap();
    assert_eq!(map.resolution, 512);
    let side: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join(format!("{target}.vdm.json"))).unwrap()).unwrap();
    assert_eq!(side["target"], target);
    assert_eq!(side["units"], "metres");
    let (mesh, d) = expected(target);
    let frames = vdm::tangent_frames(&mesh);
    let stored: Vec<DVec3> = if tangent {
        d.iter().zip(&frames).map(|(d, [t, b, n])| DVec3::new(d.dot(*t), d.dot(*b), d.dot(*n))).collect()
    } else {
        d.clone()
    };
    let skin = mesh.group("skin").unwrap().faces.clone();
    let texel = 1.0 / map.resolution as f64;
    let uv = |c: usize| {
        let [u, v] = mesh.uvs[mesh.corner_uv[c] as usize];
        (u as f64, 1.0 - v as f64)
    };
    // Per UV point: the gradient over its edges, then the largest over its
    // neighbours too (texels may lie in triangles smaller than a texel).
    let faces = skin.start as usize..skin.end as usize;
    let corners_of =
        |f: usize| -> Vec<usize> { (mesh.face_start[f] as usize..mesh.face_start[f + 1] as usize).collect() };
    let mut edges: Vec<(usize, usize)> = Vec::new();
    for f in faces.clone() {
        let cs = corners_of(f);
        for i in 0..cs.len() {
            edges.push((cs[i], cs[(i + 1) % cs.len()]));
        }
    }
    let key = |c: usize| mesh.corner_uv[c] as usize;
    let mut g1 = vec![0.0f64; mesh.uvs.len()];
    for &(a, b) in &edges {
        let (ua, ub) = (uv(a), uv(b));
        let duv = ((ua.0 - ub.0).powi(2) + (ua.1 - ub.1).powi(2)).sqrt().max(1e-9);
        let g = (stored[mesh.corner_vertex[a] as usize] - stored[mesh.corner_vertex[b] as usize]).length() / duv;
        g1[key(a)] = g1[key(a)].max(g);
        g1[key(b)] = g1[key(b)].max(g);
    }
    let mut g2 = g1.clone();
    for &(a, b) in &edges {
        g2[key(a)] = g2[key(a)].max(g1[key(b)]);
        g2[key(b)] = g2[key(b)].max(g1[key(a)]);
    }
    let (mut worst, mut checked, mut moved, mut over) = (0.0f64, 0, 0, 0);
    for f in faces {
        for c in corners_of(f) {
            let v = mesh.corner_vertex[c] as usize;
            let (u, vv) = uv(c);
            let s = vdm::sample(&map, u, vv);
            let got = DVec3::new(s[0] as f64, s[1] as f64, s[2] as f64);
            let rounding = if half { stored[v].length() * 2f64.powi(-11) * 2.0 } else { 1e-7 };
            let tolerance = g2[key(c)] * 3.0 * texel + rounding + NEIGHBOUR_ISLAND;
            let err = (got - stored[v]).length();
            assert!(
                err <= tolerance + SEAM,
                "vertex {v} at uv ({u:.4}, {vv:.4}): error {err:.3e} m > {:.3e} m",
                tolerance + SEAM
            );
            over += (err > tolerance) as usize;
            worst = worst.max(err);
            checked += 1;
            moved += (stored[v].length() > 1e-4) as usize;
        }
    }
    assert!(checked > 10_000 && moved > 500, "{checked} corners, {moved} moving");
    assert!(over * 500 <= checked, "{over} of {checked} corners beyond the gradient bound");
    eprintln!("{target} half={half} tangent={tangent}: {checked} corners, {over} beyond the gradient bound, worst error {:.4} mm", worst * 1e3);
}

#[test]
fn object_space_float_round_trip() {
    let dir = run_vdm(&["--target", "EXPR_happiness", "--resolution", "512"], "float");
    check(&dir, "EXPR_happiness", false, false);
}

#[test]
fn tangent_space_half_round_trip() {
    let dir = run_vdm(
        &["--target", "EXPR_happiness", "--resolution", "512", "--precision", "half", "--space", "tangent"],
        "half",
    );
    check(&dir, "EXPR_happiness", true, true);
}

#[test]
fn unknown_target_is_an_input_error() {
    let out = Command::new(env!("CARGO_BIN_EXE_facebake"))
        .args(["vdm", "--target", "AU99_nothing", "-o"])
        .arg(std::env::temp_dir())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("AU99_nothing"));
}
