//! The output rule of every command (docs/ERRORS.md): no device, FIFO or folder is
//! renamed over, no output replaces an input, temporaries are ours alone, and
//! shards sharing a folder across PID namespaces keep each other's work.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("facebake-outputs-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn run(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_facebake")).current_dir(dir).args(args).stdin(Stdio::null()).output().unwrap()
}

/// Exit 2, one error line, no panic, every word of `expect` in it.
fn refused(dir: &Path, args: &[&str], expect: &[&str]) {
    let out = run(dir, args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.lines().filter(|l| l.starts_with("facebake: error")).count(), 1, "{err}");
    for e in expect {
        assert!(err.contains(e), "{args:?}: expected `{e}` in {err}");
    }
}

fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into()).collect();
    names.sort();
    names
}

#[cfg(unix)]
#[test]
fn devices_fifos_and_folders_are_refused_and_stay_what_they_were() {
    use std::os::unix::fs::FileTypeExt;
    let dir = scratch("devices");
    let fifo = dir.join("fifo");
    let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    std::fs::create_dir(dir.join("folder")).unwrap();
    for target in ["/dev/null", "/dev/full", "fifo", "folder"] {
        refused(&dir, &["eval", "-o", target], &[target, "not a regular file"]);
        refused(&dir, &["rig", "-o", target], &[target, "not a regular file"]);
    }
    assert!(std::fs::symlink_metadata("/dev/null").unwrap().file_type().is_char_device());
    assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
    assert!(std::fs::symlink_metadata(dir.join("folder")).unwrap().is_dir());
    assert_eq!(listing(&dir), ["fifo", "folder"], "no temporary left");
}

#[test]
fn standard_output_is_written_through_with_messages_on_standard_error() {
    let dir = scratch("stdout");
    for target in ["-", "/dev/stdout"] {
        let out = run(&dir, &["rig", "-o", target]);
        assert!(out.status.success());
        let rig: serde_json::Value = serde_json::from_slice(&out.stdout).expect("the rig as JSON, alone");
        assert!(rig["muscles"].as_array().is_some_and(|m| !m.is_empty()));
        let out = run(&dir, &["eval", "--expression", "happiness", "-o", target]);
        assert!(out.status.success());
        let obj = String::from_utf8_lossy(&out.stdout);
        assert!(obj.lines().filter(|l| l.starts_with("v ")).count() > 1000, "the OBJ on standard output");
        assert!(!obj.contains("wrote"), "messages are not mixed into the file");
        assert!(String::from_utf8_lossy(&out.stderr).contains("wrote"));
    }
    assert!(listing(&dir).is_empty());
}

#[test]
fn outputs_that_are_inputs_are_refused_naming_both() {
    let dir = scratch("inputs");
    assert!(run(&dir, &["eval", "--expression", "happiness", "-o", "h.obj"]).status.success());
    let mesh = std::fs::read(dir.join("h.obj")).unwrap();
    refused(&dir, &["eval", "--mesh", "h.obj", "-o", "h.obj"], &["-o h.obj", "input of this run", "(h.obj)"]);
    refused(&dir, &["rig", "--mesh", "h.obj", "-o", "./h.obj"], &["-o ./h.obj", "(h.obj)"]);
    assert_eq!(std::fs::read(dir.join("h.obj")).unwrap(), mesh, "the mesh is untouched");
    std::fs::write(dir.join("r.toml"), include_str!("../assets/seed.rig.toml")).unwrap();
    refused(&dir, &["rig", "--rig", "r.toml", "-o", "r.toml"], &["-o r.toml", "(r.toml)"]);
    std::fs::write(dir.join("in.glb"), b"not read: refused first").unwrap();
    refused(&dir, &["inspect", "--mesh", "in.glb", "--json", "in.glb"], &["--json in.glb", "(in.glb)"]);
    std::fs::create_dir(dir.join("bk")).unwrap();
    std::fs::write(dir.join("bk/facebake_head.glb"), b"a bake").unwrap();
    refused(
        &dir,
        &["bake", "--mesh", "bk/facebake_head.glb", "-o", "bk"],
        &["--out-dir bk", "bk/facebake_head.glb", "input of this run"],
    );
    assert_eq!(std::fs::read(dir.join("bk/facebake_head.glb")).unwrap(), b"a bake");
    // Shard summaries by hand: two shards of one entry each.
    std::fs::create_dir(dir.join("sh")).unwrap();
    for k in 1..=2 {
        let summary = serde_json::json!({ "manifest": "m.toml", "manifest_digest": "d", "shard": { "k": k, "n": 2 },
            "manifest_entries": 2, "wall_s": 1.0, "baked": [{ "index": k - 1 }], "skipped": [], "failed": [] });
        std::fs::write(dir.join(format!("sh/shard-{k}-of-2.summary.json")), summary.to_string()).unwrap();
    }
    let first = std::fs::read(dir.join("sh/shard-1-of-2.summary.json")).unwrap();
    refused(
        &dir,
        &["merge-reports", "sh", "-o", "sh/shard-1-of-2.summary.json"],
        &["-o sh/shard-1-of-2.summary.json", "input of this run"],
    );
    assert_eq!(std::fs::read(dir.join("sh/shard-1-of-2.summary.json")).unwrap(), first);
    refused(&dir, &["merge-reports", "sh", "-o", "sh/shard-3-of-4.summary.json"], &["named like a shard summary"]);
    assert!(run(&dir, &["merge-reports", "sh"]).status.success(), "and the run still merges");
}

