//! `facebake render`: PNG previews and sheets.

use std::path::PathBuf;

use clap::Args;

use super::pose::PoseArgs;
use crate::bake::clips::{Clip, TimeChoice};
use crate::bake::targets::TargetSet;
use crate::error::{Error, Result};
use crate::input::Inputs;
use crate::model::pose::{PoseBuilder, Sides};
use crate::model::timing::Pattern;
use crate::model::Pose;
use crate::render::from_gltf::BlendFace;
use crate::render::{Image, View};
use crate::validate::read::Imported;

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// Several meshes (OBJ, .glb, .gltf): one contact sheet, crowd.png, a row per
    /// character (neutral, the six expressions and three emotions, front views).
    #[arg(value_name = "FILE")]
    pub meshes: Vec<PathBuf>,
    #[command(flatten)]
    pub inputs: Inputs,
    #[command(flatten)]
    pub pose: PoseArgs,
    /// Render the sheet of neutral and the six basic expressions (the seed's Fig. 9);
    /// the default when no pose is given.
    #[arg(long)]
    pub sheet: bool,
    /// Render the sheet of the 34 emotions of Table 2 (front views).
    #[arg(long)]
    pub emotions: bool,
    /// Close-ups of the eyes and the mouth, front and three-quarter: for a pose, also
    /// `<pose>.closeups.png`; without one, the sheet `closeups.png` (neutral, the six
    /// expressions, and the eye and lip AUs).
    #[arg(long)]
    pub closeups: bool,
    /// Which expressions the sheets show: `table3`, the paper's six at Table 3's
    /// rates (`expressions.png`), or `prototypes`, the FACS prototypes of the basic
    /// emotions (assets/sets/prototypes.toml) beside Table 3's, front and
    /// three-quarter (`prototypes.png`; in the close-up sheet they replace Table 3's).
    #[arg(long, value_name = "SET", value_enum, default_value_t = ExpressionSheet::Table3)]
    pub expressions: ExpressionSheet,
    /// Tint skin by how far it moved (red = the pose's largest displacement).
    #[arg(long)]
    pub heatmap: bool,
    /// Pixels per view (square).
    #[arg(long, value_name = "PX", default_value_t = 512, value_parser = clap::value_parser!(u32).range(64..=4096))]
    pub size: u32,
    /// Output folder.
    #[arg(short, long, value_name = "DIR", default_value = "out/render")]
    pub output: PathBuf,
    /// Render what an engine receives: read this baked .glb/.gltf and pose it by
    /// blending its morph targets. Alone it writes the target sheets.
    #[arg(long, value_name = "FILE")]
    pub from: Option<PathBuf>,
    /// Sheets of every target set, labelled (muscle basis, every AU left, right and
    /// both, expressions, any other set), blended from the targets.
    #[arg(long)]
    pub targets: bool,
    #[command(flatten)]
    pub clip: ClipArgs,
}

/// Clip previews.
#[derive(Args, Debug)]
pub struct ClipArgs {
    /// Preview this clip (as `bake` names them: onset_happiness, emotion_01_surprise,
    /// timeline_story; with --from, a clip of the file): an animated PNG at real speed
    /// and a strip of frames with time stamps.
    #[arg(long, value_name = "NAME")]
    pub clip: Option<String>,
    /// Time-variation pattern I-V (seed Fig. 7) of the clip, when not --from.
    #[arg(long, default_value = "III", value_parser = |s: &str| Pattern::parse(s).map_err(|e| e.message()))]
    pub pattern: Pattern,
    /// Which Table 4 appearance time the clip uses, when not --from.
    #[arg(long, value_enum, default_value_t = TimeChoice::Representative)]
    pub time: TimeChoice,
    /// Frames per second of the animated PNG, 1-60.
    #[arg(long, value_name = "N", default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..=60))]
    pub fps: u32,
    /// Frames in the strip, 2-32.
    #[arg(long, value_name = "N", default_value_t = 8, value_parser = clap::value_parser!(u32).range(2..=32))]
    pub strip: u32,
}

