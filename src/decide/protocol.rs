//! The protocol of an experiment session (`facebake view --experiment`): which
//! expressions experiment 1 asks for, with a slider per muscle kind and the jaw, and
//! which transitions experiment 2 shows with which patterns. The default is the
//! paper's: Table 3's six expressions and muscle kinds, the way there and back for
//! each, the five patterns. A protocol file (JSON, or TOML by its extension) makes
//! a study smaller or larger; docs/DECIDE.md gives the format.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::input::facs::{Facs, NEUTRAL};
use crate::input::limits::{self, MAX_SECONDS};
use crate::model::timing::Pattern;
use crate::model::Pose;

/// The format tag of a protocol file.
pub const FORMAT: &str = "facebake-protocol-1";
/// Most expressions, sliders or transitions one protocol asks for.
const MAX_ITEMS: usize = 1000;

/// A session's protocol.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Protocol {
    /// Always [`FORMAT`].
    pub format: String,
    /// Its name, recorded in every subject file.
    pub name: String,
    /// The rig the sliders drive (recorded; free text).
    #[serde(default)]
    pub rig: String,
    /// Experiment 1's expressions.
    #[serde(default)]
    pub expressions: Vec<Asked>,
    /// Experiment 1's sliders, one per muscle kind.
    #[serde(default)]
    pub muscles: Vec<Slider>,
    /// The jaw's slider, degrees; none: no jaw slider.
    #[serde(default)]
    pub jaw: Option<Span>,
    /// Experiment 2's transitions.
    #[serde(default)]
    pub transitions: Vec<Transition>,
    /// The patterns shown side by side.
    #[serde(default = "all_patterns")]
    pub patterns: Vec<String>,
    /// The duration slider's range, seconds.
    #[serde(default = "default_durations")]
    pub durations: Span,
}

/// One expression asked for.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Asked {
    /// Expression id.
    pub id: String,
    /// What the subject reads (default: the id and the Japanese name).
    #[serde(default)]
    pub label: String,
    /// The pose experiment 2's transitions show for it (default: its Table 3 rates).
    #[serde(default)]
    pub rates: BTreeMap<String, f64>,
}

/// One slider.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Slider {
    /// Muscle kind.
    pub kind: String,
    /// What the subject reads (default: the kind's anatomical name).
    #[serde(default)]
    pub label: String,
    /// The slider's smallest rate.
    pub min: f64,
    /// The slider's largest rate.
    pub max: f64,
}

/// A range.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Span {
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

/// One transition shown.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Transition {
    /// `neutral` or an expression id.
    pub from: String,
    /// `neutral` or an expression id.
    pub to: String,
}

fn all_patterns() -> Vec<String> {
    Pattern::ALL.iter().map(|p| p.name().to_string()).collect()
}

fn default_durations() -> Span {
    Span { min: 0.1, max: 3.0 }
}

impl Protocol {
    /// The paper's protocol on `facs`: every expression with its Table 3 rates, a
    /// slider per muscle kind Table 3 uses (from its most negative rate, or 0, to 1),
    /// the jaw from 0° to 30°, neutral → each expression and back, patterns I–V.
    pub fn paper(facs: &Facs, rig: &str) -> Protocol {
        let mut kinds: Vec<&String> =
            facs.expressions.iter().flat_map(|e| e.rates.keys()).filter(|k| *k != "jaw").collect();
        kinds.sort();
        kinds.dedup();
        let muscles = kinds
            .into_iter()
            .map(|kind| {
                let lowest = facs.expressions.iter().filter_map(|e| e.rates.get(kind)).fold(0f64, |a, &b| a.min(b));
                let name = facs.muscle(kind).map_or(kind.clone(), |m| m.name.clone());
                Slider { kind: kind.clone(), label: name, min: if lowest < 0.0 { -1.0 } else { 0.0 }, max: 1.0 }
            })
            .collect();
        let expressions: Vec<Asked> = facs
            .expressions
            .iter()
            .map(|e| Asked { id: e.id.clone(), label: format!("{} ({})", e.id, e.ja), rates: e.rates.clone() })
            .collect();
        let transitions = expressions
            .iter()
            .flat_map(|e| {
                [
                    Transition { from: NEUTRAL.into(), to: e.id.clone() },
                    Transition { from: e.id.clone(), to: NEUTRAL.into() },
                ]
            })
            .collect();
        Protocol {
            format: FORMAT.into(),
            name: "paper".into(),
            rig: rig.into(),
            expressions,
            muscles,
            jaw: Some(Span { min: 0.0, max: 30.0 }),
            transitions,
            patterns: all_patterns(),
            durations: default_durations(),
        }
    }

