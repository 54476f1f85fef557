//! The `facebake` command line: parses flags into checked inputs, then runs a stage.

use std::path::{Path, PathBuf};

use clap::{Args, Parser, Subcommand};

use crate::error::{Error, Result};
use crate::facs::{Facs, Region};
use crate::input::Inputs;
use crate::model::{FaceModel, Pose};
use crate::pose::{parse_action_unit, parse_assignment, PoseBuilder};

use crate::timing::Pattern;

/// Bake facial muscle simulation into glTF 2.0 blendshapes and animations.
///
/// With no arguments, `facebake bake` bakes the built-in MakeHuman head into out/.
#[derive(Parser, Debug)]
#[command(
    name = "facebake",
    version,
    about,
    long_about = None,
    after_help = "Examples:\n  facebake bake                                  bake the built-in head into out/facebake_head.glb\n  facebake render                                out/render/expressions.png\n  facebake eval --emotion determination          out/determination.obj\n  facebake validate out/facebake_head.glb        re-import and compare with the model\n\nDocs: README.md, docs/MODEL.md (the model), docs/RIG.md (rig files), docs/TIMELINE.md."
)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// List muscles, Action Units, expressions, emotions and time patterns.
    List(ListArgs),
    /// Pose the head and write an OBJ (metres).
    Eval(EvalArgs),
    /// Print the resolved rig: every muscle with explicit points and vertices.
    Rig(RigArgs),
    /// Shaded PNG previews: a pose (front and three-quarter) or the six expressions.
    Render(RenderArgs),
    /// Bake morph targets and animations to glTF 2.0 (default: the built-in head into out/).
    Bake(BakeArgs),
    /// Re-import a baked .glb/.gltf and compare it with direct evaluation of the model.
    Validate(ValidateArgs),
}

#[derive(Args, Debug)]
struct ListArgs {
    #[command(flatten)]
    inputs: Inputs,
}

/// What to pose: any mix adds up.
#[derive(Args, Debug, Clone, Default)]
pub struct PoseArgs {
    /// A basic expression (Table 3): happiness, surprise, fear, sadness, disgust, anger.
    #[arg(long, value_name = "NAME")]
    pub expression: Option<String>,
    /// An emotion of Table 2, by name or number 1-34.
    #[arg(long, value_name = "NAME")]
    pub emotion: Option<String>,
    /// An Action Unit with optional side and weight: 12, 12L=0.5, AU4_R=1 (repeatable).
    #[arg(long = "au", value_name = "AU[=W]")]
    pub action_units: Vec<String>,
    /// A muscle instance or kind with a contraction rate: zygomaticus_major_L=0.3 (repeatable).
    #[arg(long = "muscle", value_name = "NAME=K")]
    pub muscles: Vec<String>,
    /// Extra jaw rotation, degrees.
    #[arg(long, value_name = "DEG", default_value_t = 0.0)]
    pub jaw: f64,
    /// Scales every contraction rate and the jaw angle.
    #[arg(long, value_name = "F", default_value_t = 1.0)]
    pub intensity: f64,
}

impl PoseArgs {
    /// The pose these flags describe.
    pub fn pose(&self, model: &FaceModel, facs: &Facs) -> Result<Pose> {
        if !self.intensity.is_finite() || !self.jaw.is_finite() {
            return Err(Error::input("command line", "--intensity and --jaw must be finite numbers"));
        }
        let mut b = PoseBuilder::new(model, facs).jaw(self.jaw);
        if let Some(e) = &self.expression {
            b = b.expression(e, 1.0)?;
        }
        if let Some(e) = &self.emotion {
            b = b.emotion(e, 1.0)?;
        }
        for spec in &self.action_units {
            let (au, sides, w) = parse_action_unit(spec)?;
            b = b.action_unit(au, sides, w)?;
        }
        for spec in &self.muscles {
            let (name, k) = parse_assignment(spec)?;
            b = b.muscle(name, k)?;
        }
        let pose = b.build().scaled(self.intensity);
        pose.check_range().map_err(|m| Error::input("command line", format!("the pose has {m}")))?;
        Ok(pose)
    }

