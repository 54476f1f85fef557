//! The paper's data: muscle kinds, Table 1 (AU → muscles), Table 3 (contraction
//! rates of the six basic expressions), Table 4 (appearance times) and Table 2
//! (34 emotions → upper / middle / lower region expressions).
//!
//! The built-in copy is `assets/facs.toml`, embedded in the binary; users may load
//! their own with [`Facs::from_toml`]. Loading checks every cross reference once, so
//! later stages never re-check.

use std::collections::BTreeMap;

use serde::Deserialize;

use crate::error::{Error, Result};
use crate::input::limits::MAX_SECONDS;

/// The built-in tables, `assets/facs.toml`.
pub const BUILTIN_TOML: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/facs.toml"));

/// The muscle model a kind uses (seed section 2.3.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MuscleModel {
    /// Waters' linear muscle, eqs. (1)–(3).
    Linear,
    /// Elliptical sphincter, eq. (4).
    Sphincter,
    /// Jaw rotation, eq. (5), and the jaw's other motions (`jaw_sideways`,
    /// `jaw_thrust`; extensions).
    Jaw,
    /// The eyeball turning (`eye_yaw`, `eye_pitch`; gaze, an extension).
    Eye,
    /// A geometric shape that is not a muscle (cheek puff, tongue out).
    Bulge,
}

/// The three face regions of Table 2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Region {
    /// Brows and forehead.
    Upper,
    /// Eyes and lids.
    Middle,
    /// Cheeks, nose, mouth, chin and jaw.
    Lower,
}

impl Region {
    /// Upper, middle, lower: the column order of Table 2.
    pub const ALL: [Region; 3] = [Region::Upper, Region::Middle, Region::Lower];

    /// The region's lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Region::Upper => "upper",
            Region::Middle => "middle",
            Region::Lower => "lower",
        }
    }
}

/// A kind of muscle (one row of Table 3).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MuscleKind {
    /// Identifier, e.g. `zygomaticus_major`.
    pub id: String,
    /// Anatomical name.
    pub name: String,
    /// Which equation moves it.
    pub model: MuscleModel,
    /// The Table 2 region it belongs to.
    pub region: Region,
    /// Whether it has a left and a right instance.
    pub paired: bool,
    /// `seed` (the paper's muscles and jaw), `reconstruction` (a muscle or motion
    /// facebake adds, docs/MODEL.md §11) or `geometric` (a shape that is not a
    /// muscle). Default value: `seed`.
    #[serde(default = "seed_source")]
    pub source: String,
}

/// One Action Unit of Table 1 and what its weight 1.0 means.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActionUnit {
    /// FACS number.
    pub au: u32,
    /// FACS name, e.g. `lip corner puller`.
    pub name: String,
    /// Muscle kind → contraction at weight 1.0 (the jaw: degrees).
    pub rates: BTreeMap<String, f64>,
    /// `seed` (Table 1) or `reconstruction` (an AU the paper does not list, see
    /// docs/MODEL.md). Default value: `seed`.
    #[serde(default = "seed_source")]
    pub source: String,
}

fn seed_source() -> String {
    "seed".to_string()
}

/// Table 4's appearance times, neutral → expression, in seconds.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Appearance {
    /// Shortest natural-looking time.
    pub shortest: f64,
    /// Representative time (geometric mean of the two bounds).
    pub representative: f64,
    /// Longest natural-looking time.
    pub longest: f64,
}

/// One of the six basic expressions: Table 3's rates and Table 4's times.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Expression {
    /// Identifier, e.g. `happiness`.
    pub id: String,
    /// Japanese name as in the seed.
    pub ja: String,
    /// Muscle kind → contraction rate (the jaw: degrees). Absent = 0.
    pub rates: BTreeMap<String, f64>,
    /// Table 4.
    pub appearance_s: Appearance,
    /// Times of the way back, expression → neutral (Table 4 has none; `facebake
    /// decide` fills them from experiment 2). Absent: the way back takes the
    /// appearance time (a reconstruction, docs/MODEL.md).
    #[serde(default)]
    pub disappearance_s: Option<Appearance>,
}

