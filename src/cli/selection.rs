//! The shapes and clips a command works on, shared by `bake` and `inspect`.

use std::path::PathBuf;

use clap::Args;

use crate::bake::clips::TimeChoice;
use crate::bake::keys::Interpolation;
use crate::bake::targets::TargetSet;
use crate::bake::{ClipSet, Settings};
use crate::error::Result;
use crate::input::limits::{self, MAX_INTENSITY, MAX_SECONDS};
use crate::model::timing::Pattern;

/// Target sets, clip sets and their timing.
#[derive(Args, Debug, Clone)]
pub struct Selection {
    /// Target sets, comma-separated: muscles, facs, expressions, arkit (Apple's 52),
    /// visemes (Oculus's 15 and VRM's 18 presets), prototypes (the basic emotions as
    /// FACS prototypes, `PROTO_*`), or all (every set; over the
    /// 200-target limit with the default muscle basis, so name the ones you need).
    #[arg(long, value_delimiter = ',', default_value = "muscles,facs,expressions", value_parser = parse_target_set)]
    pub sets: Vec<Vec<TargetSet>>,
    /// Clip sets (`none` for no animations; clips need the muscles set).
    #[arg(long, value_delimiter = ',', default_value = "onsets,emotions,timelines", value_parser = parse_clip_set)]
    pub clips: Vec<Option<ClipSet>>,
    /// Only these emotions (names or numbers; repeatable); default: all 34.
    #[arg(long = "emotion", value_name = "NAME")]
    pub emotions: Vec<String>,
    /// Timeline files (TOML, docs/TIMELINE.md; repeatable); default: assets/story.timeline.toml.
    #[arg(long = "timeline", value_name = "TOML")]
    pub timelines: Vec<PathBuf>,
    /// Time-variation pattern I-V (seed Fig. 7).
    #[arg(long, default_value = "III", value_parser = |s: &str| Pattern::parse(s).map_err(|e| e.message()))]
    pub pattern: Pattern,
    /// Which Table 4 appearance time.
    #[arg(long, value_enum, default_value_t = TimeChoice::Representative)]
    pub time: TimeChoice,
    /// Scales contraction rates and jaw angles of all clips, from 0 to 10 (a clip
    /// must stay within the model's range: every rate within ±10, the jaw within ±90°).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub intensity: f64,
    /// Seconds an emotion clip holds the expression, from 0 to 3600.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub hold: f64,
}

impl Selection {
    /// The checked bake settings of this selection, with `interpolation` and the
    /// validation/texture sample rate `check_rate` (for the work budget).
    pub fn settings(&self, interpolation: Interpolation, check_rate: f64) -> Result<Settings> {
        limits::number("command line", "--intensity", self.intensity, 0.0..=MAX_INTENSITY)?;
        limits::number("command line", "--hold", self.hold, 0.0..=MAX_SECONDS)?;
        let timelines = if self.timelines.is_empty() {
            vec![("assets/story.timeline.toml".to_string(), crate::bake::STORY.to_string())]
        } else {
            self.timelines
                .iter()
                .map(|p| Ok((p.display().to_string(), crate::input::read_text(p)?)))
                .collect::<Result<_>>()?
        };
        Ok(Settings {
            sets: TargetSet::ALL.into_iter().filter(|s| self.sets.iter().flatten().any(|t| t == s)).collect(),
            clips: self.clips.iter().flatten().copied().collect(),
            emotions: self.emotions.clone(),
            timelines,
            pattern: self.pattern,
            time: self.time,
            intensity: self.intensity,
            hold: self.hold,
            interpolation,
            check_rate,
            ..Settings::default()
        })
    }
}

fn parse_target_set(s: &str) -> std::result::Result<Vec<TargetSet>, String> {
    use clap::ValueEnum;
    if s == "all" {
        return Ok(TargetSet::ALL.to_vec());
    }
    TargetSet::from_str(s, true)
        .map(|t| vec![t])
        .map_err(|_| format!("`{s}`: expected muscles, facs, expressions, arkit, visemes, prototypes or all"))
}

fn parse_clip_set(s: &str) -> std::result::Result<Option<ClipSet>, String> {
    use clap::ValueEnum;
    if s == "none" {
        return Ok(None);
    }
    ClipSet::from_str(s, true).map(Some).map_err(|_| format!("`{s}`: expected onsets, emotions, timelines or none"))
}
