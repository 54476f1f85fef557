//! `facebake inspect`: the quality report on the terminal, as JSON with `--json`,
//! exit 1 when a chosen gate fails.

use std::path::PathBuf;

use clap::Args;

use crate::bake::keys::Interpolation;
use crate::error::{Error, Result};
use crate::input::Inputs;
use crate::inspect::sculpt::PairsFile;
use crate::inspect::{self, Gate, InspectOptions, Report, ShapeReport, FACE_UNITS};

#[derive(Args, Debug)]
pub struct InspectArgs {
    #[command(flatten)]
    pub inputs: Inputs,
    /// Target sets, clips and timing, as for bake (basic expressions and emotions
    /// are always inspected; clips need the muscles set).
    #[command(flatten)]
    pub selection: super::selection::Selection,
    /// AU ↔ sculpted unit pairs and regions (TOML like assets/sculpt_pairs.toml).
    #[arg(long, value_name = "TOML")]
    pub pairs: Option<PathBuf>,
    /// Gates to check: `all`, `none` or a list of visible, inner, crease, sculpt,
    /// blink, corners, neck, faceunits (the ARKit targets against MakeHuman's Face
    /// Units pack; n/a without `--sets arkit`), mouth (what the front view shows
    /// through the lips: teeth in the open smiles, no shape but the tongue's mostly
    /// tongue). Exit 1 when one fails.
    #[arg(long, default_value = "all", value_delimiter = ',', value_parser = parse_gate)]
    pub gates: Vec<GateChoice>,
    /// Also write the whole report as JSON to this file.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Print every shape (default: the 40 worst and every shape failing a gate).
    #[arg(long)]
    pub all: bool,
}

/// A `--gates` word.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GateChoice {
    /// Every gate.
    All,
    /// No gate.
    None,
    /// One gate.
    One(Gate),
}

fn parse_gate(s: &str) -> std::result::Result<GateChoice, String> {
    use clap::ValueEnum;
    match s {
        "all" => Ok(GateChoice::All),
        "none" => Ok(GateChoice::None),
        _ => Gate::from_str(s, true).map(GateChoice::One).map_err(|_| {
            format!(
                "`{s}`: expected all, none or visible, inner, crease, sculpt, blink, corners, neck, faceunits, mouth"
            )
        }),
    }
}

impl InspectArgs {
    /// The options of the report.
    pub fn options(&self) -> Result<InspectOptions> {
        let pairs = match &self.pairs {
            Some(p) => PairsFile::from_toml(&crate::input::read_text(p)?, &p.display().to_string())?,
            None => PairsFile::builtin(),
        };
        let gates = if self.gates.contains(&GateChoice::None) {
            if self.gates.len() > 1 {
                return Err(Error::input("command line", "--gates none cannot be combined with other gates"));
            }
            Vec::new()
        } else if self.gates.contains(&GateChoice::All) {
            Gate::ALL.to_vec()
        } else {
            let mut g: Vec<Gate> =
                self.gates.iter().filter_map(|c| if let GateChoice::One(g) = c { Some(*g) } else { None }).collect();
            g.sort();
            g.dedup();
            g
        };
        let settings = self.selection.settings(Interpolation::Linear, crate::validate::SAMPLE_RATE)?;
        Ok(InspectOptions { settings, pairs, gates })
    }
}

