//! One subject's results of the paper's two subjective experiments (section 3), as
//! `facebake decide` reads them: `format = "facebake-subject-1"`, JSON (as the
//! experiment page saves it) or TOML. docs/DECIDE.md gives the format.
//!
//! * **Experiment 1** (Table 3): per basic expression, the slider settings the
//!   subject found natural: a contraction rate per muscle kind and the jaw angle
//!   (degrees, key `jaw`), as `assets/facs.toml` writes Table 3's rows.
//! * **Experiment 2** (Table 4): per transition (`neutral` → an expression, or back),
//!   the time patterns I–V the subject found unnatural, and the shortest and longest
//!   appearance time that looked natural.
//!
//! Every value is checked here, against the tables the results will be decided into:
//! known expressions and muscle kinds, rates and times within the model's limits.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Deserialize;

use crate::error::{Error, Result};
use crate::input::facs::{Facs, NEUTRAL};
use crate::input::limits::{self, MAX_SECONDS};
use crate::model::timing::Pattern;
use crate::model::Pose;

/// The format tag of a subject file.
pub const FORMAT: &str = "facebake-subject-1";
/// Most subjects one decision takes.
pub const MAX_SUBJECTS: usize = 10_000;

/// One subject's results.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Subject {
    /// Always [`FORMAT`].
    pub format: String,
    /// The subject's label (anonymous: `S1`, `S2`, …).
    pub subject: String,
    /// When the session was run (free text, ISO 8601 by the experiment page).
    #[serde(default)]
    pub date: String,
    /// The protocol the session followed (its name).
    #[serde(default)]
    pub protocol: String,
    /// The rig the sliders drove (free text).
    #[serde(default)]
    pub rig: String,
    /// Experiment 1: one entry per expression asked.
    #[serde(default)]
    pub expressions: Vec<Setting>,
    /// Experiment 2: one entry per transition asked.
    #[serde(default)]
    pub transitions: Vec<Judgement>,
}

/// Experiment 1: the settings of one expression that looked natural.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Setting {
    /// Expression id, e.g. `happiness`.
    pub id: String,
    /// Muscle kind → contraction rate; `jaw` → degrees. Every slider of the protocol.
    pub rates: BTreeMap<String, f64>,
}

/// Experiment 2: one transition as judged.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Judgement {
    /// `neutral` or an expression id.
    pub from: String,
    /// `neutral` or an expression id (one of `from`, `to` is `neutral`).
    pub to: String,
    /// Patterns (`I`–`V`) that looked unnatural.
    #[serde(default)]
    pub unnatural: Vec<String>,
    /// Shortest natural-looking time, seconds.
    pub shortest_s: f64,
    /// Longest natural-looking time, seconds.
    pub longest_s: f64,
}

impl Judgement {
    /// The expression of the transition, and whether it is the onset (neutral → it).
    pub fn expression(&self) -> (&str, bool) {
        if self.from == NEUTRAL {
            (&self.to, true)
        } else {
            (&self.from, false)
        }
    }

    /// The unnatural patterns, parsed (checked by [`Subject::read`]).
    pub fn unnatural_patterns(&self) -> Vec<Pattern> {
        self.unnatural.iter().filter_map(|p| Pattern::parse(p).ok()).collect()
    }
}

impl Subject {
    /// Reads and checks a subject file (JSON, or TOML by its `.toml` extension)
    /// against the tables `facs`.
    pub fn read(path: &Path, facs: &Facs) -> Result<Subject> {
        let origin = path.display().to_string();
        let subject: Subject = super::read_study_file(path)?;
        subject.check(facs).map_err(|m| Error::input(&origin, m))?;
        Ok(subject)
    }

    fn check(&self, facs: &Facs) -> std::result::Result<(), String> {
        if self.format != FORMAT {
            return Err(format!("format `{}`, expected `{FORMAT}`", self.format));
        }
        if self.expressions.is_empty() && self.transitions.is_empty() {
            return Err("no expressions and no transitions: nothing to decide".into());
        }
        for (i, s) in self.expressions.iter().enumerate() {
            let at = format!("expressions[{i}] ({})", s.id);
            facs.expression(&s.id).map_err(|e| format!("{at}.id: {}", e.message()))?;
            if self.expressions[..i].iter().any(|o| o.id == s.id) {
                return Err(format!("{at}: expression `{}` is given twice", s.id));
            }
            for (kind, &rate) in &s.rates {
                let max = if kind == "jaw" {
                    Pose::MAX_JAW_DEG
                } else if facs.muscle(kind).is_some() {
                    Pose::MAX_CONTRACTION
                } else {
                    return Err(format!("{at}.rates: unknown muscle kind `{kind}` (`facebake list` shows the kinds)"));
                };
                if !(rate.is_finite() && rate.abs() <= max) {
                    return Err(format!(
                        "{at}.rates.{kind} = {}: expected a number from -{max} to {max}",
                        limits::show(rate)
                    ));
                }
            }
        }
        for (i, t) in self.transitions.iter().enumerate() {
            let at = format!("transitions[{i}] ({} -> {})", t.from, t.to);
            if (t.from == NEUTRAL) == (t.to == NEUTRAL) {
                return Err(format!("{at}: one of `from` and `to` must be `{NEUTRAL}`, the other an expression"));
            }
            let (e, _) = t.expression();
            facs.expression(e).map_err(|err| format!("{at}: {}", err.message()))?;
            if self.transitions[..i].iter().any(|o| o.from == t.from && o.to == t.to) {
                return Err(format!("{at}: this transition is given twice"));
            }
            for p in &t.unnatural {
                Pattern::parse(p)
                    .map_err(|_| format!("{at}.unnatural: `{p}`: expected a pattern I, II, III, IV or V"))?;
            }
            for (field, v) in [("shortest_s", t.shortest_s), ("longest_s", t.longest_s)] {
                if !(v.is_finite() && v > 0.0 && v <= MAX_SECONDS) {
                    return Err(format!(
                        "{at}.{field} = {}: expected a number above 0 and at most {MAX_SECONDS}",
                        limits::show(v)
                    ));
                }
            }
            if t.shortest_s > t.longest_s {
                return Err(format!(
                    "{at}: shortest_s = {} is above longest_s = {}",
                    limits::show(t.shortest_s),
                    limits::show(t.longest_s)
                ));
            }
        }
        Ok(())
    }
}
