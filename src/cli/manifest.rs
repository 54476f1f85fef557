//! `bake --manifest FILE [--shard K/N]`: a TOML list of heads to bake, split
//! deterministically into N shards (entry i, counted from 0, goes to shard
//! `i mod N + 1`), resumable from the reports already written, with one summary per
//! shard for `facebake merge-reports`. docs/BATCH.md.

use std::path::{Path, PathBuf};

use serde::Deserialize;
use serde_json::{json, Value};

use crate::bake::Settings;
use crate::error::{Error, Result};
use crate::input::limits::{self, MAX_INTENSITY, MAX_SECONDS};
use crate::input::Inputs;
use crate::model::timing::Pattern;

/// Most entries in one manifest.
pub const MAX_ENTRIES: usize = 1_000_000;
/// Most shards of one run.
pub const MAX_SHARDS: usize = 10_000;
/// The `mesh` value that names the built-in head.
pub const BUILTIN_MESH: &str = "builtin";

/// One `[[entry]]` of a manifest as written.
/// One head to bake: its index in the batch or manifest, inputs, output stem and
/// settings.
pub struct Entry {
    /// Index in the batch or manifest, from 0.
    pub index: usize,
    /// Mesh, rig and tables.
    pub inputs: Inputs,
    /// Output file stem.
    pub stem: String,
    /// Bake settings (a manifest entry's options applied).
    pub settings: Settings,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEntry {
    mesh: String,
    rig: Option<String>,
    unit: Option<f64>,
    stem: Option<String>,
    intensity: Option<f64>,
    hold: Option<f64>,
    pattern: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawManifest {
    entry: Vec<toml::Value>,
}

/// Which shard of how many: `K/N`, 1 ≤ K ≤ N ≤ [`MAX_SHARDS`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This shard, from 1.
    pub k: usize,
    /// Number of shards.
    pub n: usize,
}

impl Shard {
    /// Parses `K/N` given for the manifest `origin`.
    pub fn parse(s: &str, origin: &str) -> Result<Shard> {
        let bad = || {
            Error::input(
                origin,
                format!("--shard {s}: expected K/N with whole numbers 1 ≤ K ≤ N ≤ {MAX_SHARDS}, e.g. 2/8"),
            )
        };
        // Plain digits without a leading zero: one spelling per shard, as in the
        // summary's name.
        let number = |x: &str| -> Result<usize> {
            let plain = !x.is_empty() && x.bytes().all(|b| b.is_ascii_digit()) && !x.starts_with('0');
            plain.then(|| x.parse().ok()).flatten().ok_or_else(bad)
        };
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (k, n) = (number(k)?, number(n)?);
        if k == 0 || n == 0 || k > n || n > MAX_SHARDS {
            return Err(bad());
        }
        Ok(Shard { k, n })
    }

    /// Whether entry `index` (from 0) belongs to this shard.
    pub fn holds(self, index: usize) -> bool {
        index % self.n + 1 == self.k
    }