#[cfg(unix)]
#[test]
fn planted_links_and_files_named_like_temporaries_are_left_alone() {
    let dir = scratch("planted");
    std::fs::create_dir(dir.join("out")).unwrap();
    std::fs::write(dir.join("victim"), b"keep").unwrap();
    let pid = std::process::id();
    // Links at every name an attacker could guess (the old `.NAME.tmp-PID` too),
    // and a user's own files named like temporaries.
    let links = [format!(".e.obj.tmp-{pid}"), ".e.obj.tmp-0123456789abcdef".into()];
    for l in &links {
        std::os::unix::fs::symlink(dir.join("victim"), dir.join("out").join(l)).unwrap();
    }
    let mine = [".notes.tmp-12", ".draft.tmp-00000000deadbeef"];
    for m in mine {
        std::fs::write(dir.join("out").join(m), b"mine").unwrap();
    }
    std::fs::create_dir(dir.join("out/.folder.tmp-4000000000")).unwrap();
    assert!(run(&dir, &["eval", "--expression", "anger", "-o", "out/e.obj"]).status.success());
    assert_eq!(std::fs::read(dir.join("victim")).unwrap(), b"keep", "the victim is untouched");
    assert!(std::fs::symlink_metadata(dir.join("out/e.obj")).unwrap().is_file(), "e.obj is a regular file");
    for l in &links {
        assert!(std::fs::symlink_metadata(dir.join("out").join(l)).unwrap().file_type().is_symlink());
    }
    for m in mine {
        assert_eq!(std::fs::read(dir.join("out").join(m)).unwrap(), b"mine", "{m} survives");
    }
    assert!(dir.join("out/.folder.tmp-4000000000").is_dir());
}

/// The staging folders in `dir`.
fn staging(dir: &Path) -> Vec<String> {
    listing(dir).into_iter().filter(|n| n.starts_with('.') && n.contains(".tmp-")).collect()
}

