//! A FACS file (the format of `assets/facs.toml`) with Tables 3 and 4 replaced by
//! what `facebake decide` decided: the base file is edited in place (`toml_edit`),
//! so its comments, muscles, AUs and emotions stay as they were, and a
//! `[provenance]` table records how the new values came about.

use toml_edit::{value, Array, DocumentMut, InlineTable, Item, Table};

use crate::decide::{Decision, RateRule, Rules};
use crate::error::{Error, Result};

/// Rates and times are written rounded to this many decimals (Table 3 prints 2).
const DECIMALS: i32 = 4;

fn rounded(x: f64) -> f64 {
    let s = 10f64.powi(DECIMALS);
    (x * s).round() / s
}

/// The base tables `base` (TOML text, named `origin` in errors) with `decision`'s
/// expressions and times; `date` goes into the provenance.
pub fn decided_facs(base: &str, origin: &str, decision: &Decision, rules: &Rules, date: &str) -> Result<String> {
    let mut doc: DocumentMut = base.parse().map_err(|e| Error::input(origin, format!("{e}")))?;
    let expressions = doc
        .get_mut("expression")
        .and_then(Item::as_array_of_tables_mut)
        .ok_or_else(|| Error::input(origin, "no [[expression]] tables"))?;
    for table in expressions.iter_mut() {
        let id = table.get("id").and_then(Item::as_str).unwrap_or_default().to_string();
        if let Some(e) = decision.expressions.iter().find(|e| e.id == id) {
            table.insert("rates", rates_table(e.rates.iter().map(|(k, a)| (k, a.value))));
        }
        for t in decision.transitions.iter().filter(|t| t.expression == id) {
            let mut times = InlineTable::new();
            times.insert("shortest", rounded(t.shortest).into());
            times.insert("representative", rounded(t.representative).into());
            times.insert("longest", rounded(t.longest).into());
            table.insert(if t.onset { "appearance_s" } else { "disappearance_s" }, value(times));
        }
    }
    doc.insert("provenance", Item::Table(provenance(decision, rules, date)));
    Ok(doc.to_string())
}

/// The base tables `base` with expression `id`'s rates (Table 3's row) replaced by
/// `rates` (muscle kind, and `jaw`, → rate).
pub fn with_expression_rates(
    base: &str,
    origin: &str,
    id: &str,
    rates: &std::collections::BTreeMap<String, f64>,
) -> Result<String> {
    let mut doc: DocumentMut = base.parse().map_err(|e| Error::input(origin, format!("{e}")))?;
    let table = doc
        .get_mut("expression")
        .and_then(Item::as_array_of_tables_mut)
        .and_then(|a| a.iter_mut().find(|t| t.get("id").and_then(Item::as_str) == Some(id)))
        .ok_or_else(|| Error::input(origin, format!("no expression `{id}`")))?;
    table.insert("rates", rates_table(rates.iter().map(|(k, &v)| (k, v))));
    Ok(doc.to_string())
}

/// An inline table of rates, rounded, without the zero ones (Table 3's blanks).
fn rates_table<'a>(rates: impl Iterator<Item = (&'a String, f64)>) -> Item {
    let mut t = InlineTable::new();
    for (kind, v) in rates {
        let v = rounded(v);
        if v != 0.0 {
            t.insert(kind, v.into());
        }
    }
    value(t)
}

fn provenance(decision: &Decision, rules: &Rules, date: &str) -> Table {
    let strings = |items: &mut dyn Iterator<Item = String>| items.collect::<Array>();
    let mut p = Table::new();
    p.decor_mut().set_prefix("\n# How Tables 3 and 4 above were decided (facebake decide).\n");
    p.insert("method", value("the paper's two subjective experiments (section 3), aggregated by facebake decide"));
    p.insert("date", value(date));
    p.insert("subjects", value(strings(&mut decision.subjects.iter().cloned())));
    p.insert("protocols", value(strings(&mut decision.protocols.iter().cloned())));
    let sd = match rules.deviation {
        crate::decide::Deviation::Sample => "sample",
        crate::decide::Deviation::Population => "population",
    };
    let rates = match rules.rates {
        RateRule::WithinDeviation => {
            format!("mean of the values within one standard deviation ({sd}) of the mean")
        }
        RateRule::Mean => "mean".into(),
        RateRule::Median => "median".into(),
        RateRule::TrimmedMean(f) => format!("mean after dropping {f} of the values at each end"),
    };
    p.insert("rates_rule", value(rates));
    p.insert(
        "times_rule",
        value("medians of the shortest and longest natural times; representative = their logarithmic mean"),
    );
    p.insert("natural_patterns", value(strings(&mut decision.natural.iter().map(|p| p.name().to_string()))));
    p.insert("pattern", value(decision.pattern.map_or("none", |p| p.name())));
    p
}
