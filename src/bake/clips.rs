//! Stage 3c: clips, the timing of the model (seed section 3.2, Table 4, Fig. 7).
//!
//! A [`Clip`] holds, for every muscle instance and the jaw, a [`Track`] of
//! [`Transition`]s, each following a time-variation [`Pattern`]. Clips are built by
//! [`ClipBuilder`], which moves each face region from its current state to a new one
//! at that region's own pace: an emotion's regions (Table 2) each take the
//! appearance time (Table 4) of their source expression. [`Clip::pose_at`] is the
//! exact model input at any time; [`crate::bake::keys`] turns a clip into animation keys.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::input::facs::{Facs, Region};
use crate::model::pose::PoseBuilder;
use crate::model::timing::Pattern;
use crate::model::{FaceModel, Pose};

/// One change of a value: from `from` at `start` to `to` at `start + duration`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Transition {
    /// Start time, seconds.
    pub start: f64,
    /// Duration, seconds, > 0.
    pub duration: f64,
    /// Value before.
    pub from: f64,
    /// Value after.
    pub to: f64,
    /// Shape of the change.
    pub pattern: Pattern,
}

impl Transition {
    fn end(&self) -> f64 {
        self.start + self.duration
    }
}

/// A value over time: the transitions in time order, not overlapping; the value is
/// the first `from` before them, each `to` after.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Track {
    /// Transitions in time order.
    pub transitions: Vec<Transition>,
}

/// Which side a one-sided derivative is taken from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// From earlier times (a CUBICSPLINE in-tangent).
    Before,
    /// From later times (an out-tangent).
    After,
}

impl Track {
    /// The value at time `t` (binary search: long timelines stay linear in their
    /// length).
    pub fn value(&self, t: f64) -> f64 {
        let Some(first) = self.transitions.first() else { return 0.0 };
        match self.transitions.partition_point(|x| x.start < t).checked_sub(1) {
            None => first.from,
            Some(i) => {
                let x = &self.transitions[i];
                if t >= x.end() {
                    x.to
                } else {
                    x.from + (x.to - x.from) * x.pattern.value((t - x.start) / x.duration)
                }
            }
        }
    }

    /// The one-sided derivative at `t`, per second.
    pub fn slope(&self, t: f64, side: Side) -> f64 {
        let started = match side {
            Side::Before => self.transitions.partition_point(|x| x.start < t),
            Side::After => self.transitions.partition_point(|x| x.start <= t),
        };
        let active = started.checked_sub(1).map(|i| &self.transitions[i]).filter(|x| match side {
            Side::Before => t <= x.end(),
            Side::After => t < x.end(),
        });
        active.map_or(0.0, |x| (x.to - x.from) * x.pattern.slope((t - x.start) / x.duration) / x.duration)
    }

    /// The value last reached.
    pub fn last(&self) -> f64 {
        self.transitions.last().map_or(0.0, |x| x.to)
    }
}

/// What a clip was made from, stored in glTF `extras`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClipInfo {
    /// `onset`, `offset`, `emotion` or `timeline`.
    pub kind: String,
    /// The expression, emotion or timeline name.
    pub subject: String,
    /// Intensity factor on rates and jaw angle.
    pub intensity: f64,
    /// Table 4 time used: `shortest`, `representative`, `longest` (or `timeline`).
    pub time: String,
}

/// A clip: one track per muscle instance and one for the jaw.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Clip {
    /// Clip name, unique in the asset.
    pub name: String,
    /// Length, seconds.
    pub duration: f64,
    /// Muscle instance → contraction track (muscles that never move are omitted).
    pub muscles: BTreeMap<String, Track>,
    /// Jaw angle track, degrees.
    pub jaw: Track,
    /// Provenance.
    pub info: ClipInfo,
}

impl Clip {
    /// The exact model input at time `t`.
    pub fn pose_at(&self, model: &FaceModel, t: f64) -> Pose {
        let mut pose = Pose::neutral(model);
        for (i, m) in model.muscles.iter().enumerate() {
            if let Some(track) = self.muscles.get(&m.name) {
                pose.contraction[i] = track.value(t);
            }
        }
        pose.jaw_deg = self.jaw.value(t);
        pose
    }

