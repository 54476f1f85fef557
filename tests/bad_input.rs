//! Bad input gets one clear message naming the file and the problem, exit code 2,
//! no panic and no output file.

use std::path::{Path, PathBuf};
use std::process::Command;

const RIG: &str = include_str!("../assets/seed.rig.toml");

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

/// A head frame that is not one: a zero vector, up and front not at right angles.
#[test]
fn bad_head_frame() {
    let with = |frame: &str| format!("format = \"facebake-rig-1\"\nframe = {frame}");
    let format = "format = \"facebake-rig-1\"";
    bad_rig(
        "frame0",
        format,
        &with("{ up = [0.0, 0.0, 0.0], front = [0.0, 0.0, 1.0] }"),
        &["frame: up is a zero vector"],
    );
    bad_rig(
        "frame1",
        format,
        &with("{ up = [0.0, 1.0, 0.0], front = [0.0, 1.0, 1.0] }"),
        &["up and front must be orthogonal"],
    );
    bad_rig("frame2", format, &with("{ up = [0.0, 1.0], front = [0.0, 0.0, 1.0] }"), &["rig.toml", "3 items"]);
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
    fails_with(&["eval", "--muscle", "temporalis=0.2"], &["unknown muscle `temporalis`"]);
    fails_with(&["eval", "--muscle", "risorius_L=abc"], &["not a number"]);
}

#[test]
fn unwritable_output_folder() {
    let dir = scratch("unwritable");
    let file = write(&dir, "not-a-dir", "x");
    let target = format!("{file}/pose.obj");
    fails_with(&["eval", "-o", &target], &["not-a-dir"]);
}

// ---- issue 8: every input, hostile or huge ---------------------------------------

const FACS: &str = include_str!("../assets/facs.toml");
const STORY: &str = include_str!("../assets/story.timeline.toml");

/// The files in `dir`, sorted (hidden ones included).
fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .map(|r| r.map(|e| e.unwrap().file_name().to_string_lossy().to_string()).collect())
        .unwrap_or_default();
    names.sort();
    names
}

/// `facebake bake ARGS --out-dir DIR/out` fails with exit 2 naming `expect`, within
/// `secs` seconds, and leaves the output folder as it was.
fn bake_fails(dir: &Path, args: &[&str], expect: &[&str], secs: u64) {
    let out_dir = dir.join("out");
    std::fs::create_dir_all(&out_dir).unwrap();
    let before = listing(&out_dir);
    let start = std::time::Instant::now();
    let mut all = vec!["bake", "--out-dir", out_dir.to_str().unwrap()];
    all.extend_from_slice(args);
    fails_with(&all, expect);
    assert!(start.elapsed().as_secs() < secs, "{args:?} took {:?}", start.elapsed());
    assert_eq!(listing(&out_dir), before, "{args:?}: the output folder holds nothing new");
}

#[test]
fn huge_timeline_numbers_are_refused_before_any_work() {
    let dir = scratch("timeline-huge");
    let cases = [
        ("end", STORY.replace("end = 63.0", "end = 1e12"), "end = 1e12"),
        ("end300", STORY.replace("end = 63.0", "end = 1e300"), "end = 1e300"),
        ("at", STORY.replace("at = 3.0", "at = 1e7"), "event[0].at = 1e7"),
        ("at300", STORY.replace("at = 3.0", "at = 1e300"), "event[0].at"),
        ("transition", STORY.replace("at = 3.0", "at = 3.0\ntransition = 1e9"), "event[0].transition"),
        ("intensity", STORY.replace("intensity = 0.8", "intensity = inf"), "event[1].intensity"),
    ];
    for (name, text, field) in cases {
        let t = write(&dir, &format!("{name}.toml"), &text);
        bake_fails(&dir, &["--timeline", &t], &[&format!("{name}.toml"), field], 20);
    }
    // The last change ending past one hour, from allowed parts.
    let late = "format = \"facebake-timeline-1\"\nname = \"late\"\n[[event]]\nat = 3599.0\ntransition = 100.0\nemotion = \"happiness\"\n";
    let t = write(&dir, "late.toml", late);
    bake_fails(&dir, &["--timeline", &t], &["late.toml", "3600 s limit"], 20);
}