/// One row of Table 2.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Emotion {
    /// Row number, 1–34.
    pub number: u32,
    /// Identifier, e.g. `hidden_sadness`.
    pub id: String,
    /// Japanese name.
    pub ja: String,
    /// Region expressions, upper / middle / lower: `neutral` or an expression id.
    pub regions: [String; 3],
    /// `seed` (transcribed) or `reconstruction` (docs/MODEL.md).
    pub source: String,
}

impl Emotion {
    /// The expression shown in `region`, `None` for neutral.
    pub fn region_expression(&self, region: Region) -> Option<&str> {
        let id = &self.regions[region as usize];
        (id != NEUTRAL).then_some(id.as_str())
    }
}

/// Largest |contraction rate| of a muscle (Table 3's largest is 0.65): beyond it
/// the model would fold the face inside out.
pub const MAX_CONTRACTION: f64 = 10.0;
/// Largest |jaw angle|, degrees.
pub const MAX_JAW_DEG: f64 = 90.0;
/// Largest |angle| of a motion of the jaw or the eyes, degrees (and its largest
/// |thrust|).
pub const MAX_MOTION_DEG: f64 = 60.0;
/// The kinds that are motions of the jaw and the eyes, not muscles: degrees, except
/// `jaw_thrust` (a fraction of the jaw's L).
pub const MOTION_KINDS: [&str; 5] = ["jaw_sideways", "jaw_thrust", "lips_sealed", "eye_yaw", "eye_pitch"];

/// A contraction rate within ±[`MAX_CONTRACTION`], a jaw angle within
/// ±[`MAX_JAW_DEG`] degrees, a motion within ±[`MAX_MOTION_DEG`].
fn rate_in_range(kind: &str, rate: f64) -> std::result::Result<(), String> {
    let max = match kind {
        "jaw" => MAX_JAW_DEG,
        k if MOTION_KINDS.contains(&k) => MAX_MOTION_DEG,
        _ => MAX_CONTRACTION,
    };
    if rate.is_finite() && rate.abs() <= max {
        Ok(())
    } else {
        Err(format!("rate of `{kind}` = {rate}: expected a number from -{max} to {max}"))
    }
}

/// The name of the neutral region expression in Table 2.
pub const NEUTRAL: &str = "neutral";

/// All tables, checked.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Facs {
    /// Always `facebake-facs-1`.
    pub format: String,
    /// Muscle kinds.
    #[serde(rename = "muscle")]
    pub muscles: Vec<MuscleKind>,
    /// Table 1.
    #[serde(rename = "action_unit")]
    pub action_units: Vec<ActionUnit>,
    /// Tables 3 and 4.
    #[serde(rename = "expression")]
    pub expressions: Vec<Expression>,
    /// Table 2.
    #[serde(rename = "emotion")]
    pub emotions: Vec<Emotion>,
    /// How the tables were decided, when `facebake decide` wrote them (subjects,
    /// date, rules, protocol); a record for people, not read by any command.
    #[serde(default)]
    pub provenance: Option<toml::Table>,
}

impl Facs {
    /// The built-in tables.
    pub fn builtin() -> Facs {
        Facs::from_toml(BUILTIN_TOML, "assets/facs.toml").expect("built-in facs.toml is valid")
    }

