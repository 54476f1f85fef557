//! Stage 3d: animation keys. Maps a [`Clip`] onto the muscle basis of the morph
//! targets ([`TargetLayout`]: weight = k / k_max, the contraction over the rate the
//! target holds at weight 1; relaxation targets for negative rates; jaw
//! in-betweens blended piecewise-linearly) and samples it as
//! LINEAR keys within a tolerance or as CUBICSPLINE keys with exact tangents.

use std::collections::BTreeMap;

use crate::bake::clips::{Clip, Side, Track};
use crate::model::timing::Pattern;

/// A muscle-basis target: its index and the contraction it holds at weight 1.
pub type BasisTarget = (usize, f64);

/// Where a clip's weights go: the muscle basis of the targets.
#[derive(Debug, Clone)]
pub struct TargetLayout {
    /// Number of targets in the asset.
    pub target_count: usize,
    /// Muscle instance → its basis target and the relaxation target, if any.
    pub muscles: BTreeMap<String, (BasisTarget, Option<BasisTarget>)>,
    /// The jaw in-betweens and the index of the first.
    pub jaw: Option<(crate::bake::targets::JawSteps, usize)>,
}

impl TargetLayout {
    /// Target weights at contraction/jaw values given by `value(track)`.
    fn weights_with(&self, clip: &Clip, value: impl Fn(&Track) -> f64) -> Vec<f64> {
        let mut w = vec![0.0; self.target_count];
        for (name, track) in &clip.muscles {
            let k = value(track);
            let ((unit, k_unit), relax) = self.muscles[name];
            match relax {
                Some((r, k_relax)) if k < 0.0 => w[r] = k / k_relax,
                _ => w[unit] = k / k_unit,
            }
        }
        if let Some((steps, first)) = &self.jaw {
            for (i, x) in steps.weights(value(&clip.jaw)).into_iter().enumerate() {
                w[first + i] = x;
            }
        }
        w
    }

    /// Target weights at time `t`.
    pub fn weights(&self, clip: &Clip, t: f64) -> Vec<f64> {
        self.weights_with(clip, |track| track.value(t))
    }

    /// One-sided time derivative of the weights at `t` (exact: patterns are
    /// differentiated analytically; the piece of each piecewise-linear weight map is
    /// the one on `side`).
    pub fn weight_slopes(&self, clip: &Clip, t: f64, side: Side) -> Vec<f64> {
        let h = match side {
            Side::Before => -1e-7,
            Side::After => 1e-7,
        };
        let near = self.weights_with(clip, |track| track.value(t) + track.slope(t, side) * h);
        let here = self.weights(clip, t);
        near.iter().zip(&here).map(|(a, b)| (a - b) / h).collect()
    }
}

/// Animation keys of one clip.
#[derive(Debug, Clone)]
pub struct Keys {
    /// Key times, seconds, strictly increasing.
    pub times: Vec<f64>,
    /// Per key, the weight of every target.
    pub values: Vec<Vec<f64>>,
    /// CUBICSPLINE only: per key, (in-tangents, out-tangents), per second.
    pub tangents: Option<Vec<(Vec<f64>, Vec<f64>)>>,
}

/// Interpolation of the written keys.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Default)]
pub enum Interpolation {
    /// LINEAR keys, dense enough to stay within the key tolerance.
    #[default]
    Linear,
    /// CUBICSPLINE keys with exact Hermite tangents.
    Cubicspline,
}