    /// A short file-name-friendly label.
    pub fn label(&self) -> String {
        let mut parts: Vec<String> = Vec::new();
        parts.extend(self.expression.iter().cloned());
        parts.extend(self.emotion.iter().cloned());
        parts.extend(self.action_units.iter().map(|a| format!("AU{}", a.replace('=', "-"))));
        parts.extend(self.muscles.iter().map(|m| m.replace('=', "-")));
        if self.jaw != 0.0 {
            parts.push(format!("jaw{}", self.jaw));
        }
        if parts.is_empty() {
            parts.push("neutral".into());
        }
        parts.join("+")
    }
}

#[derive(Args, Debug)]
struct EvalArgs {
    #[command(flatten)]
    inputs: Inputs,
    #[command(flatten)]
    pose: PoseArgs,
    /// Output OBJ; default: out/<pose>.obj.
    #[arg(short, long, value_name = "OBJ")]
    output: Option<PathBuf>,
}

#[derive(Args, Debug)]
struct RigArgs {
    #[command(flatten)]
    inputs: Inputs,
    /// Print JSON (the only format; kept for clarity in scripts).
    #[arg(long)]
    json: bool,
    /// Write to a file instead of standard output.
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
}

#[derive(Args, Debug)]
struct RenderArgs {
    #[command(flatten)]
    inputs: Inputs,
    #[command(flatten)]
    pose: PoseArgs,
    /// Render the sheet of neutral and the six basic expressions (the seed's Fig. 9);
    /// the default when no pose is given.
    #[arg(long)]
    sheet: bool,
    /// Render the sheet of the 34 emotions of Table 2 (front views).
    #[arg(long)]
    emotions: bool,
    /// Tint skin by how far it moved (red = the pose's largest displacement).
    #[arg(long)]
    heatmap: bool,
    /// Pixels per view (square).
    #[arg(long, value_name = "PX", default_value_t = 512, value_parser = clap::value_parser!(u32).range(64..=4096))]
    size: u32,
    /// Output folder.
    #[arg(short, long, value_name = "DIR", default_value = "out/render")]
    output: PathBuf,
}

#[derive(Args, Debug)]
struct BakeArgs {
    /// Face meshes (OBJ) to bake with --rig; default: the built-in head.
    #[arg(value_name = "OBJ")]
    meshes: Vec<PathBuf>,
    #[command(flatten)]
    inputs: Inputs,
    /// Target sets to write.
    #[arg(long, value_delimiter = ',', default_value = "muscles,facs,expressions")]
    sets: Vec<crate::targets::TargetSet>,
    /// Clip sets to write (`none` for no animations).
    #[arg(long, value_delimiter = ',', default_value = "onsets,emotions,timelines", value_parser = parse_clip_set)]
    clips: Vec<Option<crate::bake::ClipSet>>,
    /// Only these emotions (names or numbers; repeatable); default: all 34.
    #[arg(long = "emotion", value_name = "NAME")]
    emotions: Vec<String>,
    /// Timeline files (TOML, docs/TIMELINE.md; repeatable); default: assets/story.timeline.toml.
    #[arg(long = "timeline", value_name = "TOML")]
    timelines: Vec<PathBuf>,
    /// Time-variation pattern I-V (seed Fig. 7).
    #[arg(long, default_value = "III", value_parser = |s: &str| Pattern::parse(s).map_err(|e| e.message()))]
    pattern: Pattern,
    /// Which Table 4 appearance time.
    #[arg(long, value_enum, default_value_t = crate::clips::TimeChoice::Representative)]
    time: crate::clips::TimeChoice,
    /// Scales contraction rates and jaw angles of all clips.
    #[arg(long, default_value_t = 1.0)]
    intensity: f64,
    /// Seconds an emotion clip holds the expression.
    #[arg(long, default_value_t = 1.0)]
    hold: f64,
    /// Animation key interpolation.
    #[arg(long, value_enum, default_value_t = crate::keys::Interpolation::Linear)]
    interpolation: crate::keys::Interpolation,
    /// Output format.
    #[arg(long, value_enum, default_value_t = crate::bake::Format::Glb)]
    format: crate::bake::Format,
    /// Output folder.
    #[arg(short, long, value_name = "DIR", default_value = "out")]
    out_dir: PathBuf,
    /// Skip re-importing and validating the output.
    #[arg(long)]
    no_validate: bool,
    /// Also write the targets as a float32 EXR texture (row = target, column = vertex,
    /// RGB = displacement in metres).
    #[arg(long)]
    exr: bool,
    /// Write every morph target densely instead of sparse (larger; for comparison).
    #[arg(long)]
    dense: bool,
    /// Also write a vertex animation texture (EXR, row = frame) per clip at this rate.
    #[arg(long, value_name = "FPS")]
    vat_fps: Option<f64>,
}