#[cfg(unix)]
#[test]
fn a_killed_runs_temporaries_are_removed_by_the_next_run() {
    let dir = scratch("killed");
    let out = dir.join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_facebake"))
        .current_dir(&dir)
        .args(["bake", "--subdivide", "2", "--no-validate", "--clips", "none", "-o", "out"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait (without a deadline: the bake is minutes long on a loaded machine) for
    // its staging folder and the lock file in it, then kill it as a node would.
    let left = loop {
        let found = if out.is_dir() { staging(&out) } else { Vec::new() };
        let lock = |s: &String| std::fs::read_to_string(out.join(s).join(".facebake-lock")).unwrap_or_default();
        if found.first().is_some_and(|s| lock(s).contains("pid ")) {
            break found;
        }
        if child.try_wait().unwrap().is_some() {
            panic!("the bake ended before its staging folder was seen");
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    };
    child.kill().unwrap();
    child.wait().unwrap();
    let marker = std::fs::read_to_string(out.join(&left[0]).join(".facebake-lock")).unwrap();
    assert!(marker.starts_with("facebake staging folder") && marker.contains("pid "), "{marker}");
    assert!(run(&dir, &["eval", "-o", "out/x.obj"]).status.success());
    assert!(staging(&out).is_empty(), "the killed run's {left:?} is removed");
}

#[test]
fn shards_in_separate_pid_namespaces_keep_each_others_work() {
    let probe = Command::new("unshare").args(["-pf", "--mount-proc", "true"]).output();
    if !probe.is_ok_and(|o| o.status.success()) {
        println!("note: `unshare -pf --mount-proc` is not available here (needs root or user namespaces); skipped");
        return;
    }
    let dir = scratch("namespaces");
    let entries: String = (0..8)
        .map(|i| format!("[[entry]]\nmesh = \"builtin\"\nstem = \"n{i}\"\nintensity = {}\n\n", 0.2 + 0.1 * i as f64))
        .collect();
    std::fs::write(dir.join("m.toml"), entries).unwrap();
    // Each shard under a shell, shard 1 after three short processes: its process
    // id in its namespace (5) is one the other namespace does not have, and the
    // other's (2) one it does not have, as on two nodes.
    let shard = |k: u32| {
        let before = if k == 1 { "/bin/true; /bin/true; /bin/true; " } else { "" };
        let bake = format!(
            "{before}{} bake --manifest m.toml --shard {k}/2 --sets muscles --clips onsets -o out; exit $?",
            env!("CARGO_BIN_EXE_facebake")
        );
        Command::new("unshare")
            .current_dir(&dir)
            .args(["-pf", "--mount-proc", "sh", "-c", &bake])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (shard(1), shard(2));
    for (k, child) in [(1, a), (2, b)] {
        let out = child.wait_with_output().unwrap();
        assert!(out.status.success(), "shard {k}/2: {}", String::from_utf8_lossy(&out.stderr));
    }
    let names = listing(&dir.join("out"));
    for i in 0..8 {
        assert!(names.contains(&format!("n{i}.glb")) && names.contains(&format!("n{i}.report.json")), "{names:?}");
    }
    assert!(staging(&dir.join("out")).is_empty(), "{names:?}");
    assert!(run(&dir, &["merge-reports", "out"]).status.success());
}

#[test]
fn bad_stems_and_shards_are_refused() {
    let dir = scratch("stems");
    assert!(run(&dir, &["eval", "-o", "h.obj"]).status.success());
    for name in ["..obj", ".obj", "a\nb.obj"] {
        std::fs::copy(dir.join("h.obj"), dir.join(name)).unwrap();
        refused(&dir, &["bake", name, "--no-validate", "-o", "out"], &["output stem", "may not"]);
    }
    assert!(!dir.join("out").exists() || listing(&dir.join("out")).is_empty());
    let entry = |stem: &str| format!("[[entry]]\nmesh = \"builtin\"\nstem = \"{stem}\"\n\n");
    let text = format!("{}{}", entry("Head"), entry("head"));
    std::fs::write(dir.join("m.toml"), text).unwrap();
    refused(&dir, &["bake", "--manifest", "m.toml"], &["m.toml entry 1", "`head`", "entry 0", "case"]);
    std::fs::write(dir.join("one.toml"), entry("a")).unwrap();
    for shard in [" 1/2", "+1/2", "01/02", "1/ 2", "1/2 ", "0/2", "1/0"] {
        refused(&dir, &["bake", "--manifest", "one.toml", "--shard", shard], &["--shard", "expected K/N"]);
    }
}

#[test]
fn obj_coordinates_are_reported_as_written() {
    let dir = scratch("coordinate");
    std::fs::write(dir.join("big.obj"), "v 0 0 0\nv 1e308 1 0\nv 1 0 0\nf 1 2 3\n").unwrap();
    refused(&dir, &["eval", "--mesh", "big.obj", "-o", "x.obj"], &["big.obj", "1e308", "`v` line 2"]);
    let out = run(&dir, &["eval", "--mesh", "big.obj", "-o", "x.obj"]);
    assert!(!String::from_utf8_lossy(&out.stderr).contains("inf"));
}

#[test]
fn render_from_a_file_without_targets_says_so() {
    let dir = scratch("untargeted");
    // One triangle, no morph targets (like 27 files of the Khronos sample corpus).
    let bin: Vec<u8> =
        [0.0f32, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.01, 0.0].iter().flat_map(|f| f.to_le_bytes()).collect();
    use base64::Engine;
    let uri =
        format!("data:application/octet-stream;base64,{}", base64::engine::general_purpose::STANDARD.encode(&bin));
    let gltf = serde_json::json!({
        "asset": { "version": "2.0" }, "scene": 0, "scenes": [{ "nodes": [0] }], "nodes": [{ "mesh": 0 }],
        "meshes": [{ "primitives": [{ "attributes": { "POSITION": 0 } }] }],
        "accessors": [{ "bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                        "min": [0.0, 0.0, 0.0], "max": [0.01, 0.01, 0.0] }],
        "bufferViews": [{ "buffer": 0, "byteLength": 36 }],
        "buffers": [{ "byteLength": 36, "uri": uri }],
    });
    std::fs::write(dir.join("plain.gltf"), gltf.to_string()).unwrap();
    refused(&dir, &["render", "--from", "plain.gltf", "-o", "r"], &["plain.gltf", "no morph targets"]);
    refused(&dir, &["render", "--from", "plain.gltf", "--targets", "-o", "r"], &["no morph targets"]);
    refused(&dir, &["render", "--from", "plain.gltf", "--expression", "happiness", "-o", "r"], &["--from"]);
    assert!(!dir.join("r").exists(), "nothing written");
}

#[test]
fn budgets_are_checked_before_the_work_and_name_the_commands_own_options() {
    let dir = scratch("budgets");
    refused(
        &dir,
        &["render", "--clip", "timeline_story", "--fps", "60", "--size", "4096", "-o", "r"],
        &["frames of clip `timeline_story`", "GB", "--fps", "--size"],
    );
    let out = run(&dir, &["inspect", "--subdivide", "4", "--gates", "none"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("inspect's limit") && err.contains("--subdivide 2"), "{err}");
    for foreign in ["--no-validate", "--vat-fps", "--hold", "--clips"] {
        assert!(!err.contains(foreign), "inspect's hint names only its own options: {err}");
    }
    assert!(!dir.join("r").exists());
}
