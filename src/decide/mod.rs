//! The decision of muscle parameters (the paper's section 3): its two subjective
//! experiments' results turned into Tables 3 and 4 ([`decide`]), and any target
//! shape turned into muscle rates ([`solve`]).
//!
//! ```text
//!  subject files ──► decide() ──► Decision ──► write::facs (a FACS file for --facs)
//!  (experiment page)  the paper's rules
//!  target shape ────► solve::solve() ──► rates + jaw angle ──► a recipe bake takes
//! ```
//!
//! The paper's rules, each the default of its option (docs/DECIDE.md):
//! * **Rates and jaw angles (experiment 1, Table 3).** Per expression and muscle, the
//!   mean of only those subjects' values that lie within one standard deviation of
//!   the mean of all of them: subjects who exaggerated are left out.
//! * **Patterns (experiment 2).** A pattern that any subject found unnatural, for any
//!   transition, is set aside; of those left, the first in the preference order
//!   (III, the paper's choice, then IV, II, I, V) is adopted.
//! * **Times (experiment 2, Table 4).** The shortest and the longest natural time are
//!   the medians of the subjects' bounds; the representative time is the logarithmic
//!   mean of the two medians, √(shortest · longest).

pub mod protocol;
pub mod set_spec;
pub mod solve;
pub mod subject;

use std::collections::BTreeMap;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::model::timing::Pattern;
use subject::Subject;

/// Reads a study file (subject results, a protocol): TOML by its `.toml` extension,
/// else JSON, within the text size limit; errors name the file.
fn read_study_file<T: serde::de::DeserializeOwned>(path: &std::path::Path) -> Result<T> {
    let origin = path.display().to_string();
    let text = crate::input::limits::read_text(path, crate::input::limits::MAX_TEXT_BYTES)?;
    if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("toml")) {
        toml::from_str(&text).map_err(|e| Error::input(&origin, e.to_string()))
    } else {
        serde_json::from_str(&text).map_err(|e| Error::input(&origin, e.to_string()))
    }
}

/// How the subjects' values of one slider become the table's value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum RateRule {
    /// The paper's: the mean of the values within one standard deviation of the mean.
    WithinDeviation,
    /// The plain mean.
    Mean,
    /// The median.
    Median,
    /// The mean after dropping this fraction of the values at each end (0 ≤ f < 0.5).
    TrimmedMean(f64),
}

/// Which standard deviation the paper's rule takes (the paper does not say).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Deviation {
    /// Σ(x − mean)² / (n − 1): the sample standard deviation (default).
    Sample,
    /// Σ(x − mean)² / n.
    Population,
}

/// Options of [`decide`].
#[derive(Debug, Clone)]
pub struct Rules {
    /// Experiment 1's aggregation.
    pub rates: RateRule,
    /// The standard deviation of [`RateRule::WithinDeviation`].
    pub deviation: Deviation,
    /// Patterns in order of preference, among those no subject found unnatural.
    pub preference: Vec<Pattern>,
}

impl Default for Rules {
    fn default() -> Rules {
        Rules {
            rates: RateRule::WithinDeviation,
            deviation: Deviation::Sample,
            preference: vec![Pattern::III, Pattern::IV, Pattern::II, Pattern::I, Pattern::V],
        }
    }
}

/// The arithmetic mean; NaN for no values.
pub fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

/// The median (the mean of the two middle values for an even count); NaN for none.
pub fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => (v[n / 2 - 1] + v[n / 2]) / 2.0,
    }
}

/// The standard deviation of `values` (0 for fewer than two values).
pub fn deviation(values: &[f64], kind: Deviation) -> f64 {
    let n = values.len();
    if n < 2 {
        return 0.0;
    }
    let m = mean(values);
    let sum: f64 = values.iter().map(|x| (x - m) * (x - m)).sum();
    let div = match kind {
        Deviation::Sample => (n - 1) as f64,
        Deviation::Population => n as f64,
    };
    (sum / div).sqrt()
}

/// The logarithmic (geometric) mean of two positive times: Table 4's representative.
pub fn log_mean(a: f64, b: f64) -> f64 {
    (a * b).sqrt()
}

/// One slider's decided value and the subjects it came from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Aggregate {
    /// The table's value.
    pub value: f64,
    /// How many subjects' values it takes.
    pub kept: usize,
    /// How many subjects gave one.
    pub of: usize,
}

