//! `facebake solve`: the muscle rates and jaw angle whose displacement best matches
//! a target shape (decide::solve), with the residual per face region and a recipe
//! that `bake` takes.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use clap::Args;
use glam::DVec3;
use serde::Serialize;

use crate::decide::set_spec::{eyes, SetSpec};
use crate::decide::solve::{self, Problem, Solution};
use crate::error::{Error, Result};
use crate::input::face_sets::FaceSet;
use crate::input::{Inputs, Loaded};
use crate::model::FaceModel;

#[derive(Args, Debug)]
#[command(
    after_help = "Examples:\n  facebake solve happiness.obj                     rates of a shape of the same mesh\n  facebake solve out/facebake_head.glb --shape EXPR_anger\n  facebake solve faceunits:mouthSmileLeft --muscles zygomaticus_major,risorius --recipe smile.set.toml\n  facebake solve makehuman:eye-left-closure --muscles AU45\n\nThe method and its bounds: docs/DECIDE.md."
)]
pub struct SolveArgs {
    #[command(flatten)]
    pub inputs: Inputs,
    /// The target: an OBJ of the same mesh (posed), a baked .glb/.gltf (with --shape),
    /// `makehuman:NAME` (a sculpted expression unit) or `faceunits:NAME` (a Face Units
    /// ARKit shape); the last two on the built-in head's vertices.
    #[arg(value_name = "TARGET", required_unless_present = "derive")]
    pub target: Option<String>,
    /// The morph target of a .glb/.gltf to solve for.
    #[arg(long, value_name = "NAME")]
    pub shape: Option<String>,
    /// Metres per unit of an OBJ target (default: whichever of the mesh's unit and
    /// metres puts it nearer the rest mesh).
    #[arg(long, value_name = "M")]
    pub target_unit: Option<f64>,
    /// Solve only for these: muscle instances (`zygomaticus_major_L`), kinds (both
    /// sides) or Action Units (`AU12`: the muscles of its recipe); comma-separated.
    /// Default: every muscle of the rig.
    #[arg(long, value_delimiter = ',', value_name = "LIST")]
    pub muscles: Vec<String>,
    /// The jaw angle's largest value, degrees (default: the largest any table gives).
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub max_jaw: Option<f64>,
    /// Keep the jaw at rest.
    #[arg(long)]
    pub no_jaw: bool,
    /// Solve for these eyes' yaw and pitch too (`L`, `R` or `L,R`: the eye joints'
    /// rotation, gaze); default: the eyes look ahead.
    #[arg(long, value_delimiter = ',', value_name = "EYES")]
    pub gaze: Vec<String>,
    /// Tie the two sides of each paired kind to one rate (as Table 3's rows do).
    #[arg(long)]
    pub symmetric: bool,
    /// Bounds: the tables' range of each kind times this (default 1: from the most
    /// negative to the largest rate the tables give it).
    #[arg(long, value_name = "F", default_value_t = 1.0)]
    pub rate_scale: f64,
    /// Write the FACS tables with this expression's rates (Table 3's row) replaced by
    /// the solved ones (per kind, both sides: implies --symmetric).
    #[arg(long, value_name = "EXPRESSION")]
    pub as_expression: Option<String>,
    /// Where --as-expression writes the tables (default: out/EXPRESSION.facs.toml).
    #[arg(long, value_name = "TOML")]
    pub facs_out: Option<PathBuf>,
    /// Write the rates as a face set (`facebake-set-1`, one shape: the recipe format of
    /// assets/sets/); to bake solved rates, use --as-expression.
    #[arg(long, value_name = "TOML")]
    pub recipe: Option<PathBuf>,
    /// The shape's name in the recipe (default: from the target).
    #[arg(long, value_name = "NAME")]
    pub name: Option<String>,
    /// Also write the rates and residuals as JSON.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Solve a whole face set instead: every shape of this spec
    /// (`facebake-solve-set-1`, e.g. assets/sets/arkit.solve.toml) solved over the
    /// muscles it names, written as one face set to --recipe.
    #[arg(long, value_name = "TOML", requires = "recipe", conflicts_with_all = ["target", "as_expression"])]
    pub derive: Option<PathBuf>,
}

