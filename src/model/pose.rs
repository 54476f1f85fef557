//! Stage 3a: from the paper's vocabulary to a [`Pose`] of the model.
//!
//! Seed section 2.3.1–2.3.2: an emotion gives a basic expression per face region
//! (Table 2); each region expression contributes the Table 3 rates of the muscles of
//! that region; Action Units contribute their Table 1 muscles at the documented
//! weight-1.0 rates. Contributions add up, like the displacements they cause.

use crate::error::{Error, Result};
use crate::input::facs::{Facs, Region};
use crate::model::{FaceModel, Pose};

/// Which instances of a paired muscle kind an action applies to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sides {
    /// Both sides (and unpaired muscles).
    Both,
    /// Only the character's left (`_L`).
    Left,
    /// Only the character's right (`_R`).
    Right,
}

impl Sides {
    fn admits(self, instance: &str) -> bool {
        match self {
            Sides::Both => true,
            Sides::Left => !instance.ends_with("_R"),
            Sides::Right => !instance.ends_with("_L"),
        }
    }
}

/// The kinds that are motions of the jaw and the eyes ([`crate::model::Motion`]),
/// not muscles (the FACS tables' vocabulary).
pub use crate::input::facs::MOTION_KINDS;

/// Accumulates contributions into a [`Pose`].
pub struct PoseBuilder<'a> {
    model: &'a FaceModel,
    facs: &'a Facs,
    pose: Pose,
}

impl<'a> PoseBuilder<'a> {
    /// Starts from the neutral pose.
    pub fn new(model: &'a FaceModel, facs: &'a Facs) -> PoseBuilder<'a> {
        PoseBuilder { model, facs, pose: Pose::neutral(model) }
    }

    /// Adds `rate` to every instance of muscle kind `kind` on `sides` (`jaw`: degrees).
    pub fn kind(mut self, kind: &str, rate: f64, sides: Sides) -> PoseBuilder<'a> {
        let m = &mut self.pose.motion;
        match kind {
            "jaw" => self.pose.jaw_deg += rate,
            "jaw_sideways" => m.jaw_sideways_deg += rate,
            "jaw_thrust" => m.jaw_thrust += rate,
            "lips_sealed" => m.lips_sealed_deg += rate,
            "eye_yaw" | "eye_pitch" => {
                let angles = if kind == "eye_yaw" { &mut m.eye_yaw_deg } else { &mut m.eye_pitch_deg };
                for (angle, suffix) in angles.iter_mut().zip(["_L", "_R"]) {
                    if sides.admits(suffix) {
                        *angle += rate;
                    }
                }
            }
            _ => {}
        }
        for (m, k) in self.model.muscles.iter().zip(&mut self.pose.contraction) {
            if m.kind == kind && sides.admits(&m.name) {
                *k += rate;
            }
        }
        self
    }

    /// Adds a basic expression (Table 3) at `intensity` (1 = the table's rates).
    pub fn expression(self, id: &str, intensity: f64) -> Result<PoseBuilder<'a>> {
        let e = self.facs.expression(id)?;
        Ok(e.rates.iter().fold(self, |b, (kind, rate)| b.kind(kind, rate * intensity, Sides::Both)))
    }

    /// Adds basic expression `id`'s rates for the muscles of `region` only.
    pub fn region_expression(self, id: &str, region: Region, intensity: f64) -> Result<PoseBuilder<'a>> {
        let facs = self.facs;
        let e = facs.expression(id)?;
        Ok(facs.region_rates(e, region).fold(self, |b, (kind, rate)| b.kind(kind, rate * intensity, Sides::Both)))
    }

    /// Adds an emotion (Table 2): each region's expression on that region.
    pub fn emotion(self, id: &str, intensity: f64) -> Result<PoseBuilder<'a>> {
        let em = self.facs.emotion(id)?;
        Region::ALL.iter().try_fold(self, |b, &region| match em.region_expression(region) {
            Some(expr) => b.region_expression(expr, region, intensity),
            None => Ok(b),
        })
    }

    /// Adds Action Unit `au` (Table 1, with the rig's additions) at `weight` on
    /// `sides`. A mid-plane muscle a rig adds to a paired AU is shared by its two
    /// sides: one side contracts it at half the rate, so that left + right is the
    /// AU on both sides.
    pub fn action_unit(self, au: u32, sides: Sides, weight: f64) -> Result<PoseBuilder<'a>> {
        let facs = self.facs;
        let action_unit = facs.action_unit(au)?;
        let rates = self.model.action_unit_rates(action_unit);
        Ok(rates.iter().fold(self, |b, (kind, rate)| {
            let half = sides != Sides::Both && facs.shared_by_sides(action_unit, kind);
            b.kind(kind, if half { rate * weight / 2.0 } else { rate * weight }, sides)
        }))
    }

    /// Adds contraction `k` to a muscle instance (`zygomaticus_major_L`) or to every
    /// instance of a kind (`zygomaticus_major`); for the jaw (`jaw`,
    /// `jaw_sideways`, `jaw_thrust`, `lips_sealed`) and the eyes (`eye_yaw`, `eye_pitch`, or one
    /// eye: `eye_yaw_L`), degrees (the thrust: a fraction of L).
    pub fn muscle(self, name: &str, k: f64) -> Result<PoseBuilder<'a>> {
        if let Some(i) = self.model.muscle_index(name) {
            let mut b = self;
            b.pose.contraction[i] += k;
            return Ok(b);
        }
        if self.model.muscles.iter().any(|m| m.kind == name) {
            return Ok(self.kind(name, k, Sides::Both));
        }
        let (stem, sides) = match (name.strip_suffix("_L"), name.strip_suffix("_R")) {
            (Some(stem), _) => (stem, Sides::Left),
            (_, Some(stem)) => (stem, Sides::Right),
            _ => (name, Sides::Both),
        };
        let has_eyes = self.model.eyes.iter().all(Option::is_some);
        let moves = match stem {
            "jaw" | "jaw_sideways" | "jaw_thrust" | "lips_sealed" => sides == Sides::Both && self.model.jaw.is_some(),
            "eye_yaw" | "eye_pitch" => has_eyes,
            _ => false,
        };
        if moves {
            return Ok(self.kind(stem, k, sides));
        }
        let known: Vec<_> = self.model.muscles.iter().map(|m| m.name.as_str()).collect();
        Err(Error::input(
            "command line",
            format!(
                "unknown muscle `{name}` (or the rig has no jaw or eyes for it); the rig has: {}",
                known.join(", ")
            ),
        ))
    }

    /// Adds one term of a recipe: an Action Unit (`AU12`, `AU12L`, `AU45_R`) or a
    /// basic expression (`happiness`) at `value`, or a muscle, jaw or eye motion as
    /// in [`PoseBuilder::muscle`].
    pub fn term(self, name: &str, value: f64) -> Result<PoseBuilder<'a>> {
        if name.starts_with("AU") {
            let (au, sides, _) = parse_action_unit(name)?;
            return self.action_unit(au, sides, value);
        }
        if self.facs.expressions.iter().any(|e| e.id == name) {
            return self.expression(name, value);
        }
        self.muscle(name, value)
    }

    /// Adds `degrees` of jaw rotation.
    pub fn jaw(mut self, degrees: f64) -> PoseBuilder<'a> {
        self.pose.jaw_deg += degrees;
        self
    }

    /// The accumulated pose.
    pub fn build(self) -> Pose {
        self.pose
    }
}

