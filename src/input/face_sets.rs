//! The face sets beside FACS — Apple ARKit's 52 blendshapes, the Oculus/Meta
//! visemes and VRM 1.0's expression presets — as recipe tables
//! (`assets/sets/*.toml`, embedded): each shape a sum of Action Units, muscles,
//! jaw and eye motions at weights, evaluated by the muscle model like any pose.

use std::collections::BTreeMap;

use serde::Deserialize;

use crate::error::{Error, Result};

/// A recipe table.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaceSet {
    /// Always `facebake-set-1`.
    pub format: String,
    /// The set's name, as `--sets` takes it.
    pub name: String,
    /// What the set is for.
    pub title: String,
    /// Where the names and the mappings come from.
    pub sources: Vec<String>,
    /// The shapes, in file order (the order of the targets).
    #[serde(rename = "shape")]
    pub shapes: Vec<SetShape>,
}

/// One shape of a set.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SetShape {
    /// The target's name, exactly as the set spells it.
    pub name: String,
    /// Terms → weights: `AU12L` (an Action Unit at a weight), a muscle kind or
    /// instance (a contraction), `jaw` / `jaw_sideways` (degrees), `jaw_thrust`
    /// (a fraction of L), `lips_sealed` (degrees), `eye_yaw_L` / `eye_pitch_R`
    /// (degrees), or a basic expression (`happiness`, at an intensity). Empty = the
    /// rest face.
    #[serde(default)]
    pub recipe: BTreeMap<String, f64>,
    /// Why the recipe is what it is.
    #[serde(default)]
    pub note: String,
    /// A corrective's base: the shape of the same set it is made to be added to
    /// (`mouthClose` with `jawOpen`); `inspect` judges the two together.
    #[serde(default)]
    pub with: Option<String>,
}

/// The built-in sets: ARKit, the visemes (Oculus and VRM) and the emotions' prototypes.
pub const BUILTIN: [(&str, &str); 3] = [
    ("assets/sets/arkit.toml", include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/sets/arkit.toml"))),
    ("assets/sets/visemes.toml", include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/sets/visemes.toml"))),
    ("assets/sets/prototypes.toml", include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/sets/prototypes.toml"))),
];

impl FaceSet {
    /// Parses and checks a table: names unique and non-empty, weights finite and
    /// within ±90 (degrees for the jaw and eyes); whether each term exists is
    /// checked against the rig when the set is planned.
    pub fn from_toml(text: &str, origin: &str) -> Result<FaceSet> {
        let set: FaceSet = crate::input::parse_toml(text, origin, "facebake-set-1", |s: &FaceSet| &s.format)?;
        for (i, shape) in set.shapes.iter().enumerate() {
            if shape.name.is_empty() || set.shapes[..i].iter().any(|s| s.name == shape.name) {
                return Err(Error::input(origin, format!("shape[{i}]: name `{}` is empty or used twice", shape.name)));
            }
            if let Some(base) = &shape.with {
                if !set.shapes.iter().any(|s| &s.name == base && s.with.is_none()) {
                    return Err(Error::input(
                        origin,
                        format!(
                            "shape[{i}] ({}): with = `{base}` is not a shape of the set (or is itself a corrective)",
                            shape.name
                        ),
                    ));
                }
            }
            for (term, &w) in &shape.recipe {
                crate::input::limits::number(
                    origin,
                    &format!("shape[{i}] ({}).recipe.{term}", shape.name),
                    w,
                    -90.0..=90.0,
                )?;
            }
        }
        Ok(set)
    }

    /// The built-in set `name`.
    pub fn builtin(name: &str) -> FaceSet {
        let (origin, text) =
            BUILTIN.iter().find(|(o, _)| o.ends_with(&format!("/{name}.toml"))).expect("a built-in set");
        FaceSet::from_toml(text, origin).expect("built-in sets are valid")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_sets_parse_and_arkit_has_apples_52_names() {
        let arkit = FaceSet::builtin("arkit");
        assert_eq!(arkit.shapes.len(), 52);
        // Apple's names: 7 per eye, 4 jaw, 23 mouth, 5 brow, 3 cheek, 2 nose, tongue.
        let count = |prefix: &str| arkit.shapes.iter().filter(|s| s.name.starts_with(prefix)).count();
        assert_eq!(
            [count("eye"), count("jaw"), count("mouth"), count("brow"), count("cheek"), count("nose"), count("tongue")],
            [14, 4, 23, 5, 3, 2, 1]
        );
        let visemes = FaceSet::builtin("visemes");
        assert_eq!(visemes.shapes.iter().filter(|s| s.name.starts_with("viseme_")).count(), 15);
    }

    #[test]
    fn bad_tables_are_refused() {
        let head = "format = \"facebake-set-1\"\nname = \"x\"\ntitle = \"t\"\nsources = []\n";
        let twice = format!("{head}[[shape]]\nname = \"a\"\n[[shape]]\nname = \"a\"\n");
        assert!(FaceSet::from_toml(&twice, "t.toml").unwrap_err().to_string().contains("used twice"));
        let huge = format!("{head}[[shape]]\nname = \"a\"\nrecipe = {{ jaw = 1e300 }}\n");
        assert!(FaceSet::from_toml(&huge, "t.toml").unwrap_err().to_string().contains("recipe.jaw"));
    }
}