/// What `solve` reports.
#[derive(Debug, Serialize)]
pub struct Report {
    /// The target as given.
    pub target: String,
    /// Unknown (a muscle instance, or a kind with --symmetric) → rate.
    pub rates: BTreeMap<String, f64>,
    /// The jaw angle, degrees.
    pub jaw_deg: f64,
    /// The solved eyes' angles, degrees: `eye_yaw_L`, `eye_pitch_L`, … (recipe terms).
    pub gaze_deg: BTreeMap<String, f64>,
    /// Muscles left out because they move the skin as a mix of earlier ones, and
    /// (`NAME at k < 0`) lid parts kept at rates ≥ 0 because their field at k = −1 is.
    pub dependent: Vec<String>,
    /// RMS of the target's displacement over the vertices it moves, mm.
    pub target_rms_mm: f64,
    /// Per face region (and `all`): residual RMS and largest, mm, over its vertices.
    pub residual: BTreeMap<String, Residual>,
    /// Cosine of the solved shape with the target over every vertex.
    pub cosine: f64,
    /// RMS magnitude of the solved shape over the target's (over every vertex).
    pub ratio: f64,
}

/// One region's residual.
#[derive(Debug, Serialize, Clone, Copy)]
pub struct Residual {
    /// Vertices in the region that the target or the solution moves.
    pub vertices: usize,
    /// RMS of the residual, mm.
    pub rms_mm: f64,
    /// Largest residual, mm.
    pub max_mm: f64,
}

/// How one shape is solved: [`SolveArgs`]' options, or a spec entry's.
pub struct Options<'a> {
    /// `--muscles`; `None`: every muscle of the rig.
    pub muscles: Option<&'a [String]>,
    /// `--symmetric`.
    pub symmetric: bool,
    /// `--rate-scale`.
    pub rate_scale: f64,
    /// `--max-jaw`; `None`: the tables' largest.
    pub max_jaw: Option<f64>,
    /// `--no-jaw`.
    pub no_jaw: bool,
    /// `--gaze`: per eye (left, right), whether it turns.
    pub gaze: [bool; 2],
}

/// Solves and reports.
pub fn run(a: &SolveArgs) -> Result<()> {
    let l = a.inputs.load()?;
    if let Some(spec) = &a.derive {
        let out = a.recipe.as_ref().expect("clap: --derive requires --recipe");
        return derive(&l, spec, out);
    }
    let target_spec = a.target.as_deref().expect("clap: TARGET unless --derive");
    let target = read_target(target_spec, a.shape.as_deref(), a.target_unit, &l)?;
    let options = Options {
        muscles: (!a.muscles.is_empty()).then_some(&a.muscles[..]),
        symmetric: a.symmetric || a.as_expression.is_some(),
        rate_scale: a.rate_scale,
        max_jaw: a.max_jaw,
        no_jaw: a.no_jaw,
        gaze: eyes("command line", "--gaze", &a.gaze)?,
    };
    let report = solve_shape(&l, target_spec, &target, &options)?;
    print(&report);
    if let Some(p) = &a.recipe {
        let name = a.name.clone().unwrap_or_else(|| default_name(a));
        crate::write::atomic::write_bytes(p, recipe_toml(&name, &report).as_bytes())?;
        crate::say!("wrote {} (a face-set recipe; bake solved rates with --as-expression)", p.display());
    }
    if let Some(id) = &a.as_expression {
        let out = a.facs_out.clone().unwrap_or_else(|| PathBuf::from("out").join(format!("{id}.facs.toml")));
        let mut rates: BTreeMap<String, f64> = report.rates.clone();
        rates.insert("jaw".into(), report.jaw_deg);
        let text = crate::write::facs::with_expression_rates(&l.facs_text, &inputs_origin(a), id, &rates)?;
        crate::input::facs::Facs::from_toml(&text, &out.display().to_string())?;
        crate::write::atomic::write_bytes(&out, text.as_bytes())?;
        crate::say!("wrote {} (expression `{id}` with the solved rates: bake --facs {})", out.display(), out.display());
    }
    if let Some(p) = &a.json {
        crate::write::atomic::write_bytes(p, serde_json::to_string_pretty(&report).expect("serialises").as_bytes())?;
    }
    Ok(())
}

