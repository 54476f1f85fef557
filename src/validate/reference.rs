//! `validate --reference`: two files compared target by target and clip by clip,
//! e.g. our file against the same file re-saved by Blender. Vertices are matched
//! by their rest position (to 1 µm), so a re-saver may reorder or split them.

use std::collections::HashMap;
use std::path::Path;

use glam::DVec3;
use serde::Serialize;

use super::read::{read, Imported};
use crate::error::{Error, Result};

/// Tolerance, metres.
pub const TOLERANCE_M: f64 = 1e-5;

/// One compared target or clip.
#[derive(Debug, Clone, Serialize)]
pub struct Line {
    /// Target or clip name.
    pub name: String,
    /// Largest position difference, millimetres.
    pub max_mm: f64,
    /// RMS position difference, millimetres.
    pub rms_mm: f64,
    /// Rest position (metres, in the first file) of the vertex with the largest difference.
    pub worst_at_m: [f64; 3],
    /// Within tolerance.
    pub passed: bool,
}

/// Accumulates per-vertex differences.
#[derive(Default)]
struct Diff {
    max: f64,
    sum_sq: f64,
    n: usize,
    worst: usize,
}

impl Diff {
    fn add(&mut self, d: f64, vertex: usize) {
        self.sum_sq += d * d;
        self.n += 1;
        if d > self.max {
            self.max = d;
            self.worst = vertex;
        }
    }

    fn line(&self, name: String, base: &[DVec3], tolerance: f64) -> Line {
        Line {
            name,
            max_mm: self.max * 1e3,
            rms_mm: (self.sum_sq / self.n.max(1) as f64).sqrt() * 1e3,
            worst_at_m: base.get(self.worst).map_or([0.0; 3], |p| p.to_array()),
            passed: self.max <= tolerance,
        }
    }
}

/// The comparison.
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    /// The two files.
    pub files: [String; 2],
    /// Per target, then per clip.
    pub lines: Vec<Line>,
    /// Names present in only one of the files.
    pub missing: Vec<String>,
    /// What the readers skipped or read differently, per file.
    pub notes: Vec<String>,
    /// Everything matched within tolerance.
    pub passed: bool,
}

impl Comparison {
    /// The table.
    pub fn table(&self) -> String {
        let mut s = format!(
            "{} vs {}\n{:<40} {:>12} {:>12} {:>26} {:>4}\n",
            self.files[0], self.files[1], "target / clip", "max mm", "rms mm", "worst at (m)", "ok"
        );
        for l in &self.lines {
            let [x, y, z] = l.worst_at_m;
            let at = format!("({x:.4}, {y:.4}, {z:.4})");
            s += &format!(
                "{:<40} {:>12.6} {:>12.6} {at:>26} {:>4}\n",
                l.name,
                l.max_mm,
                l.rms_mm,
                if l.passed { "yes" } else { "NO" }
            );
        }
        for m in &self.missing {
            s += &format!("{m:<40} {:>12} {:>12} {:>26} {:>4}\n", "missing", "", "", "NO");
        }
        for n in &self.notes {
            s += &format!("note: {n}\n");
        }
        s
    }

    /// One line.
    pub fn summary(&self) -> String {
        let bad = self.lines.iter().filter(|l| !l.passed).count();
        format!("{} compared, {bad} differ, {} missing from one file", self.lines.len(), self.missing.len())
    }
}

/// Every vertex of every primitive, flattened: (rest positions, per target deltas).
struct Flat {
    base: Vec<DVec3>,
    targets: Vec<Vec<DVec3>>,
}

fn flatten(f: &Imported) -> Flat {
    let base = f.primitives.iter().flat_map(|p| p.base.iter().map(|b| DVec3::from(b.map(f64::from)))).collect();
    let width = f.primitives.first().map_or(0, |p| p.targets.len());
    let targets = (0..width)
        .map(|j| {
            f.primitives
                .iter()
                .flat_map(|p| p.targets[j].dense(p.base.len()).0.into_iter().map(|d| DVec3::from(d.map(f64::from))))
                .collect()
        })
        .collect();
    Flat { base, targets }
}

/// Compares `a` with `b`.
pub fn compare(a: &Path, b: &Path) -> Result<Comparison> {
    let (fa, fb) = (read(a)?, read(b)?);
    let (xa, xb) = (flatten(&fa), flatten(&fb));
    let cell = |p: DVec3| (p * 1e6).round().as_i64vec3().to_array();
    let index: HashMap<[i64; 3], usize> = xb.base.iter().enumerate().map(|(i, p)| (cell(*p), i)).collect();
    let map: Vec<usize> = xa
        .base
        .iter()
        .map(|p| {
            index.get(&cell(*p)).copied().ok_or_else(|| {
                Error::input(
                    b.display(),
                    format!("has no vertex at ({:.6}, {:.6}, {:.6}) m, where {} has one", p.x, p.y, p.z, a.display()),
                )
            })
        })
        .collect::<Result<_>>()?;
    let mut lines = Vec::new();
    let mut missing = Vec::new();
    for (ja, name) in fa.target_names.iter().enumerate() {
        let Some(jb) = fb.target_names.iter().position(|n| n == name) else {
            missing.push(format!("target {name}"));
            continue;
        };
        let mut diff = Diff::default();
        for (i, &k) in map.iter().enumerate() {
            diff.add((xa.targets[ja][i] - xb.targets[jb][k]).length(), i);
        }
        lines.push(diff.line(format!("target {name}"), &xa.base, TOLERANCE_M));
    }
    // Target j of `a` is target pair[j] of `b`.
    let pair: Vec<Option<usize>> =
        fa.target_names.iter().map(|n| fb.target_names.iter().position(|m| m == n)).collect();
    for anim in &fa.animations {
        let Some(other) = fb.animations.iter().find(|o| o.name == anim.name) else {
            missing.push(format!("clip {}", anim.name));
            continue;
        };
        let end = *anim.sampler.times.last().unwrap_or(&0.0) as f64;
        let n = (end * 120.0).ceil().max(1.0) as usize;
        let mut diff = Diff::default();
        for s in 0..=n {
            let t = end * s as f64 / n as f64;
            let (wa, wb) = (anim.sampler.sample(t), other.sampler.sample(t));
            let active: Vec<(usize, usize)> = pair
                .iter()
                .enumerate()
                .filter_map(|(j, k)| Some((j, (*k)?)))
                .filter(|&(j, k)| wa[j] != 0.0 || wb[k] != 0.0)
                .collect();
            for (i, &v) in map.iter().enumerate() {
                let d: DVec3 = active.iter().map(|&(j, k)| wa[j] * xa.targets[j][i] - wb[k] * xb.targets[k][v]).sum();
                diff.add(d.length(), i);
            }
        }
        lines.push(diff.line(format!("clip {}", anim.name), &xa.base, TOLERANCE_M * 10.0));
    }
    let passed = missing.is_empty() && lines.iter().all(|l| l.passed);
    let notes = [(a, &fa), (b, &fb)]
        .iter()
        .flat_map(|(p, f)| f.notes.iter().map(move |n| format!("{}: {n}", p.display())))
        .collect();
    Ok(Comparison { files: [a.display().to_string(), b.display().to_string()], lines, missing, notes, passed })
}