    /// Every track, jaw last.
    pub fn tracks(&self) -> impl Iterator<Item = &Track> {
        self.muscles.values().chain(std::iter::once(&self.jaw))
    }
}

/// Which Table 4 time a transition takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Default)]
pub enum TimeChoice {
    /// The shortest natural-looking time.
    Shortest,
    /// The representative (geometric mean) time.
    #[default]
    Representative,
    /// The longest natural-looking time.
    Longest,
}

impl TimeChoice {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            TimeChoice::Shortest => "shortest",
            TimeChoice::Representative => "representative",
            TimeChoice::Longest => "longest",
        }
    }
}

/// A region state: the expression it shows (`None` = neutral) and its intensity.
#[derive(Debug, Clone, PartialEq)]
struct RegionState {
    expression: Option<String>,
    intensity: f64,
}

/// Builds clips region by region.
pub struct ClipBuilder<'a> {
    model: &'a FaceModel,
    facs: &'a Facs,
    time: TimeChoice,
    pattern: Pattern,
    regions: [RegionState; 3],
    tracks: Vec<Track>,
    jaw: Track,
    current: Pose,
    end: f64,
}

impl<'a> ClipBuilder<'a> {
    /// Starts at neutral at time 0.
    pub fn new(model: &'a FaceModel, facs: &'a Facs, time: TimeChoice, pattern: Pattern) -> ClipBuilder<'a> {
        let neutral = RegionState { expression: None, intensity: 0.0 };
        ClipBuilder {
            model,
            facs,
            time,
            pattern,
            regions: [neutral.clone(), neutral.clone(), neutral],
            tracks: vec![Track::default(); model.muscles.len()],
            jaw: Track::default(),
            current: Pose::neutral(model),
            end: 0.0,
        }
    }

    /// Starts the clip at the given region expressions instead of neutral.
    pub fn start_from(&mut self, targets: [Option<&str>; 3], intensity: f64) -> Result<()> {
        for region in Region::ALL {
            if let Some(e) = targets[region as usize] {
                let pose = PoseBuilder::new(self.model, self.facs).region_expression(e, region, intensity)?.build();
                for (i, m) in self.model.muscles.iter().enumerate() {
                    if m.region == region {
                        self.current.contraction[i] = pose.contraction[i];
                    }
                }
                if region == Region::Lower {
                    self.current.jaw_deg = pose.jaw_deg;
                }
                self.regions[region as usize] = RegionState { expression: Some(e.to_string()), intensity };
            }
        }
        Ok(())
    }

    /// The Table 4 time of `expression` (as chosen), or with `back` its time back to
    /// neutral (the tables' `disappearance_s`; without one, the appearance time).
    pub fn appearance(&self, expression: &str, back: bool) -> Result<f64> {
        let e = self.facs.expression(expression)?;
        let a = if back { e.disappearance_s.unwrap_or(e.appearance_s) } else { e.appearance_s };
        Ok(match self.time {
            TimeChoice::Shortest => a.shortest,
            TimeChoice::Representative => a.representative,
            TimeChoice::Longest => a.longest,
        })
    }

    /// From `start`, moves each region to the given expression (`None` = neutral) at
    /// `intensity`. A region takes `duration` when given, else the Table 4 time of
    /// the expression it goes to, or, going to neutral, the way-back time of the one
    /// it leaves (reconstruction without one: offset time = onset time). Returns when the last region
    /// arrives.
    pub fn go_to(
        &mut self,
        start: f64,
        targets: [Option<&str>; 3],
        intensity: f64,
        duration: Option<f64>,
    ) -> Result<f64> {
        let mut arrive = start;
        for region in Region::ALL {
            let r = region as usize;
            let next = RegionState { expression: targets[r].map(str::to_string), intensity };
            if next.expression.is_none() && self.regions[r].expression.is_none() {
                continue;
            }
            let pace = match (&next.expression, &self.regions[r].expression) {
                (Some(e), _) => self.appearance(e, false)?,
                (None, Some(e)) => self.appearance(e, true)?,
                (None, None) => unreachable!("skipped above"),
            };
            let d = duration.unwrap_or(pace);
            let pose = match &next.expression {
                Some(e) => PoseBuilder::new(self.model, self.facs).region_expression(e, region, intensity)?.build(),
                None => Pose::neutral(self.model),
            };
            for (i, m) in self.model.muscles.iter().enumerate() {
                if m.region == region {
                    push(
                        &mut self.tracks[i],
                        &mut self.current.contraction[i],
                        start,
                        d,
                        pose.contraction[i],
                        self.pattern,
                    );
                }
            }
            if region == Region::Lower {
                push(&mut self.jaw, &mut self.current.jaw_deg, start, d, pose.jaw_deg, self.pattern);
            }
            self.regions[r] = next;
            arrive = arrive.max(start + d);
        }
        self.end = self.end.max(arrive);
        Ok(arrive)
    }

    /// Moves every region to expression `id` (or neutral).
    pub fn all_regions(id: Option<&str>) -> [Option<&str>; 3] {
        [id, id, id]
    }

    /// Finishes the clip; `duration` at least the last arrival.
    pub fn build(self, name: String, duration: Option<f64>, info: ClipInfo) -> Clip {
        let muscles = self
            .model
            .muscles
            .iter()
            .zip(self.tracks)
            .filter(|(_, t)| !t.transitions.is_empty())
            .map(|(m, t)| (m.name.clone(), t))
            .collect();
        Clip { name, duration: duration.unwrap_or(self.end).max(self.end), muscles, jaw: self.jaw, info }
    }
}