/// Runs the report.
pub fn run(a: &InspectArgs) -> Result<()> {
    if let Some(p) = &a.json {
        let inputs =
            a.inputs.files().chain(a.pairs.as_deref()).chain(a.selection.timelines.iter().map(|t| t.as_path()));
        crate::write::atomic::refuse_input("--json", p, inputs)?;
    }
    let options = a.options()?;
    check_budget(&a.inputs)?;
    let l = a.inputs.load()?;
    let report = inspect::inspect(&l, &options)?;
    // A fitted rig (`facebake fit`) carries how it was registered: shown beside the gates.
    let registration = crate::input::rig::RigFile::from_toml(&l.rig_text, "rig")?.registration;
    if let Some(path) = &a.json {
        let mut json = serde_json::to_value(&report).expect("report serializes");
        if let (Some(r), Some(map)) = (&registration, json.as_object_mut()) {
            map.insert("registration".into(), serde_json::to_value(r).expect("registration serializes"));
        }
        let text = serde_json::to_string_pretty(&json).expect("report serializes");
        crate::write::atomic::write_bytes(path, text.as_bytes())?;
    }
    if let Some(r) = &registration {
        let regions: Vec<String> = r.regions_mm.iter().map(|(k, v)| format!("{k} {v:.2}")).collect();
        crate::say!(
            "fitted to {}: landmarks rms {:.2} mm, surface rms {:.2} mm; per region (mm): {}; poor: {}; missing: {}",
            r.mesh,
            r.landmark_rms_mm,
            r.surface_rms_mm,
            regions.join(", "),
            if r.poor_regions.is_empty() { "none".to_string() } else { r.poor_regions.join(", ") },
            if r.missing.is_empty() { "none".to_string() } else { r.missing.join("; ") }
        );
    }
    print(&report, a.all);
    if let Some(path) = &a.json {
        crate::say!("wrote {}", path.display());
    }
    let failed = report.failed();
    if failed.is_empty() {
        Ok(())
    } else {
        let names: Vec<&str> = failed.iter().map(|g| g.name()).collect();
        Err(Error::ValidationFailed(format!("inspect: {} gate(s) failed: {}", failed.len(), names.join(", "))))
    }
}

/// Most mesh vertices `inspect` measures (its figures are per triangle and per
/// pixel of its eye and mouth views, for every shape): the built-in head at
/// `--subdivide 2` (76 k).
pub const MAX_INSPECT_VERTICES: usize = 1 << 17;

/// Refuses, before anything is built, a mesh that `--subdivide` would take past
/// [`MAX_INSPECT_VERTICES`] (each level about 4× the vertices).
fn check_budget(inputs: &Inputs) -> Result<()> {
    if inputs.subdivide == 0 {
        return Ok(());
    }
    let base = Inputs { subdivide: 0, ..inputs.clone() }.load()?.mesh.positions.len();
    let estimate = base.saturating_mul(1 << (2 * inputs.subdivide as usize));
    if estimate <= MAX_INSPECT_VERTICES {
        return Ok(());
    }
    let fits = (0..inputs.subdivide).rev().find(|&n| base << (2 * n as usize) <= MAX_INSPECT_VERTICES).unwrap_or(0);
    Err(Error::input(
        "command line",
        format!(
            "--subdivide {} makes about {estimate} vertices from {base}, over inspect's limit of \
             {MAX_INSPECT_VERTICES}; inspect with --subdivide {fits} (the figures are per triangle: the finer levels \
             only refine them)",
            inputs.subdivide
        ),
    ))
}

fn opt(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| format!("{x:.1}"))
}

fn line(s: &ShapeReport) -> String {
    let f = &s.figures;
    let eye = |side: &str| f.eyes.get(side);
    let gap = |side: &str| opt(eye(side).and_then(|e| e.gap_max_mm));
    let inside = f.eyes.values().map(|e| e.inside).sum::<usize>();
    let corner = f
        .eyes
        .values()
        .filter_map(|e| e.corner_motion_mm)
        .fold(None, |a: Option<f64>, b| Some(a.map_or(b, |a| a.max(b))));
    let (cross, teeth) = f
        .mouth
        .map_or(("-".into(), "-".into()), |m| (format!("{:.1}", m.lip_overlap_mm), m.teeth_in_front.to_string()));
    format!(
        "{:<44} {:<7} {:>4} {:>5} {:>6.1} {:>6.1} {:>6.1} {:>6} {:>5}/{:<5} {:>4} {:>5} {:>5} {:>5} {:>17}",
        truncate(&s.name, 44),
        s.region.as_deref().unwrap_or("-"),
        f.surface.inverted_visible,
        f.surface.inverted_inner,
        f.surface.crease_max_deg,
        f.surface.crease_p999_deg,
        f.max_displacement_mm,
        f.max_vertex_hm08.unwrap_or(f.surface.max_vertex),
        gap("L"),
        gap("R"),
        inside,
        opt(corner),
        cross,
        teeth,
        f.mouth.map_or("-".into(), |m| interior(&m.interior))
    )
}

