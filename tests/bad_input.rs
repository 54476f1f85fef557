//! Bad input gets one clear message naming the file and the problem, exit code 2,
//! no panic and no output file.

use std::path::{Path, PathBuf};
use std::process::Command;

const RIG: &str = include_str!("../assets/hm08.rig.toml");

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("facebake-bad-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs facebake; asserts exit code 2, no panic, and `expect` in the message.
fn fails_with(args: &[&str], expect: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_facebake")).args(args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: exit {:?}, stderr: {err}", out.status.code());
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    assert_eq!(err.lines().filter(|l| l.starts_with("facebake: error")).count(), 1, "one error line: {err}");
    for e in expect {
        assert!(err.contains(e), "{args:?}: expected `{e}` in: {err}");
    }
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

fn bad_rig(name: &str, from: &str, to: &str, expect: &[&str]) {
    let dir = scratch(name);
    assert!(RIG.contains(from), "fixture: `{from}` not in the rig");
    let rig = write(&dir, "rig.toml", &RIG.replacen(from, to, 1));
    let out = dir.join("pose.obj");
    let mut all = vec!["rig.toml"];
    all.extend_from_slice(expect);
    fails_with(&["eval", "--rig", &rig, "-o", out.to_str().unwrap()], &all);
    assert!(!out.exists(), "no output after an error");
}

#[test]
fn rig_naming_a_missing_vertex() {
    bad_rig("missing", "vertex = 7184 }", "vertex = 91234 }", &["hm08 vertex 91234", "v2"]);
}

#[test]
fn zero_length_muscle() {
    bad_rig(
        "zero",
        "v2 = { vertex = 6983 }",
        "v2 = { vertex = 11853, normal_offset = -0.05 }",
        &["zero-length muscle", "frontalis_medial_L"],
    );
}

#[test]
fn rs_not_below_rf() {
    bad_rig("rsrf", "rs = 0.9\nrf = 1.4", "rs = 1.4\nrf = 1.4", &["rs < rf", "corrugator"]);
}

#[test]
fn zero_semi_axis() {
    bad_rig("axis", "lx = 0.42", "lx = 0.0", &["lx = 0", "above 0", "orbicularis_oris"]);
}

#[test]
fn unknown_muscle_kind_and_group() {
    bad_rig("kind", "muscle = \"risorius\"", "muscle = \"risorious\"", &["unknown muscle `risorious`"]);
    bad_rig("group", "groups = [\"lower_face\"]", "groups = [\"chin\"]", &["unknown group `chin`"]);
}

#[test]
fn malformed_rig_toml() {
    bad_rig("toml", "format = \"facebake-rig-1\"", "format = facebake", &["rig.toml"]);
}

#[test]
fn broken_and_nan_obj() {
    let dir = scratch("obj");
    let broken = write(&dir, "broken.obj", "v 0 0 0\nv 1 0 0\nf 1 2 7\n");
    fails_with(&["eval", "--rig", "/nonexistent.toml"], &["/nonexistent.toml"]);
    fails_with(&["eval", "--mesh", &broken], &["broken.obj"]);
    let nan = write(&dir, "nan.obj", "v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n");
    fails_with(&["eval", "--mesh", &nan], &["nan.obj", "non-finite"]);
    fails_with(&["eval", "--mesh", &dir.join("absent.obj").display().to_string()], &["absent.obj"]);
}

#[test]
fn unknown_names_on_the_command_line() {
    fails_with(&["eval", "--expression", "joy"], &["unknown expression `joy`", "happiness"]);
    fails_with(&["eval", "--emotion", "glee"], &["unknown emotion `glee`"]);
    fails_with(&["eval", "--emotion", "35"], &["unknown emotion `35`"]);
    fails_with(&["eval", "--au", "3"], &["unknown Action Unit 3"]);
    fails_with(&["eval", "--muscle", "buccinator=0.2"], &["unknown muscle `buccinator`"]);
    fails_with(&["eval", "--muscle", "risorius_L=abc"], &["not a number"]);
}

#[test]
fn unwritable_output_folder() {
    let dir = scratch("unwritable");
    let file = write(&dir, "not-a-dir", "x");
    let target = format!("{file}/pose.obj");
    fails_with(&["eval", "-o", &target], &["not-a-dir"]);
}