/// Samples `clip` for `layout`. LINEAR keys are spaced so that linear interpolation
/// departs from each pattern by at most `tolerance` of the transition's range
/// (|f''|·h²/8 ≤ tolerance); CUBICSPLINE keys sit at transition ends (and inside
/// the patterns that are not one cubic).
pub fn sample(clip: &Clip, layout: &TargetLayout, interpolation: Interpolation, tolerance: f64) -> Keys {
    let mut times = vec![0.0, clip.duration];
    for track in clip.tracks() {
        for x in &track.transitions {
            let pieces = match interpolation {
                Interpolation::Linear => {
                    (x.pattern.max_curvature() / (8.0 * tolerance)).sqrt().ceil().max(1.0) as usize
                }
                Interpolation::Cubicspline => match x.pattern {
                    Pattern::IV => 8,
                    Pattern::V => 2,
                    _ => 1,
                },
            };
            times.extend((0..=pieces).map(|i| x.start + x.duration * i as f64 / pieces as f64));
        }
    }
    if let Some((steps, _)) = &layout.jaw {
        times.extend(jaw_crossings(&clip.jaw, steps));
    }
    times.retain(|t| (0.0..=clip.duration).contains(t));
    times.sort_by(f64::total_cmp);
    // Keys are stored as float32: keep them distinct there (10 µs apart at least).
    times.dedup_by(|a, b| (*a - *b).abs() < 1e-5 || (*a as f32) == (*b as f32));
    let values = times.iter().map(|&t| layout.weights(clip, t)).collect();
    let tangents = (interpolation == Interpolation::Cubicspline).then(|| {
        times
            .iter()
            .map(|&t| (layout.weight_slopes(clip, t, Side::Before), layout.weight_slopes(clip, t, Side::After)))
            .collect()
    });
    Keys { times, values, tangents }
}

/// Times at which the jaw angle passes an in-between angle, where the weights'
/// piecewise-linear map has a kink (found by bisection; patterns are monotone).
fn jaw_crossings(jaw: &Track, steps: &crate::bake::targets::JawSteps) -> Vec<f64> {
    let mut out = Vec::new();
    for x in &jaw.transitions {
        for i in 1..steps.count {
            let a = steps.angle(i);
            if (a - x.from) * (a - x.to) >= 0.0 {
                continue;
            }
            let (mut lo, mut hi) = (0.0, 1.0);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                let v = x.from + (x.to - x.from) * x.pattern.value(mid);
                if (v - a) * (x.to - x.from) < 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            out.push(x.start + x.duration * 0.5 * (lo + hi));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bake::clips::{ClipInfo, Transition};
    use crate::validate::interp::{Interpolation as Interp, Sampler};

    fn clip(pattern: Pattern) -> (Clip, TargetLayout) {
        let track = Track { transitions: vec![Transition { start: 0.2, duration: 0.6, from: 0.0, to: 0.5, pattern }] };
        let clip = Clip {
            name: "t".into(),
            duration: 1.0,
            muscles: BTreeMap::from([("m".to_string(), track)]),
            jaw: Track::default(),
            info: ClipInfo { kind: "test".into(), subject: "t".into(), intensity: 1.0, time: "test".into() },
        };
        let layout =
            TargetLayout { target_count: 1, muscles: BTreeMap::from([("m".to_string(), ((0, 1.0), None))]), jaw: None };
        (clip, layout)
    }

    fn max_error(pattern: Pattern, interpolation: Interpolation) -> f64 {
        let (c, layout) = clip(pattern);
        let k = sample(&c, &layout, interpolation, 2e-3);
        let mut outputs = Vec::new();
        for (i, v) in k.values.iter().enumerate() {
            match &k.tangents {
                Some(t) => outputs.extend([t[i].0[0] as f32, v[0] as f32, t[i].1[0] as f32]),
                None => outputs.push(v[0] as f32),
            }
        }
        let interp = if k.tangents.is_some() { Interp::CubicSpline } else { Interp::Linear };
        let s =
            Sampler { interpolation: interp, times: k.times.iter().map(|&t| t as f32).collect(), outputs, width: 1 };
        (0..=2000)
            .map(|i| i as f64 / 2000.0)
            .map(|t| (s.sample(t)[0] - c.muscles["m"].value(t)).abs())
            .fold(0.0, f64::max)
    }

    #[test]
    fn linear_keys_stay_within_the_tolerance_of_every_pattern() {
        for p in Pattern::ALL {
            let e = max_error(p, Interpolation::Linear);
            assert!(e <= 2e-3 * 0.5 + 1e-6, "{p:?}: {e}");
        }
    }

    #[test]
    fn cubicspline_keys_reproduce_cubic_patterns_exactly() {
        for p in [Pattern::I, Pattern::II, Pattern::III, Pattern::V] {
            let e = max_error(p, Interpolation::Cubicspline);
            assert!(e < 1e-6, "{p:?}: {e}");
        }
        assert!(max_error(Pattern::IV, Interpolation::Cubicspline) < 1e-4);
    }
}