/// Solves `target` (named `target_spec`) under `o` and reports.
pub fn solve_shape(l: &Loaded, target_spec: &str, target: &[DVec3], o: &Options) -> Result<Report> {
    let muscles = chosen_muscles(l, o.muscles)?;
    let mut unknowns: Vec<Vec<usize>> = Vec::new();
    for &i in &muscles {
        let kind = &l.model.muscles[i].kind;
        match unknowns.iter_mut().find(|u| o.symmetric && &l.model.muscles[u[0]].kind == kind) {
            Some(u) => u.push(i),
            None => unknowns.push(vec![i]),
        }
    }
    let ranges = crate::bake::targets::rate_ranges(&l.facs, &l.model);
    let scale = crate::input::limits::positive("command line", "--rate-scale", o.rate_scale, 100.0)?;
    let bound = |u: &Vec<usize>| {
        let (k_max, k_min) = ranges.get(&l.model.muscles[u[0]].kind).copied().unwrap_or((1.0, 0.0));
        (k_min * scale, k_max * scale)
    };
    let fields = solve::unknown_fields(&l.model, &unknowns);
    let keep = solve::independent(&fields.iter().map(|f| &f.0).collect::<Vec<_>>(), l.model.rest.len());
    let mut dependent: Vec<String> = (0..unknowns.len())
        .filter(|i| !keep.contains(i))
        .map(|i| solve::unknown_name(&l.model, &unknowns[i]))
        .collect();
    let unknowns: Vec<Vec<usize>> = keep.iter().map(|&i| unknowns[i].clone()).collect();
    let mut bounds: Vec<(f64, f64)> = unknowns.iter().map(bound).collect();
    // A lid part at k < 0 moves by its field at k = −1: where that is a mix of the
    // kept unit fields (a levator on its surface), its rates stay ≥ 0.
    let relaxing: Vec<(usize, &crate::model::SparseField)> = keep
        .iter()
        .enumerate()
        .filter_map(|(u, &i)| fields[i].1.as_ref().filter(|_| bounds[u].0 < 0.0).map(|f| (u, f)))
        .collect();
    let kept = keep.iter().map(|&i| &fields[i].0).chain(relaxing.iter().map(|r| r.1)).collect::<Vec<_>>();
    let independent = solve::independent(&kept, l.model.rest.len());
    for (n, (u, _)) in relaxing.iter().enumerate() {
        if !independent.contains(&(keep.len() + n)) {
            bounds[*u].0 = 0.0;
            dependent.push(format!("{} at k < 0", solve::unknown_name(&l.model, &unknowns[*u])));
        }
    }
    let jaw_max = match o.max_jaw {
        Some(d) => crate::input::limits::number("command line", "--max-jaw", d, 0.0..=crate::model::Pose::MAX_JAW_DEG)?,
        None => ranges.get("jaw").map_or(0.0, |r| r.0),
    };
    if o.gaze.iter().zip(&l.model.eyes).any(|(on, eye)| *on && eye.is_none()) {
        return Err(Error::input("command line", "--gaze: the rig has no eye joints to turn"));
    }
    let problem =
        Problem { unknowns, bounds, jaw: (!o.no_jaw && l.model.jaw.is_some()).then_some((0.0, jaw_max)), gaze: o.gaze };
    let solution = solve::solve(&l.model, target, &problem)?;
    Ok(report(target_spec, l, target, &problem, &solution, dependent))
}

fn inputs_origin(a: &SolveArgs) -> String {
    a.inputs.facs.as_ref().map_or("assets/facs.toml".to_string(), |p| p.display().to_string())
}

fn default_name(a: &SolveArgs) -> String {
    a.shape.clone().unwrap_or_else(|| {
        let target = a.target.as_deref().unwrap_or_default();
        let t = target.rsplit(':').next().unwrap_or(target);
        Path::new(t).file_stem().map_or(t.to_string(), |s| s.to_string_lossy().to_string())
    })
}

/// The muscles `--muscles` names (all when `None`), in rig order.
fn chosen_muscles(l: &Loaded, spec: Option<&[String]>) -> Result<Vec<usize>> {
    let m = &l.model;
    let Some(spec) = spec else {
        return Ok((0..m.muscles.len()).collect());
    };
    let mut kinds: Vec<String> = Vec::new();
    let mut instances: Vec<usize> = Vec::new();
    for s in spec {
        let s = s.trim();
        if let Some(i) = m.muscle_index(s) {
            instances.push(i);
        } else if m.muscles.iter().any(|x| x.kind == s) {
            kinds.push(s.to_string());
        } else if let Some(n) = s.strip_prefix("AU").and_then(|n| n.parse::<u32>().ok()) {
            let au = l.facs.action_unit(n)?;
            kinds.extend(m.action_unit_rates(au).into_keys().filter(|k| k != "jaw"));
        } else {
            let known: Vec<&str> = m.muscles.iter().map(|x| x.name.as_str()).collect();
            return Err(Error::input(
                "command line",
                format!("--muscles: `{s}` is no muscle, kind or AU of the rig; it has {}", known.join(", ")),
            ));
        }
    }
    Ok((0..m.muscles.len()).filter(|&i| instances.contains(&i) || kinds.contains(&m.muscles[i].kind)).collect())
}

