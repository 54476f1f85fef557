//! `cargo bench`: times the pipeline's stages on the built-in head in one run, with
//! one thread and with every thread of the machine, and prints a table (median of
//! several runs each), beside the NumPy peer (`tools/numpy_peer.py`, run from the
//! venv `target/venv` when it exists) timed in the same run.

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use glam::Vec3;

use facebake::bake::keys::Interpolation;
use facebake::bake::targets::{self, JawSteps};
use facebake::bake::{self, ClipSet, Settings};
use facebake::input::Loaded;
use facebake::model::{Blend, FaceModel, Pose};
use facebake::validate::{self, read};
use facebake::write::gltf::{self, Asset, SampledClip};

/// Contraction of every muscle and jaw angle of the "full pose".
const FULL_K: f64 = 0.3;
const FULL_JAW_DEG: f64 = 10.0;

fn median_ms(runs: usize, f: impl FnMut()) -> f64 {
    median_and_best_ms(runs, f).0
}

/// The median and the fastest of `runs` timings, ms (the fastest is the run least
/// disturbed by other work on the machine).
fn median_and_best_ms(runs: usize, mut f: impl FnMut()) -> (f64, f64) {
    let mut t: Vec<f64> = (0..runs)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    (t[runs / 2], t[0])
}

/// CPU time of this process so far (every thread, user + system), ms; Linux
/// `/proc/self/stat`, in clock ticks of 10 ms.
fn cpu_ms() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let fields: Vec<&str> = stat.rsplit(')').next().unwrap_or("").split_whitespace().collect();
    let ticks = |i: usize| fields.get(i).and_then(|f| f.parse::<f64>().ok()).unwrap_or(f64::NAN);
    (ticks(11) + ticks(12)) * 10.0
}

/// Peak resident memory of this process so far, MB (Linux `VmHWM`).
fn peak_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    Some(line.split_whitespace().nth(1)?.parse::<f64>().ok()? / 1e3)
}

/// Every muscle at `FULL_K`, the jaw at `FULL_JAW_DEG`.
fn full_pose(model: &FaceModel) -> Pose {
    Pose { contraction: vec![FULL_K; model.muscles.len()], jaw_deg: FULL_JAW_DEG, motion: Default::default() }
}

/// The NumPy peer's JSON line, or why it did not run.
fn numpy_peer(l: &Loaded, dir: &Path) -> Result<serde_json::Value, String> {
    let python = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/venv/bin/python");
    if !python.exists() {
        return Err("no target/venv (python3 -m venv target/venv && target/venv/bin/pip install numpy)".into());
    }
    let rig = dir.join("rig.json");
    std::fs::write(&rig, serde_json::to_string(&l.model).expect("model serialises")).map_err(|e| e.to_string())?;
    let (rest, posed) = (dir.join("rest.obj"), dir.join("pose.obj"));
    facebake::write::obj::write(&rest, &l.mesh, &l.model.rest, "rest").map_err(|e| e.to_string())?;
    facebake::write::obj::write(&posed, &l.mesh, &l.model.positions(&full_pose(&l.model)), "full pose")
        .map_err(|e| e.to_string())?;
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/numpy_peer.py");
    let out = Command::new(python)
        .arg(script)
        .args([&rig, &rest])
        .arg(l.mesh.unit_m.to_string())
        .arg(&posed)
        .args([FULL_K.to_string(), FULL_JAW_DEG.to_string(), "21".into()])
        .output()
        .map_err(|e| e.to_string())?;
    if !out.status.success() {
        return Err(String::from_utf8_lossy(&out.stderr).into_owned());
    }
    serde_json::from_slice(&out.stdout).map_err(|e| e.to_string())
}