#[derive(Args, Debug)]
struct ValidateArgs {
    /// The baked file (.glb or .gltf).
    file: PathBuf,
    /// The mesh it was baked from (default: the built-in head).
    #[arg(long, value_name = "OBJ")]
    mesh: Option<PathBuf>,
    /// Metres per unit of --mesh.
    #[arg(long, value_name = "M", default_value_t = 1.0)]
    unit: f64,
    /// The rig it was baked from (default: the rig stored in the file).
    #[arg(long, value_name = "TOML")]
    rig: Option<PathBuf>,
    /// FACS tables (default: built-in).
    #[arg(long, value_name = "TOML")]
    facs: Option<PathBuf>,
    /// Where to write the report as JSON (default: FILE with .validation.json).
    #[arg(long, value_name = "JSON")]
    json: Option<PathBuf>,
    /// Also compare vertex positions computed by another reader (three.js,
    /// pygltflib: see tools/) with direct evaluation.
    #[arg(long, value_name = "JSON")]
    external: Vec<PathBuf>,
    /// Compare with another file instead (e.g. ours re-saved by Blender): target by
    /// target and clip by clip.
    #[arg(long, value_name = "FILE")]
    reference: Option<PathBuf>,
}

fn validate(a: &ValidateArgs) -> Result<()> {
    use crate::validate;
    if let Some(other) = &a.reference {
        let report = validate::reference::compare(&a.file, other)?;
        crate::say!("{}", report.table().trim_end());
        write_json(&a.json.clone().unwrap_or_else(|| a.file.with_extension("reference.json")), &report)?;
        return finish(report.passed, &report.summary());
    }
    let imported = validate::read::read(&a.file)?;
    let rig = match &a.rig {
        Some(_) => None,
        None => Some(validate::read::stored_rig(&imported, &a.file)?),
    };
    let inputs = Inputs { mesh: a.mesh.clone(), unit: a.unit, rig: a.rig.clone(), facs: a.facs.clone() };
    let l = inputs.load_with_rig_text(rig)?;
    let mut report = validate::validate_imported(&imported, &a.file, &l)?;
    for ext in &a.external {
        report.clips.push(validate::external::compare(ext, &l)?);
    }
    report.passed = report.targets.iter().chain(&report.clips).all(|r| r.passed);
    crate::say!("{}", report.table().trim_end());
    write_json(&a.json.clone().unwrap_or_else(|| a.file.with_extension("validation.json")), &report)?;
    finish(report.passed, &report.summary())
}

fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<()> {
    crate::atomic::write_bytes(path, serde_json::to_string_pretty(value).expect("JSON").as_bytes())?;
    crate::say!("report: {}", path.display());
    Ok(())
}

fn finish(passed: bool, summary: &str) -> Result<()> {
    if passed {
        crate::say!("PASSED: {summary}");
        Ok(())
    } else {
        Err(Error::ValidationFailed(summary.to_string()))
    }
}

fn parse_clip_set(s: &str) -> std::result::Result<Option<crate::bake::ClipSet>, String> {
    use clap::ValueEnum;
    if s == "none" {
        return Ok(None);
    }
    crate::bake::ClipSet::from_str(s, true)
        .map(Some)
        .map_err(|_| format!("`{s}`: expected onsets, emotions, timelines or none"))
}

