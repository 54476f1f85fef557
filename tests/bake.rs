//! `bake` end to end on the built-in head: the file's structure (read back with the
//! `gltf` crate), the promised conventions, and validation figures.

use std::process::Command;

use gltf::Gltf;

fn bake(args: &[&str], name: &str) -> (std::path::PathBuf, String) {
    let dir = std::env::temp_dir().join(format!("facebake-bake-{}-{name}", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_facebake"))
        .arg("bake")
        .args(args)
        .arg("--out-dir")
        .arg(&dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(out.status.success(), "bake {args:?}: {}\n{stdout}", String::from_utf8_lossy(&out.stderr));
    (dir, stdout)
}

#[test]
fn default_bake_follows_the_conventions() {
    let (dir, stdout) = bake(&[], "default");
    assert!(stdout.contains("validation passed"), "{stdout}");
    let path = dir.join("facebake_head.glb");
    let bytes = std::fs::read(&path).unwrap();
    let gltf = Gltf::from_slice(&bytes).unwrap();
    let blob = gltf.blob.clone().unwrap();
    let mesh = gltf.meshes().next().unwrap();
    let extras: serde_json::Value = serde_json::from_str(mesh.extras().as_ref().unwrap().get()).unwrap();
    let names: Vec<String> = serde_json::from_value(extras["targetNames"].clone()).unwrap();
    assert!(names.len() <= 200 && names.len() > 60, "{} targets", names.len());
    let mut unique = names.clone();
    unique.sort();
    unique.dedup();
    assert_eq!(unique.len(), names.len(), "target names are unique");
    for must in [
        "M_zygomaticus_major_L",
        "M_orbicularis_oculi_upper_R_relax",
        "AU12_lip_corner_puller_R",
        "AU26_jaw_drop",
        "EXPR_anger",
        "JAW_1of4",
    ] {
        assert!(names.iter().any(|n| n == must), "{must} in {names:?}");
    }
    assert!(mesh.weights().unwrap().iter().all(|w| *w == 0.0));
    let mut sparse = 0;
    let mut zero_views = std::collections::BTreeSet::new();
    for prim in mesh.primitives() {
        assert_eq!(prim.morph_targets().count(), names.len(), "every primitive has every target");
        let reader = prim.reader(|_| Some(&blob[..]));
        let pos: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
        // POSITION min/max are the stored float32 values' bounds.
        let acc = prim.get(&gltf::Semantic::Positions).unwrap();
        let min: Vec<f32> = serde_json::from_value(acc.min().unwrap()).unwrap();
        let max: Vec<f32> = serde_json::from_value(acc.max().unwrap()).unwrap();
        for k in 0..3 {
            assert_eq!(min[k], pos.iter().map(|p| p[k]).fold(f32::INFINITY, f32::min));
            assert_eq!(max[k], pos.iter().map(|p| p[k]).fold(f32::NEG_INFINITY, f32::max));
        }
        for (p, (dp, _, _)) in prim.morph_targets().zip(reader.read_morph_targets()) {
            let a = p.positions().unwrap();
            sparse += a.sparse().is_some() as usize;
            for a in [Some(a.clone()), p.normals()].into_iter().flatten().filter(|a| a.sparse().is_some()) {
                // Godot 3 reads a sparse accessor without a bufferView at twice the
                // rest position; Babylon.js writes sparse values into a packed
                // (12-byte stride) float view in place, for all who share it.
                let v = a.view().expect("a sparse target starts from a bufferView of zeros");
                assert!(v.stride().is_some_and(|s| s > 12), "stride {:?}", v.stride());
                assert!(blob[v.offset()..v.offset() + v.length()].iter().all(|&b| b == 0));
                zero_views.insert(v.index());
            }
            let d: Vec<[f32; 3]> = dp.unwrap().collect();
            let lo: Vec<f32> = serde_json::from_value(a.min().unwrap()).unwrap();
            for k in 0..3 {
                assert!(lo[k] <= d.iter().map(|v| v[k]).fold(f32::INFINITY, f32::min));
            }
        }
    }
    assert!(sparse > names.len() * 3, "most targets are sparse ({sparse})");
    assert_eq!(zero_views.len(), 1, "one zero view shared by every sparse target");
    // Metres, +Y up, face to +Z: a head 0.2-0.3 m tall whose nose points to +Z.
    let (lo, hi) = {
        let prim = mesh.primitives().next().unwrap();
        let b = prim.bounding_box();
        (b.min, b.max)
    };
    assert!((0.2..0.3).contains(&(hi[1] - lo[1])) && hi[2] > -lo[2], "{lo:?} {hi:?}");
    let anims: Vec<String> = gltf.animations().map(|a| a.name().unwrap().to_string()).collect();
    assert_eq!(anims.len(), 6 * 2 + 34 + 1);
    assert!(anims.contains(&"emotion_33_determination".to_string()) && anims.contains(&"timeline_story".to_string()));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("facebake_head.report.json")).unwrap()).unwrap();
    assert_eq!(report["validation"]["passed"], true);
    assert_eq!(report["targets"]["total"], names.len());
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn the_eyes_and_teeth_carry_their_textures() {
    let (dir, _) = bake(&["--sets", "facs", "--clips", "none"], "eyes");
    let bytes = std::fs::read(dir.join("facebake_head.glb")).unwrap();
    let gltf = Gltf::from_slice(&bytes).unwrap();
    let blob = gltf.blob.clone().unwrap();
    // The eye material samples texture 0, an embedded PNG.
    let eye = gltf.materials().find(|m| m.name() == Some("eye")).unwrap();
    let info = eye.pbr_metallic_roughness().base_color_texture().expect("the eyes are textured");
    assert_eq!(info.tex_coord(), 0);
    let gltf::image::Source::View { view, mime_type } = info.texture().source().source() else { panic!("embedded") };
    assert_eq!(mime_type, "image/png");
    let png = &blob[view.offset()..view.offset() + view.length()];
    let mut reader = png::Decoder::new(std::io::Cursor::new(png)).read_info().unwrap();
    let mut texels = vec![0; reader.output_buffer_size()];
    let frame = reader.next_frame(&mut texels).unwrap();
    assert_eq!(frame.color_type, png::ColorType::Rgb);
    let (w, h) = (frame.width as f32, frame.height as f32);
    let texel = |[u, v]: [f32; 2]| {
        let (x, y) = (((u * w) as usize).min(w as usize - 1), ((v * h) as usize).min(h as usize - 1));
        let i = (y * w as usize + x) * 3;
        [texels[i], texels[i + 1], texels[i + 2]]
    };
    // Pupil in the middle, sclera in the corner.
    assert!(texel([0.5, 0.5]).iter().all(|&c| c < 40), "{:?}", texel([0.5, 0.5]));
    assert!(texel([0.0, 0.0]).iter().all(|&c| c > 200), "{:?}", texel([0.0, 0.0]));
    // Round: the same texel value at the same radius in every direction (to a level
    // or two: the texel grid).
    for r in [0.1f32, 0.17, 0.25] {
        let ring: Vec<[u8; 3]> = (0..16)
            .map(|k| (k as f32 * std::f32::consts::PI / 8.0).sin_cos())
            .map(|(s, c)| texel([0.5 + r * c, 0.5 + r * s]))
            .collect();
        let spread =
            (0..3).map(|k| ring.iter().map(|t| t[k]).max().unwrap() - ring.iter().map(|t| t[k]).min().unwrap());
        assert!(spread.max().unwrap() <= 8, "radius {r}: {ring:?}");
    }
    let mut eyes = 0;
    for prim in gltf.meshes().next().unwrap().primitives() {
        if prim.material().name() != Some("eye") {
            continue;
        }
        eyes += 1;
        assert!(prim.get(&gltf::Semantic::Colors(0)).is_none(), "the texture replaces the vertex colours");
        let reader = prim.reader(|_| Some(&blob[..]));
        let pos: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
        let uv: Vec<[f32; 2]> = reader.read_tex_coords(0).unwrap().into_f32().collect();
        assert_eq!(uv.len(), pos.len());
        // Each vertex's coordinates: its direction from the eyeball's centre seen
        // along +Z, on the square round the eyeball (u to +X, v down).
        let n = pos.len() as f32;
        let centre: [f32; 3] = std::array::from_fn(|k| pos.iter().map(|p| p[k]).sum::<f32>() / n);
        let mut front = (0.0f32, [0.0; 2]);
        for (p, t) in pos.iter().zip(&uv) {
            let d: [f32; 3] = std::array::from_fn(|k| p[k] - centre[k]);
            let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let (x, y, z) = (d[0] / len, d[1] / len, d[2] / len);
            assert!(
                (t[0] - (0.5 + 0.5 * x)).abs() < 1e-4 && (t[1] - (0.5 - 0.5 * y)).abs() < 1e-4,
                "{t:?} against {x} {y}"
            );
            if z > front.0 {
                front = (z, *t);
            }
            // Well off the axis on the front half (45° to 90°): sclera. (The back
            // half, inside the head, projects onto the same disc.)
            if (0.0..0.7).contains(&z) {
                assert!(texel(*t).iter().all(|&c| c > 200), "{:?} at {t:?}", texel(*t));
            }
        }
        // The vertex nearest the axis (hm08: about 11° off it) is on the iris: dark
        // and brown.
        let [r, g, b] = texel(front.1);
        assert!(front.0 > 0.95 && r < 150 && g < 150 && r > b + 20, "{:?} at {:?}", [r, g, b], front);
    }
    assert_eq!(eyes, 2);
    // The teeth: texture 1, 512 × 160, on coordinates of their own.
    let teeth = gltf.materials().find(|m| m.name() == Some("teeth")).unwrap();
    let info = teeth.pbr_metallic_roughness().base_color_texture().expect("the teeth are textured");
    assert_eq!(info.texture().index(), 1);
    assert_eq!(teeth.pbr_metallic_roughness().base_color_factor(), [1.0; 4], "the texture is the colour");
    let gltf::image::Source::View { view, mime_type } = info.texture().source().source() else { panic!("embedded") };
    assert_eq!(mime_type, "image/png");
    let mut reader = png::Decoder::new(std::io::Cursor::new(&blob[view.offset()..view.offset() + view.length()]))
        .read_info()
        .unwrap();
    let mut teeth_texels = vec![0; reader.output_buffer_size()];
    let frame = reader.next_frame(&mut teeth_texels).unwrap();
    assert_eq!((frame.width, frame.height, frame.color_type), (512, 160, png::ColorType::Rgb));
    let teeth_texel = |[u, v]: [f32; 2]| {
        let (x, y) = (((u * 512.0) as usize).min(511), ((v * 160.0) as usize).min(159));
        let i = (y * 512 + x) * 3;
        teeth_texels[i..i + 3].iter().map(|&c| u32::from(c)).sum::<u32>()
    };
    // Dark from the first row of the inner faces (the biting edge falls between
    // rows 127 and 128): in every column, each channel of row 128 under half of
    // row 127's (in sRGB; a quarter in linear light), so no lit band runs along
    // the inner side of the edge.
    let edge_row = (facebake::write::palette::EDGE_V * 160.0).round() as usize;
    for x in 0..512 {
        let at = |y: usize| &teeth_texels[(y * 512 + x) * 3..][..3];
        let (outer, inner) = (at(edge_row - 1), at(edge_row));
        assert!(
            (0..3).all(|k| 2 * u32::from(inner[k]) < u32::from(outer[k])),
            "column {x}: {inner:?} against {outer:?}"
        );
    }
    let mut arches = 0;
    for prim in gltf.meshes().next().unwrap().primitives() {
        let extras: serde_json::Value =
            prim.extras().as_ref().map(|e| serde_json::from_str(e.get()).unwrap()).unwrap_or_default();
        let group = extras["facebake"]["group"].as_str().unwrap_or_default().to_string();
        if prim.material().name() != Some("teeth") {
            continue;
        }
        arches += 1;
        let upper = group.contains("upper");
        let reader = prim.reader(|_| Some(&blob[..]));
        let pos: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
        let uv: Vec<[f32; 2]> = reader.read_tex_coords(0).unwrap().into_f32().collect();
        let indices: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
        let triangles: Vec<[u32; 3]> = indices.chunks(3).map(|t| [t[0], t[1], t[2]]).collect();
        assert!(prim.get(&gltf::Semantic::Colors(0)).is_none(), "the texture carries the teeth's shade");
        // Mirror images (x ↔ -x) get mirrored coordinates (u ↔ 1 - u, the same v).
        let mut pairs = 0;
        for (i, p) in pos.iter().enumerate() {
            if let Some(j) = pos.iter().position(|q| (q[0] + p[0]).abs() < 1e-6 && q[1] == p[1] && q[2] == p[2]) {
                assert!((uv[i][0] + uv[j][0] - 1.0).abs() < 1e-5 && (uv[i][1] - uv[j][1]).abs() < 1e-5, "{i} {j}");
                pairs += 1;
            }
        }
        assert!(pairs > pos.len() / 2, "{group}: {pairs} mirrored of {}", pos.len());
        // On the mid-plane's front, the vertex nearest the biting edge (the lowest
        // of the upper arch, the highest of the lower) is at the edge's v, and the
        // one nearest the gum near v = 0, both at u = 0.5.
        let front = pos.iter().map(|p| p[2]).fold(f32::NEG_INFINITY, f32::max);
        let middle: Vec<usize> =
            (0..pos.len()).filter(|&i| pos[i][0].abs() < 1e-4 && pos[i][2] > front - 0.012).collect();
        let height = |i: &usize| if upper { pos[*i][1] } else { -pos[*i][1] };
        let edge = *middle.iter().min_by(|a, b| height(a).total_cmp(&height(b))).unwrap();
        let gum = *middle.iter().max_by(|a, b| height(a).total_cmp(&height(b))).unwrap();
        let edge_v = facebake::write::palette::EDGE_V;
        assert!(uv[edge][1] == edge_v && uv[gum][1] < 0.2, "{group}: edge {:?}, gum {:?}", uv[edge], uv[gum]);
        assert!((uv[edge][0] - 0.5).abs() < 1e-4 && (uv[gum][0] - 0.5).abs() < 1e-4);
        // The coordinates the previews paint (facebake's own function of the rest
        // positions) are the file's.
        let rest: Vec<glam::DVec3> = pos.iter().map(|p| glam::Vec3::from_array(*p).as_dvec3()).collect();
        let ours = facebake::write::palette::painted_uvs(&group, &rest, &triangles).unwrap();
        assert!(ours.iter().zip(&uv).all(|(a, b)| (a[0] - b[0]).abs() < 1e-4 && (a[1] - b[1]).abs() < 1e-4));
        // The triangles facing into the arch (their normal, by winding, towards the
        // arch's centre, horizontally): the file's texture at their centroid is
        // under a third as bright as the same tooth's outer face at mid height.
        let n = pos.len() as f32;
        let (cx, cz) = (pos.iter().map(|p| p[0]).sum::<f32>() / n, pos.iter().map(|p| p[2]).sum::<f32>() / n);
        let mut inward = 0;
        for t in &triangles {
            let [a, b, c] = t.map(|i| glam::Vec3::from_array(pos[i as usize]));
            let normal = (b - a).cross(c - a);
            let mid = (a + b + c) / 3.0;
            if (mid.x - cx) * normal.x + (mid.z - cz) * normal.z >= 0.0 {
                continue;
            }
            inward += 1;
            let at =
                t.iter().fold([0.0f32; 2], |s, &i| [s[0] + uv[i as usize][0] / 3.0, s[1] + uv[i as usize][1] / 3.0]);
            let (inner, outer) = (teeth_texel(at), teeth_texel([at[0], 0.6 * edge_v]));
            assert!(3 * inner < outer, "{group}: {t:?} at {at:?}: {inner} against {outer}");
        }
        assert!(inward >= 32, "{group}: {inward} inner triangles");
        // Everything on the arch's front half lies on the texture's middle half.
        assert!(uv.iter().zip(&pos).filter(|(_, p)| p[2] > front - 0.01).all(|(t, _)| (0.25..0.75).contains(&t[0])));
    }
    assert_eq!(arches, 2);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn the_mouths_lining_is_tinted_dark_by_color_0() {
    use facebake::write::palette::{Part, CAVITY};
    let (dir, _) = bake(&["--sets", "facs", "--clips", "none"], "lining");
    let bytes = std::fs::read(dir.join("facebake_head.glb")).unwrap();
    let gltf = Gltf::from_slice(&bytes).unwrap();
    let blob = gltf.blob.clone().unwrap();
    let skin = Part::Skin.albedo();
    for prim in gltf.meshes().next().unwrap().primitives() {
        let reader = prim.reader(|_| Some(&blob[..]));
        let colors = reader.read_colors(0).map(|c| c.into_rgb_f32().collect::<Vec<_>>());
        if prim.material().name() != Some("skin") {
            assert!(colors.is_none(), "only the skin carries COLOR_0");
            continue;
        }
        let colors = colors.expect("the skin carries COLOR_0");
        let positions: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
        let front = positions.iter().map(|p| p[2]).fold(f32::MIN, f32::max);
        let (mut dark, mut plain) = (0, 0);
        for (c, p) in colors.iter().zip(&positions) {
            if *c == [1.0; 3] {
                plain += 1;
                continue;
            }
            dark += 1;
            // Skin × tint = the cavity's colour, on skin inside the mouth: behind
            // the nose's tip (the face's front) by more than 1 cm, within 5 cm of
            // the mid-plane.
            for k in 0..3 {
                assert!((skin[k] * c[k] - CAVITY[k]).abs() < 1e-6, "{c:?}");
            }
            assert!(
                p[2] < front - 0.01 && p[0].abs() < 0.05,
                "a tinted vertex at {p:?}, the face's front at z {front}"
            );
        }
        assert!(dark > 20 && plain > 5 * dark, "{dark} dark, {plain} plain");
    }
}

#[test]
fn teeth_that_fit_no_arch_keep_a_plain_material() {
    // The built-in head with its lower teeth flattened onto one plane: no arch fits
    // them, and the two arches share the teeth's material, so it is plain (ivory, no
    // texture) and the file stays valid; the eyes are still textured.
    let dir = std::env::temp_dir().join(format!("facebake-flat-teeth-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let head = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/head.obj")).unwrap();
    let mut v = 0;
    let obj: String = head
        .lines()
        .map(|l| {
            if let Some(xyz) = l.strip_prefix("v ") {
                v += 1;
                // teeth_lower: vertices 4538..4606 (head.json's groups), 1-based in OBJ.
                if (4539..=4606).contains(&v) {
                    let c: Vec<&str> = xyz.split_whitespace().collect();
                    return format!("v {} 6.5 {}\n", c[0], c[2]);
                }
            }
            format!("{l}\n")
        })
        .collect();
    let mesh = dir.join("flat.obj");
    std::fs::write(&mesh, obj).unwrap();
    let (out, stdout) = bake(&["--mesh", mesh.to_str().unwrap(), "--sets", "facs", "--clips", "none"], "flat");
    assert!(stdout.contains("validation passed"), "{stdout}");
    let gltf = Gltf::from_slice(&std::fs::read(out.join("flat.glb")).unwrap()).unwrap();
    let material = |name: &str| gltf.materials().find(|m| m.name() == Some(name)).unwrap();
    assert!(material("teeth").pbr_metallic_roughness().base_color_texture().is_none());
    assert_eq!(material("teeth").pbr_metallic_roughness().base_color_factor()[..3], [0.86, 0.82, 0.70]);
    assert!(material("eye").pbr_metallic_roughness().base_color_texture().is_some());
    assert_eq!(gltf.textures().count(), 1);
    std::fs::remove_dir_all(out).unwrap();
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn emotion_regions_keep_their_own_pace() {
    // Row 33, determination: sad brows (sadness, 0.78 s) and anger's lips (0.50 s).
    let (dir, _) =
        bake(&["--sets", "muscles", "--clips", "emotions", "--emotion", "determination", "--no-validate"], "pace");
    let bytes = std::fs::read(dir.join("facebake_head.glb")).unwrap();
    let gltf = Gltf::from_slice(&bytes).unwrap();
    let anim = gltf.animations().next().unwrap();
    let extras: serde_json::Value = serde_json::from_str(anim.extras().as_ref().unwrap().get()).unwrap();
    let clip: facebake::bake::clips::Clip = serde_json::from_value(extras["facebake"]["clip"].clone()).unwrap();
    let brow = &clip.muscles["frontalis_medial_L"].transitions[0];
    let lips = &clip.muscles["orbicularis_oris"].transitions[0];
    assert_eq!((brow.start, brow.duration, brow.to), (0.0, 0.78, 0.29));
    assert_eq!((lips.start, lips.duration, lips.to), (0.0, 0.50, 0.46));
    let offset = &clip.muscles["orbicularis_oris"].transitions[1];
    assert!((offset.start - (0.78 + 1.0)).abs() < 1e-12, "offset after the slowest region and the hold");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn gltf_and_cubicspline_variant_validates() {
    let (dir, stdout) =
        bake(&["--format", "gltf", "--interpolation", "cubicspline", "--clips", "onsets,timelines"], "cubic");
    assert!(stdout.contains("validation passed"), "{stdout}");
    assert!(dir.join("facebake_head.gltf").exists() && dir.join("facebake_head.bin").exists());
    let out = Command::new(env!("CARGO_BIN_EXE_facebake"))
        .arg("validate")
        .arg(dir.join("facebake_head.gltf"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stdout));
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn bad_bake_input_is_refused_without_output() {
    let dir = std::env::temp_dir().join(format!("facebake-bakebad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let timeline = dir.join("t.toml");
    std::fs::write(&timeline, "format = \"facebake-timeline-1\"\nname = \"x\"\n[[event]]\nat = 1.0\nemotion = \"happiness\"\n[[event]]\nat = 1.2\nemotion = \"anger\"\n").unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["--emotion".into(), "glee".into()], "unknown emotion `glee`"),
        (vec!["--sets".into(), "wrinkles".into()], "wrinkles"),
        (vec!["--timeline".into(), timeline.display().to_string()], "overlapping"),
        (vec!["--sets".into(), "facs".into()], "clips drive the muscle basis"),
    ];
    for (args, expect) in cases {
        let out = Command::new(env!("CARGO_BIN_EXE_facebake"))
            .arg("bake")
            .args(&args)
            .arg("--out-dir")
            .arg(&dir)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(expect) && !err.contains("panicked"), "{args:?}: {err}");
    }
    let negative = dir.join("n.toml");
    std::fs::write(&negative, "format = \"facebake-timeline-1\"\nname = \"n\"\n[[event]]\nat = -1.0\nneutral = true\n")
        .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_facebake"))
        .args(["bake", "--timeline"])
        .arg(&negative)
        .arg("--out-dir")
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("n.toml: event[0]"));
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().extension().is_some_and(|x| x == "glb"))
        .collect();
    assert!(leftovers.is_empty(), "no output after an error");
    std::fs::remove_dir_all(dir).unwrap();
}

fn facebake(args: &[&std::ffi::OsStr]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_facebake")).args(args).output().unwrap()
}

#[test]
fn unwritable_folder_and_mismatched_rig_are_input_errors() {
    let dir = std::env::temp_dir().join(format!("facebake-bakeio-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("not-a-folder");
    std::fs::write(&file, "x").unwrap();
    let out = facebake(&["bake".as_ref(), "--out-dir".as_ref(), file.join("sub").as_os_str()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not-a-folder"));
    // A mesh the built-in rig does not fit: a single quad.
    let quad = dir.join("quad.obj");
    std::fs::write(&quad, "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n").unwrap();
    let out = facebake(&["bake".as_ref(), quad.as_os_str(), "--out-dir".as_ref(), dir.as_os_str()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("quad.obj") && !err.contains("panicked"), "{err}");
    assert_eq!(err.lines().filter(|l| l.starts_with("facebake: error")).count(), 1, "{err}");
    assert!(!dir.join("quad.glb").exists());
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn validate_refuses_another_rig_and_compares_references() {
    let (dir, _) = bake(&["--sets", "muscles", "--clips", "onsets", "--no-validate"], "digest");
    let glb = dir.join("facebake_head.glb");
    let rig = dir.join("other.rig.toml");
    let text = include_str!("../assets/hm08.rig.toml").replace("scale = 2.5", "scale = 2.4");
    std::fs::write(&rig, text).unwrap();
    let out = facebake(&["validate".as_ref(), glb.as_os_str(), "--rig".as_ref(), rig.as_os_str()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("rig digest mismatch"), "{err}");
    // --reference: a file against itself matches target by target and clip by clip.
    let out = facebake(&["validate".as_ref(), glb.as_os_str(), "--reference".as_ref(), glb.as_os_str()]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    assert!(stdout.contains("target M_zygomaticus_major_L") && stdout.contains("clip onset_anger"), "{stdout}");
    // Against a bake from another rig, the targets of the changed muscle differ.
    let other = dir.join("other");
    let out = facebake(&[
        "bake".as_ref(),
        "--rig".as_ref(),
        rig.as_os_str(),
        "--sets".as_ref(),
        "muscles".as_ref(),
        "--clips".as_ref(),
        "onsets".as_ref(),
        "--no-validate".as_ref(),
        "--out-dir".as_ref(),
        other.as_os_str(),
    ]);
    assert!(out.status.success());
    let out = facebake(&[
        "validate".as_ref(),
        glb.as_os_str(),
        "--reference".as_ref(),
        other.join("facebake_head.glb").as_os_str(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    assert!(stdout.lines().any(|l| l.contains("target M_risorius_L") && l.ends_with("NO")), "{stdout}");
    assert!(stdout.lines().any(|l| l.contains("target M_zygomaticus_major_L") && l.ends_with("yes")), "{stdout}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn review_regressions() {
    // Pattern V at the longest times puts a jaw crossing on V's stop: keys must
    // stay strictly increasing as float32.
    let (dir, stdout) =
        bake(&["--sets", "muscles", "--clips", "onsets", "--pattern", "V", "--time", "longest"], "patv");
    assert!(stdout.contains("validation passed"), "{stdout}");
    // A timeline name is part of file names: no paths.
    let t = dir.join("t.toml");
    std::fs::write(
        &t,
        "format = \"facebake-timeline-1\"\nname = \"x/../../escaped\"\n[[event]]\nat = 0.0\nneutral = true\n",
    )
    .unwrap();
    let out = facebake(&["bake".as_ref(), "--timeline".as_ref(), t.as_os_str(), "--out-dir".as_ref(), dir.as_os_str()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("letters, digits"));
    // Two inputs with one stem would overwrite each other.
    let (a, b) = (dir.join("a"), dir.join("b"));
    for d in [&a, &b] {
        std::fs::create_dir_all(d).unwrap();
        std::fs::write(d.join("face.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    }
    let out = facebake(&[
        "bake".as_ref(),
        a.join("face.obj").as_os_str(),
        b.join("face.obj").as_os_str(),
        "--out-dir".as_ref(),
        dir.as_os_str(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("would both write `face`"));
    // A .gltf whose buffer is a symbolic link is refused, wherever the link points.
    let (gdir, _) = bake(&["--format", "gltf", "--sets", "muscles", "--clips", "onsets", "--no-validate"], "link");
    let bin = gdir.join("facebake_head.bin");
    std::fs::rename(&bin, gdir.join("real.bin")).unwrap();
    std::os::unix::fs::symlink(gdir.join("real.bin"), &bin).unwrap();
    let out = facebake(&["validate".as_ref(), gdir.join("facebake_head.gltf").as_os_str()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("is a link or not a regular file"));
    std::fs::remove_dir_all(dir).unwrap();
    std::fs::remove_dir_all(gdir).unwrap();
}

/// The README's multi-OBJ example with the head-only rig of docs/RIG.md §10, and
/// the provenance: the same mesh named two ways gives the same bytes, and the file
/// holds the mesh's name and digest, never its folder.
#[test]
fn readme_multi_obj_example_and_mesh_names_without_folders() {
    let doc = include_str!("../docs/RIG.md");
    let section = &doc[doc.find("## 10. A minimal rig").expect("RIG.md §10")..];
    let start = section.find("```toml\n").unwrap() + "```toml\n".len();
    let rig = &section[start..start + section[start..].find("```").unwrap()];
    let dir = std::env::temp_dir().join(format!("facebake-bake-{}-multi", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("my.rig.toml"), rig).unwrap();
    let head = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/head.obj");
    for name in ["a.obj", "b.obj"] {
        std::fs::copy(&head, dir.join(name)).unwrap();
    }
    let run = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_facebake")).current_dir(&dir).args(args).output().unwrap();
        assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    };
    run(&["bake", "a.obj", "b.obj", "--rig", "my.rig.toml", "--unit", "0.1", "--clips", "onsets"]);
    for stem in ["a", "b"] {
        assert!(dir.join(format!("out/{stem}.glb")).is_file() && dir.join(format!("out/{stem}.report.json")).is_file());
    }
    let absolute = dir.join("a.obj").display().to_string();
    run(&["bake", "--mesh", &absolute, "--rig", "my.rig.toml", "--unit", "0.1", "--clips", "none", "-o", "abs"]);
    run(&["bake", "--mesh", "./a.obj", "--rig", "my.rig.toml", "--unit", "0.1", "--clips", "none", "-o", "rel"]);
    let (abs, rel) = (std::fs::read(dir.join("abs/a.glb")).unwrap(), std::fs::read(dir.join("rel/a.glb")).unwrap());
    assert_eq!(abs, rel, "the same mesh named two ways gives the same file");
    let gltf = Gltf::from_slice(&abs).unwrap();
    let extras: serde_json::Value =
        serde_json::from_str(gltf.document.as_json().asset.extras.as_ref().unwrap().get()).unwrap();
    assert_eq!(extras["facebake"]["mesh"]["file"], "a.obj");
    let digest = extras["facebake"]["mesh"]["digest"].as_str().unwrap();
    assert_eq!(digest.len(), 64);
    let text = String::from_utf8_lossy(&abs);
    assert!(!text.contains(&dir.display().to_string()), "no local folder in the file");
    std::fs::remove_dir_all(dir).unwrap();
}

/// `--origin`: the built-in head stands on the origin by default (its skin's lowest
/// point at height 0, centred in x and z, by the node's translation alone); `keep`
/// and a given mesh leave the file's frame.
#[test]
fn origin_base_puts_the_head_on_the_origin_and_keep_leaves_the_frame() {
    let fast = ["--sets", "expressions", "--clips", "none", "--no-validate"];
    let node_and_skin = |dir: &std::path::Path, stem: &str| {
        let bytes = std::fs::read(dir.join(format!("{stem}.glb"))).unwrap();
        let gltf = Gltf::from_slice(&bytes).unwrap();
        let blob = gltf.blob.clone().unwrap();
        let node = gltf.nodes().next().unwrap();
        let (translation, rotation, scale) = node.transform().decomposed();
        assert_eq!((rotation, scale), ([0.0, 0.0, 0.0, 1.0], [1.0; 3]));
        let prim = gltf.meshes().next().unwrap().primitives().next().unwrap();
        let group: serde_json::Value = serde_json::from_str(prim.extras().as_ref().unwrap().get()).unwrap();
        assert_eq!(group["facebake"]["group"], "skin");
        let skin: Vec<[f32; 3]> = prim.reader(|_| Some(&blob[..])).read_positions().unwrap().collect();
        (translation, skin)
    };
    let (dir, _) = bake(&fast, "origin-default");
    let (t, skin) = node_and_skin(&dir, "facebake_head");
    let lo = (0..3).map(|k| skin.iter().map(|p| p[k]).fold(f32::INFINITY, f32::min)).collect::<Vec<_>>();
    let hi = (0..3).map(|k| skin.iter().map(|p| p[k]).fold(f32::NEG_INFINITY, f32::max)).collect::<Vec<_>>();
    assert!(lo[1] > 0.5, "the built-in head's skin starts {} m up in MakeHuman's frame", lo[1]);
    assert!((lo[1] + t[1]).abs() < 1e-6, "lowest point at {} + {}", lo[1], t[1]);
    for k in [0, 2] {
        assert!(((lo[k] + hi[k]) / 2.0 + t[k]).abs() < 1e-6, "axis {k} centred: {t:?}");
    }
    let (dir, _) = bake(&[&fast[..], &["--origin", "keep"]].concat(), "origin-keep");
    let (t, kept) = node_and_skin(&dir, "facebake_head");
    assert_eq!((t, &kept), ([0.0; 3], &skin), "keep: no translation, the same vertices");
    let obj = dir.join("head.obj");
    let out =
        Command::new(env!("CARGO_BIN_EXE_facebake")).args(["eval", "--au", "12=0", "-o"]).arg(&obj).output().unwrap();
    assert!(out.status.success());
    let (dir, _) = bake(&[&fast[..], &["--mesh", obj.to_str().unwrap()]].concat(), "origin-mesh");
    assert_eq!(node_and_skin(&dir, "head").0, [0.0; 3], "a given mesh keeps its frame");
}

/// `--compress meshopt` writes EXT_meshopt_compression and KHR_mesh_quantization
/// that facebake reads back as the uncompressed bake (rest positions bit for bit
/// through the node's power-of-two scale, position deltas within half the scale a
/// component, normal deltas within half a step of 1/127, texture coordinates and
/// weights within half a step of 1/65535),
/// under half the size; a damaged encoded byte range is refused or fails
/// validation, never panics.
#[test]
fn meshopt_bake_round_trips() {
    let (plain_dir, _) = bake(&["--sets", "muscles", "--clips", "onsets"], "plain");
    let (dir, stdout) = bake(&["--sets", "muscles", "--clips", "onsets", "--compress", "meshopt"], "meshopt");
    assert!(stdout.contains("validation passed"), "{stdout}");
    let (plain, packed) = (plain_dir.join("facebake_head.glb"), dir.join("facebake_head.glb"));
    let bytes = std::fs::read(&packed).unwrap();
    let glb = gltf::Glb::from_slice(&bytes).unwrap();
    let json: serde_json::Value = serde_json::from_slice(&glb.json).unwrap();
    for ext in ["EXT_meshopt_compression", "KHR_mesh_quantization"] {
        assert!(json["extensionsRequired"].as_array().unwrap().iter().any(|x| x == ext), "{ext}");
    }
    let scale = json["nodes"][0]["scale"][0].as_f64().unwrap() as f32;
    assert_eq!(scale.to_bits() & 0x007f_ffff, 0, "the node's scale {scale} is a power of two");
    let size = |p: &std::path::Path| std::fs::metadata(p).unwrap().len();
    assert!(size(&packed) * 2 < size(&plain), "{} vs {} bytes", size(&packed), size(&plain));
    let (a, b) = (facebake::validate::read::read(&plain).unwrap(), facebake::validate::read::read(&packed).unwrap());
    assert_eq!(a.primitives.len(), b.primitives.len());
    for (p, q) in a.primitives.iter().zip(&b.primitives) {
        assert_eq!(p.base, q.base, "rest positions exact");
        // meshoptimizer's index codec may rotate a triangle's corners (same winding).
        let turned = |t: &[u32; 3]| {
            let r = (0..3).min_by_key(|&i| t[i]).unwrap();
            [t[r], t[(r + 1) % 3], t[(r + 2) % 3]]
        };
        assert!(p.triangles.iter().map(turned).eq(q.triangles.iter().map(turned)), "same triangles, same winding");
        let unit_step = 0.5 / 65535.0 + f32::EPSILON;
        assert!(p.uvs.iter().flatten().zip(q.uvs.iter().flatten()).all(|(x, y)| (x - y).abs() <= unit_step));
        for (s, t) in p.targets.iter().zip(&q.targets) {
            let ((dense_s, normals_s), (dense_t, normals_t)) = (s.dense(p.base.len()), t.dense(q.base.len()));
            for (x, y) in dense_s.iter().zip(&dense_t) {
                for k in 0..3 {
                    assert!((x[k] - y[k]).abs() <= 0.5 * scale * (1.0 + 1e-6), "{x:?} {y:?} (unit {scale} m)");
                }
            }
            // Normal deltas as normalized bytes (or finer, through the exponential
            // filter), entries that round to zero left out: within half of 1/127.
            let byte_step = 0.5 / 127.0 + 1e-6;
            for (x, y) in normals_s.iter().zip(&normals_t) {
                assert!((0..3).all(|k| (x[k] - y[k]).abs() <= byte_step), "normal delta {x:?} read as {y:?}");
            }
        }
    }
    for (x, y) in a.animations.iter().zip(&b.animations) {
        assert_eq!(x.sampler.times, y.sampler.times);
        let step = 0.5 / 65535.0 + f32::EPSILON;
        assert!(x.sampler.outputs.iter().zip(&y.sampler.outputs).all(|(u, v)| (u - v).abs() <= step), "{}", x.name);
    }
    // Damage the middle of the largest encoded view.
    let (offset, length) = json["bufferViews"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|v| v["extensions"]["EXT_meshopt_compression"].as_object())
        .map(|e| (e["byteOffset"].as_u64().unwrap_or(0) as usize, e["byteLength"].as_u64().unwrap() as usize))
        .max_by_key(|e| e.1)
        .unwrap();
    let bin_at = bytes.len() - glb.bin.as_ref().unwrap().len();
    let mut damaged = bytes.clone();
    for b in &mut damaged[bin_at + offset + length / 3..bin_at + offset + length / 2] {
        *b ^= 0x5a;
    }
    let path = dir.join("damaged.glb");
    std::fs::write(&path, damaged).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_facebake")).arg("validate").arg(&path).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(matches!(out.status.code(), Some(1 | 2)), "{stderr}");
    assert!(!stderr.contains("panicked") && stderr.contains("damaged.glb"), "{stderr}");
    std::fs::remove_dir_all(dir).unwrap();
    std::fs::remove_dir_all(plain_dir).unwrap();
}