fn main() {
    let threads = rayon::current_num_threads();
    if std::env::args().any(|a| a == "fit") {
        fit_head(threads);
        return;
    }
    let l = facebake::input::Inputs::default().load().expect("built-in inputs");
    let settings = Settings::default();
    let single = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    // (stage, wall ms with 1 thread, with all threads, CPU ms per run with all).
    let mut rows: Vec<(String, f64, f64, f64)> = Vec::new();
    let mut both = |name: &str, runs: usize, f: &(dyn Fn() + Sync)| {
        let one = median_ms(runs, || single.install(f));
        let cpu = cpu_ms();
        let all = median_ms(runs, f);
        rows.push((name.to_string(), one, all, (cpu_ms() - cpu) / runs as f64));
    };

    // The model.
    let model = &l.model;
    let pose = full_pose(model);
    let without_jaw = Pose { jaw_deg: 0.0, ..pose.clone() };
    let evaluations: usize = model.muscles.iter().map(|m| m.vertices.len()).sum();
    let muscles_ms = median_ms(51, || drop(model.displacements(&without_jaw)));
    let pose_ms = median_ms(51, || drop(model.displacements(&pose)));
    let mut blend = Blend::new(model).expect("fewer than 65,536 muscles");
    let mut blended = vec![Vec3::ZERO; model.rest.len()];
    let combined_ms =
        single.install(|| median_ms(51, || blend.displacements(&pose.contraction, FULL_JAW_DEG, &mut blended)));
    let mut jaw = Vec::new();
    let levers = model.jaw_levers().expect("the built-in rig has a jaw");
    let jaw_field_ms = median_ms(51, || model.jaw_field(FULL_JAW_DEG, &mut jaw));
    let jaw_levers_ms = median_ms(51, || levers.field(FULL_JAW_DEG, &mut jaw));
    both("unit fields of every muscle (once per validation)", 21, &|| drop(model.unit_fields()));

    // The bake.
    let jaw_steps = JawSteps::plan(model, 14.4, 2.5e-4 * l.mesh.head_height());
    let planned = targets::plan(model, &l.facs, &settings.sets, jaw_steps).unwrap();
    both("bake: evaluate all targets", 9, &|| drop(targets::evaluate(model, &planned)));
    both("bake: targets + clip keys", 5, &|| drop(bake::bake(model, &l.facs, &l.mesh, &settings).unwrap()));
    let baked = bake::bake(model, &l.facs, &l.mesh, &settings).unwrap();
    let build = |dense: bool| {
        let clips = baked
            .clips
            .iter()
            .map(|(clip, keys)| SampledClip { clip, keys, interpolation: Interpolation::Linear })
            .collect();
        gltf::build(&Asset { mesh: &l.mesh, targets: &baked.targets, clips, provenance: serde_json::json!({}), dense })
    };
    both("bake: the mouth's cavity colour (palette::cavity_vertices, 26 views)", 5, &|| {
        drop(facebake::write::palette::cavity_vertices(&l.mesh))
    });
    both("bake: glTF build, sparse targets", 5, &|| drop(build(false)));
    both("bake: glTF build, dense targets", 5, &|| drop(build(true)));
    let (sparse_bytes, dense_bytes) = (build(false).1.len(), build(true).1.len());
    let dir = std::env::temp_dir().join(format!("facebake-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bench.glb");
    let options = bake::WriteOptions {
        format: bake::Format::Glb,
        interpolation: Interpolation::Linear,
        dense: false,
        origin: bake::Origin::Keep,
        compress: None,
    };
    let write = || drop(bake::write(&path, options, &l.mesh, &baked, bake::provenance(&l, &baked, &settings)).unwrap());
    both("bake: glTF build + write .glb", 5, &write);
    let file_bytes = std::fs::metadata(&path).unwrap().len();
    let inspect_options = |clips: Vec<ClipSet>| facebake::inspect::InspectOptions {
        settings: Settings { clips, ..settings.clone() },
        pairs: facebake::inspect::sculpt::PairsFile::builtin(),
        gates: facebake::inspect::Gate::ALL.to_vec(),
    };
    let (no_clips, with_clips) = (inspect_options(vec![]), inspect_options(settings.clips.clone()));
    let inspect_shapes_ms = median_ms(3, || drop(facebake::inspect::inspect(&l, &no_clips).unwrap()));
    let inspect_all_ms = median_ms(3, || drop(facebake::inspect::inspect(&l, &with_clips).unwrap()));

    // Previews: the ambient occlusion of one pose (26 depth buffers of the posed head).
    let (posed, triangles) = (model.positions(&pose), l.mesh.triangles());
    let normals = l.mesh.vertex_normals(&posed);
    for pixels in [64, 128] {
        let occlusion = || drop(facebake::render::ortho::ambient_occlusion(&posed, &normals, &triangles, pixels));
        both(&format!("render: ambient occlusion of a pose, {pixels}² views"), 5, &occlusion);
    }

    // Validation.
    both("validate: re-import (gltf crate)", 5, &|| drop(read::read(&path).unwrap()));
    let imported = read::read(&path).unwrap();
    both("validate: compare with the model", 5, &|| {
        assert!(validate::validate_imported(&imported, &path, &l).unwrap().passed)
    });
    both("validate: whole (re-import + compare)", 5, &|| assert!(validate::validate_file(&path, &l).unwrap().passed));
    let peak = peak_mb();
    let peer = numpy_peer(&l, &dir);
    std::fs::remove_dir_all(&dir).unwrap();
    let recognise_ms = median_ms(5, || drop(facebake::input::hm08::recognise(&l.mesh, None, false).unwrap()));

    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "facebake pipeline on the built-in head ({} vertices, {} targets, {} clips), {threads} threads, load average {}",
        l.mesh.positions.len(),
        baked.targets.len(),
        baked.clips.len(),
        load.split_whitespace().next().unwrap_or("?")
    );
    println!();
    println!("| model (1 thread) | ms | rate |");
    println!("|---|---|---|");
    println!(
        "| every muscle at k = {FULL_K} (eqs. 1-4, {evaluations} vertex-muscle evaluations) | {muscles_ms:.3} | {:.1} M evaluations/s |",
        evaluations as f64 / muscles_ms / 1e3
    );
    println!("| full pose: every muscle + jaw {FULL_JAW_DEG}° (eqs. 1-5) | {pose_ms:.3} | {:.0} fps |", 1e3 / pose_ms);
    println!(
        "| full pose from unit fields (`Blend`: Σ k·field + eq. 5 by levers, float32) | {combined_ms:.3} | {:.0} fps |",
        1e3 / combined_ms
    );
    let jaw_vertices = model.jaw_vertices().count();
    println!(
        "| jaw at {FULL_JAW_DEG}° (eq. 5, {jaw_vertices} vertices), `jaw_field` | {jaw_field_ms:.4} | {:.0} M vertices/s |",
        jaw_vertices as f64 / jaw_field_ms / 1e3
    );
    println!(
        "| the same by `JawLevers` (as validation evaluates it per distinct angle) | {jaw_levers_ms:.4} | {:.0} M vertices/s |",
        jaw_vertices as f64 / jaw_levers_ms / 1e3
    );
    match &peer {
        Ok(p) => {
            let (np_pose, np_fields) =
                (p["pose_ms"].as_f64().unwrap_or(f64::NAN), p["unit_fields_ms"].as_f64().unwrap_or(f64::NAN));
            println!(
                "| NumPy {} peer: full pose (same equations; deviation {:.1e} mm) | {np_pose:.3} | facebake {:.1}× faster |",
                p["numpy"].as_str().unwrap_or("?"),
                p["max_deviation_mm"].as_f64().unwrap_or(f64::NAN),
                np_pose / pose_ms
            );
            println!(
                "| NumPy peer: full pose from unit fields | {np_fields:.3} | facebake {:.1}× faster |",
                np_fields / combined_ms
            );
        }
        Err(why) => println!("| NumPy peer: not run ({}) | | |", why.trim()),
    }
    println!();
    println!("| stage | ms, 1 thread | ms, {threads} threads | speed-up | CPU ms, {threads} threads |");
    println!("|---|---|---|---|---|");
    for (name, one, all, cpu) in &rows {
        println!("| {name} | {one:.2} | {all:.2} | {:.2} | {cpu:.0} |", one / all);
    }
    println!("| input: recognise hm08 by topology (the head as --mesh) | {recognise_ms:.2} | | | |");
    println!("| inspect: targets, expressions, emotions | | {inspect_shapes_ms:.2} | | |");
    println!("| inspect: + every clip sample | | {inspect_all_ms:.2} | | |");
    println!();
    println!("| output | MB |");
    println!("|---|---|");
    println!("| buffer, sparse targets | {:.2} |", sparse_bytes as f64 / 1e6);
    println!(
        "| buffer, dense targets | {:.2} ({:.2}×) |",
        dense_bytes as f64 / 1e6,
        dense_bytes as f64 / sparse_bytes as f64
    );
    println!("| .glb file | {:.2} |", file_bytes as f64 / 1e6);
    if let Some(mb) = peak {
        println!("| peak resident memory of the benchmark | {mb:.0} |");
    }
    target_growth(&l, &planned, &baked.targets);
    subdivided_heads(&settings, &single, threads);
    fit_head(threads);
}