/// Runs the command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::List(a) => list(&a.inputs),
        Command::Eval(a) => eval(&a),
        Command::Rig(a) => rig_json(&a),
        Command::Render(a) => render(&a),
        Command::Bake(a) => crate::bake_cli::run(&a.to_job_args()?),
        Command::Validate(a) => validate(&a),
    }
}

fn list(inputs: &Inputs) -> Result<()> {
    let l = inputs.load()?;
    crate::say!("Muscles of the rig `{}` ({} + jaw), seed section 2.3.3:", l.model.name, l.model.muscles.len());
    for m in &l.model.muscles {
        let kind = l.facs.muscle(&m.kind).expect("resolved");
        crate::say!(
            "  {:<44} {:<9} {:<6} {} vertices  ({})",
            m.name,
            format!("{:?}", kind.model).to_lowercase(),
            m.region.name(),
            m.vertices.len(),
            kind.name
        );
    }
    if let Some(j) = &l.model.jaw {
        crate::say!(
            "  {:<44} {:<9} {:<6} {} skin + {} rigid vertices",
            "jaw",
            "jaw",
            "lower",
            j.region.len(),
            j.rigid.len()
        );
    }
    crate::say!("\nAction Units (Table 1; weight 1.0 = the rates shown):");
    for a in &l.facs.action_units {
        let rates: Vec<_> = a.rates.iter().map(|(k, r)| format!("{k} {r}")).collect();
        crate::say!("  AU{:<3} {:<22} {}", a.au, a.name, rates.join(", "));
    }
    crate::say!(
        "\nBasic expressions (Table 3 rates, Table 4 appearance times in s: shortest / representative / longest):"
    );
    for e in &l.facs.expressions {
        let a = e.appearance_s;
        let rates: Vec<_> = e.rates.iter().map(|(k, r)| format!("{k} {r}")).collect();
        crate::say!(
            "  {:<10} {:>4.2} / {:>4.2} / {:>4.2}   {}",
            e.id,
            a.shortest,
            a.representative,
            a.longest,
            rates.join(", ")
        );
    }
    crate::say!("\nEmotions (Table 2: upper / middle / lower region expressions):");
    for e in &l.facs.emotions {
        let r: Vec<_> = Region::ALL.iter().map(|&g| e.regions[g as usize].as_str()).collect();
        crate::say!("  {:>2} {:<17} {:<14} {:<30} [{}]", e.number, e.id, e.ja, r.join(" / "), e.source);
    }
    crate::say!("\nTime-variation patterns (Fig. 7; docs/MODEL.md):");
    for p in Pattern::ALL {
        crate::say!("  {:<4} {}", p.name(), p.description());
    }
    Ok(())
}

fn eval(a: &EvalArgs) -> Result<()> {
    let l = a.inputs.load()?;
    let pose = a.pose.pose(&l.model, &l.facs)?;
    let positions = l.model.positions(&pose);
    let path = a.output.clone().unwrap_or_else(|| PathBuf::from("out").join(format!("{}.obj", a.pose.label())));
    let max = l.model.displacements(&pose).iter().map(|d| d.length()).fold(0.0, f64::max);
    crate::obj::write(&path, &l.mesh, &positions, &format!("facebake eval: {}", a.pose.label()))?;
    crate::say!(
        "wrote {} ({} vertices, largest displacement {:.2} mm)",
        path.display(),
        positions.len(),
        max * l.mesh.unit_m * 1000.0
    );
    Ok(())
}

fn rig_json(a: &RigArgs) -> Result<()> {
    let l = a.inputs.load()?;
    let json = serde_json::to_string_pretty(&l.model).expect("model serialises");
    match &a.output {
        Some(p) => crate::atomic::write_bytes(p, json.as_bytes()),
        None => {
            crate::say!("{json}");
            Ok(())
        }
    }
}