    /// The summary's file name, `shard-K-of-N.summary.json`.
    pub fn summary_name(self) -> String {
        format!("shard-{}-of-{}.summary.json", self.k, self.n)
    }
}

/// Reads a manifest: every entry checked (whatever its shard, so every shard
/// refuses the same bad manifest), stems unique. Paths are relative to the
/// manifest's folder; `mesh = "builtin"` is the built-in head. Returns the entries
/// and the digest of the manifest's text.
pub fn read(path: &Path, base: &Inputs, settings: &Settings) -> Result<(Vec<Entry>, String)> {
    let origin = path.display().to_string();
    let text = crate::input::read_text(path)?;
    let raw: RawManifest = toml::from_str(&text).map_err(|e| Error::input(&origin, e.message().to_string()))?;
    limits::count(&origin, "manifest entries", raw.entry.len(), MAX_ENTRIES)?;
    if raw.entry.is_empty() {
        return Err(Error::input(&origin, "no [[entry]]: list at least one mesh"));
    }
    let folder = path.parent().unwrap_or(Path::new(""));
    let mut out: Vec<Entry> = Vec::with_capacity(raw.entry.len());
    for (index, value) in raw.entry.into_iter().enumerate() {
        let at = format!("{origin} entry {index}");
        let e = RawEntry::deserialize(value).map_err(|e| Error::input(&at, e.message().to_string()))?;
        let entry = resolve(e, index, &at, folder, base, settings)?;
        if let Some(other) = out.iter().find(|o| o.stem.eq_ignore_ascii_case(&entry.stem)) {
            return Err(Error::input(
                &at,
                format!(
                    "stem `{}` is also the stem of entry {} (`{}`; file names that differ only by case are one \
                     file on case-insensitive file systems); give one of them another `stem`",
                    entry.stem, other.index, other.stem
                ),
            ));
        }
        out.push(entry);
    }
    Ok((out, crate::bake::text_digest(&text)))
}

fn resolve(e: RawEntry, index: usize, at: &str, folder: &Path, base: &Inputs, settings: &Settings) -> Result<Entry> {
    let mesh = (e.mesh != BUILTIN_MESH).then(|| folder.join(&e.mesh));
    if let Some(unit) = e.unit {
        limits::number(at, "unit", unit, limits::UNIT_M)?;
    }
    let rig = e.rig.map(|r| match crate::input::rig::builtin_named(&r) {
        Some(_) => PathBuf::from(r),
        None => folder.join(r),
    });
    let mut s = settings.clone();
    if let Some(v) = e.intensity {
        s.intensity = limits::number(at, "intensity", v, 0.0..=MAX_INTENSITY)?;
    }
    if let Some(v) = e.hold {
        s.hold = limits::number(at, "hold", v, 0.0..=MAX_SECONDS)?;
    }
    if let Some(p) = e.pattern {
        s.pattern = Pattern::parse(&p).map_err(|err| Error::input(at, format!("pattern: {}", err.message())))?;
    }
    let stem = match e.stem {
        Some(stem) => stem,
        None => mesh
            .as_ref()
            .and_then(|m| m.file_stem())
            .map_or("facebake_head".to_string(), |s| s.to_string_lossy().to_string()),
    };
    let plain = |c: char| c.is_ascii_alphanumeric() || "-_.".contains(c);
    if stem.is_empty() || stem.starts_with('.') || !stem.chars().all(plain) {
        return Err(Error::input(
            at,
            format!("stem `{stem}`: expected letters, digits, `-`, `_` and `.` (not first), no folders"),
        ));
    }
    let inputs = Inputs { mesh, unit: e.unit.or(base.unit), rig: rig.or_else(|| base.rig.clone()), ..base.clone() };
    Ok(Entry { index, inputs, stem, settings: s })
}

/// The digests an entry's report records, which decide whether it is baked again:
/// mesh, rig, FACS tables and every setting and output option.
pub fn input_digests(l: &crate::input::Loaded, settings_key: &str) -> Value {
    use crate::bake::{mesh_digest, text_digest};
    json!({
        "mesh": mesh_digest(&l.mesh),
        "rig": text_digest(&l.rig_text),
        "facs": text_digest(&l.facs_text),
        "settings": text_digest(settings_key),
    })
}

/// Whether `dir/STEM.report.json` exists, records `digests` and lists outputs
/// that all exist: then the entry is already baked.
pub fn already_baked(dir: &Path, stem: &str, digests: &Value) -> Option<PathBuf> {
    let report = dir.join(format!("{stem}.report.json"));
    let bytes = std::fs::read(&report).ok()?;
    let r: Value = serde_json::from_slice(&bytes).ok()?;
    let outputs = r["output"].as_array()?;
    let present = !outputs.is_empty()
        && outputs
            .iter()
            .all(|o| o.as_str().and_then(|p| Path::new(p).file_name()).is_some_and(|n| dir.join(n).is_file()));
    (present && r["inputs"] == *digests).then_some(report)
}
