//! `facebake decide`: the paper's two subjective experiments' results (one file per
//! subject) aggregated by its rules into Tables 3 and 4, written as a FACS file that
//! `--facs` takes.

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use crate::decide::subject::{Subject, MAX_SUBJECTS};
use crate::decide::{self, Decision, Deviation, RateRule, Rules};
use crate::error::{Error, Result};
use crate::input::facs::{Facs, BUILTIN_TOML};
use crate::input::limits;
use crate::model::timing::Pattern;

#[derive(Args, Debug)]
#[command(
    after_help = "Examples:\n  facebake decide results/*.json                       out/decided.facs.toml\n  facebake decide s*.json --rates median -o my.facs.toml\n  facebake bake --facs out/decided.facs.toml            bake with the decided tables\n\nThe subject file format and the rules: docs/DECIDE.md."
)]
pub struct DecideArgs {
    /// Subject files (`facebake-subject-1`, JSON as the experiment page saves them, or TOML).
    #[arg(required = true, value_name = "RESULTS")]
    pub results: Vec<PathBuf>,
    /// The tables the results replace Table 3's and 4's rows in; default: the built-in tables.
    #[arg(long, value_name = "TOML")]
    pub facs: Option<PathBuf>,
    /// The decided FACS file.
    #[arg(short, long, value_name = "TOML", default_value = "out/decided.facs.toml")]
    pub output: PathBuf,
    /// Experiment 1's aggregation: the paper's mean within one standard deviation, or an alternative.
    #[arg(long, value_enum, default_value_t = RatesArg::WithinSd)]
    pub rates: RatesArg,
    /// The standard deviation of `--rates within-sd` (the paper does not say which).
    #[arg(long, value_enum, default_value_t = SdArg::Sample)]
    pub sd: SdArg,
    /// The fraction dropped at each end by `--rates trimmed`, from 0 to 0.45.
    #[arg(long, default_value_t = 0.2, allow_negative_numbers = true)]
    pub trim: f64,
    /// Patterns in order of preference, among those no subject found unnatural.
    #[arg(long, value_delimiter = ',', default_value = "III,IV,II,I,V", value_parser = |s: &str| Pattern::parse(s).map_err(|e| e.message()))]
    pub prefer: Vec<Pattern>,
    /// Also write the decision (every aggregate, with how many subjects it kept) as JSON.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
}

/// `--rates`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RatesArg {
    /// Mean of the values within one standard deviation of the mean (the paper's).
    WithinSd,
    /// Plain mean.
    Mean,
    /// Median.
    Median,
    /// Mean after dropping `--trim` of the values at each end.
    Trimmed,
}

/// `--sd`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SdArg {
    /// Divide by n − 1.
    Sample,
    /// Divide by n.
    Population,
}

/// Reads the subjects, decides and writes the FACS file.
pub fn run(a: &DecideArgs) -> Result<()> {
    let (base, origin) = match &a.facs {
        Some(p) => (crate::input::read_text(p)?, p.display().to_string()),
        None => (BUILTIN_TOML.to_string(), "assets/facs.toml".to_string()),
    };
    let facs = Facs::from_toml(&base, &origin)?;
    limits::count("command line", "subject files", a.results.len(), MAX_SUBJECTS)?;
    let trim = limits::number("command line", "--trim", a.trim, 0.0..=0.45)?;
    let rules = Rules {
        rates: match a.rates {
            RatesArg::WithinSd => RateRule::WithinDeviation,
            RatesArg::Mean => RateRule::Mean,
            RatesArg::Median => RateRule::Median,
            RatesArg::Trimmed => RateRule::TrimmedMean(trim),
        },
        deviation: match a.sd {
            SdArg::Sample => Deviation::Sample,
            SdArg::Population => Deviation::Population,
        },
        preference: a.prefer.clone(),
    };
    let subjects = a
        .results
        .iter()
        .map(|p| Ok((p.display().to_string(), Subject::read(p, &facs)?)))
        .collect::<Result<Vec<_>>>()?;
    let decision = decide::decide(&subjects, &rules)?;
    let text = crate::write::facs::decided_facs(&base, &origin, &decision, &rules, &today())?;
    // The file must read back as tables every command takes.
    let out = a.output.display().to_string();
    Facs::from_toml(&text, &out).map_err(|e| Error::input(&out, format!("decided tables refused: {}", e.message())))?;
    crate::write::atomic::write_bytes(&a.output, text.as_bytes())?;
    if let Some(j) = &a.json {
        let json = serde_json::to_string_pretty(&decision).expect("a decision serialises");
        crate::write::atomic::write_bytes(j, json.as_bytes())?;
    }
    print_tables(&decision, &facs);
    crate::say!("wrote {} ({} subjects): bake with --facs {}", a.output.display(), subjects.len(), a.output.display());
    if let Some(p) = decision.pattern.filter(|p| *p != Pattern::III) {
        crate::say!("the adopted pattern is {}: bake with --pattern {}", p.name(), p.name());
    }
    Ok(())
}

/// Today's date, UTC, as YYYY-MM-DD (from the system clock).
fn today() -> String {
    let days =
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs() / 86_400) as i64;
    // Howard Hinnant's days-from-civil inverse.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}")
}

/// The decided tables beside the base's.
fn print_tables(d: &Decision, base: &Facs) {
    crate::say!("Table 3 (experiment 1): decided (subjects kept / of) | base tables");
    for e in &d.expressions {
        let old = base.expression(&e.id).map(|x| x.rates.clone()).unwrap_or_default();
        crate::say!("  {}", e.id);
        let mut kinds: Vec<&String> = e.rates.keys().chain(old.keys()).collect();
        kinds.sort();
        kinds.dedup();
        for kind in kinds {
            let was = old.get(kind).copied().unwrap_or(0.0);
            match e.rates.get(kind) {
                Some(a) => crate::say!("    {kind:<40} {:>8.3} ({}/{}) | {was:.3}", a.value, a.kept, a.of),
                None => crate::say!("    {kind:<40} {:>8} | {was:.3}", "-"),
            }
        }
    }
    if d.transitions.is_empty() {
        return;
    }
    crate::say!("Table 4 (experiment 2): shortest / representative / longest, s | base tables; unnatural patterns");
    for t in &d.transitions {
        let way = if t.onset { format!("neutral -> {}", t.expression) } else { format!("{} -> neutral", t.expression) };
        let was = base.expression(&t.expression).ok().and_then(|e| {
            if t.onset {
                Some(e.appearance_s)
            } else {
                e.disappearance_s
            }
        });
        let was =
            was.map_or("-".to_string(), |a| format!("{:.2} / {:.2} / {:.2}", a.shortest, a.representative, a.longest));
        let unnatural: Vec<&str> = t.unnatural.iter().map(|p| p.name()).collect();
        crate::say!(
            "  {way:<28} {:.2} / {:.2} / {:.2} ({} subjects) | {was}; unnatural: {}",
            t.shortest,
            t.representative,
            t.longest,
            t.subjects,
            if unnatural.is_empty() { "none".to_string() } else { unnatural.join(", ") }
        );
    }
    let natural: Vec<&str> = d.natural.iter().map(|p| p.name()).collect();
    crate::say!(
        "patterns natural to every subject: {}; adopted: {}",
        if natural.is_empty() { "none".to_string() } else { natural.join(", ") },
        d.pattern.map_or("none (keep --pattern)", |p| p.name())
    );
}