impl BakeArgs {
    fn to_job_args(&self) -> Result<crate::bake_cli::BakeJobs> {
        for (name, v, max) in [("--intensity", self.intensity, 10.0), ("--hold", self.hold, 3600.0)] {
            if !(v.is_finite() && (0.0..=max).contains(&v)) {
                return Err(Error::input("command line", format!("{name} must be a number from 0 to {max}")));
            }
        }
        let timelines = if self.timelines.is_empty() {
            vec![("assets/story.timeline.toml".to_string(), crate::bake::STORY.to_string())]
        } else {
            self.timelines
                .iter()
                .map(|p| Ok((p.display().to_string(), crate::input::read_text(p)?)))
                .collect::<Result<_>>()?
        };
        let settings = crate::bake::Settings {
            sets: self.sets.clone(),
            clips: self.clips.iter().flatten().copied().collect(),
            emotions: self.emotions.clone(),
            timelines,
            pattern: self.pattern,
            time: self.time,
            intensity: self.intensity,
            hold: self.hold,
            interpolation: self.interpolation,
            key_tolerance: 2e-3,
            jaw_tolerance: 2.5e-4,
        };
        let inputs = if self.meshes.is_empty() {
            vec![self.inputs.clone()]
        } else {
            self.meshes.iter().map(|m| Inputs { mesh: Some(m.clone()), ..self.inputs.clone() }).collect()
        };
        if self.vat_fps.is_some_and(|f| !(f.is_finite() && f > 0.0 && f <= 1000.0)) {
            return Err(Error::input("command line", "--vat-fps must be a rate in (0, 1000]"));
        }
        Ok(crate::bake_cli::BakeJobs {
            inputs,
            settings,
            format: self.format,
            out_dir: self.out_dir.clone(),
            validate: !self.no_validate,
            exr: self.exr,
            vat_fps: self.vat_fps,
            dense: self.dense,
        })
    }
}

fn render(a: &RenderArgs) -> Result<()> {
    use crate::render::{contact_sheet, FacePreview};
    use rayon::prelude::*;
    let l = a.inputs.load()?;
    let preview = FacePreview::new(&l.mesh);
    let write_png = |name: String, image: &crate::render::Image| -> Result<()> {
        let path = a.output.join(name);
        crate::atomic::write_file(&path, |w| image.write_png(w).map_err(std::io::Error::other))?;
        crate::say!("wrote {}", path.display());
        Ok(())
    };
    let posed = a.pose.label() != "neutral";
    if posed {
        let pose = a.pose.pose(&l.model, &l.facs)?;
        let image = preview.pair(&l.model.positions(&pose), a.size, a.heatmap);
        write_png(format!("{}.png", a.pose.label()), &image)?;
    }
    let sheet = |tiles: Vec<(String, Pose)>, pair: bool, cols: usize, title: String, file: &str| -> Result<()> {
        let size = if pair { a.size / 2 + a.size / 4 } else { a.size / 2 };
        let images: Vec<(String, crate::render::Image)> = tiles
            .par_iter()
            .map(|(name, pose)| {
                let p = l.model.positions(pose);
                let image = if pair {
                    preview.pair(&p, size, a.heatmap)
                } else {
                    preview.render(&p, crate::render::View::Front, size, a.heatmap)
                };
                (name.clone(), image)
            })
            .collect();
        write_png(file.into(), &contact_sheet(&images, cols, &title))
    };
    if a.sheet || (!posed && !a.emotions) {
        let mut tiles = vec![("neutral".to_string(), Pose::neutral(&l.model))];
        for e in &l.facs.expressions {
            tiles
                .push((e.id.clone(), PoseBuilder::new(&l.model, &l.facs).expression(&e.id, a.pose.intensity)?.build()));
        }
        let title =
            format!("facebake: six basic expressions (Table 3 rates x {}), rig {}", a.pose.intensity, l.model.name);
        sheet(tiles, true, 2, title, "expressions.png")?;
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
            false,
            6,
            format!("facebake: the 34 emotions of Table 2 (x {})", a.pose.intensity),
            "emotions.png",
        )?;
    }
    Ok(())
}