fn write_png(a: &RenderArgs, name: String, image: &Image) -> Result<()> {
    let path = a.output.join(name);
    crate::write::atomic::write_file(&path, |w| image.write_png(w).map_err(std::io::Error::other))?;
    crate::say!("wrote {}", path.display());
    Ok(())
}

/// Refuses, before rendering, `images` pictures of `px` × `px` held at once (a
/// clip's frames, a sheet's tiles) over the memory limit, or `images` × `work`
/// (model evaluations per picture, in vertex poses) over the work limit; `hint`
/// names the options that lower them.
fn check_budget(what: &str, images: f64, px: u32, work: f64, hint: &str) -> Result<()> {
    use crate::input::limits::Budget;
    Budget::memory("command line", what, images * (px as f64).powi(2) * 3.0, hint)?;
    let mut budget = Budget::default();
    budget.add(what, 0.0, 0.0, images as usize, work as usize);
    budget.check("command line", hint)
}

/// The Action Units the close-up sheet shows: the eyes' and the lips'.
const CLOSEUP_AUS: [u32; 9] = [43, 5, 6, 7, 4, 9, 10, 15, 16];

/// The expressions of the sheets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ExpressionSheet {
    /// Table 3's six basic expressions.
    Table3,
    /// The FACS prototypes of the basic emotions (`PROTO_*`).
    Prototypes,
}

/// The prototypes of assets/sets/prototypes.toml at `intensity`: name without the
/// `PROTO_` prefix, pose.
fn prototypes(l: &crate::input::Loaded, intensity: f64) -> Result<Vec<(String, Pose)>> {
    let steps = crate::bake::targets::JawSteps { max_deg: 0.0, count: 0 };
    Ok(crate::bake::targets::plan(&l.model, &l.facs, &[TargetSet::Prototypes], steps)?
        .into_iter()
        .map(|(name, _, pose)| (name.trim_start_matches("PROTO_").to_string(), pose.scaled(intensity)))
        .collect())
}

/// What a sheet's tile shows.
#[derive(Clone, Copy)]
enum Tile {
    /// Front and three-quarter.
    Pair,
    /// Front only.
    Front,
    /// Eyes and mouth, front and three-quarter.
    Closeups,
}