/// The target `spec` (a file, `makehuman:NAME`, `faceunits:NAME`; `shape` its
/// morph target in a glTF, `target_unit` an OBJ's metres per unit) as a
/// displacement per mesh vertex, mesh units.
pub fn read_target(spec: &str, shape: Option<&str>, target_unit: Option<f64>, l: &Loaded) -> Result<Vec<DVec3>> {
    let mesh = &l.mesh;
    let n = mesh.positions.len();
    if let Some((pack, name)) = spec.split_once(':').filter(|(p, _)| matches!(*p, "makehuman" | "faceunits")) {
        let pairs = crate::inspect::sculpt::PairsFile::builtin();
        let units = crate::inspect::sculpt::units_on(mesh, &pairs).ok_or_else(|| {
            Error::input("command line", format!("{pack}:{name}: the sculpted packs are on the built-in head only"))
        })?;
        let units = if pack == "faceunits" { crate::inspect::sculpt::face_units_on(mesh, &pairs) } else { units };
        let names: Vec<&str> = units.iter().map(|u| u.name.as_str()).collect();
        return units.iter().find(|u| u.name == name).map(|u| u.displacement.clone()).ok_or_else(|| {
            Error::input("command line", format!("{pack}:{name}: no such shape; the pack has {}", names.join(", ")))
        });
    }
    let path = Path::new(spec);
    let origin = path.display().to_string();
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    if matches!(ext.as_deref(), Some("glb" | "gltf")) {
        let shape = shape.ok_or_else(|| {
            Error::input("command line", format!("{origin}: name the morph target to solve for with --shape"))
        })?;
        let imported = crate::validate::read::read(path)?;
        let k = imported.target_names.iter().position(|t| t == shape).ok_or_else(|| {
            Error::input(&origin, format!("no morph target `{shape}`; it has {}", imported.target_names.join(", ")))
        })?;
        // The file splits vertices at UV seams: each file vertex is matched to the
        // mesh vertex at its exact position (float32 metres).
        let key = |p: [f32; 3]| p.map(f32::to_bits);
        let index: std::collections::HashMap<[u32; 3], usize> =
            mesh.positions.iter().enumerate().map(|(v, q)| (key((*q * mesh.unit_m).as_vec3().to_array()), v)).collect();
        let mut out = vec![DVec3::ZERO; n];
        let mut seen = vec![false; n];
        for p in &imported.primitives {
            let (dp, _) = p.targets.get(k).map(|t| t.dense(p.base.len())).unwrap_or_default();
            for (b, d) in p.base.iter().zip(&dp) {
                let v = *index.get(&key(*b)).ok_or_else(|| {
                    Error::input(
                        &origin,
                        format!("base vertex {b:?} is no vertex of --mesh: give the mesh it was baked from"),
                    )
                })?;
                out[v] = DVec3::from_array(d.map(f64::from)) / mesh.unit_m;
                seen[v] = true;
            }
        }
        if let Some(v) = seen.iter().position(|s| !s) {
            return Err(Error::input(
                &origin,
                format!("vertex {v} of --mesh is not in the file: give the mesh it was baked from"),
            ));
        }
        return Ok(out);
    }
    let raw = crate::input::load_mesh(path, 1.0)?;
    if raw.positions.len() != n {
        return Err(Error::input(
            &origin,
            format!("{} vertices, the mesh has {n}: the target must be a posed copy of the mesh", raw.positions.len()),
        ));
    }
    let unit = match target_unit {
        Some(u) => crate::input::limits::number("command line", "--target-unit", u, crate::input::limits::UNIT_M)?,
        None => {
            let spread = |u: f64| -> f64 {
                raw.positions
                    .iter()
                    .zip(&mesh.positions)
                    .map(|(p, q)| (*p * u - *q * mesh.unit_m).length_squared())
                    .sum()
            };
            if spread(1.0) < spread(mesh.unit_m) {
                1.0
            } else {
                mesh.unit_m
            }
        }
    };
    Ok(raw.positions.iter().zip(&mesh.positions).map(|(p, q)| *p * (unit / mesh.unit_m) - *q).collect())
}