/// Cost against the number of targets on the built-in head: evaluating the first
/// quarter, half and all of the planned targets, and the glTF build of those
/// targets (no clips), with the growth exponent per step against the work, the
/// (vertex, target) pairs the targets move (log time ratio / log pair ratio): the
/// targets differ in size (one muscle, an expression), so a step that doubles the
/// targets does not double the work.
fn target_growth(
    l: &Loaded,
    planned: &[(String, facebake::bake::targets::TargetSet, Pose)],
    baked: &[targets::Target],
) {
    println!();
    println!("| targets | moved (vertex, target) pairs | evaluate ms | exponent (per pair) | glTF build ms | exponent (per pair) |");
    println!("|---|---|---|---|---|---|");
    let mut before: Option<(f64, f64, f64)> = None;
    for n in [planned.len() / 4, planned.len() / 2, planned.len()] {
        let eval_ms = median_ms(9, || drop(targets::evaluate(&l.model, &planned[..n])));
        let asset = Asset {
            mesh: &l.mesh,
            targets: &baked[..n],
            clips: Vec::new(),
            provenance: serde_json::json!({}),
            dense: false,
        };
        let build_ms = median_ms(5, || drop(gltf::build(&asset)));
        let pairs = baked[..n].iter().map(|t| t.field.vertices.len()).sum::<usize>() as f64;
        let exponent = |t: f64, t0: f64, p0: f64| format!("{:.2}", (t / t0).ln() / (pairs / p0).ln());
        let (ee, be) = match before {
            Some((n0, e0, b0)) => (exponent(eval_ms, e0, n0), exponent(build_ms, b0, n0)),
            None => (String::new(), String::new()),
        };
        println!("| {n} | {pairs} | {eval_ms:.2} | {ee} | {build_ms:.2} | {be} |");
        before = Some((pairs, eval_ms, build_ms));
    }
}