/// Renders the requested pose and sheets.
pub fn run(a: &RenderArgs) -> Result<()> {
    if let Some(file) = &a.from {
        return run_from(a, file);
    }
    use crate::render::{contact_sheet, FacePreview};
    use rayon::prelude::*;
    a.pose.check()?;
    if !a.meshes.is_empty() {
        return crowd(a);
    }
    let l = a.inputs.load()?;
    let preview = FacePreview::new(&l.mesh, &l.model);
    let write_png = |name: String, image: &Image| write_png(a, name, image);
    if a.targets {
        let settings = bake_settings(a, crate::bake::Settings::default().sets);
        let baked =
            crate::bake::bake(&l.model, &l.facs, &l.mesh, &crate::bake::Settings { clips: vec![], ..settings })?;
        let face = BlendFace::from_targets(&l.mesh, &baked.targets);
        let sets: Vec<(String, String)> =
            baked.targets.iter().map(|t| (t.name.clone(), t.set.name().to_string())).collect();
        target_sheets(a, &face, &sets, &format!("direct evaluation, rig {}", l.model.name))?;
    }
    if let Some(name) = &a.clip.clip {
        let settings = bake_settings(a, vec![]);
        let clips = crate::bake::build_clips(&l.model, &l.facs, &settings)?;
        let clip = find_clip(&clips, name, "command line")?;
        let render = |t: f64| {
            preview.render(&l.model.positions(&clip.pose_at(&l.model, t)), View::Front, clip_size(a), a.heatmap)
        };
        let title = format!("{} pattern {} ({}), direct evaluation", clip.name, a.clip.pattern.name(), clip.info.time);
        let work = (l.mesh.positions.len() * (l.model.muscles.len() + 1)) as f64;
        clip_preview(a, &clip.name, clip.duration, &title, work, render)?;
    }
    if a.targets || a.clip.clip.is_some() {
        return Ok(());
    }
    let posed = !a.pose.is_rest();
    if posed {
        let pose = a.pose.pose(&l.model, &l.facs)?;
        let positions = l.model.positions(&pose);
        write_png(format!("{}.png", a.pose.label()), &preview.pair(&positions, a.size, a.heatmap))?;
        if a.closeups {
            let image = preview.closeups(&positions, a.size, a.size / 2, a.heatmap);
            write_png(format!("{}.closeups.png", a.pose.label()), &image)?;
        }
    }
    let sheet = |tiles: Vec<(String, Pose)>, tile: Tile, cols: usize, title: String, file: &str| -> Result<()> {
        // Every tile held at once, and the sheet: about twice the tiles' pixels.
        let views = match tile {
            Tile::Pair | Tile::Closeups => 4.0,
            Tile::Front => 2.0,
        };
        let work = (l.mesh.positions.len() * (l.model.muscles.len() + 1)) as f64;
        check_budget(file, tiles.len() as f64 * views, a.size / 2 + a.size / 4, work, "lower --size")?;
        for (name, pose) in &tiles {
            pose.check_range().map_err(|m| {
                Error::input("command line", format!("{name} at --intensity {}: {m}", a.pose.intensity))
            })?;
        }
        let images: Vec<(String, crate::render::Image)> = tiles
            .par_iter()
            .map(|(name, pose)| {
                let p = l.model.positions(pose);
                let image = match tile {
                    Tile::Pair => preview.pair(&p, a.size / 2 + a.size / 4, a.heatmap),
                    Tile::Front => preview.render(&p, crate::render::View::Front, a.size / 2, a.heatmap),
                    Tile::Closeups => preview.closeups(&p, a.size / 2, a.size / 4, a.heatmap),
                };
                (name.clone(), image)
            })
            .collect();
        write_png(file.into(), &contact_sheet(&images, cols, &title))
    };
    let table3 = || -> Result<Vec<(String, Pose)>> {
        l.facs
            .expressions
            .iter()
            .map(|e| {
                Ok((e.id.clone(), PoseBuilder::new(&l.model, &l.facs).expression(&e.id, a.pose.intensity)?.build()))
            })
            .collect()
    };
    if a.closeups && !posed {
        let mut tiles = vec![("neutral".to_string(), Pose::neutral(&l.model))];
        match a.expressions {
            ExpressionSheet::Table3 => tiles.extend(table3()?),
            ExpressionSheet::Prototypes => {
                tiles.extend(prototypes(&l, a.pose.intensity)?.into_iter().map(|(n, p)| (format!("prototype {n}"), p)))
            }
        }
        for unit in l.facs.action_units.iter().filter(|u| CLOSEUP_AUS.contains(&u.au)) {
            let pose = PoseBuilder::new(&l.model, &l.facs).action_unit(unit.au, Sides::Both, a.pose.intensity)?.build();
            tiles.push((format!("AU{} {}", unit.au, unit.name), pose));
        }
        let title = format!("facebake: eyes and mouth close up (x {}), rig {}", a.pose.intensity, l.model.name);
        sheet(tiles, Tile::Closeups, 1, title, "closeups.png")?;
    }
    if (a.sheet || (!posed && !a.emotions && !a.closeups)) && a.expressions == ExpressionSheet::Table3 {
        let mut tiles = vec![("neutral".to_string(), Pose::neutral(&l.model))];
        tiles.extend(table3()?);
        let title =
            format!("facebake: six basic expressions (Table 3 rates x {}), rig {}", a.pose.intensity, l.model.name);
        sheet(tiles, Tile::Pair, 2, title, "expressions.png")?;
    }
    if (a.sheet || (!posed && !a.emotions && !a.closeups)) && a.expressions == ExpressionSheet::Prototypes {
        // Each Table 3 expression (left) beside its prototype (right); a prototype
        // Table 3 has no expression of its name for (anger's open-mouthed variant)
        // beside neutral.
        let mut protos = prototypes(&l, a.pose.intensity)?;
        let mut tiles = Vec::new();
        for (id, pose) in table3()? {
            let Some(i) = protos.iter().position(|(n, _)| *n == id) else { continue };
            let (name, proto) = protos.remove(i);
            tiles.push((format!("Table 3 {id}"), pose));
            tiles.push((format!("prototype {name}"), proto));
        }
        for (name, proto) in protos {
            tiles.push(("neutral".to_string(), Pose::neutral(&l.model)));
            tiles.push((format!("prototype {name}"), proto));
        }
        let title = format!(
            "facebake: Table 3's expressions (left) beside the FACS prototypes (right), x {}, rig {}",
            a.pose.intensity, l.model.name
        );
        sheet(tiles, Tile::Pair, 2, title, "prototypes.png")?;
    }
    if a.emotions {
        let tiles = l
            .facs
            .emotions
            .iter()
            .map(|e| {
                Ok((
                    format!("{} {}", e.number, e.id),
                    PoseBuilder::new(&l.model, &l.facs).emotion(&e.id, a.pose.intensity)?.build(),
                ))
            })
            .collect::<Result<_>>()?;
        sheet(
            tiles,
            Tile::Front,
            6,
            format!("facebake: the 34 emotions of Table 2 (x {})", a.pose.intensity),
            "emotions.png",
        )?;
    }
    Ok(())
}

