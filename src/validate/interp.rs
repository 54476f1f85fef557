//! Animation sampler interpolation exactly as the glTF 2.0 specification defines it
//! (§3.8.2 "Animations", Appendix C "Interpolation"): STEP, LINEAR and CUBICSPLINE
//! over keyframes of `width` values each (morph weights: one value per target).
//!
//! Before the first key the first value holds; after the last key, the last value.

/// A sampler's interpolation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interpolation {
    /// Hold the previous key.
    Step,
    /// Linear blend of neighbouring keys.
    Linear,
    /// Cubic Hermite with per-key in- and out-tangents.
    CubicSpline,
}

/// Keyframes: `times` strictly increasing; `outputs` holds `width` values per key,
/// or `3 × width` for CUBICSPLINE (in-tangents, values, out-tangents).
#[derive(Debug, Clone)]
pub struct Sampler {
    /// Interpolation.
    pub interpolation: Interpolation,
    /// Key times, seconds.
    pub times: Vec<f32>,
    /// Output values.
    pub outputs: Vec<f32>,
    /// Values per key (targets).
    pub width: usize,
}

impl Sampler {
    fn value(&self, key: usize, i: usize) -> f64 {
        match self.interpolation {
            Interpolation::CubicSpline => self.outputs[key * 3 * self.width + self.width + i] as f64,
            _ => self.outputs[key * self.width + i] as f64,
        }
    }

    fn in_tangent(&self, key: usize, i: usize) -> f64 {
        self.outputs[key * 3 * self.width + i] as f64
    }

    fn out_tangent(&self, key: usize, i: usize) -> f64 {
        self.outputs[key * 3 * self.width + 2 * self.width + i] as f64
    }

    /// The interpolated values at time `t`.
    pub fn sample(&self, t: f64) -> Vec<f64> {
        let n = self.times.len();
        let w = self.width;
        if n == 0 {
            return vec![0.0; w];
        }
        let time = |k: usize| self.times[k] as f64;
        if t <= time(0) {
            return (0..w).map(|i| self.value(0, i)).collect();
        }
        if t >= time(n - 1) {
            return (0..w).map(|i| self.value(n - 1, i)).collect();
        }
        // The key k with t_k <= t < t_{k+1}.
        let k = self.times.partition_point(|&x| (x as f64) <= t) - 1;
        let td = time(k + 1) - time(k);
        let u = (t - time(k)) / td;
        (0..w)
            .map(|i| match self.interpolation {
                Interpolation::Step => self.value(k, i),
                Interpolation::Linear => (1.0 - u) * self.value(k, i) + u * self.value(k + 1, i),
                Interpolation::CubicSpline => {
                    let (u2, u3) = (u * u, u * u * u);
                    (2.0 * u3 - 3.0 * u2 + 1.0) * self.value(k, i)
                        + td * (u3 - 2.0 * u2 + u) * self.out_tangent(k, i)
                        + (-2.0 * u3 + 3.0 * u2) * self.value(k + 1, i)
                        + td * (u3 - u2) * self.in_tangent(k + 1, i)
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sampler(interpolation: Interpolation, outputs: Vec<f32>) -> Sampler {
        Sampler { interpolation, times: vec![1.0, 2.0, 4.0], outputs, width: 1 }
    }

    #[test]
    fn step_holds_the_previous_key() {
        let s = sampler(Interpolation::Step, vec![0.0, 1.0, 0.5]);
        assert_eq!(s.sample(1.5), [0.0]);
        assert_eq!(s.sample(2.0), [1.0]);
        assert_eq!(s.sample(3.99), [1.0]);
        assert_eq!(s.sample(9.0), [0.5]);
    }

    #[test]
    fn linear_blends_neighbours_and_clamps_outside() {
        let s = sampler(Interpolation::Linear, vec![0.0, 1.0, 0.5]);
        assert_eq!(s.sample(0.0), [0.0]);
        assert_eq!(s.sample(1.25), [0.25]);
        assert_eq!(s.sample(3.0), [0.75]);
        assert_eq!(s.sample(5.0), [0.5]);
    }

    #[test]
    fn cubicspline_reproduces_a_cubic_with_exact_tangents() {
        // p(t) = t³ − t: keys at 1, 2, 4 with value p and tangent p' = 3t² − 1
        // (tangents are per second; the spec scales them by the key interval).
        let p = |t: f32| t * t * t - t;
        let dp = |t: f32| 3.0 * t * t - 1.0;
        let out: Vec<f32> = [1.0f32, 2.0, 4.0].iter().flat_map(|&t| [dp(t), p(t), dp(t)]).collect();
        let s = sampler(Interpolation::CubicSpline, out);
        for t in [1.0, 1.3, 1.999, 2.5, 3.7] {
            assert!((s.sample(t)[0] - (t * t * t - t)).abs() < 1e-4, "{t}");
        }
    }

    #[test]
    fn cubicspline_uses_in_tangent_of_the_next_key_and_out_tangent_of_this_one() {
        // Zero values, out-tangent 1 at key 0, in-tangent 0 at key 1: the curve is
        // td·(u³ − 2u² + u) on [1, 2].
        let out = vec![9.0, 0.0, 1.0, 0.0, 0.0, 9.0, 0.0, 0.0, 0.0];
        let s = sampler(Interpolation::CubicSpline, out);
        let u: f64 = 0.5;
        assert!((s.sample(1.5)[0] - (u.powi(3) - 2.0 * u * u + u)).abs() < 1e-12);
    }
}
