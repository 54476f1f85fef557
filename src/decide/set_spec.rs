//! A face set derived by `solve`: a spec (`facebake-solve-set-1`) names, per shape,
//! its target (a sculpt) and the muscles it may use; `facebake solve --derive`
//! solves each and writes the set (`facebake-set-1`) that `bake --sets` takes, so
//! the set's recipes are reproducible from their sculpts (assets/sets/arkit.solve.toml
//! → assets/sets/arkit.toml, tools/derive_arkit.sh).

use std::collections::BTreeMap;
use std::path::Path;

use serde::Deserialize;

use crate::cli::solve::{eyes, read_target, recipe_terms, solve_shape, Options};
use crate::error::{Error, Result};
use crate::input::face_sets::FaceSet;
use crate::input::Loaded;

/// A set's spec.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SetSpec {
    /// Always `facebake-solve-set-1`.
    pub format: String,
    /// The set's name, title and sources, as the set written has them.
    pub name: String,
    /// What the set is for.
    pub title: String,
    /// Where the names, the targets and the mappings come from.
    pub sources: Vec<String>,
    /// Comment lines written at the head of the set.
    #[serde(default)]
    pub comment: String,
    /// The rates' bounds: the tables' range of each kind times this (default 1).
    #[serde(default = "one")]
    pub rate_scale: f64,
    /// The shapes, in the order of the set.
    #[serde(rename = "shape")]
    pub shapes: Vec<ShapeSpec>,
}

fn one() -> f64 {
    1.0
}

/// One shape: solved from `target` over `muscles` (with the jaw and gaze when
/// asked), or a `recipe` kept as written for what `solve` does not search.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShapeSpec {
    /// The shape's name in the set.
    pub name: String,
    /// The target (as `facebake solve` takes it); default `faceunits:NAME`.
    #[serde(default)]
    pub target: Option<String>,
    /// The unknowns: muscle instances, kinds or AUs (as `--muscles`); none: only
    /// the jaw or the gaze is solved.
    #[serde(default)]
    pub muscles: Vec<String>,
    /// Tie the two sides of each kind (`--symmetric`).
    #[serde(default)]
    pub symmetric: bool,
    /// The jaw angle's largest value, degrees; absent: the jaw stays at rest.
    #[serde(default)]
    pub max_jaw: Option<f64>,
    /// The eyes whose yaw and pitch are unknowns (`L`, `R`).
    #[serde(default)]
    pub gaze: Vec<String>,
    /// This shape's rate scale (default: the spec's).
    #[serde(default)]
    pub rate_scale: Option<f64>,
    /// A recipe kept as written instead of solved (jaw sideways and thrust, the
    /// lips sealed: motions `solve` does not search).
    #[serde(default)]
    pub recipe: Option<BTreeMap<String, f64>>,
    /// A corrective's base shape (as the set's `with`).
    #[serde(default)]
    pub with: Option<String>,
    /// What the shape is and which Action Units and muscles FACS gives it.
    pub note: String,
}

impl SetSpec {
    /// Reads and checks a spec: the format, each shape solved or written (not both).
    pub fn read(path: &Path) -> Result<SetSpec> {
        let origin = path.display().to_string();
        let text = crate::input::limits::read_text(path, crate::input::limits::MAX_TEXT_BYTES)?;
        let spec: SetSpec = crate::input::parse_toml(&text, &origin, "facebake-solve-set-1", |s: &SetSpec| &s.format)?;
        crate::input::limits::positive(&origin, "rate_scale", spec.rate_scale, 100.0)?;
        for (i, s) in spec.shapes.iter().enumerate() {
            let field = |f: &str| format!("shape[{i}] ({}).{f}", s.name);
            let solved = !s.muscles.is_empty() || s.max_jaw.is_some() || !s.gaze.is_empty();
            if s.recipe.is_some() == solved {
                return Err(Error::input(
                    &origin,
                    format!(
                        "{}: give `muscles`, `max_jaw` or `gaze` to solve, or a `recipe`; not both",
                        field("recipe")
                    ),
                ));
            }
            if let Some(k) = s.rate_scale {
                crate::input::limits::positive(&origin, &field("rate_scale"), k, 100.0)?;
            }
            eyes(&origin, &field("gaze"), &s.gaze)?;
        }
        Ok(spec)
    }
}

/// Solves every shape of the spec at `spec_path` on `l` and writes the set to `out`
/// (checked by the set reader before it is written).
pub fn derive(l: &Loaded, spec_path: &Path, out: &Path) -> Result<()> {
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
