//! `bake --manifest --shard K/N` and `merge-reports`: three shard processes together
//! write exactly the files of one unsharded run, byte for byte; a second run skips
//! every entry; changing one entry's option re-bakes that entry only; bad manifests
//! and shard numbers are refused (exit 2) naming the manifest and the entry.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

const SMALL: [&str; 6] = ["--sets", "muscles", "--clips", "emotions", "--emotion", "happiness"];

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("facebake-manifest-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The built-in head five times under different stems and intensities.
fn manifest(folder: &Path, changed: Option<f64>) -> PathBuf {
    let mut text = String::new();
    for (i, intensity) in [1.0, 0.5, 0.8, 1.2, 0.3].iter().enumerate() {
        let intensity = if i == 2 { changed.unwrap_or(*intensity) } else { *intensity };
        text += &format!("[[entry]]\nmesh = \"builtin\"\nstem = \"head{i}\"\nintensity = {intensity}\n\n");
    }
    let path = folder.join("heads.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn facebake(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_facebake")).args(args).output().unwrap()
}

fn bake(manifest: &Path, out: &Path, shard: Option<&str>) -> std::process::Child {
    let mut c = Command::new(env!("CARGO_BIN_EXE_facebake"));
    c.arg("bake").arg("--manifest").arg(manifest).args(SMALL).arg("--out-dir").arg(out);
    if let Some(s) = shard {
        c.arg("--shard").arg(s);
    }
    c.stdout(std::process::Stdio::piped()).stderr(std::process::Stdio::piped()).spawn().unwrap()
}

fn finish(child: std::process::Child) -> String {
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(out.status.success(), "{}\n{stdout}", String::from_utf8_lossy(&out.stderr));
    stdout
}

/// Every entry output (not the summaries) by name: glTF bytes, and each report
/// without its timings, its output folder written as `DIR`.
fn outputs(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| !n.ends_with(".summary.json"))
        .map(|n| {
            let bytes = std::fs::read(dir.join(&n)).unwrap();
            let bytes = if n.ends_with(".report.json") {
                let text = String::from_utf8(bytes).unwrap().replace(dir.to_str().unwrap(), "DIR");
                let mut r: Value = serde_json::from_str(&text).unwrap();
                r.as_object_mut().unwrap().remove("seconds");
                serde_json::to_vec(&r).unwrap()
            } else {
                bytes
            };
            (n, bytes)
        })
        .collect()
}

fn summary(dir: &Path, name: &str) -> Value {
    serde_json::from_slice(&std::fs::read(dir.join(name)).unwrap()).unwrap()
}

fn stems(summary: &Value, key: &str) -> Vec<String> {
    let mut out: Vec<String> = summary[key]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["entry"]["mesh"].as_str().or(e["mesh"].as_str()).unwrap().to_string())
        .collect();
    out.sort();
    out
}

