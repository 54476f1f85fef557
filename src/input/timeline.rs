//! Timelines: a documented TOML file of emotion or expression changes becomes one
//! clip (docs/TIMELINE.md; example `assets/story.timeline.toml`).
//!
//! Each event, at its time, moves every face region from where it is directly to the
//! new state, each region at its own pace (Table 4 via the region's expression)
//! unless the event gives a `transition` time; `via_neutral = true` returns to
//! neutral first.

use serde::Deserialize;

use crate::bake::clips::{Clip, ClipBuilder, ClipInfo, TimeChoice};
use crate::error::{Error, Result};
use crate::input::facs::{Facs, Region};
use crate::input::limits::{self, MAX_EVENTS, MAX_INTENSITY, MAX_SECONDS};
use crate::model::timing::Pattern;
use crate::model::FaceModel;

/// One change.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Event {
    /// Start time, seconds, ≥ 0, later than the previous event's arrival.
    pub at: f64,
    /// An emotion of Table 2 (name or number).
    pub emotion: Option<String>,
    /// A basic expression of Table 3.
    pub expression: Option<String>,
    /// Back to neutral.
    #[serde(default)]
    pub neutral: bool,
    /// Intensity factor on rates and jaw angle, ≥ 0. Default value: 1.
    #[serde(default = "one")]
    pub intensity: f64,
    /// Transition time for every region, seconds, > 0. Default value: Table 4.
    pub transition: Option<f64>,
    /// Return to neutral before the change. Default value: false (direct).
    #[serde(default)]
    pub via_neutral: bool,
}

fn one() -> f64 {
    1.0
}

/// A timeline file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Timeline {
    /// Always `facebake-timeline-1`.
    pub format: String,
    /// Clip name (the clip is called `timeline_<name>`).
    pub name: String,
    /// Time-variation pattern I–V. Default value: III.
    #[serde(default)]
    pub pattern: Option<String>,
    /// Table 4 time: shortest, representative, longest. Default value: representative.
    #[serde(default)]
    pub time: Option<String>,
    /// Clip length, seconds. Default value: the last arrival.
    pub end: Option<f64>,
    /// The changes, in time order.
    #[serde(rename = "event")]
    pub events: Vec<Event>,
}

impl Timeline {
    /// Parses a timeline; `origin` names the file in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Timeline> {
        let t: Timeline = crate::input::parse_toml(text, origin, "facebake-timeline-1", |t: &Timeline| &t.format)?;
        if t.name.is_empty() || !t.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
            return Err(Error::input(
                origin,
                format!("name `{}`: use letters, digits, `_` and `-` only (it names the clip and files)", t.name),
            ));
        }
        limits::count(origin, "events", t.events.len(), MAX_EVENTS)?;
        if let Some(end) = t.end {
            limits::number(origin, "end", end, 0.0..=MAX_SECONDS)?;
        }
        for (i, e) in t.events.iter().enumerate() {
            limits::number(origin, &format!("event[{i}].at"), e.at, 0.0..=MAX_SECONDS)?;
            limits::number(origin, &format!("event[{i}].intensity"), e.intensity, 0.0..=MAX_INTENSITY)?;
            if let Some(d) = e.transition {
                limits::positive(origin, &format!("event[{i}].transition"), d, MAX_SECONDS)?;
            }
        }
        Ok(t)
    }

    /// The clip, checking times: no negative or overlapping events.
    pub fn clip(&self, model: &FaceModel, facs: &Facs, origin: &str) -> Result<Clip> {
        let bad = |i: usize, m: String| Error::input(origin, format!("event[{i}]: {m}"));
        let pattern = self
            .pattern
            .as_deref()
            .map(Pattern::parse)
            .transpose()
            .map_err(|e| Error::input(origin, e.message()))?
            .unwrap_or_default();
        let time = match self.time.as_deref().unwrap_or("representative") {
            "shortest" => TimeChoice::Shortest,
            "representative" => TimeChoice::Representative,
            "longest" => TimeChoice::Longest,
            other => {
                return Err(Error::input(
                    origin,
                    format!("time `{other}`: expected shortest, representative or longest"),
                ))
            }
        };
        let mut b = ClipBuilder::new(model, facs, time, pattern);
        let mut free_at = 0.0;
        for (i, e) in self.events.iter().enumerate() {
            if e.at < free_at {
                return Err(bad(
                    i,
                    format!("starts at {} s, overlapping the previous change, which ends at {free_at:.3} s", e.at),
                ));
            }
            let targets = self.targets(facs, e).map_err(|m| bad(i, m))?;
            let mut start = e.at;
            if e.via_neutral {
                start = b.go_to(start, [None; 3], e.intensity, e.transition).map_err(|m| bad(i, m.message()))?;
            }
            let refs = [0, 1, 2].map(|r| targets[r].as_deref());
            free_at = b.go_to(start, refs, e.intensity, e.transition).map_err(|m| bad(i, m.message()))?;
        }
        if free_at > MAX_SECONDS {
            return Err(Error::input(
                origin,
                format!("the last change ends at {free_at:.3} s, after the {MAX_SECONDS} s limit of a clip"),
            ));
        }
        if let Some(end) = self.end {
            if end < free_at {
                return Err(Error::input(
                    origin,
                    format!("end = {end} s comes before the last change ends ({free_at:.3} s)"),
                ));
            }
        }
        let info =
            ClipInfo { kind: "timeline".into(), subject: self.name.clone(), intensity: 1.0, time: time.name().into() };
        Ok(b.build(format!("timeline_{}", self.name), self.end, info))
    }

    fn targets(&self, facs: &Facs, e: &Event) -> std::result::Result<[Option<String>; 3], String> {
        match (&e.emotion, &e.expression, e.neutral) {
            (Some(id), None, false) => {
                let em = facs.emotion(id).map_err(|x| x.message())?;
                Ok(Region::ALL.map(|r| em.region_expression(r).map(str::to_string)))
            }
            (None, Some(id), false) => {
                facs.expression(id).map_err(|x| x.message())?;
                Ok([Some(id.clone()), Some(id.clone()), Some(id.clone())])
            }
            (None, None, true) => Ok([None, None, None]),
            _ => Err("give exactly one of emotion, expression or neutral = true".into()),
        }
    }
}
