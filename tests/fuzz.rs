//! Fuzzing the text readers with fixed-seed generators (the same cases every run):
//! the OBJ reader, and the rig, FACS and timeline TOML formats, each from parsing
//! through resolving (rig on the built-in head, tables, a timeline's clip). No input
//! may panic; one that does is kept in `tests/corpus/regressions/` and replayed
//! first on every later run.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use facebake::bake::{self, Settings};
use facebake::input::facs::Facs;
use facebake::input::mesh::Mesh;
use facebake::input::rig::{self, RigFile};
use facebake::input::timeline::Timeline;

const RIG: &str = include_str!("../assets/hm08.rig.toml");
const FACS: &str = include_str!("../assets/facs.toml");
const STORY: &str = include_str!("../assets/story.timeline.toml");

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        self.0 >> 33
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    fn pick<'a>(&mut self, from: &[&'a str]) -> &'a str {
        from[self.below(from.len())]
    }
}

/// Numbers and words that break readers.
const HOSTILE: [&str; 22] = [
    "0",
    "-0.0",
    "-1",
    "1e308",
    "-1e308",
    "1e-320",
    "nan",
    "inf",
    "-inf",
    "4294967296",
    "18446744073709551616",
    "1e12",
    "3600",
    "3600.5",
    "89",
    "90.0001",
    "10.5",
    "\"\"",
    "\"skin\"",
    "[]",
    "{}",
    "true",
];

/// `text` with 1–3 changes: a number or value replaced by a hostile one, a line
/// removed or doubled.
fn mutate_toml(text: &str, rng: &mut Rng) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for _ in 0..1 + rng.below(3) {
        let i = rng.below(lines.len());
        match rng.below(5) {
            0 => {
                lines.remove(i);
            }
            1 => {
                let copy = lines[i].clone();
                lines.insert(i, copy);
            }
            _ => {
                // Replace one token after a `=` or inside a list.
                let line = lines[i].clone();
                let cuts: Vec<usize> = line
                    .char_indices()
                    .filter(|(_, c)| *c == '=' || *c == ',' || *c == '[')
                    .map(|(k, _)| k + 1)
                    .collect();
                if let Some(&at) = cuts.get(rng.below(cuts.len())) {
                    let rest = &line[at..];
                    let end = rest.find([',', ']', '}', '#']).unwrap_or(rest.len());
                    lines[i] = format!("{} {}{}", &line[..at], rng.pick(&HOSTILE), &rest[end..]);
                }
            }
        }
    }
    lines.join("\n")
}

/// A random OBJ: vertices with hostile coordinates, faces with hostile indices.
fn random_obj(rng: &mut Rng) -> String {
    let mut s = String::new();
    let numbers = ["0", "1", "-1", "0.5", "1e308", "nan", "inf", "-0", "1e-300", "x"];
    let indices = ["1", "2", "3", "4", "0", "-1", "-5", "99999999999", "1/1", "2//2", "1/2/3", "a"];
    for _ in 0..rng.below(40) {
        match rng.below(8) {
            0..=2 => s += &format!("v {} {} {}\n", rng.pick(&numbers), rng.pick(&numbers), rng.pick(&numbers)),
            3 => s += &format!("vt {} {}\n", rng.pick(&numbers), rng.pick(&numbers)),
            4 => s += &format!("g {}\n", rng.pick(&["skin", "eye_L", "", "a b"])),
            5 => s += "mtllib x.mtl\nusemtl m\n",
            _ => {
                let n = 1 + rng.below(5);
                let f: Vec<&str> = (0..n).map(|_| rng.pick(&indices)).collect();
                s += &format!("f {}\n", f.join(" "));
            }
        }
    }
    s
}

fn regressions() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus/regressions")
}

/// Runs `cases` generated inputs (and every kept regression file ending in `ext`)
/// through `read`; keeps and reports any that panic.
fn fuzz(ext: &str, cases: usize, seed: u64, generate: impl Fn(&mut Rng) -> String, read: impl Fn(&str)) {
    let start = Instant::now();
    let mut inputs: Vec<String> = std::fs::read_dir(regressions())
        .map(|d| {
            d.filter_map(|e| e.ok())
                .filter(|e| e.file_name().to_string_lossy().ends_with(ext))
                .filter_map(|e| std::fs::read_to_string(e.path()).ok())
                .collect()
        })
        .unwrap_or_default();
    let mut rng = Rng(seed);
    inputs.extend((0..cases).map(|_| generate(&mut rng)));
    let mut crashed = Vec::new();
    for (i, text) in inputs.iter().enumerate() {
        if std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| read(text))).is_err() {
            let keep = regressions().join(format!("fuzz_{seed}_{i}{ext}"));
            std::fs::create_dir_all(regressions()).unwrap();
            std::fs::write(&keep, text).unwrap();
            crashed.push(keep.display().to_string());
        }
    }
    assert!(crashed.is_empty(), "inputs that crashed (kept): {crashed:?}");
    assert!(start.elapsed() < Duration::from_secs(120), "{ext}: took {:?}", start.elapsed());
}

#[test]
fn fuzzed_objs_never_crash() {
    fuzz(".obj", 20_000, 1, random_obj, |text| {
        for unit in [1.0, 0.1, 0.0, f64::NAN] {
            let _ = Mesh::from_obj_text(text, "fuzz.obj", unit);
        }
    });
}

#[test]
fn fuzzed_rigs_never_crash() {
    let mesh = Mesh::builtin_head();
    let facs = Facs::builtin();
    fuzz(
        ".rig.toml",
        1500,
        2,
        |rng| mutate_toml(RIG, rng),
        |text| {
            if let Ok(file) = RigFile::from_toml(text, "fuzz.rig.toml") {
                let _ = rig::resolve(&file, "fuzz.rig.toml", &mesh, &facs);
            }
        },
    );
}

#[test]
fn fuzzed_facs_tables_never_crash() {
    let mesh = Mesh::builtin_head();
    let rig_file = RigFile::builtin();
    fuzz(
        ".facs.toml",
        1500,
        3,
        |rng| mutate_toml(FACS, rng),
        |text| {
            let Ok(facs) = Facs::from_toml(text, "fuzz.facs.toml") else { return };
            let Ok(model) = rig::resolve(&rig_file, "built-in rig", &mesh, &facs) else { return };
            let s = Settings { check_rate: 0.0, ..Settings::default() };
            if let Ok(clips) = bake::build_clips(&model, &facs, &s) {
                let _ = bake::jaw_steps(&model, &facs, &mesh, &clips, &s);
            }
        },
    );
}

#[test]
fn fuzzed_timelines_never_crash() {
    let mesh = Mesh::builtin_head();
    let facs = Facs::builtin();
    let model = rig::resolve(&RigFile::builtin(), "built-in rig", &mesh, &facs).unwrap();
    fuzz(
        ".timeline.toml",
        5000,
        4,
        |rng| mutate_toml(STORY, rng),
        |text| {
            if let Ok(t) = Timeline::from_toml(text, "fuzz.timeline.toml") {
                if let Ok(clip) = t.clip(&model, &facs, "fuzz.timeline.toml") {
                    let _ = clip.pose_at(&model, clip.duration / 2.0);
                }
            }
        },
    );
}