fn report(
    target_spec: &str,
    l: &Loaded,
    target: &[DVec3],
    p: &Problem,
    s: &Solution,
    dependent: Vec<String>,
) -> Report {
    let mm = l.mesh.unit_m * 1000.0;
    let model: &FaceModel = &l.model;
    let region = vertex_regions(model);
    let mut sums: BTreeMap<String, (usize, f64, f64)> = BTreeMap::new();
    let (mut dot, mut tt, mut ss) = (0.0, 0.0, 0.0);
    let mut moved = 0usize;
    for (v, (t, r)) in target.iter().zip(&s.residual).enumerate() {
        let solved = *t - *r;
        dot += solved.dot(*t);
        tt += t.length_squared();
        ss += solved.length_squared();
        if *t == DVec3::ZERO && solved == DVec3::ZERO {
            continue;
        }
        moved += 1;
        let d = r.length() * mm;
        for key in [region[v].clone(), "all".to_string()] {
            let e = sums.entry(key).or_default();
            *e = (e.0 + 1, e.1 + d * d, e.2.max(d));
        }
    }
    let residual = sums
        .into_iter()
        .map(|(k, (n, sq, max))| (k, Residual { vertices: n, rms_mm: (sq / n as f64).sqrt(), max_mm: max }))
        .collect();
    let gaze_deg = (0..2)
        .filter(|&i| p.gaze[i])
        .flat_map(|i| {
            let side = ["L", "R"][i];
            [(format!("eye_yaw_{side}"), s.gaze_deg[i][0]), (format!("eye_pitch_{side}"), s.gaze_deg[i][1])]
        })
        .collect();
    Report {
        target: target_spec.to_string(),
        rates: p.unknowns.iter().zip(&s.rates).map(|(u, &k)| (solve::unknown_name(model, u), k)).collect(),
        jaw_deg: s.jaw_deg,
        gaze_deg,
        dependent,
        target_rms_mm: if moved > 0 { (tt / moved as f64).sqrt() * mm } else { 0.0 },
        residual,
        cosine: if tt > 0.0 && ss > 0.0 { dot / (tt * ss).sqrt() } else { 0.0 },
        ratio: if tt > 0.0 { (ss / tt).sqrt() } else { 0.0 },
    }
}

/// Per vertex, the Table 2 region of the muscle that moves it most at unit rate
/// (`jaw` for the jaw's vertices no muscle moves, `other` for the rest).
fn vertex_regions(model: &FaceModel) -> Vec<String> {
    let mut best = vec![(0.0, "other".to_string()); model.rest.len()];
    for v in model.jaw_vertices() {
        best[v as usize].1 = "jaw".to_string();
    }
    for (m, f) in model.muscles.iter().zip(model.unit_fields()) {
        for (v, d) in f.iter() {
            let b = &mut best[v as usize];
            if d.length() > b.0 {
                *b = (d.length(), m.region.name().to_string());
            }
        }
    }
    best.into_iter().map(|b| b.1).collect()
}

fn print(r: &Report) {
    crate::say!(
        "{}: cosine {:.3} with the solved shape, ratio {:.2}; target RMS {:.2} mm",
        r.target,
        r.cosine,
        r.ratio,
        r.target_rms_mm
    );
    for (name, k) in r.rates.iter().filter(|(_, k)| k.abs() > 1e-9) {
        crate::say!("  {name:<44} {k:>9.4}");
    }
    crate::say!("  {:<44} {:>9.3} deg", "jaw", r.jaw_deg);
    for (name, a) in &r.gaze_deg {
        crate::say!("  {name:<44} {a:>9.3} deg");
    }
    crate::say!("residual per region (vertices, RMS mm, max mm):");
    for (region, e) in &r.residual {
        crate::say!("  {region:<10} {:>6} {:>8.3} {:>8.3}", e.vertices, e.rms_mm, e.max_mm);
    }
    if !r.dependent.is_empty() {
        crate::say!("left out (they move the skin as a mix of the others): {}", r.dependent.join(", "));
    }
}