    /// Parses and checks tables; `origin` names the file in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Facs> {
        let facs: Facs = crate::input::parse_toml(text, origin, "facebake-facs-1", |f: &Facs| &f.format)?;
        facs.check().map_err(|m| Error::input(origin, m))?;
        Ok(facs)
    }

    fn check(&self) -> std::result::Result<(), String> {
        let known_kind = |id: &str| self.muscles.iter().any(|m| m.id == id);
        let twice = |ids: Vec<String>, what: &str| match ids.iter().enumerate().find(|(i, id)| ids[..*i].contains(id)) {
            Some((_, id)) => Err(format!("{what} `{id}` is listed twice; names must be unique")),
            None => Ok(()),
        };
        twice(self.muscles.iter().map(|m| m.id.clone()).collect(), "muscle")?;
        twice(self.expressions.iter().map(|e| e.id.clone()).collect(), "expression")?;
        twice(self.action_units.iter().map(|a| format!("AU{}", a.au)).collect(), "action_unit")?;
        for au in &self.action_units {
            for (kind, rate) in &au.rates {
                if !known_kind(kind) {
                    return Err(format!("action_unit AU{}: unknown muscle `{kind}`", au.au));
                }
                rate_in_range(kind, *rate).map_err(|m| format!("action_unit AU{}: {m}", au.au))?;
            }
        }
        for e in &self.expressions {
            for (kind, rate) in &e.rates {
                if !known_kind(kind) {
                    return Err(format!("expression `{}`: unknown muscle `{kind}`", e.id));
                }
                rate_in_range(kind, *rate).map_err(|m| format!("expression `{}`: {m}", e.id))?;
            }
            let times = [("appearance_s", Some(e.appearance_s)), ("disappearance_s", e.disappearance_s)];
            for (name, a) in times.into_iter().filter_map(|(n, a)| Some((n, a?))) {
                for (field, t) in
                    [("shortest", a.shortest), ("representative", a.representative), ("longest", a.longest)]
                {
                    if !(t.is_finite() && t > 0.0 && t <= MAX_SECONDS) {
                        return Err(format!(
                            "expression `{}`: {name}.{field} = {t}: expected a number above 0 and at most {MAX_SECONDS}",
                            e.id
                        ));
                    }
                }
                if !(a.shortest <= a.representative && a.representative <= a.longest) {
                    return Err(format!(
                        "expression `{}`: {name} times must satisfy 0 < shortest <= representative <= longest",
                        e.id
                    ));
                }
            }
        }
        for em in &self.emotions {
            for r in &em.regions {
                if r != NEUTRAL && !self.expressions.iter().any(|e| &e.id == r) {
                    return Err(format!("emotion `{}`: unknown region expression `{r}`", em.id));
                }
            }
            if self.emotions.iter().filter(|o| o.id == em.id).count() > 1 {
                return Err(format!("emotion `{}` is listed twice", em.id));
            }
            if self.emotions.iter().filter(|o| o.number == em.number).count() > 1 {
                return Err(format!("emotion number {} is used twice (`{}` and another)", em.number, em.id));
            }
        }
        Ok(())
    }

    /// Whether `au`'s recipe has muscles and every one is paired: its targets are one
    /// per side.
    pub fn paired(&self, au: &ActionUnit) -> bool {
        !au.rates.is_empty() && au.rates.keys().all(|k| self.muscle(k).is_some_and(|m| m.paired))
    }

    /// Whether `kind`, added to `au`'s recipe by a rig, is shared by the AU's two
    /// sides: a mid-plane kind in a paired AU, which one side's AU contracts at half
    /// the rate so that left + right is the AU on both sides.
    pub fn shared_by_sides(&self, au: &ActionUnit, kind: &str) -> bool {
        self.paired(au) && self.muscle(kind).is_some_and(|m| !m.paired)
    }

    /// The muscle kind `id`.
    pub fn muscle(&self, id: &str) -> Option<&MuscleKind> {
        self.muscles.iter().find(|m| m.id == id)
    }

    /// The basic expression `id`, or an error listing the known ones.
    pub fn expression(&self, id: &str) -> Result<&Expression> {
        self.expressions.iter().find(|e| e.id == id).ok_or_else(|| {
            let known: Vec<_> = self.expressions.iter().map(|e| e.id.as_str()).collect();
            Error::input("command line", format!("unknown expression `{id}`; expected one of: {}", known.join(", ")))
        })
    }

    /// The emotion `id` (or its row number), or an error listing the known ones.
    pub fn emotion(&self, id: &str) -> Result<&Emotion> {
        self.emotions.iter().find(|e| e.id == id || e.number.to_string() == id).ok_or_else(|| {
            let known: Vec<_> = self.emotions.iter().map(|e| e.id.as_str()).collect();
            Error::input(
                "command line",
                format!(
                    "unknown emotion `{id}`; expected a number 1-{} or one of: {}",
                    self.emotions.len(),
                    known.join(", ")
                ),
            )
        })
    }

    /// Action Unit number `au`, or an error listing the known ones.
    pub fn action_unit(&self, au: u32) -> Result<&ActionUnit> {
        self.action_units.iter().find(|a| a.au == au).ok_or_else(|| {
            let known: Vec<_> = self.action_units.iter().map(|a| a.au.to_string()).collect();
            Error::input("command line", format!("unknown Action Unit {au}; Table 1 has AU {}", known.join(", ")))
        })
    }

    /// The rates of `expression` restricted to the muscles of `region`.
    pub fn region_rates<'a>(
        &'a self,
        expression: &'a Expression,
        region: Region,
    ) -> impl Iterator<Item = (&'a str, f64)> + 'a {
        expression
            .rates
            .iter()
            .filter(move |(kind, _)| self.muscle(kind).is_some_and(|m| m.region == region))
            .map(|(k, r)| (k.as_str(), *r))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_tables_have_the_seeds_sizes() {
        let f = Facs::builtin();
        let seed_aus = f.action_units.iter().filter(|a| a.source.starts_with("seed")).count();
        assert_eq!(seed_aus, 14, "Table 1 has 14 AUs");
        assert!(f.action_units.iter().all(|a| a.source.starts_with("seed") || a.source.starts_with("reconstruction")));
        assert_eq!(f.expressions.len(), 6);
        assert_eq!(f.emotions.len(), 34);
        let in_table_3 = |m: &&MuscleKind| f.expressions.iter().any(|e| e.rates.contains_key(&m.id));
        let linear = f.muscles.iter().filter(in_table_3).filter(|m| m.model == MuscleModel::Linear).count();
        assert_eq!(linear, 11, "Table 3 has eleven linear muscle kinds");
        for (i, e) in f.emotions.iter().enumerate() {
            assert_eq!(e.number as usize, i + 1);
        }
    }

    #[test]
    fn seed_rows_of_table_2_are_verbatim() {
        let f = Facs::builtin();
        let rows = [
            (1, ["surprise", "surprise", "surprise"]),
            (2, ["surprise", "neutral", "neutral"]),
            (3, ["neutral", "surprise", "neutral"]),
            (14, ["neutral", "neutral", "disgust"]),
            (33, ["sadness", "sadness", "anger"]),
            (34, ["sadness", "sadness", "surprise"]),
        ];
        for (n, regions) in rows {
            let e = f.emotion(&n.to_string()).unwrap();
            assert_eq!(e.regions, regions.map(String::from), "row {n}");
            assert_eq!(e.source, "seed");
        }
        let seeds = f.emotions.iter().filter(|e| e.source == "seed").count();
        assert_eq!(seeds, 6);
    }

    #[test]
    fn table_4_representative_is_the_geometric_mean() {
        for e in &Facs::builtin().expressions {
            let a = e.appearance_s;
            let g = (a.shortest * a.longest).sqrt();
            assert!((g - a.representative).abs() < 0.03, "{}: {g} vs {}", e.id, a.representative);
        }
    }

    #[test]
    fn region_rates_split_an_expression() {
        let f = Facs::builtin();
        let det = f.expression("sadness").unwrap();
        let upper: Vec<_> = f.region_rates(det, Region::Upper).map(|(k, _)| k).collect();
        assert_eq!(upper, ["corrugator", "frontalis_medial", "procerus"]);
        let lower: Vec<_> = f.region_rates(det, Region::Lower).map(|(k, _)| k).collect();
        assert_eq!(lower, ["depressor_anguli_oris", "jaw"]);
    }

    #[test]
    fn unknown_names_are_clear_errors() {
        let f = Facs::builtin();
        let msg = f.emotion("glee").unwrap_err().to_string();
        assert!(msg.contains("unknown emotion `glee`") && msg.contains("hidden_sadness"), "{msg}");
        assert!(f.action_unit(3).is_err());
        let bad = BUILTIN_TOML.replace("rates = { risorius = 0.13 }", "rates = { risoruis = 0.13 }");
        let msg = Facs::from_toml(&bad, "my.toml").unwrap_err().to_string();
        assert!(msg.starts_with("my.toml: ") && msg.contains("risoruis"), "{msg}");
    }
}