/// `--subdivide N` for N = 0..=4 (4,832 to 1.2 M vertices; each head loaded once
/// for its pose rows, level 4's load timed once): load + subdivide + resolve the
/// rig, evaluating every target, with the growth exponent per level (log time
/// ratio / log vertex ratio) against the level before; then the full pose (every
/// muscle at `FULL_K`, the jaw at `FULL_JAW_DEG`) in frames per second, by the
/// equations (`FaceModel::displacements`) and from unit fields (`Blend`), with 1
/// thread and with all: median (fastest) of the runs.
fn subdivided_heads(settings: &Settings, single: &rayon::ThreadPool, threads: usize) {
    let mut growth = Vec::new();
    let mut poses = Vec::new();
    let mut before: Option<(f64, f64, f64)> = None;
    for level in 0..=4u8 {
        let (runs, pose_runs) = match level {
            0..=2 => (5, 21),
            3 => (3, 5),
            _ => (1, 3),
        };
        let inputs = facebake::input::Inputs { subdivide: level, ..Default::default() };
        let load_ms = if runs > 1 { median_ms(runs, || drop(inputs.load().unwrap())) } else { f64::NAN };
        let start = Instant::now();
        let l = inputs.load().unwrap();
        let load_ms = if runs > 1 { load_ms } else { start.elapsed().as_secs_f64() * 1e3 };
        let jaw_steps = JawSteps::plan(&l.model, 14.4, 2.5e-4 * l.mesh.head_height());
        let planned = targets::plan(&l.model, &l.facs, &settings.sets, jaw_steps).unwrap();
        let eval_ms = median_ms(runs.max(3), || drop(targets::evaluate(&l.model, &planned)));
        let n = l.mesh.positions.len() as f64;
        let exponent = |t: f64, t0: f64, n0: f64| format!("{:.2}", (t / t0).ln() / (n / n0).ln());
        let (le, ee) = match before {
            Some((n0, l0, e0)) => (exponent(load_ms, l0, n0), exponent(eval_ms, e0, n0)),
            None => (String::new(), String::new()),
        };
        growth.push(format!("| {level} | {n} | {load_ms:.1} | {le} | {eval_ms:.1} | {ee} |"));
        before = Some((n, load_ms, eval_ms));

        let model = &l.model;
        let pose = full_pose(model);
        let evaluations: usize = model.muscles.iter().map(|m| m.vertices.len()).sum();
        // Timed inside the one-thread pool: no hand-over to it per run.
        let direct_one = single.install(|| median_and_best_ms(pose_runs, || drop(model.displacements(&pose))));
        let direct_all = median_and_best_ms(pose_runs, || drop(model.displacements(&pose)));
        let mut blend = Blend::new(model).expect("fewer than 65,536 muscles");
        let mut out = vec![Vec3::ZERO; model.rest.len()];
        let mut blended = || blend.displacements(&pose.contraction, FULL_JAW_DEG, &mut out);
        let blend_one = single.install(|| median_and_best_ms(pose_runs * 5, &mut blended));
        let blend_all = median_and_best_ms(pose_runs * 5, &mut blended);
        let deviation = facebake::model::blend::deviation(&out, &model.displacements(&pose));
        let fps = |(median, best): (f64, f64)| format!("{:.0} ({:.0})", 1e3 / median, 1e3 / best);
        poses.push(format!(
            "| {level} | {n} | {:.2} M | {} | {} | {} | {} | {:.0} | {deviation:.0e} |",
            evaluations as f64 / 1e6,
            fps(direct_one),
            fps(direct_all),
            fps(blend_one),
            fps(blend_all),
            blend.bytes_per_vertex()
        ));
    }
    println!();
    println!("| --subdivide | vertices | load + subdivide + rig ms | exponent | evaluate all targets ms | exponent |");
    println!("|---|---|---|---|---|---|");
    growth.iter().for_each(|r| println!("{r}"));
    println!();
    println!(
        "| --subdivide | vertices | vertex-muscle evaluations | eqs. 1-5 fps (best), 1 thread | {threads} threads | Σ k·unit field + eq. 5 (`Blend`) fps (best), 1 thread | {threads} threads | `Blend` bytes/vertex | `Blend` deviation (of largest) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    poses.iter().for_each(|r| println!("{r}"));
}

/// `facebake fit` (similarity, spline, non-rigid ICP, the rig carried) of the
/// built-in head subdivided once and twice (~19 k and ~76 k vertices), landmarks
/// given as positions, and turned with no landmarks (the pose found from the
/// surface, then the fit), with the growth exponent against the vertex count (log time
/// ratio / log vertex ratio). `cargo bench --bench pipeline -- fit` runs this table
/// alone.
fn fit_head(threads: usize) {
    use facebake::fit::landmarks::{LandmarkFile, Point, SET};
    use facebake::input::mesh::Mesh;
    let plain = Mesh::from_obj_text(facebake::input::mesh::BUILTIN_OBJ, "head.obj", 0.1).expect("head");
    let head = Mesh::builtin_head();
    let ids = head.hm08_index.as_ref().expect("hm08");
    let points = SET
        .iter()
        .map(|l| {
            let v = ids.iter().position(|&i| i == l.hm08).expect("landmark");
            (l.name.to_string(), Point::Xyz(head.positions[v].to_array()))
        })
        .collect();
    let file = LandmarkFile { format: "facebake-landmarks-1".into(), points, parts: Default::default() };
    let facs = facebake::input::facs::Facs::builtin();
    println!();
    println!("| fit ({threads} threads) | vertices | ms | CPU ms | exponent (per vertex) |");
    println!("|---|---|---|---|---|");
    let mut before: Option<(f64, f64)> = None;
    for level in [1, 2] {
        let fine = facebake::input::subdivide::subdivide(&plain, level).expect("subdivides");
        let cpu = cpu_ms();
        let ms = median_ms(3, || {
            facebake::fit::fit(&fine, &file, "bench", &facs).expect("fits");
        });
        let cpu = (cpu_ms() - cpu) / 3.0;
        let n = fine.positions.len() as f64;
        let exponent = before.map_or(String::new(), |(t0, n0)| format!("{:.2}", (ms / t0).ln() / (n / n0).ln()));
        println!(
            "| `facebake fit`: the built-in head subdivided {level}×, 30 landmarks | {n} | {ms:.0} | {cpu:.0} | {exponent} |"
        );
        before = Some((ms, n));
    }
    // With no landmarks: the pose from the surface (autolandmarks), on the head
    // turned and moved so that it starts from none of the search's starts.
    let turn = glam::DQuat::from_axis_angle(glam::DVec3::new(-0.5, 0.2, 1.0).normalize(), 2.6);
    let mut before: Option<(f64, f64)> = None;
    for level in [1, 2] {
        let mut fine = facebake::input::subdivide::subdivide(&plain, level).expect("subdivides");
        fine.positions.iter_mut().for_each(|p| *p = turn * *p + glam::DVec3::new(-3.0, 25.0, 6.0));
        let cpu = cpu_ms();
        let ms = median_ms(3, || {
            let (found, _) = facebake::fit::autolandmarks::complete(&fine, None, "bench").expect("finds the pose");
            facebake::fit::fit(&fine, &found, "bench", &facs).expect("fits");
        });
        let cpu = (cpu_ms() - cpu) / 3.0;
        let n = fine.positions.len() as f64;
        let exponent = before.map_or(String::new(), |(t0, n0)| format!("{:.2}", (ms / t0).ln() / (n / n0).ln()));
        println!(
            "| `facebake fit`: the built-in head subdivided {level}×, turned, no landmarks | {n} | {ms:.0} | {cpu:.0} | {exponent} |"
        );
        before = Some((ms, n));
    }
}
