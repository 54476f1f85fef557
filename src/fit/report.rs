//! The registration report: how far the fitted template lies from the mesh, per
//! face region and per landmark, and where the fit is poor. Regions are the
//! landmarks' (forehead, brows, eyes, nose, cheeks, mouth, chin, jaw, ears): each
//! template vertex belongs to its nearest landmark's region, or to `head` (scalp,
//! neck, the back) when none lies within an eighth of the head's height.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use glam::DVec3;
use serde::Serialize;

use super::landmarks::{LandmarkFile, SET};

/// A region's residual is poor over this share of the head's height (2.9 mm on an
/// adult head) or when fewer than [`POOR_MATCHED`] of its vertices find the mesh.
pub const POOR_SHARE: f64 = 0.01;
/// See [`POOR_SHARE`].
pub const POOR_MATCHED: f64 = 0.6;
/// The fit has diverged in a face region whose residual is over this share of the
/// head's height or where fewer than [`DIVERGED_MATCHED`] of its vertices find the mesh.
pub const DIVERGED_SHARE: f64 = 0.05;
/// See [`DIVERGED_SHARE`].
pub const DIVERGED_MATCHED: f64 = 0.25;

/// Per template vertex, its region.
pub fn template_regions(rest: &[DVec3], landmark: impl Fn(u32) -> DVec3, height: f64) -> Vec<&'static str> {
    let marks: Vec<(DVec3, &'static str)> = SET.iter().map(|l| (landmark(l.hm08), l.region)).collect();
    rest.iter()
        .map(|p| {
            let (d, r) = marks
                .iter()
                .map(|(q, r)| (q.distance(*p), *r))
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .unwrap_or((f64::INFINITY, "head"));
            if d <= height / 8.0 {
                r
            } else {
                "head"
            }
        })
        .collect()
}

/// One region's figures.
#[derive(Debug, Clone, Serialize)]
pub struct Region {
    /// Region name.
    pub name: String,
    /// Template vertices in it.
    pub vertices: usize,
    /// Share of them that found the mesh.
    pub matched: f64,
    /// Root mean square distance of those to the mesh, mm.
    pub rms_mm: f64,
    /// Largest distance, mm.
    pub max_mm: f64,
    /// Whether the fit is poor here.
    pub poor: bool,
}

/// One landmark's error.
#[derive(Debug, Clone, Serialize)]
pub struct LandmarkError {
    /// Landmark name.
    pub name: String,
    /// Distance between the carried template landmark and the given point, mm.
    pub error_mm: f64,
}

/// The registration report (`HEAD.fit.json`).
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// The mesh.
    pub mesh: String,
    /// Metres per mesh unit.
    pub unit_m: f64,
    /// The head's height on the mesh, mm (the template's, scaled by the similarity).
    pub head_height_mm: f64,
    /// Seconds the fit took.
    pub seconds: f64,
    /// Per face region.
    pub regions: Vec<Region>,
    /// Root mean square residual over the face regions, mm.
    pub surface_rms_mm: f64,
    /// Per landmark given.
    pub landmarks: Vec<LandmarkError>,
    /// Root mean square landmark error, mm.
    pub landmark_rms_mm: f64,
    /// Landmarks of the set not given, which would help the fit.
    pub landmarks_missing: Vec<String>,
    /// Template part → mesh group.
    pub parts: BTreeMap<String, String>,
    /// Parts the mesh lacks.
    pub parts_missing: Vec<String>,
    /// What the carried rig leaves out for lack of them.
    pub notes: Vec<String>,
}

impl Report {
    /// Figures from the registration's per-vertex distances (mesh units).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        mesh: &str,
        unit_m: f64,
        height: f64,
        regions: &[&'static str],
        distance: &[f64],
        landmarks: &[(String, f64)],
        parts: &BTreeMap<String, String>,
        parts_missing: Vec<String>,
        file: &LandmarkFile,
    ) -> Report {
        let mm = unit_m * 1000.0;
        let mut names: Vec<&str> = regions.to_vec();
        names.sort_unstable();
        names.dedup();
        let (mut sum, mut count) = (0.0, 0usize);
        let regions: Vec<Region> = names
            .iter()
            .map(|&name| {
                let d: Vec<f64> = regions.iter().zip(distance).filter(|(r, _)| **r == name).map(|(_, d)| *d).collect();
                let hit: Vec<f64> = d.iter().copied().filter(|d| d.is_finite()).collect();
                let rms = (hit.iter().map(|d| d * d).sum::<f64>() / hit.len().max(1) as f64).sqrt();
                if name != "head" {
                    sum += hit.iter().map(|d| d * d).sum::<f64>();
                    count += hit.len();
                }
                let matched = hit.len() as f64 / d.len().max(1) as f64;
                Region {
                    name: name.to_string(),
                    vertices: d.len(),
                    matched,
                    rms_mm: rms * mm,
                    max_mm: hit.iter().fold(0.0f64, |a, b| a.max(*b)) * mm,
                    poor: name != "head" && (rms > POOR_SHARE * height || matched < POOR_MATCHED),
                }
            })
            .collect();
        let lm: Vec<LandmarkError> =
            landmarks.iter().map(|(n, e)| LandmarkError { name: n.clone(), error_mm: e * mm }).collect();
        let landmark_rms_mm = (lm.iter().map(|l| l.error_mm.powi(2)).sum::<f64>() / lm.len().max(1) as f64).sqrt();
        Report {
            mesh: mesh.to_string(),
            unit_m,
            head_height_mm: height * mm,
            seconds: 0.0,
            regions,
            surface_rms_mm: (sum / count.max(1) as f64).sqrt() * mm,
            landmarks: lm,
            landmark_rms_mm,
            landmarks_missing: SET
                .iter()
                .filter(|l| !file.points.contains_key(l.name))
                .map(|l| l.name.to_string())
                .collect(),
            parts: parts.clone(),
            parts_missing,
            notes: Vec::new(),
        }
    }

