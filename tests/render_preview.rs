//! `render --from` and `render --clip` end to end: a bake read back and previewed,
//! the APNG decoded by the png crate (frame count and delays from the clip's length
//! and the rate), the sheets' layout from the file's target sets.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn facebake(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_facebake")).args(args).output().unwrap()
}

fn dir(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("facebake-preview-{}-{name}", std::process::id()))
}

fn png_size(path: &Path) -> (u32, u32) {
    let dec = png::Decoder::new(std::fs::File::open(path).unwrap()).read_info().unwrap();
    (dec.info().width, dec.info().height)
}

/// (frames, total delay in seconds) of an APNG.
fn apng(path: &Path) -> (u32, f64) {
    let mut dec = png::Decoder::new(std::fs::File::open(path).unwrap()).read_info().unwrap();
    let frames = dec.info().animation_control.expect("an animated PNG").num_frames;
    let mut buf = vec![0; dec.output_buffer_size()];
    let mut total = 0.0;
    for _ in 0..frames {
        dec.next_frame(&mut buf).unwrap();
        let fc = dec.info().frame_control.unwrap();
        total += fc.delay_num as f64 / fc.delay_den as f64;
    }
    (frames, total)
}

#[test]
fn previews_from_a_bake_and_from_the_model() {
    let out = dir("bake");
    let o = out.to_str().unwrap();
    let b = facebake(&["bake", "--clips", "emotions", "--emotion", "surprise", "--out-dir", o, "--no-validate"]);
    assert!(b.status.success(), "{}", String::from_utf8_lossy(&b.stderr));
    let glb = out.join("facebake_head.glb");
    let g = glb.to_str().unwrap();
    let r = facebake(&[
        "render",
        "--from",
        g,
        "--targets",
        "--clip",
        "emotion_01_surprise",
        "--fps",
        "10",
        "--size",
        "128",
        "-o",
        o,
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    // The clip lasts onset + 1 s hold + offset; the file's last key time is its length.
    let gltf = gltf::Gltf::open(&glb).unwrap();
    let clip = gltf.animations().find(|a| a.name() == Some("emotion_01_surprise")).unwrap();
    let length = clip.samplers().next().unwrap().input().max().unwrap()[0].as_f64().unwrap();
    let (frames, total) = apng(&out.join("emotion_01_surprise.png"));
    assert_eq!(frames as f64, (length * 10.0).ceil() + 1.0, "one frame per 0.1 s and one at the end");
    assert!((total - (length + 0.1)).abs() < 0.01, "real speed: delays add up to {total} s for {length} s");
    // Frames of size/4 = 32 px in a strip of 8.
    let (sw, _) = png_size(&out.join("emotion_01_surprise_strip.png"));
    assert!(sw >= 8 * 32, "strip {sw} px wide");
    // AU sheet: 6 columns; every paired AU as three tiles (L, R, both).
    let names: Vec<String> = gltf
        .meshes()
        .next()
        .unwrap()
        .extras()
        .as_ref()
        .map(|e| {
            let v: serde_json::Value = serde_json::from_str(e.get()).unwrap();
            v["targetNames"].as_array().unwrap().iter().map(|n| n.as_str().unwrap().to_string()).collect()
        })
        .unwrap();
    let aus: Vec<&String> = names.iter().filter(|n| n.starts_with("AU")).collect();
    let paired = aus.iter().filter(|n| n.ends_with("_L")).count();
    let tiles = 3 * paired + (aus.len() - 2 * paired);
    let (w, h) = png_size(&out.join("sheet_facs.png"));
    let rows = tiles.div_ceil(6) as u32;
    assert!(w >= 6 * 32 && h >= rows * 32 && h < (rows + 2) * (32 + 30), "{w} x {h} for {tiles} tiles");
    for set in ["muscles", "expressions"] {
        assert!(out.join(format!("sheet_{set}.png")).is_file(), "sheet_{set}.png");
    }
    // The same clip from the model, pattern IV: same length, so the same frame count.
    let m = dir("model");
    let r = facebake(&[
        "render",
        "--clip",
        "emotion_01_surprise",
        "--pattern",
        "IV",
        "--fps",
        "10",
        "--size",
        "128",
        "-o",
        m.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert_eq!(apng(&m.join("emotion_01_surprise.png")).0, frames);
    // An unknown clip names the file's clips; exit 2.
    let bad = facebake(&["render", "--from", g, "--clip", "no_such_clip", "-o", o]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("emotion_01_surprise"));
    let _ = std::fs::remove_dir_all(out);
    let _ = std::fs::remove_dir_all(m);
}