#[test]
fn three_shards_write_the_files_of_one_run_and_resume() {
    let root = dir("shards");
    let m = manifest(&root, None);
    let (one, three) = (root.join("one"), root.join("three"));
    finish(bake(&m, &one, None));
    let children: Vec<_> = ["1/3", "2/3", "3/3"].iter().map(|s| bake(&m, &three, Some(s))).collect();
    children.into_iter().for_each(|c| {
        finish(c);
    });

    let (a, b) = (outputs(&one), outputs(&three));
    let names: Vec<&String> = a.keys().collect();
    assert_eq!(names.len(), 10, "five .glb and five reports: {names:?}");
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>(), "same set of files");
    for (name, bytes) in &a {
        assert!(
            b[name] == *bytes,
            "{name} differs between the sharded and the unsharded run:\n{}\n{}",
            String::from_utf8_lossy(bytes),
            String::from_utf8_lossy(&b[name])
        );
    }
    // Different intensities give different clips, so the comparison is not vacuous.
    assert_ne!(a["head0.glb"], a["head1.glb"]);

    // Entry i goes to shard i mod 3 + 1.
    for (k, want) in [(1, vec!["head0", "head3"]), (2, vec!["head1", "head4"]), (3, vec!["head2"])] {
        let s = summary(&three, &format!("shard-{k}-of-3.summary.json"));
        assert_eq!(stems(&s, "baked"), want, "shard {k}");
        assert_eq!(s["manifest_entries"], 5);
    }

    // merge-reports: counts add up to the manifest.
    let merged = facebake(&["merge-reports", three.to_str().unwrap()]);
    assert!(merged.status.success(), "{}", String::from_utf8_lossy(&merged.stderr));
    let run = summary(&three, "run.summary.json");
    assert_eq!((run["shards"].as_u64(), run["entries"].as_u64()), (Some(3), Some(5)));
    assert_eq!((run["baked"].as_u64(), run["skipped"].as_u64(), run["failed"].as_u64()), (Some(5), Some(0), Some(0)));

    // A second run skips every entry and leaves the files as they were.
    let before = std::fs::read(one.join("head0.glb")).unwrap();
    let stdout = finish(bake(&m, &one, None));
    let s = summary(&one, "shard-1-of-1.summary.json");
    assert_eq!(stems(&s, "skipped").len(), 5, "{stdout}");
    assert!(stems(&s, "baked").is_empty());
    assert_eq!(std::fs::read(one.join("head0.glb")).unwrap(), before);

    // Changing one entry's intensity re-bakes that entry only.
    manifest(&root, Some(0.9));
    finish(bake(&m, &one, None));
    let s = summary(&one, "shard-1-of-1.summary.json");
    assert_eq!(stems(&s, "baked"), vec!["head2"]);
    assert_eq!(stems(&s, "skipped"), vec!["head0", "head1", "head3", "head4"]);
    let provenance = gltf::Gltf::open(one.join("head2.glb")).unwrap();
    let extras: Value = serde_json::from_str(provenance.as_json().asset.extras.as_ref().unwrap().get()).unwrap();
    assert_eq!(extras["facebake"]["settings"]["intensity"], 0.9);

    // A removed output is baked again even though its report is there.
    std::fs::remove_file(one.join("head4.glb")).unwrap();
    finish(bake(&m, &one, None));
    assert_eq!(stems(&summary(&one, "shard-1-of-1.summary.json"), "baked"), vec!["head4"]);
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn merge_reports_refuses_missing_and_duplicated_shards() {
    let root = dir("merge");
    let m = manifest(&root, None);
    let (x, y) = (root.join("x"), root.join("y"));
    finish(bake(&m, &x, Some("1/2")));
    let missing = facebake(&["merge-reports", x.to_str().unwrap()]);
    assert_eq!(missing.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("missing: 2/2"));
    finish(bake(&m, &y, Some("2/2")));
    let both = facebake(&["merge-reports", x.to_str().unwrap(), y.to_str().unwrap()]);
    assert!(both.status.success(), "{}", String::from_utf8_lossy(&both.stderr));
    assert_eq!(summary(&x, "run.summary.json")["baked"], 5);
    let twice = facebake(&["merge-reports", x.to_str().unwrap(), y.to_str().unwrap(), x.to_str().unwrap()]);
    assert_eq!(twice.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&twice.stderr).contains("given twice"));
    let odd = root.join("odd");
    std::fs::create_dir_all(&odd).unwrap();
    for name in ["shard-0-of-3", "shard-5-of-2", "shard-1-of-99999"] {
        let path = odd.join(format!("{name}.summary.json"));
        std::fs::write(&path, "{}").unwrap();
        let out = facebake(&["merge-reports", odd.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(2), "{name}");
        assert!(String::from_utf8_lossy(&out.stderr).contains(name), "{name}");
        std::fs::remove_file(&path).unwrap();
    }
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn bad_manifests_and_shards_exit_2_naming_the_manifest_and_entry() {
    let root = dir("bad");
    let good = "[[entry]]\nmesh = \"builtin\"\nstem = \"a\"\n\n";
    let cases: [(&str, String, &[&str], &str); 6] = [
        (
            "unknown",
            format!("{good}[[entry]]\nmesh = \"builtin\"\nstem = \"b\"\nsmile = 1\n"),
            &[],
            "entry 1: unknown field `smile`",
        ),
        ("nomesh", format!("{good}[[entry]]\nstem = \"b\"\n"), &[], "entry 1: missing field `mesh`"),
        ("duplicate", format!("{good}{good}"), &[], "entry 1: stem `a` is also the stem of entry 0"),
        (
            "intensity",
            format!("{good}[[entry]]\nmesh = \"builtin\"\nstem = \"b\"\nintensity = 1e9\n"),
            &[],
            "entry 1: intensity",
        ),
        ("k_above_n", good.to_string(), &["--shard", "4/3"], "--shard 4/3"),
        ("k_zero", good.to_string(), &["--shard", "0/3"], "--shard 0/3"),
    ];
    for (name, text, extra, want) in cases {
        let path = root.join(format!("{name}.toml"));
        std::fs::write(&path, text).unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_facebake"))
            .args(["bake", "--manifest", path.to_str().unwrap()])
            .args(extra)
            .arg("--out-dir")
            .arg(root.join("out"))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        assert!(stderr.contains(path.to_str().unwrap()) && stderr.contains(want), "{name}: {stderr}");
        assert!(!root.join("out").exists(), "{name}: nothing is written");
    }
    std::fs::remove_dir_all(&root).unwrap();
}