    /// Reads and checks a protocol file against `facs`; expressions without rates
    /// get their Table 3 rates, sliders and expressions without labels their names.
    pub fn read(path: &Path, facs: &Facs, rig: &str) -> Result<Protocol> {
        let origin = path.display().to_string();
        let mut p: Protocol = super::read_study_file(path)?;
        p.check(facs).map_err(|m| Error::input(&origin, m))?;
        for a in &mut p.expressions {
            let e = facs.expression(&a.id)?;
            if a.rates.is_empty() {
                a.rates = e.rates.clone();
            }
            if a.label.is_empty() {
                a.label = format!("{} ({})", e.id, e.ja);
            }
        }
        for s in &mut p.muscles {
            if s.label.is_empty() {
                s.label = facs.muscle(&s.kind).map_or(s.kind.clone(), |m| m.name.clone());
            }
        }
        if p.rig.is_empty() {
            p.rig = rig.into();
        }
        Ok(p)
    }

    fn check(&self, facs: &Facs) -> std::result::Result<(), String> {
        if self.format != FORMAT {
            return Err(format!("format `{}`, expected `{FORMAT}`", self.format));
        }
        for (what, n) in [
            ("expressions", self.expressions.len()),
            ("muscles", self.muscles.len()),
            ("transitions", self.transitions.len()),
        ] {
            if n > MAX_ITEMS {
                return Err(format!("{what}: {n} entries, at most {MAX_ITEMS}"));
            }
        }
        if self.expressions.is_empty() && self.transitions.is_empty() {
            return Err("no expressions and no transitions: nothing to ask".into());
        }
        let range = |at: &str, s: Span, max: f64| {
            let ok =
                s.min.is_finite() && s.max.is_finite() && s.min < s.max && s.min.abs() <= max && s.max.abs() <= max;
            if ok {
                Ok(())
            } else {
                Err(format!(
                    "{at}: min = {}, max = {}: expected min < max, both within ±{max}",
                    limits::show(s.min),
                    limits::show(s.max)
                ))
            }
        };
        for (i, a) in self.expressions.iter().enumerate() {
            facs.expression(&a.id).map_err(|e| format!("expressions[{i}].id: {}", e.message()))?;
            for (kind, &k) in &a.rates {
                let max = if kind == "jaw" { Pose::MAX_JAW_DEG } else { Pose::MAX_CONTRACTION };
                if kind != "jaw" && facs.muscle(kind).is_none() {
                    return Err(format!("expressions[{i}] ({}).rates: unknown muscle kind `{kind}`", a.id));
                }
                if !(k.is_finite() && k.abs() <= max) {
                    return Err(format!(
                        "expressions[{i}] ({}).rates.{kind} = {}: expected ±{max}",
                        a.id,
                        limits::show(k)
                    ));
                }
            }
        }
        for (i, s) in self.muscles.iter().enumerate() {
            if facs.muscle(&s.kind).is_none() {
                return Err(format!(
                    "muscles[{i}]: unknown muscle kind `{}` (`facebake list` shows the kinds)",
                    s.kind
                ));
            }
            range(&format!("muscles[{i}] ({})", s.kind), Span { min: s.min, max: s.max }, Pose::MAX_CONTRACTION)?;
        }
        if let Some(j) = self.jaw {
            range("jaw", j, Pose::MAX_JAW_DEG)?;
        }
        for (i, t) in self.transitions.iter().enumerate() {
            if (t.from == NEUTRAL) == (t.to == NEUTRAL) {
                return Err(format!(
                    "transitions[{i}]: one of `from` and `to` must be `{NEUTRAL}`, the other an expression"
                ));
            }
            let e = if t.from == NEUTRAL { &t.to } else { &t.from };
            facs.expression(e).map_err(|err| format!("transitions[{i}]: {}", err.message()))?;
        }
        for p in &self.patterns {
            Pattern::parse(p).map_err(|_| format!("patterns: `{p}`: expected I, II, III, IV or V"))?;
        }
        if self.patterns.is_empty() && !self.transitions.is_empty() {
            return Err("patterns: none to show".into());
        }
        range("durations", self.durations, MAX_SECONDS)?;
        if self.durations.min <= 0.0 {
            return Err("durations.min: expected a time above 0".into());
        }
        Ok(())
    }
}