/// `values` aggregated by `rule` (at least one value).
pub fn aggregate(values: &[f64], rule: RateRule, kind: Deviation) -> Aggregate {
    let of = values.len();
    match rule {
        RateRule::WithinDeviation => {
            let (m, s) = (mean(values), deviation(values, kind));
            // Inclusive, with a rounding margin: a value exactly one deviation away stays.
            let within: Vec<f64> =
                values.iter().copied().filter(|x| (x - m).abs() <= s * (1.0 + 1e-12) + 1e-15).collect();
            Aggregate { value: mean(&within), kept: within.len(), of }
        }
        RateRule::Mean => Aggregate { value: mean(values), kept: of, of },
        RateRule::Median => Aggregate { value: median(values), kept: of, of },
        RateRule::TrimmedMean(f) => {
            let mut v = values.to_vec();
            v.sort_by(f64::total_cmp);
            let cut = ((of as f64) * f).floor() as usize;
            let kept = &v[cut..of - cut];
            Aggregate { value: mean(kept), kept: kept.len(), of }
        }
    }
}

/// Experiment 1's outcome for one expression.
#[derive(Debug, Clone, Serialize)]
pub struct ExpressionDecision {
    /// Expression id.
    pub id: String,
    /// Muscle kind (and `jaw`) → its decided rate.
    pub rates: BTreeMap<String, Aggregate>,
}

/// Experiment 2's outcome for one transition.
#[derive(Debug, Clone, Serialize)]
pub struct TransitionDecision {
    /// Expression id.
    pub expression: String,
    /// `true`: neutral → the expression (Table 4); `false`: back to neutral.
    pub onset: bool,
    /// Subjects who judged it.
    pub subjects: usize,
    /// Patterns some subject found unnatural for it.
    pub unnatural: Vec<Pattern>,
    /// Median of the subjects' shortest natural times, seconds.
    pub shortest: f64,
    /// Logarithmic mean of the two medians, seconds.
    pub representative: f64,
    /// Median of the subjects' longest natural times, seconds.
    pub longest: f64,
}

/// Everything decided from a set of subjects.
#[derive(Debug, Clone, Serialize)]
pub struct Decision {
    /// The subjects' labels, in the order given.
    pub subjects: Vec<String>,
    /// Their protocols (distinct, in order of appearance).
    pub protocols: Vec<String>,
    /// Experiment 1, per expression in the order first met.
    pub expressions: Vec<ExpressionDecision>,
    /// Experiment 2, per transition in the order first met.
    pub transitions: Vec<TransitionDecision>,
    /// Patterns no subject found unnatural for any transition.
    pub natural: Vec<Pattern>,
    /// The adopted pattern: the first of the preference among `natural`.
    pub pattern: Option<Pattern>,
}

/// Aggregates `subjects` (each with the file it came from, for errors) by `rules`.
///
/// Every subject who did an expression must give every slider that any other
/// subject gave for it (the sliders start at neutral, so an untouched one is 0,
/// not absent): a missing one is an error naming that file and the field.
pub fn decide(subjects: &[(String, Subject)], rules: &Rules) -> Result<Decision> {
    if subjects.is_empty() {
        return Err(Error::input("command line", "no subject files given"));
    }
    let mut labels: Vec<String> = Vec::new();
    for (origin, s) in subjects {
        if labels.contains(&s.subject) {
            return Err(Error::input(origin, format!("subject `{}` is given twice", s.subject)));
        }
        labels.push(s.subject.clone());
    }
    let mut protocols: Vec<String> = Vec::new();
    for (_, s) in subjects {
        if !protocols.contains(&s.protocol) {
            protocols.push(s.protocol.clone());
        }
    }
    Ok(Decision {
        subjects: labels,
        protocols,
        expressions: decide_rates(subjects, rules)?,
        transitions: decide_times(subjects),
        natural: natural_patterns(subjects),
        pattern: natural_patterns(subjects)
            .into_iter()
            .min_by_key(|p| rules.preference.iter().position(|q| q == p).unwrap_or(usize::MAX)),
    })
}

fn decide_rates(subjects: &[(String, Subject)], rules: &Rules) -> Result<Vec<ExpressionDecision>> {
    let mut ids: Vec<&str> = Vec::new();
    for (_, s) in subjects {
        for e in &s.expressions {
            if !ids.contains(&e.id.as_str()) {
                ids.push(&e.id);
            }
        }
    }
    ids.iter()
        .map(|&id| {
            let settings: Vec<(&String, &subject::Setting)> = subjects
                .iter()
                .filter_map(|(origin, s)| s.expressions.iter().find(|e| e.id == id).map(|e| (origin, e)))
                .collect();
            let mut kinds: Vec<&String> = settings.iter().flat_map(|(_, e)| e.rates.keys()).collect();
            kinds.sort();
            kinds.dedup();
            let mut rates = BTreeMap::new();
            for kind in kinds {
                let mut values = Vec::with_capacity(settings.len());
                for (origin, e) in &settings {
                    let Some(&v) = e.rates.get(kind) else {
                        let other = settings.iter().find(|(_, o)| o.rates.contains_key(kind)).map(|(o, _)| o);
                        return Err(Error::input(
                            origin,
                            format!(
                                "expression `{id}`: rates has no `{kind}` ({} has it): every subject records every \
                                 slider of the protocol (0 for one left at neutral)",
                                other.map_or("another file".to_string(), |o| o.to_string())
                            ),
                        ));
                    };
                    values.push(v);
                }
                rates.insert(kind.clone(), aggregate(&values, rules.rates, rules.deviation));
            }
            Ok(ExpressionDecision { id: id.to_string(), rates })
        })
        .collect()
}