fn bake_settings(a: &RenderArgs, sets: Vec<TargetSet>) -> crate::bake::Settings {
    use crate::bake::ClipSet;
    crate::bake::Settings {
        sets,
        clips: vec![ClipSet::Onsets, ClipSet::Emotions, ClipSet::Timelines],
        emotions: vec![],
        timelines: vec![("assets/story.timeline.toml".to_string(), crate::bake::STORY.to_string())],
        pattern: a.clip.pattern,
        time: a.clip.time,
        intensity: a.pose.intensity,
        hold: 1.0,
        interpolation: crate::bake::keys::Interpolation::Linear,
        key_tolerance: 2e-3,
        jaw_tolerance: 2.5e-4,
        check_rate: crate::validate::SAMPLE_RATE,
    }
}

fn find_clip<'c>(clips: &'c [Clip], name: &str, origin: &str) -> Result<&'c Clip> {
    clips.iter().find(|c| c.name == name).ok_or_else(|| {
        let names: Vec<&str> = clips.iter().map(|c| c.name.as_str()).collect();
        Error::input(origin, format!("--clip {name}: no such clip; clips are {}", names.join(", ")))
    })
}

/// Pixels per clip frame: a quarter of --size (a small README-sized animation).
fn clip_size(a: &RenderArgs) -> u32 {
    (a.size / 4).max(32)
}

/// Writes `<clip>.png` (APNG at real speed) and `<clip>_strip.png`.
fn clip_preview(
    a: &RenderArgs,
    name: &str,
    duration: f64,
    title: &str,
    frame_work: f64,
    render: impl Fn(f64) -> Image + Sync,
) -> Result<()> {
    use crate::render::clip::{frame_times, strip, strip_times, write_apng};
    use rayon::prelude::*;
    if !(duration.is_finite() && duration > 0.0 && duration * a.clip.fps as f64 <= 20_000.0) {
        return Err(Error::input(
            "--clip",
            format!("{name} lasts {duration} s: previews need 0 < length x fps <= 20000 frames"),
        ));
    }
    let times = frame_times(duration, a.clip.fps);
    check_budget(
        &format!("the {} frames of clip `{name}` at {} px", times.len() + a.clip.strip as usize, clip_size(a)),
        (times.len() + a.clip.strip as usize) as f64,
        clip_size(a),
        frame_work,
        "lower --fps or --size, or preview a shorter --clip",
    )?;
    let st = strip_times(duration, a.clip.strip as usize);
    let bar = crate::progress::Bar::new(&format!("{name} frames"), (times.len() + st.len()) as u64);
    let render = |t: f64| {
        let image = render(t);
        bar.inc();
        image
    };
    let frames: Vec<Image> = times.par_iter().map(|&t| render(t)).collect();
    let path = a.output.join(format!("{name}.png"));
    crate::write::atomic::write_file(&path, |w| {
        write_apng(&frames, &times, a.clip.fps, w).map_err(std::io::Error::other)
    })?;
    crate::say!("wrote {} ({} frames at {} fps, {duration:.2} s)", path.display(), frames.len(), a.clip.fps);
    let tiles: Vec<Image> = st.par_iter().map(|&t| render(t)).collect();
    drop(bar);
    write_png(a, format!("{name}_strip.png"), &strip(&tiles, &st, title))
}

