//! Time-variation patterns I–V of a contraction (seed Fig. 7, not in the text).
//!
//! Each pattern maps normalised time u ∈ [0, 1] to the fraction f(u) ∈ [0, 1] of the
//! way from the start value to the end value. The seed adopts pattern III. The shapes
//! are a reconstruction (docs/MODEL.md §5) that keeps what the seed reports: III and
//! IV look natural both ways, V pauses (its speed drops to zero) midway.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// A time-variation pattern.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Pattern {
    /// I: linear, f = u.
    I,
    /// II: decelerating, f = 1 − (1 − u)².
    II,
    /// III: cubic ease, f = 3u² − 2u³ (the seed's choice; zero speed at both ends,
    /// exactly a cubic Hermite segment with zero tangents).
    #[default]
    III,
    /// IV: sinusoidal ease, f = (1 − cos πu) / 2.
    IV,
    /// V: two cubic-ease stages with a stop at u = ½.
    V,
}

impl Pattern {
    /// All five, in order.
    pub const ALL: [Pattern; 5] = [Pattern::I, Pattern::II, Pattern::III, Pattern::IV, Pattern::V];

    /// f(u), with u clamped to [0, 1].
    pub fn value(self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        let ease = |u: f64| u * u * (3.0 - 2.0 * u);
        match self {
            Pattern::I => u,
            Pattern::II => 1.0 - (1.0 - u) * (1.0 - u),
            Pattern::III => ease(u),
            Pattern::IV => (1.0 - (PI * u).cos()) / 2.0,
            Pattern::V if u < 0.5 => 0.5 * ease(2.0 * u),
            Pattern::V => 0.5 + 0.5 * ease(2.0 * u - 1.0),
        }
    }

    /// df/du, for exact Hermite tangents.
    pub fn slope(self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        let ease_slope = |u: f64| 6.0 * u * (1.0 - u);
        match self {
            Pattern::I => 1.0,
            Pattern::II => 2.0 * (1.0 - u),
            Pattern::III => ease_slope(u),
            Pattern::IV => PI / 2.0 * (PI * u).sin(),
            Pattern::V if u < 0.5 => ease_slope(2.0 * u),
            Pattern::V => ease_slope(2.0 * u - 1.0),
        }
    }

    /// The largest |f''| on [0, 1], which bounds linear-interpolation error.
    pub fn max_curvature(self) -> f64 {
        match self {
            Pattern::I => 0.0,
            Pattern::II => 2.0,
            Pattern::III => 6.0,
            Pattern::IV => PI * PI / 2.0,
            Pattern::V => 12.0,
        }
    }

    /// The pattern's Roman numeral.
    pub fn name(self) -> &'static str {
        match self {
            Pattern::I => "I",
            Pattern::II => "II",
            Pattern::III => "III",
            Pattern::IV => "IV",
            Pattern::V => "V",
        }
    }

    /// A one-line description.
    pub fn description(self) -> &'static str {
        match self {
            Pattern::I => "linear, f = u",
            Pattern::II => "decelerating, f = 1 - (1 - u)^2",
            Pattern::III => "cubic ease, f = 3u^2 - 2u^3 (seed default)",
            Pattern::IV => "sinusoidal ease, f = (1 - cos(pi u)) / 2",
            Pattern::V => "two cubic-ease stages with a stop at u = 1/2",
        }
    }

    /// Parses `I`…`V` (or 1–5).
    pub fn parse(s: &str) -> Result<Pattern> {
        let p = match s.trim().to_ascii_uppercase().as_str() {
            "I" | "1" => Pattern::I,
            "II" | "2" => Pattern::II,
            "III" | "3" => Pattern::III,
            "IV" | "4" => Pattern::IV,
            "V" | "5" => Pattern::V,
            _ => {
                return Err(Error::input(
                    "command line",
                    format!("unknown time pattern `{s}`; expected I, II, III, IV or V"),
                ))
            }
        };
        Ok(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_pattern_runs_from_0_to_1_monotonically() {
        for p in Pattern::ALL {
            assert_eq!(p.value(0.0), 0.0, "{p:?}");
            assert!((p.value(1.0) - 1.0).abs() < 1e-15, "{p:?}");
            let mut last = 0.0;
            for i in 1..=1000 {
                let v = p.value(i as f64 / 1000.0);
                assert!(v >= last - 1e-15, "{p:?} decreases at {i}");
                last = v;
            }
        }
    }

    #[test]
    fn slopes_match_finite_differences_and_bound_curvature() {
        for p in Pattern::ALL {
            for i in 1..100 {
                let u = i as f64 / 100.0;
                let h = 1e-6;
                let fd = (p.value(u + h) - p.value(u - h)) / (2.0 * h);
                assert!((fd - p.slope(u)).abs() < 1e-5, "{p:?} at {u}");
                let f2 = (p.value(u + 1e-4) - 2.0 * p.value(u) + p.value(u - 1e-4)) / 1e-8;
                assert!(f2.abs() <= p.max_curvature() + 1e-3, "{p:?} f'' {f2} at {u}");
            }
        }
    }

    #[test]
    fn iii_has_zero_speed_at_both_ends_and_v_stops_midway() {
        assert_eq!(Pattern::III.slope(0.0), 0.0);
        assert_eq!(Pattern::III.slope(1.0), 0.0);
        assert_eq!(Pattern::V.slope(0.5), 0.0);
        assert_eq!(Pattern::V.value(0.5), 0.5);
        assert!(Pattern::I.slope(0.0) > 0.0 && Pattern::II.slope(1.0) == 0.0);
        assert_eq!(Pattern::parse("iii").unwrap(), Pattern::III);
        assert!(Pattern::parse("VI").is_err());
    }
}