/// The solved recipe's terms: the rates (muscle instances or kinds), the jaw and
/// the eyes' angles, those not 0 at six decimals, as a TOML inline table's body.
pub fn recipe_terms(r: &Report) -> String {
    let jaw = ("jaw".to_string(), r.jaw_deg);
    let terms = r.rates.iter().map(|(m, k)| (m.clone(), *k)).chain([jaw]).chain(r.gaze_deg.clone());
    let terms: Vec<String> = terms
        .filter(|(_, k)| format!("{k:.6}").trim_start_matches('-') != "0.000000")
        .map(|(m, k)| format!("{m} = {k:.6}"))
        .collect();
    terms.join(", ")
}

/// A one-shape face set holding the solved rates (muscle instances and the jaw).
fn recipe_toml(name: &str, r: &Report) -> String {
    let quoted = serde_json::to_string(name).expect("a string serialises");
    format!(
        "# facebake face set: muscle rates solved by `facebake solve` for {}\n\
         # (cosine {:.3}, residual RMS {:.3} mm over the moved vertices).\n\
         format = \"facebake-set-1\"\nname = {quoted}\ntitle = {quoted}\nsources = [{}]\n\n\
         [[shape]]\nname = {quoted}\nrecipe = {{ {} }}\nnote = \"solved by facebake solve\"\n",
        r.target,
        r.cosine,
        r.residual.get("all").map_or(0.0, |e| e.rms_mm),
        serde_json::to_string(&format!("facebake solve {}", r.target)).expect("serialises"),
        recipe_terms(r)
    )
}

/// Solves every shape of the spec at `spec_path` on `l` and writes the set to `out`
/// (checked by the set reader before it is written).
fn derive(l: &Loaded, spec_path: &Path, out: &Path) -> Result<()> {
    let spec = SetSpec::read(spec_path)?;
    let origin = spec_path.display().to_string();
    let quote = |s: &str| serde_json::to_string(s).expect("a string serialises");
    let mut text = String::new();
    for line in spec.comment.lines() {
        text += &format!("# {line}\n").replace("# \n", "#\n");
    }
    text += &format!(
        "# Made by `facebake solve --derive {origin}` (tools/derive_arkit.sh): edit the spec\n\
         # and derive again, not this file.\n\
         format = \"facebake-set-1\"\nname = {}\ntitle = {}\nsources = [\n{}]\n",
        quote(&spec.name),
        quote(&spec.title),
        spec.sources.iter().map(|s| format!("    {},\n", quote(s))).collect::<String>()
    );
    for (i, s) in spec.shapes.iter().enumerate() {
        let (terms, note) = match &s.recipe {
            Some(recipe) => {
                let terms: Vec<String> = recipe.iter().map(|(k, v)| format!("{k} = {v:?}")).collect();
                (terms.join(", "), s.note.clone())
            }
            None => {
                let target_spec = s.target.clone().unwrap_or_else(|| format!("faceunits:{}", s.name));
                let target = read_target(&target_spec, None, None, l)
                    .map_err(|e| Error::input(&origin, format!("shape[{i}] ({}).target: {e}", s.name)))?;
                let options = Options {
                    muscles: Some(&s.muscles),
                    symmetric: s.symmetric,
                    rate_scale: s.rate_scale.unwrap_or(spec.rate_scale),
                    max_jaw: s.max_jaw,
                    no_jaw: s.max_jaw.is_none(),
                    gaze: eyes(&origin, "gaze", &s.gaze)?,
                };
                let r = solve_shape(l, &target_spec, &target, &options)
                    .map_err(|e| Error::input(&origin, format!("shape[{i}] ({}): {e}", s.name)))?;
                crate::say!("{:<22} cosine {:.3} ratio {:.2}", s.name, r.cosine, r.ratio);
                let note = format!(
                    "{} Solved from {target_spec} over {}: cosine {:.2}, ratio {:.2}.",
                    s.note,
                    s.muscles.join(", "),
                    r.cosine,
                    r.ratio
                );
                (recipe_terms(&r), note)
            }
        };
        text += &format!("\n[[shape]]\nname = {}\nrecipe = {{ {terms} }}\nnote = {}\n", quote(&s.name), quote(&note));
        if let Some(base) = &s.with {
            text += &format!("with = {}\n", quote(base));
        }
    }
    FaceSet::from_toml(&text, &out.display().to_string())?;
    crate::write::atomic::write_bytes(out, text.as_bytes())?;
    crate::say!("wrote {} ({} shapes)", out.display(), spec.shapes.len());
    Ok(())
}