/// Parses `NAME=VALUE` (value defaults to 1 when `=VALUE` is absent).
pub fn parse_assignment(spec: &str) -> Result<(&str, f64)> {
    let (name, value) = spec.split_once('=').unwrap_or((spec, "1"));
    let v: f64 = value
        .trim()
        .parse()
        .map_err(|_| Error::input("command line", format!("`{spec}`: `{value}` is not a number")))?;
    if !v.is_finite() {
        return Err(Error::input("command line", format!("`{spec}`: value must be finite")));
    }
    Ok((name.trim(), v))
}

/// Parses an AU spec `12`, `12L`, `12R`, `AU12_L`, with an optional `=weight`.
pub fn parse_action_unit(spec: &str) -> Result<(u32, Sides, f64)> {
    let (name, weight) = parse_assignment(spec)?;
    let bare = name.trim_start_matches("AU").trim_start_matches("au");
    let (digits, sides) = match bare.trim_end_matches(['L', 'R', '_']) {
        d if bare.ends_with('L') => (d, Sides::Left),
        d if bare.ends_with('R') => (d, Sides::Right),
        d => (d, Sides::Both),
    };
    let au = digits
        .parse()
        .map_err(|_| Error::input("command line", format!("`{spec}`: expected an AU like 12, 12L or AU12_R")))?;
    Ok((au, sides, weight))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_specs() {
        assert_eq!(parse_assignment("zygomaticus_major_L=0.3").unwrap(), ("zygomaticus_major_L", 0.3));
        assert_eq!(parse_assignment("jaw").unwrap(), ("jaw", 1.0));
        assert!(parse_assignment("x=abc").is_err());
        assert!(parse_assignment("x=NaN").is_err());
        assert_eq!(parse_action_unit("12").unwrap(), (12, Sides::Both, 1.0));
        assert_eq!(parse_action_unit("AU12_L=0.5").unwrap(), (12, Sides::Left, 0.5));
        assert_eq!(parse_action_unit("4R").unwrap(), (4, Sides::Right, 1.0));
        assert!(parse_action_unit("brow").is_err());
    }
}