/// The mouth's opening in the front view: mm², and the shares of upper teeth, lower
/// teeth, tongue and cavity in percent.
fn interior(i: &inspect::mouth::Interior) -> String {
    if i.opening_mm2 < 0.5 {
        return "0".into();
    }
    let pct = |x: f64| (100.0 * x).round();
    format!("{:.0} {}/{}/{}/{}", i.opening_mm2, pct(i.upper_teeth), pct(i.lower_teeth), pct(i.tongue), pct(i.cavity))
}

fn truncate(s: &str, n: usize) -> String {
    if s.chars().count() <= n {
        s.to_string()
    } else {
        format!("{}…", s.chars().take(n - 1).collect::<String>())
    }
}

/// Badness used to order the table: inversions first, then creases.
fn badness(s: &ShapeReport) -> f64 {
    let f = &s.figures.surface;
    f.inverted_visible as f64 * 1e6 + f.inverted_inner as f64 * 1e3 + f.crease_max_deg
}

/// Prints the report as tables.
pub fn print(r: &Report, all: bool) {
    let a = &r.anatomy;
    crate::say!("facebake inspect: rig `{}` on {}", r.rig, r.mesh);
    crate::say!(
        "  skin: {} triangles ({} on inner surfaces), {} interior edges; eyes: {}; mouth: {}; sculpted units: {}",
        a.triangles,
        a.inner_triangles,
        a.edges,
        if a.eyes.is_empty() {
            "none (no eye_L/eye_R part)".to_string()
        } else {
            a.eyes
                .iter()
                .map(|(s, _, r, m)| format!("{s} r={r:.1} mm{}", if *m { "" } else { " (no lid margin)" }))
                .collect::<Vec<_>>()
                .join(", ")
        },
        if a.mouth { "lip margin found" } else { "none" },
        if a.sculpt { "yes" } else { "n/a (not the built-in head's vertices)" }
    );
    let header = format!(
        "{:<44} {:<7} {:>4} {:>5} {:>6} {:>6} {:>6} {:>6} {:>11} {:>4} {:>5} {:>5} {:>5} {:>17}",
        "shape",
        "region",
        "inv",
        "inner",
        "crease",
        "p99.9",
        "disp",
        "at",
        "lid gap L/R",
        "eyeb",
        "cornr",
        "lipX",
        "teeth",
        "mouth u/l/t/c"
    );
    let units = "  (inv/inner: inverted visible/inner-surface triangles; crease, p99.9: degrees; disp: largest displacement mm at hm08 vertex; lid gap: largest mm; eyeb: lid vertices inside the eyeball; cornr: eye-corner motion mm; lipX: lips overlap mm; teeth: teeth/tongue vertices in front of the lips; mouth: the opening seen from the front, mm², and its shares in % of upper teeth / lower teeth / tongue / cavity)";
    let failing: Vec<&str> =
        r.gates.iter().flat_map(|g| g.failures.iter()).filter_map(|f| f.split(':').next()).collect();
    let mut shapes: Vec<&ShapeReport> = r.shapes.iter().collect();
    shapes.sort_by(|a, b| badness(b).total_cmp(&badness(a)));
    crate::say!("\nOur shapes, worst first ({} shapes):", shapes.len());
    crate::say!("{header}");
    let mut hidden = 0;
    for (i, s) in shapes.iter().enumerate() {
        if all || i < 40 || failing.iter().any(|f| f.starts_with(&s.name)) {
            crate::say!("{}", line(s));
        } else {
            hidden += 1;
        }
    }
    if hidden > 0 {
        crate::say!("  … {hidden} more shapes (--all prints them)");
    }
    crate::say!("{units}");
    let mouths: Vec<&ShapeReport> = r
        .shapes
        .iter()
        .filter(|s| s.name.starts_with("EXPR_") || inspect::OPEN_SMILES.contains(&s.name.as_str()))
        .filter(|s| s.figures.mouth.is_some())
        .collect();
    if !mouths.is_empty() {
        crate::say!("\nThe mouth's interior from the front (expressions and open smiles):");
        crate::say!(
            "{:<44} {:>8} {:>6} {:>6} {:>6} {:>6} {:>10}",
            "shape",
            "open mm²",
            "upper",
            "lower",
            "tongue",
            "cavity",
            "tongue top"
        );
        for s in mouths {
            let i = s.figures.mouth.map(|m| m.interior).unwrap_or_default();
            let pct = |x: f64| format!("{:.0} %", 100.0 * x);
            crate::say!(
                "{:<44} {:>8.0} {:>6} {:>6} {:>6} {:>6} {:>10}",
                s.name,
                i.opening_mm2,
                pct(i.upper_teeth),
                pct(i.lower_teeth),
                pct(i.tongue),
                pct(i.cavity),
                opt(i.tongue_above_teeth_mm)
            );
        }
        crate::say!("  (tongue top: the highest tongue seen above the lower incisors' edge, mm; negative = below)");
    }
    for (face, title) in
        [(false, "MakeHuman's sculpted units"), (true, "MakeHuman's Face Units pack (the ARKit shapes)")]
    {
        let references: Vec<_> = r.references.iter().filter(|u| (u.kind == FACE_UNITS) == face).collect();
        if !references.is_empty() {
            crate::say!("\nReference: {title}, measured the same way:");
            crate::say!("{header}");
            for s in references {
                crate::say!("{}", line(s));
            }
        }
    }
    for (face, title) in [(false, "the sculpted units"), (true, "the Face Units pack (ARKit targets)")] {
        let pairs: Vec<_> = r.pairs.iter().filter(|p| p.face_unit == face).collect();
        if pairs.is_empty() {
            continue;
        }
        crate::say!(
            "\nAgainst {title} (cosine = overlap × direction; ratio = RMS ours / sculpt{}):",
            if face {
                ""
            } else {
                "; sculptors = the unit's cosine with the Face Units pack's sculpt of the same action"
            }
        );
        crate::say!(
            "{:<44} {:<30} {:>7} {:>7} {:>9} {:>6} {:>9}",
            "shape",
            "unit",
            "cosine",
            "overlap",
            "direction",
            "ratio",
            if face { "" } else { "sculptors" }
        );
        for p in pairs {
            let s = &p.similarity;
            let sculptors =
                p.sculptors.as_ref().map_or(if face { String::new() } else { "-".into() }, |(_, c)| format!("{c:.2}"));
            let mark = if p.another_action {
                "  reference is another action (not gated)".to_string()
            } else if p.min_cosine != inspect::limits::COSINE {
                format!("  gated at cosine ≥ {}", p.min_cosine)
            } else {
                String::new()
            };
            crate::say!(
                "{:<44} {:<30} {:>7.2} {:>7.2} {:>9.2} {:>6.2} {:>9}{mark}",
                p.shape,
                p.unit,
                s.cosine,
                s.overlap,
                s.direction,
                s.ratio,
                sculptors
            );
        }
    }
    let n = &r.neck;
    crate::say!(
        "\nNeck boundary: {} loop(s), {} vertices, largest turn {:.1}°, largest step out of its plane {:.2} mm",
        n.loops,
        n.vertices,
        n.max_turn_deg,
        n.max_step_mm
    );
    if !r.gates.is_empty() {
        crate::say!("\nGates:");
        for g in &r.gates {
            crate::say!(
                "  {:<9} {:<4} {} checks, {} failing — {}",
                g.gate.name(),
                g.status,
                g.checked,
                g.failures.len(),
                g.note
            );
            for f in g.failures.iter().take(5) {
                crate::say!("             {f}");
            }
            if g.failures.len() > 5 {
                crate::say!("             … {} more", g.failures.len() - 5);
            }
        }
    }
}