fn push(track: &mut Track, current: &mut f64, start: f64, duration: f64, to: f64, pattern: Pattern) {
    if *current != to {
        track.transitions.push(Transition { start, duration, from: *current, to, pattern });
        *current = to;
    }
}

/// Onset (neutral → expression) or offset (expression → neutral) of a basic
/// expression.
pub fn expression_clip(
    model: &FaceModel,
    facs: &Facs,
    id: &str,
    onset: bool,
    time: TimeChoice,
    pattern: Pattern,
    intensity: f64,
) -> Result<Clip> {
    let mut b = ClipBuilder::new(model, facs, time, pattern);
    let kind = if onset { "onset" } else { "offset" };
    if onset {
        b.go_to(0.0, ClipBuilder::all_regions(Some(id)), intensity, None)?;
    } else {
        b.start_from(ClipBuilder::all_regions(Some(id)), intensity)?;
        b.go_to(0.0, ClipBuilder::all_regions(None), intensity, None)?;
    }
    let info = ClipInfo { kind: kind.into(), subject: id.into(), intensity, time: time.name().into() };
    Ok(b.build(format!("{kind}_{id}"), None, info))
}

/// An emotion (Table 2): onset at each region's pace, `hold` seconds after the last
/// region arrives, then offset at each region's pace.
pub fn emotion_clip(
    model: &FaceModel,
    facs: &Facs,
    id: &str,
    hold: f64,
    time: TimeChoice,
    pattern: Pattern,
    intensity: f64,
) -> Result<Clip> {
    let em = facs.emotion(id)?;
    let mut b = ClipBuilder::new(model, facs, time, pattern);
    let regions = Region::ALL.map(|r| em.region_expression(r));
    let arrive = b.go_to(0.0, regions, intensity, None)?;
    b.go_to(arrive + hold, ClipBuilder::all_regions(None), intensity, None)?;
    let info = ClipInfo { kind: "emotion".into(), subject: em.id.clone(), intensity, time: time.name().into() };
    Ok(b.build(format!("emotion_{:02}_{}", em.number, em.id), None, info))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track() -> Track {
        Track {
            transitions: vec![
                Transition { start: 1.0, duration: 2.0, from: 0.0, to: 0.5, pattern: Pattern::III },
                Transition { start: 4.0, duration: 1.0, from: 0.5, to: 0.0, pattern: Pattern::I },
            ],
        }
    }

    #[test]
    fn track_values_and_one_sided_slopes() {
        let t = track();
        assert_eq!(t.value(0.0), 0.0);
        assert_eq!(t.value(2.0), 0.25);
        assert_eq!(t.value(3.5), 0.5);
        assert_eq!(t.value(4.5), 0.25);
        assert_eq!(t.value(6.0), 0.0);
        assert_eq!(t.slope(4.0, Side::Before), 0.0);
        assert_eq!(t.slope(4.0, Side::After), -0.5);
        assert_eq!(t.slope(2.0, Side::After), 0.5 * 1.5 / 2.0);
    }
}
