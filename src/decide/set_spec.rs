//! A face set derived by `solve`: a spec (`facebake-solve-set-1`) names, per shape,
//! its target (a sculpt) and the muscles it may use; `facebake solve --derive`
//! solves each and writes the set (`facebake-set-1`) that `bake --sets` takes, so
//! the set's recipes are reproducible from their sculpts (assets/sets/arkit.solve.toml
//! → assets/sets/arkit.toml, tools/derive_arkit.sh).

use std::collections::BTreeMap;
use std::path::Path;

use serde::Deserialize;

use crate::error::{Error, Result};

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

/// `L`, `R` (either case) → which eyes turn; `origin` and `field` name the input.
pub fn eyes(origin: &str, field: &str, spec: &[String]) -> Result<[bool; 2]> {
    let mut on = [false; 2];
    for s in spec {
        match s.trim() {
            "L" | "l" => on[0] = true,
            "R" | "r" => on[1] = true,
            other => return Err(Error::input(origin, format!("{field}: `{other}` is no eye; give L, R or L,R"))),
        }
    }
    Ok(on)
}
