//! `facebake merge-reports DIR...`: the shard summaries of one
//! `bake --manifest --shard K/N` run (`shard-K-of-N.summary.json`) merged into one
//! run summary: counts, failures, throughput. Refuses (exit 2) a run with a shard
//! missing or given twice, or summaries of different manifests.

use std::path::{Path, PathBuf};

use clap::Args;
use serde_json::{json, Value};

use crate::error::{Error, Result};
use crate::input::limits;

/// Largest shard summary, bytes.
const MAX_SUMMARY_BYTES: u64 = 1 << 30;

#[derive(Args, Debug)]
pub struct MergeReportsArgs {
    /// Folders holding shard-K-of-N.summary.json files (the --out-dir of each shard).
    #[arg(value_name = "DIR", required = true)]
    pub dirs: Vec<PathBuf>,
    /// Where to write the run summary (JSON); default: FIRST-DIR/run.summary.json.
    #[arg(short, long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

/// One shard summary read back.
struct ShardSummary {
    path: PathBuf,
    k: usize,
    n: usize,
    body: Value,
}

/// `shard-K-of-N.summary.json` → (K, N).
fn shard_of(name: &str) -> Option<(usize, usize)> {
    let (k, n) = name.strip_prefix("shard-")?.strip_suffix(".summary.json")?.split_once("-of-")?;
    Some((k.parse().ok()?, n.parse().ok()?))
}

fn read_summaries(dirs: &[PathBuf]) -> Result<Vec<ShardSummary>> {
    let mut out = Vec::new();
    for dir in dirs {
        let mut names: Vec<(PathBuf, usize, usize)> = std::fs::read_dir(dir)
            .map_err(|e| Error::io(dir, e))?
            .flatten()
            .filter_map(|e| {
                let (k, n) = shard_of(e.file_name().to_str()?)?;
                Some((e.path(), k, n))
            })
            .collect();
        names.sort();
        for (path, k, n) in names {
            let origin = path.display().to_string();
            super::manifest::Shard::parse(&format!("{k}/{n}"), &origin)?;
            let bytes = limits::read_bytes(&path, MAX_SUMMARY_BYTES)?;
            let body: Value = serde_json::from_slice(&bytes).map_err(|e| Error::input(&origin, e.to_string()))?;
            if body["shard"]["k"] != json!(k) || body["shard"]["n"] != json!(n) {
                return Err(Error::input(&origin, format!("its `shard` field is not {k}/{n} as its name says")));
            }
            out.push(ShardSummary { path, k, n, body });
        }
    }
    Ok(out)
}

/// Checks that `shards` are exactly shards 1..=N of one manifest, each once.
fn check_complete(shards: &[ShardSummary], dirs: &[PathBuf]) -> Result<usize> {
    let shown = || dirs.iter().map(|d| d.display().to_string()).collect::<Vec<_>>().join(", ");
    let first = shards.first().ok_or_else(|| Error::input(shown(), "no shard-K-of-N.summary.json found"))?;
    for s in shards {
        if s.n != first.n || s.body["manifest_digest"] != first.body["manifest_digest"] {
            return Err(Error::input(
                s.path.display(),
                format!(
                    "not of the same run as {} (another shard count or manifest); merge one run at a time",
                    first.path.display()
                ),
            ));
        }
    }
    // Every K/N was checked by `Shard::parse` when it was read.
    let n = first.n;
    let mut seen: Vec<Option<&Path>> = vec![None; n];
    for s in shards {
        match seen[s.k - 1] {
            Some(other) => {
                return Err(Error::input(
                    s.path.display(),
                    format!("shard {}/{n} is given twice (also {}); give each shard once", s.k, other.display()),
                ))
            }
            None => seen[s.k - 1] = Some(&s.path),
        }
    }
    let missing: Vec<String> = (1..=n).filter(|k| seen[k - 1].is_none()).map(|k| format!("{k}/{n}")).collect();
    if !missing.is_empty() {
        let more = if missing.len() > 10 { format!(" and {} more", missing.len() - 10) } else { String::new() };
        return Err(Error::input(
            shown(),
            format!(
                "shard summaries missing: {}{more}; run those shards (or give their folders)",
                missing[..missing.len().min(10)].join(", ")
            ),
        ));
    }
    Ok(n)
}

/// The run summary of complete shard summaries.
fn merge(shards: &[ShardSummary], n: usize) -> Result<Value> {
    let len = |s: &ShardSummary, key: &str| s.body[key].as_array().map_or(0, Vec::len);
    let total = |key: &str| shards.iter().map(|s| len(s, key)).sum::<usize>();
    let (baked, skipped) = (total("baked"), total("skipped"));
    let failed: Vec<Value> = shards
        .iter()
        .flat_map(|s| {
            s.body["failed"].as_array().into_iter().flatten().map(move |f| json!({ "shard": s.k, "failure": f }))
        })
        .collect();
    let entries = shards[0].body["manifest_entries"].as_u64().unwrap_or(0) as usize;
    if baked + skipped + failed.len() != entries {
        return Err(Error::input(
            shards[0].path.display(),
            format!(
                "the shards account for {} of the manifest's {entries} entries; re-run the shards",
                baked + skipped + failed.len()
            ),
        ));
    }
    let walls: Vec<f64> = shards.iter().map(|s| s.body["wall_s"].as_f64().unwrap_or(0.0)).collect();
    let shard_seconds: f64 = walls.iter().sum();
    Ok(json!({
        "manifest": shards[0].body["manifest"],
        "manifest_digest": shards[0].body["manifest_digest"],
        "shards": n,
        "entries": entries,
        "baked": baked,
        "skipped": skipped,
        "failed": failed.len(),
        "failures": failed,
        "shard_seconds": shard_seconds,
        "longest_shard_s": walls.iter().copied().fold(0.0, f64::max),
        "baked_per_shard_second": baked as f64 / shard_seconds.max(1e-9),
        "summaries": shards.iter().map(|s| s.path.display().to_string()).collect::<Vec<_>>(),
    }))
}

/// Runs `merge-reports`.
pub fn run(a: &MergeReportsArgs) -> Result<()> {
    let shards = read_summaries(&a.dirs)?;
    let n = check_complete(&shards, &a.dirs)?;
    let summary = merge(&shards, n)?;
    let out = a.out.clone().unwrap_or_else(|| a.dirs[0].join("run.summary.json"));
    crate::write::atomic::refuse_input("-o", &out, shards.iter().map(|s| s.path.as_path()))?;
    if out.file_name().and_then(|n| n.to_str()).and_then(shard_of).is_some() {
        return Err(Error::input(
            "command line",
            format!("-o {}: named like a shard summary, which merges read as one; give another name", out.display()),
        ));
    }
    crate::write::atomic::write_bytes(&out, serde_json::to_string_pretty(&summary).expect("JSON").as_bytes())?;
    for f in summary["failures"].as_array().into_iter().flatten() {
        eprintln!("failed (shard {}): {}", f["shard"], f["failure"]["error"].as_str().unwrap_or("?"));
    }
    crate::say!(
        "{n} shards, {} entries: {} baked, {} skipped, {} failed; {:.2} baked per shard-second; run summary {}",
        summary["entries"],
        summary["baked"],
        summary["skipped"],
        summary["failed"],
        summary["baked_per_shard_second"].as_f64().unwrap_or(0.0),
        out.display()
    );
    Ok(())
}