/// The sheets of every target set: `sheet_<set>.png`; AUs as left, right, both.
fn target_sheets(a: &RenderArgs, face: &BlendFace, sets: &[(String, String)], source: &str) -> Result<()> {
    use rayon::prelude::*;
    let tile = (a.size / 4).max(32);
    let mut order: Vec<&str> = Vec::new();
    for (_, set) in sets {
        if !order.contains(&set.as_str()) {
            order.push(set);
        }
    }
    for set in order {
        let names: Vec<&str> = sets.iter().filter(|(_, s)| s == set).map(|(n, _)| n.as_str()).collect();
        // (label, weights as (target, weight)).
        let mut tiles: Vec<(String, Vec<(usize, f64)>)> = Vec::new();
        let idx = |n: &str| face.index(n).expect("sheet names come from the face");
        if set == "facs" {
            for n in &names {
                // Labels by AU number (`AU12 L`); the title names the set.
                let au = n.split('_').next().unwrap_or(n);
                if let Some(base) = n.strip_suffix("_L") {
                    let right = format!("{base}_R");
                    tiles.push((format!("{au} L"), vec![(idx(n), 1.0)]));
                    if names.contains(&right.as_str()) {
                        tiles.push((format!("{au} R"), vec![(idx(&right), 1.0)]));
                        tiles.push((format!("{au} both"), vec![(idx(n), 1.0), (idx(&right), 1.0)]));
                    }
                } else if n.ends_with("_R") && names.contains(&format!("{}_L", &n[..n.len() - 2]).as_str()) {
                    continue;
                } else {
                    tiles.push((au.to_string(), vec![(idx(n), 1.0)]));
                }
            }
        } else {
            // A face set's corrective is shown on its base (`mouthClose` on `jawOpen`).
            let table = <TargetSet as clap::ValueEnum>::from_str(set, false).ok().and_then(TargetSet::recipes);
            let base_of = |n: &str| {
                let shape = table.as_ref()?.shapes.iter().find(|s| s.name == n)?;
                shape.with.clone().filter(|b| names.contains(&b.as_str()))
            };
            tiles = names
                .iter()
                .map(|n| match base_of(n) {
                    Some(b) => (format!("{n} + {b}"), vec![(idx(n), 1.0), (idx(&b), 1.0)]),
                    None => (n.strip_prefix("M_").unwrap_or(n).to_string(), vec![(idx(n), 1.0)]),
                })
                .collect();
        }
        let images: Vec<(String, Image)> = tiles
            .par_iter()
            .map(|(label, ws)| {
                let mut w = vec![0.0; face.names.len()];
                for &(i, x) in ws {
                    w[i] = x;
                }
                (label.clone(), face.render(&w, View::Front, tile))
            })
            .collect();
        let cols = if set == "facs" { 6 } else { 8 };
        let what =
            if set == "facs" { "Action Units (left, right, both)".to_string() } else { format!("{set} targets") };
        let title = format!("facebake: {what} at weight 1, {source}");
        write_png(a, format!("sheet_{set}.png"), &crate::render::contact_sheet(&images, cols, &title))?;
    }
    Ok(())
}