#[test]
fn too_many_events_are_refused_and_many_are_fast() {
    let dir = scratch("events");
    let events = |n: usize| {
        let mut t = "format = \"facebake-timeline-1\"\nname = \"many\"\n".to_string();
        for i in 0..n {
            let e = if i % 2 == 0 { "happiness" } else { "sadness" };
            t += &format!("[[event]]\nat = {}\nexpression = \"{e}\"\ntransition = 0.1\n", i as f64 * 0.2);
        }
        t
    };
    let t = write(&dir, "too_many.toml", &events(10_001));
    bake_fails(&dir, &["--timeline", &t], &["too_many.toml", "10001 events", "10000"], 20);
    // 4,000 events (800 s) bake in linear time: keys by binary search.
    let t = write(&dir, "many.toml", &events(4_000));
    let out = dir.join("many");
    let start = std::time::Instant::now();
    let run = Command::new(env!("CARGO_BIN_EXE_facebake"))
        .args(["bake", "--clips", "timelines", "--sets", "muscles", "--no-validate", "--timeline", &t, "--out-dir"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    assert!(start.elapsed().as_secs() < 30, "4000 events took {:?}", start.elapsed());
}

#[test]
fn huge_facs_numbers_and_duplicates_are_refused() {
    let dir = scratch("facs-huge");
    let cases = [
        ("jaw", FACS.replace("jaw = 14.4", "jaw = 1e6"), "rate of `jaw` = 1000000"),
        ("rate", FACS.replace("zygomaticus_major = 0.19", "zygomaticus_major = 1e300"), "zygomaticus_major"),
        ("longest", FACS.replacen("longest = 1.00", "longest = inf", 1), "appearance_s.longest = inf"),
        (
            "dup_expression",
            FACS.replace("id = \"surprise\"", "id = \"happiness\""),
            "expression `happiness` is listed twice",
        ),
        ("dup_number", FACS.replace("number = 2\n", "number = 1\n"), "emotion number 1 is used twice"),
    ];
    for (name, text, field) in cases {
        assert_ne!(text, FACS, "fixture {name} changed nothing");
        let f = write(&dir, &format!("{name}.toml"), &text);
        bake_fails(&dir, &["--facs", &f], &[&format!("{name}.toml"), field], 20);
    }
}

#[test]
fn huge_rig_numbers_are_refused() {
    bad_rig("scale", "scale = 1.3", "scale = 1e308", &["scale = 1e308", "at most 1000"]);
    bad_rig(
        "offset",
        "vertex = 11853, normal_offset = -0.05",
        "vertex = 11853, normal_offset = -1e300",
        &["normal_offset = -1e300"],
    );
}

#[test]
fn still_skin_above_the_lips_needs_a_width_and_a_height() {
    let still =
        |lx: &str, dy: &str| format!("[jaw]\nstill_above = {{ centre = {{ vertex = 523 }}, lx = {lx}, dy = {dy} }}\n");
    bad_rig("still_lx", "[jaw]\n", &still("-0.2", "0.05"), &["jaw.still_above.lx = -0.2"]);
    bad_rig("still_dy", "[jaw]\n", &still("0.2", "-1"), &["jaw.still_above.dy = -1"]);
    bad_rig("still_nan", "[jaw]\n", &still("nan", "0.05"), &["jaw.still_above.lx"]);
}

#[test]
fn masks_naming_masks_resolve_once() {
    // Eight masks, each naming the next eight times: 8^8 resolutions if each were
    // resolved every time it is named.
    let dir = scratch("masks");
    let mut rig = RIG.to_string();
    for i in 0..8 {
        let next = if i == 7 { "skin".to_string() } else { format!("m{}", i + 1) };
        let groups = vec![format!("\"{next}\""); 8].join(", ");
        rig += &format!("\n[[mask]]\nname = \"m{i}\"\ngroups = [{groups}]\nweight_map = \"jaw_region\"\n");
    }
    rig = rig.replacen("groups = [\"lower_face\"]", "groups = [\"m0\"]", 1);
    let path = write(&dir, "masks.rig.toml", &rig);
    let start = std::time::Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_facebake")).args(["rig", "--rig", &path]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(start.elapsed().as_secs() < 10, "took {:?}", start.elapsed());
}

#[test]
fn budget_over_clips_rates_and_vertices_is_checked_first() {
    let dir = scratch("budget");
    bake_fails(&dir, &["--vat-fps", "1000", "--hold", "3600"], &["command line", "vertex poses", "--vat-fps"], 20);
    bake_fails(&dir, &["--intensity", "10"], &["command line", "beyond the model", "--intensity"], 20);
    bake_fails(&dir, &["--intensity", "-1"], &["--intensity = -1", "from 0 to 10"], 20);
    bake_fails(&dir, &["--vat-fps", "0"], &["--vat-fps = 0"], 20);
    bake_fails(&dir, &["--hold", "nan"], &["--hold = NaN"], 20);
    // A jaw beyond what LINEAR keys can follow within the clip tolerance.
    let f = write(&dir, "jaw89.toml", &FACS.replace("jaw = 14.4", "jaw = 89"));
    bake_fails(&dir, &["--facs", &f], &["clip `onset_surprise`", "jaw reaches 89"], 20);
    // Tables with more Action Units than the 200 targets allowed.
    let many: String = (100..220)
        .map(|n| format!("\n[[action_unit]]\nau = {n}\nname = \"extra {n}\"\nrates = {{ risorius = 0.1 }}\n"))
        .collect();
    let f = write(&dir, "many_aus.toml", &(FACS.to_string() + &many));
    bake_fails(&dir, &["--facs", &f, "--clips", "none"], &["morph targets", "over the limit of 200"], 20);
}

#[test]
fn devices_fifos_and_degenerate_meshes_are_refused() {
    let dir = scratch("devices");
    let fifo = dir.join("fifo");
    let made = Command::new("mkfifo").arg(&fifo).status().map(|s| s.success()).unwrap_or(false);
    let mut specials = vec!["/dev/zero".to_string()];
    if made {
        specials.push(fifo.display().to_string());
    }
    for s in &specials {
        for flag in ["--mesh", "--rig", "--facs", "--timeline"] {
            bake_fails(&dir, &[flag, s], &[s, "not a regular file"], 10);
        }
        fails_with(&["validate", s], &[s, "not a regular file"]);
    }
    let point = write(&dir, "point.obj", "v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 3\n");
    bake_fails(&dir, &["--mesh", &point], &["point.obj", "a point or a line"], 10);
    let flat = write(&dir, "flat.obj", "v 0 0 0\nv 1 0 0\nv 0 0 1\nf 1 2 3\n");
    bake_fails(&dir, &["--mesh", &flat], &["flat.obj", "no height"], 10);
    bake_fails(&dir, &[&point, "--mesh", &flat], &["--mesh and OBJ arguments"], 10);
}

#[test]
fn command_line_numbers_name_their_range() {
    fails_with(&["render", "--intensity", "nan", "-o", "/nonexistent-render"], &["--intensity = NaN", "-10 to 10"]);
    fails_with(&["eval", "--jaw", "-200"], &["--jaw = -200", "-90 to 90"]);
    fails_with(&["eval", "--unit", "0"], &["--unit = 0"]);
    let help = Command::new(env!("CARGO_BIN_EXE_facebake")).args(["bake", "--help"]).output().unwrap();
    let help = String::from_utf8_lossy(&help.stdout);
    for range in ["from 0 to 10", "from 0 to 3600", "at most 1000 frames per second", "from 1e-6 to 1000"] {
        assert!(help.contains(range), "bake --help states `{range}`: {help}");
    }
}

#[test]
fn eval_names_the_intensity_and_keeps_links() {
    let dir = scratch("eval-names");
    let run =
        |args: &[&str]| Command::new(env!("CARGO_BIN_EXE_facebake")).current_dir(&dir).args(args).output().unwrap();
    assert!(run(&["eval", "--expression", "happiness"]).status.success());
    assert!(run(&["eval", "--expression", "happiness", "--intensity", "0.7"]).status.success());
    assert_eq!(listing(&dir.join("out")), ["happiness.obj", "happiness@0.7.obj"]);
    let full = std::fs::read(dir.join("out/happiness.obj")).unwrap();
    assert_ne!(full, std::fs::read(dir.join("out/happiness@0.7.obj")).unwrap());
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink("out/happiness.obj", dir.join("link.obj")).unwrap();
        fails_with(
            &["eval", "-o", dir.join("link.obj").to_str().unwrap(), "--expression", "anger"],
            &["link.obj", "symbolic link"],
        );
        assert_eq!(std::fs::read(dir.join("out/happiness.obj")).unwrap(), full, "the link's target is untouched");
        assert!(std::fs::symlink_metadata(dir.join("link.obj")).unwrap().file_type().is_symlink());
    }
}

#[test]
fn failed_output_sets_leave_nothing_and_stale_temporaries_are_cleaned() {
    let dir = scratch("sets");
    // A clip name too long for a file name: the VAT fails after the .glb was staged.
    let long = "x".repeat(240);
    let t = write(&dir, "long.toml", &STORY.replace("name = \"story\"", &format!("name = \"{long}\"")));
    bake_fails(&dir, &["--timeline", &t, "--clips", "timelines", "--vat-fps", "1", "--no-validate"], &["long"], 60);
    // Files named like temporaries but without facebake's marker (the removal of a
    // killed run's own is tested in tests/outputs.rs) are kept, as are others' files.
    let out = dir.join("out");
    std::fs::create_dir_all(out.join(".facebake_head.tmp-4000000000")).unwrap();
    std::fs::write(out.join(".facebake_head.glb.tmp-4000000001"), b"partial").unwrap();
    std::fs::write(out.join("notes.txt"), b"mine").unwrap();
    let run = Command::new(env!("CARGO_BIN_EXE_facebake"))
        .args(["bake", "--sets", "muscles", "--clips", "none", "--out-dir"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    assert_eq!(
        listing(&out),
        [
            ".facebake_head.glb.tmp-4000000001",
            ".facebake_head.tmp-4000000000",
            "facebake_head.glb",
            "facebake_head.report.json",
            "notes.txt"
        ]
    );
}

#[test]
fn press_fade_out_of_range_or_off_the_lids() {
    bad_rig("fade_range", "lx = 0.42", "lx = 0.42\npress_fade = 2.0", &["press_fade", "2"]);
    bad_rig("fade_lid", "lx = 0.42", "lx = 0.42\npress_fade = 0.5", &["press_fade 0.5 needs direction = \"lid\""]);
    // The fade's power: within 1–4, and only where there is a fade to raise.
    bad_rig("power_range", "lx = 0.42", "lx = 0.42\npress_power = 0.5", &["press_power = 0.5", "from 1 to 4"]);
    bad_rig("power_nan", "lx = 0.42", "lx = 0.42\npress_power = nan", &["press_power = NaN"]);
    bad_rig(
        "power_unfaded",
        "lx = 0.42",
        "lx = 0.42\npress_power = 2.0",
        &["press_power 2 needs direction = \"lid\" and a press_fade"],
    );
}

#[test]
fn tables_without_a_kind_the_rig_places_say_where_to_find_it() {
    // FACS tables written before the built-in ones gained the depressor supercilii
    // (which the built-in rig places): one error naming the rig's entry, the kind,
    // and the entry to copy.
    let dir = scratch("facs_old_kind");
    let entry = "[[muscle]]\nid = \"depressor_supercilii\"";
    assert!(FACS.contains(entry), "fixture");
    let start = FACS.find(entry).unwrap();
    let end = start + FACS[start..].find("\n\n").unwrap() + 2;
    let facs = write(&dir, "facs.toml", &format!("{}{}", &FACS[..start], &FACS[end..]));
    let out = dir.join("pose.obj");
    fails_with(
        &["eval", "--facs", &facs, "-o", out.to_str().unwrap()],
        &["built-in rig", "unknown muscle `depressor_supercilii`", "copy its [[muscle]] entry from assets/facs.toml"],
    );
    assert!(!out.exists());
}

#[test]
fn fixed_length_lists_refuse_extra_or_missing_items() {
    // serde's own arrays and tuples stop reading after their length: a third corner,
    // a fourth coordinate or a third item in a [vertex, weight] pair would load.
    bad_rig(
        "pair_extra",
        "[[6983, 0.5], [6996, 0.5]]",
        "[[6983, 0.5, 7], [6996, 0.5]]",
        &["invalid length 3", "[vertex index, weight]"],
    );
    bad_rig(
        "pair_short",
        "[[6983, 0.5], [6996, 0.5]]",
        "[[6983], [6996, 0.5]]",
        &["invalid length 1", "[vertex index, weight]"],
    );
    bad_rig(
        "axis_extra",
        "x_axis = [1.0, 0.0, 0.0]",
        "x_axis = [1.0, 0.0, 0.0, 0.0]",
        &["invalid length 4", "3 items"],
    );
    bad_rig(
        "offset_short",
        "normal_offset = -0.05 }",
        "normal_offset = -0.05, offset = [0.0, 0.1] }",
        &["invalid length 2", "3 items"],
    );
    bad_rig("wrap_extra", "lx = 0.42", "lx = 0.42\nwrap = [0.5, 0.0, 0.1]", &["invalid length 3", "2 items"]);
}

#[test]
fn lid_wrap_out_of_range_or_without_corners() {
    bad_rig("wrap_range", "lx = 0.42", "lx = 0.42\nwrap = [2.0, 0.0]", &["wrap (inner corner)", "2"]);
    bad_rig("wrap_nan", "lx = 0.42", "lx = 0.42\nwrap = [0.5, nan]", &["wrap (outer corner)", "NaN"]);
    bad_rig("wrap_corners", "lx = 0.42", "lx = 0.42\nwrap = [0.5, 0.0]", &["orbicularis_oris", "wrap needs corners"]);
    bad_rig(
        "edge_rings_corners",
        "lx = 0.42",
        "lx = 0.42\nedge_rings = 3",
        &["orbicularis_oris", "edge_rings needs corners"],
    );
    bad_rig(
        "margin_reach_range",
        "lx = 0.42",
        "lx = 0.42\nmargin_reach = 5.0",
        &["orbicularis_oris", "margin_reach 5 is not from 0 to 4"],
    );
    bad_rig(
        "margin_reach_corners",
        "lx = 0.42",
        "lx = 0.42\nmargin_reach = 1.0",
        &["orbicularis_oris", "margin_reach needs corners"],
    );
    bad_rig(
        "edge_rings_many",
        "lx = 0.42",
        "lx = 0.42\nedge_rings = 21",
        &["orbicularis_oris", "edge_rings 21 is more than 20"],
    );
    bad_rig(
        "tilt_corners",
        "lx = 0.42",
        "lx = 0.42\ncorner_tilt = true",
        &["orbicularis_oris", "corner_tilt needs corners"],
    );
}

#[test]
fn recruits_and_the_tongues_level_name_their_field() {
    let last = "rigid_groups = [\"teeth_lower\", \"tongue\"]";
    let jaw = |name: &str, lines: &str, expect: &[&str]| bad_rig(name, last, &format!("{last}\n{lines}"), expect);
    jaw("level_range", "level_groups = [\"tongue\"]\nlevel = 1.5", &["jaw.level", "1.5 is not a share from 0 to 1"]);
    jaw("level_nan", "level_groups = [\"tongue\"]\nlevel = nan", &["jaw.level", "NaN"]);
    jaw(
        "level_none",
        "level_groups = [\"eye_L\"]\nlevel = 0.5",
        &["jaw.level_groups", "selects no vertex of rigid_groups"],
    );
    let recruit = |name: &str, table: &str, expect: &[&str]| {
        bad_rig(name, last, &format!("{last}\n\n[[recruit]]\n{table}\n"), expect)
    };
    recruit(
        "recruit_share",
        "muscle = \"zygomaticus_major\"\nadd = { levator_labii_superioris = 1.5 }",
        &["recruit[0] (zygomaticus_major).add.levator_labii_superioris", "share 1.5: expected 0 to 1"],
    );
    recruit(
        "recruit_unplaced",
        "muscle = \"mentalis\"\nadd = { levator_labii_superioris = 0.3 }",
        &["recruit[0] (mentalis)", "not a muscle this rig places"],
    );
    recruit(
        "recruit_chain",
        "muscle = \"zygomaticus_major\"\nadd = { zygomaticus_major = 0.3 }",
        &["recruit[0] (zygomaticus_major).add.zygomaticus_major", "recruits do not chain"],
    );
    recruit("recruit_field", "muscle = \"zygomaticus_major\"\nadd = {}\nwhy = 1", &["unknown field `why`"]);
}

#[test]
fn action_unit_additions_name_their_field() {
    let last = "rigid_groups = [\"teeth_lower\", \"tongue\"]";
    let add = |name: &str, table: &str, expect: &[&str]| {
        bad_rig(name, last, &format!("{last}\n\n[[action_unit]]\n{table}\n"), expect)
    };
    add(
        "au_unplaced",
        "au = 7\nadd = { mentalis = 0.2 }",
        &["action_unit[0] (AU7).add.mentalis", "not a muscle this rig places"],
    );
    add("au_jaw", "au = 7\nadd = { jaw = 2.0 }", &["action_unit[0] (AU7).add.jaw", "only muscles"]);
    // Each rate within ±10, and its sum with the tables' (AU45's upper lid: 1.0) too.
    add(
        "au_sum",
        "au = 45\nadd = { orbicularis_oculi_upper = 9.5 }",
        &["(AU45).add.orbicularis_oculi_upper", "at 10.5"],
    );
    add(
        "au_huge",
        "au = 7\nadd = { orbicularis_oculi_upper = 1e9 }",
        &["action_unit[0] (AU7).add.orbicularis_oculi_upper = 1e9", "from -10 to 10"],
    );
    add("au_field", "au = 7\nadd = { orbicularis_oculi_upper = 0.2 }\nwhy = \"x\"", &["unknown field `why`"]);
    let twice = "au = 7\nadd = { orbicularis_oculi_upper = 0.2 }\n\n[[action_unit]]\nau = 7\nadd = { orbicularis_oculi_upper = 0.1 }";
    add("au_twice", twice, &["action_unit[1] (AU7)", "given twice"]);
    // An AU the tables lack is skipped (the rig may meet other tables), but twice is
    // still an error.
    let missing =
        "au = 99\nadd = { orbicularis_oculi_upper = 0.2 }\n\n[[action_unit]]\nau = 99\nadd = { mentalis = 1.0 }";
    add("au_missing_twice", missing, &["action_unit[1] (AU99)", "given twice"]);
}
