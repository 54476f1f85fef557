//! `cargo bench`: times the pipeline's stages on the built-in head in one run and
//! prints a table with ratios (median of several runs each).

use std::time::Instant;

use facebake::bake::clips::TimeChoice;
use facebake::bake::keys::Interpolation;
use facebake::bake::targets::{self, JawSteps, TargetSet};
use facebake::bake::{self, ClipSet, Settings};
use facebake::model::timing::Pattern;
use facebake::write::gltf::{self, Asset, SampledClip};

fn median_ms(runs: usize, mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..runs)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[runs / 2]
}

fn main() {
    let l = facebake::input::Inputs::default().load().expect("built-in inputs");
    let settings = Settings {
        sets: vec![TargetSet::Muscles, TargetSet::Facs, TargetSet::Expressions],
        clips: vec![ClipSet::Onsets, ClipSet::Emotions, ClipSet::Timelines],
        emotions: vec![],
        timelines: vec![("story".into(), bake::STORY.into())],
        pattern: Pattern::III,
        time: TimeChoice::Representative,
        intensity: 1.0,
        hold: 1.0,
        interpolation: Interpolation::Linear,
        key_tolerance: 2e-3,
        jaw_tolerance: 2.5e-4,
        check_rate: facebake::validate::SAMPLE_RATE,
    };
    let jaw = JawSteps::plan(&l.model, 14.4, 2.5e-4 * l.mesh.head_height());
    let planned = targets::plan(&l.model, &l.facs, &settings.sets, jaw).unwrap();
    let single = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let eval_par = median_ms(9, || drop(targets::evaluate(&l.model, &planned)));
    let eval_one = median_ms(9, || single.install(|| drop(targets::evaluate(&l.model, &planned))));
    let baked = bake::bake(&l.model, &l.facs, &l.mesh, &settings).unwrap();
    let bake_ms = median_ms(5, || drop(bake::bake(&l.model, &l.facs, &l.mesh, &settings).unwrap()));
    let build = |dense: bool| {
        let clips = baked
            .clips
            .iter()
            .map(|(clip, keys)| SampledClip { clip, keys, interpolation: Interpolation::Linear })
            .collect();
        gltf::build(&Asset { mesh: &l.mesh, targets: &baked.targets, clips, provenance: serde_json::json!({}), dense })
    };
    let sparse_ms = median_ms(5, || drop(build(false)));
    let dense_ms = median_ms(5, || drop(build(true)));
    let (sparse_bytes, dense_bytes) = (build(false).1.len(), build(true).1.len());
    let dir = std::env::temp_dir().join(format!("facebake-bench-{}", std::process::id()));
    let path = dir.join("bench.glb");
    let options = bake::WriteOptions { format: bake::Format::Glb, interpolation: Interpolation::Linear, dense: false };
    bake::write(&path, options, &l.mesh, &baked, bake::provenance(&l, &baked, &settings)).unwrap();
    let validate_ms = median_ms(3, || assert!(facebake::validate::validate_file(&path, &l).unwrap().passed));
    std::fs::remove_dir_all(&dir).unwrap();

    println!(
        "facebake pipeline on the built-in head ({} vertices, {} targets, {} clips), {} threads",
        l.mesh.positions.len(),
        baked.targets.len(),
        baked.clips.len(),
        rayon::current_num_threads()
    );
    println!("{:<46} {:>10} {:>10}", "stage", "ms", "ratio");
    println!("{:<46} {:>10.2} {:>10}", "evaluate all targets, 1 thread", eval_one, "1.00");
    println!("{:<46} {:>10.2} {:>10.2}", "evaluate all targets, rayon", eval_par, eval_one / eval_par);
    println!("{:<46} {:>10.2} {:>10}", "bake: targets + clip sampling", bake_ms, "");
    println!("{:<46} {:>10.2} {:>10}", "glTF build, sparse targets", sparse_ms, "1.00");
    println!("{:<46} {:>10.2} {:>10.2}", "glTF build, dense targets", dense_ms, dense_ms / sparse_ms);
    println!("{:<46} {:>10.2} {:>10}", "validate (re-import, all targets and clips)", validate_ms, "");
    println!("{:<46} {:>10.2} {:>10}", "buffer MB, sparse", sparse_bytes as f64 / 1e6, "1.00");
    println!(
        "{:<46} {:>10.2} {:>10.2}",
        "buffer MB, dense",
        dense_bytes as f64 / 1e6,
        dense_bytes as f64 / sparse_bytes as f64
    );
}