    /// The face region where the fit diverged, if it did.
    pub fn diverged(&self) -> Option<String> {
        let height = self.head_height_mm;
        self.regions
            .iter()
            .filter(|r| r.name != "head")
            .find(|r| r.rms_mm > DIVERGED_SHARE * height || r.matched < DIVERGED_MATCHED)
            .map(|r| r.name.clone())
    }

    /// One region's figures in words.
    pub fn region_summary(&self, name: &str) -> String {
        self.regions.iter().find(|r| r.name == name).map_or(String::new(), |r| {
            format!("{:.0} % of its vertices found the mesh, {:.2} mm from it", 100.0 * r.matched, r.rms_mm)
        })
    }

    /// The regions where the fit is poor.
    pub fn poor_regions(&self) -> Vec<String> {
        self.regions.iter().filter(|r| r.poor).map(|r| r.name.clone()).collect()
    }

    /// The printed table.
    pub fn table(&self) -> String {
        let mut out = String::new();
        let _ =
            writeln!(out, "| region | vertices | found the mesh | rms mm | max mm | |\n|---|---:|---:|---:|---:|---|");
        for r in &self.regions {
            let _ = writeln!(
                out,
                "| {} | {} | {:.0} % | {:.2} | {:.2} | {} |",
                r.name,
                r.vertices,
                100.0 * r.matched,
                r.rms_mm,
                r.max_mm,
                if r.poor { "poor" } else { "" }
            );
        }
        let _ = writeln!(out, "\n| landmark | error mm |\n|---|---:|");
        for l in &self.landmarks {
            let _ = writeln!(out, "| {} | {:.2} |", l.name, l.error_mm);
        }
        let _ = writeln!(
            out,
            "\nface surface rms {:.2} mm, landmarks rms {:.2} mm, head height {:.0} mm, {:.1} s",
            self.surface_rms_mm, self.landmark_rms_mm, self.head_height_mm, self.seconds
        );
        if !self.landmarks_missing.is_empty() {
            let _ = writeln!(out, "landmarks not given (they would help): {}", self.landmarks_missing.join(", "));
        }
        let parts: Vec<String> = self.parts.iter().map(|(k, v)| format!("{k} = {v}")).collect();
        let _ = writeln!(out, "parts: {}", parts.join(", "));
        if !self.parts_missing.is_empty() {
            let _ = writeln!(out, "parts missing: {}", self.parts_missing.join(", "));
        }
        for n in &self.notes {
            let _ = writeln!(out, "note: {n}");
        }
        out
    }

    /// The rig's `[group_names]` and `[registration]` tables (docs/RIG.md).
    pub fn rig_table(&self) -> String {
        let q = |s: &str| format!("\"{}\"", s.replace('\\', "\\\\").replace('"', "\\\""));
        let mut out = String::from("[group_names]\n");
        for (part, group) in &self.parts {
            let _ = writeln!(out, "{part} = {}", q(group));
        }
        let list = |v: &[String]| format!("[{}]", v.iter().map(|s| q(s)).collect::<Vec<_>>().join(", "));
        let missing: Vec<String> =
            self.parts_missing.iter().map(|p| format!("no {p}")).chain(self.notes.iter().cloned()).collect();
        let _ = writeln!(
            out,
            "\n[registration]\nmesh = {}\nlandmark_rms_mm = {:?}\nsurface_rms_mm = {:?}\npoor_regions = {}\nmissing = {}",
            q(&self.mesh),
            self.landmark_rms_mm,
            self.surface_rms_mm,
            list(&self.poor_regions()),
            list(&missing)
        );
        let regions: Vec<String> = self.regions.iter().map(|r| format!("{} = {:?}", r.name, r.rms_mm)).collect();
        let _ = writeln!(out, "regions_mm = {{ {} }}", regions.join(", "));
        out
    }
}