fn decide_times(subjects: &[(String, Subject)]) -> Vec<TransitionDecision> {
    let mut keys: Vec<(String, bool)> = Vec::new();
    for (_, s) in subjects {
        for t in &s.transitions {
            let (e, onset) = t.expression();
            if !keys.iter().any(|(k, o)| k == e && *o == onset) {
                keys.push((e.to_string(), onset));
            }
        }
    }
    keys.into_iter()
        .map(|(expression, onset)| {
            let judged: Vec<&subject::Judgement> = subjects
                .iter()
                .flat_map(|(_, s)| &s.transitions)
                .filter(|t| t.expression() == (expression.as_str(), onset))
                .collect();
            let mut unnatural: Vec<Pattern> = judged.iter().flat_map(|t| t.unnatural_patterns()).collect();
            unnatural.sort_by_key(|p| *p as u8);
            unnatural.dedup();
            let shortest = median(&judged.iter().map(|t| t.shortest_s).collect::<Vec<_>>());
            let longest = median(&judged.iter().map(|t| t.longest_s).collect::<Vec<_>>());
            TransitionDecision {
                expression,
                onset,
                subjects: judged.len(),
                unnatural,
                shortest,
                representative: log_mean(shortest, longest),
                longest,
            }
        })
        .collect()
}

/// The patterns no subject marked unnatural for any transition (all five when no
/// transition was judged).
fn natural_patterns(subjects: &[(String, Subject)]) -> Vec<Pattern> {
    Pattern::ALL
        .into_iter()
        .filter(|p| !subjects.iter().flat_map(|(_, s)| &s.transitions).any(|t| t.unnatural_patterns().contains(p)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn an_exaggerating_subject_is_left_out() {
        // Mean 0.3, sample SD sqrt(((-0.1)^2*3 + 0.3^2... computed by hand below.
        let v = [0.2, 0.2, 0.2, 0.6];
        // mean 0.3; deviations -0.1 ×3, 0.3; Σ² = 0.03 + 0.09 = 0.12; sample SD = sqrt(0.04) = 0.2.
        assert!(close(deviation(&v, Deviation::Sample), 0.2));
        let a = aggregate(&v, RateRule::WithinDeviation, Deviation::Sample);
        // 0.6 is 0.3 from the mean, beyond 0.2: the three 0.2 stay.
        assert_eq!((a.kept, a.of), (3, 4));
        assert!(close(a.value, 0.2), "{a:?}");
        // Population SD sqrt(0.03) = 0.173: the same subject goes.
        let p = aggregate(&v, RateRule::WithinDeviation, Deviation::Population);
        assert_eq!(p.kept, 3);
    }

    #[test]
    fn values_one_deviation_away_stay() {
        // Two values: each exactly one population SD from the mean.
        let a = aggregate(&[1.0, 3.0], RateRule::WithinDeviation, Deviation::Population);
        assert_eq!(a.kept, 2);
        assert!(close(a.value, 2.0));
        let same = aggregate(&[0.4; 5], RateRule::WithinDeviation, Deviation::Sample);
        assert_eq!((same.kept, same.value), (5, 0.4));
    }

    #[test]
    fn medians_and_trimmed_means() {
        assert!(close(median(&[3.0, 1.0, 2.0]), 2.0));
        assert!(close(median(&[4.0, 1.0, 3.0, 2.0]), 2.5));
        let t = aggregate(&[0.0, 1.0, 2.0, 3.0, 100.0], RateRule::TrimmedMean(0.2), Deviation::Sample);
        assert_eq!(t.kept, 3);
        assert!(close(t.value, 2.0));
    }

    #[test]
    fn the_logarithmic_mean_is_table_4s_representative() {
        // Table 4, happiness: 0.36 and 1.00 → 0.60; sadness 0.40 and 1.52 → 0.78.
        assert!(close(log_mean(0.36, 1.0), 0.6));
        assert!((log_mean(0.40, 1.52) - 0.78).abs() < 0.001);
    }
}