/// `render --from FILE`: sheets and clip previews of a baked file.
fn run_from(a: &RenderArgs, file: &std::path::Path) -> Result<()> {
    if !a.pose.is_rest() {
        return Err(Error::input(
            "command line",
            "--from renders the file's own targets (--targets) and clips (--clip NAME); a pose of the model \
             (--expression, --au, --emotion, ...) is rendered without --from",
        ));
    }
    let imported: Imported = crate::validate::read::read(file)?;
    if imported.primitives.iter().all(|p| p.triangles.is_empty()) {
        return Err(Error::input(file.display(), "meshes[0] has no triangles to render"));
    }
    let face = BlendFace::from_imported(&imported);
    if face.names.is_empty() && (a.targets || a.clip.clip.is_none()) {
        return Err(Error::input(
            file.display(),
            "meshes[0] has no morph targets: there is no target sheet to render (a facebake bake has them; \
             --clip NAME previews an animation)",
        ));
    }
    let records = imported.target_records.as_ref().and_then(|r| r.as_array());
    let sets: Vec<(String, String)> = face
        .names
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let set = records.and_then(|r| r.get(i)).and_then(|r| r["set"].as_str()).unwrap_or("targets");
            (n.clone(), set.to_string())
        })
        .collect();
    let source = format!("from {} (what engines receive)", file.display());
    if let Some(name) = &a.clip.clip {
        let anim = imported.animations.iter().find(|x| &x.name == name).ok_or_else(|| {
            let names: Vec<&str> = imported.animations.iter().map(|x| x.name.as_str()).collect();
            Error::input(file.display(), format!("--clip {name}: no such animation; the file has {}", names.join(", ")))
        })?;
        let duration = anim.sampler.times.last().copied().unwrap_or(0.0) as f64;
        let render = |t: f64| face.render(&anim.sampler.sample(t), View::Front, clip_size(a));
        let work = (imported.primitives.iter().map(|p| p.base.len()).sum::<usize>() * (face.names.len() + 1)) as f64;
        clip_preview(a, name, duration, &format!("{name}, {source}"), work, render)?;
    }
    if a.targets || a.clip.clip.is_none() {
        target_sheets(a, &face, &sets, &source)?;
    }
    Ok(())
}

/// The emotions of the crowd sheet, after neutral and the six expressions.
const CROWD_EMOTIONS: [&str; 3] = ["polite_smile", "contempt", "determination"];

/// One row per mesh: neutral, the six expressions, [`CROWD_EMOTIONS`].
fn crowd(a: &RenderArgs) -> Result<()> {
    use crate::render::{contact_sheet, FacePreview, View};
    use rayon::prelude::*;
    let size = a.size / 2;
    // Every tile of every row held at once, and the sheet (twice the tiles).
    let tiles = (a.meshes.len() * (7 + CROWD_EMOTIONS.len())) as f64;
    check_budget("crowd.png", 2.0 * tiles, size, 0.0, "render fewer meshes per sheet, or lower --size")?;
    let rows: Vec<Vec<(String, crate::render::Image)>> = a
        .meshes
        .par_iter()
        .map(|m| {
            let l = Inputs { mesh: Some(m.clone()), ..a.inputs.clone() }.load()?;
            let stem = m.file_stem().map_or(String::new(), |s| s.to_string_lossy().to_string());
            let build = || PoseBuilder::new(&l.model, &l.facs);
            let mut poses = vec![("neutral".to_string(), Pose::neutral(&l.model))];
            for e in &l.facs.expressions {
                poses.push((e.id.clone(), build().expression(&e.id, a.pose.intensity)?.build()));
            }
            for e in CROWD_EMOTIONS {
                poses.push((e.to_string(), build().emotion(e, a.pose.intensity)?.build()));
            }
            let preview = FacePreview::new(&l.mesh, &l.model);
            Ok(poses
                .into_iter()
                .enumerate()
                .map(|(i, (name, pose))| {
                    let image = preview.render(&l.model.positions(&pose), View::Front, size, a.heatmap);
                    (if i == 0 { stem.clone() } else { name }, image)
                })
                .collect())
        })
        .collect::<Result<_>>()?;
    let cols = rows[0].len();
    let mut tiles: Vec<(String, crate::render::Image)> = Vec::new();
    for (r, row) in rows.into_iter().enumerate() {
        // Expression names on the first row; each row starts with the character.
        tiles.extend(
            row.into_iter()
                .enumerate()
                .map(|(c, (label, image))| (if r == 0 || c == 0 { label } else { String::new() }, image)),
        );
    }
    let title = format!(
        "facebake: {} characters x neutral, six expressions, {} (x {})",
        a.meshes.len(),
        CROWD_EMOTIONS.join(", "),
        a.pose.intensity
    );
    let path = a.output.join("crowd.png");
    let image = contact_sheet(&tiles, cols, &title);
    crate::write::atomic::write_file(&path, |w| image.write_png(w).map_err(std::io::Error::other))?;
    crate::say!("wrote {}", path.display());
    Ok(())
}
