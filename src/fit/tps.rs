//! Step 2: a thin-plate spline through the landmarks, the smooth warp that takes
//! each (similarity-aligned) template landmark exactly onto the mesh's. In three
//! dimensions the spline's kernel is φ(r) = r, the fundamental solution of the
//! biharmonic operator (J. Duchon, "Splines minimizing rotation-invariant
//! semi-norms in Sobolev spaces", 1977; F. L. Bookstein, "Principal warps: thin-plate
//! splines and the decomposition of deformations", IEEE PAMI 11(6), 1989, whose
//! 2-D system this is with that kernel): f(x) = a₀ + A x + Σ wᵢ φ(|x − cᵢ|), with
//! Σ wᵢ = 0 and Σ wᵢ cᵢᵀ = 0.

use glam::{DMat3, DVec3};

/// A thin-plate spline R³ → R³.
#[derive(Debug, Clone)]
pub struct ThinPlate {
    centres: Vec<DVec3>,
    weights: Vec<DVec3>,
    affine: [DVec3; 4],
}

impl ThinPlate {
    /// The spline taking `from[i]` to `to[i]`; `smoothing` ≥ 0 (in length units) lets
    /// it pass near rather than through them (0: exactly through). `None` if the
    /// system is singular (fewer than four points, or all in one plane).
    pub fn fit(from: &[DVec3], to: &[DVec3], smoothing: f64) -> Option<ThinPlate> {
        let n = from.len().min(to.len());
        let m = n + 4;
        let mut a = vec![0.0; m * m];
        let mut rhs = vec![[0.0; 3]; m];
        for i in 0..n {
            for j in 0..n {
                a[i * m + j] = from[i].distance(from[j]) + if i == j { smoothing } else { 0.0 };
            }
            let row = [1.0, from[i].x, from[i].y, from[i].z];
            for (k, r) in row.iter().enumerate() {
                a[i * m + n + k] = *r;
                a[(n + k) * m + i] = *r;
            }
            rhs[i] = to[i].to_array();
        }
        let x = solve(&mut a, &mut rhs, m)?;
        Some(ThinPlate {
            centres: from[..n].to_vec(),
            weights: x[..n].iter().map(|w| DVec3::from(*w)).collect(),
            affine: [0, 1, 2, 3].map(|k| DVec3::from(x[n + k])),
        })
    }

    /// The warped position of `p`.
    pub fn apply(&self, p: DVec3) -> DVec3 {
        let [a0, ax, ay, az] = self.affine;
        let mut out = a0 + ax * p.x + ay * p.y + az * p.z;
        for (c, w) in self.centres.iter().zip(&self.weights) {
            out += *w * p.distance(*c);
        }
        out
    }

    /// The spline's Jacobian at `p` (∂f/∂x as columns).
    pub fn jacobian(&self, p: DVec3) -> DMat3 {
        let [_, ax, ay, az] = self.affine;
        let mut j = DMat3::from_cols(ax, ay, az);
        for (c, w) in self.centres.iter().zip(&self.weights) {
            let d = p - *c;
            let r = d.length();
            if r > 0.0 {
                let g = d / r;
                j += DMat3::from_cols(*w * g.x, *w * g.y, *w * g.z);
            }
        }
        j
    }
}

/// Solves `a x = rhs` (m × m, three right-hand sides) by Gaussian elimination with
/// partial pivoting; `None` if a pivot vanishes.
#[allow(clippy::needless_range_loop)] // matrix index arithmetic
fn solve(a: &mut [f64], rhs: &mut [[f64; 3]], m: usize) -> Option<Vec<[f64; 3]>> {
    let scale = a.iter().fold(0.0f64, |s, x| s.max(x.abs())).max(1e-300);
    for col in 0..m {
        let pivot = (col..m).max_by(|&i, &j| a[i * m + col].abs().total_cmp(&a[j * m + col].abs()))?;
        if a[pivot * m + col].abs() <= 1e-13 * scale {
            return None;
        }
        if pivot != col {
            for k in 0..m {
                a.swap(col * m + k, pivot * m + k);
            }
            rhs.swap(col, pivot);
        }
        for row in col + 1..m {
            let f = a[row * m + col] / a[col * m + col];
            if f != 0.0 {
                for k in col..m {
                    a[row * m + k] -= f * a[col * m + k];
                }
                for d in 0..3 {
                    rhs[row][d] -= f * rhs[col][d];
                }
            }
        }
    }
    let mut x = vec![[0.0; 3]; m];
    for row in (0..m).rev() {
        let mut v = rhs[row];
        for k in row + 1..m {
            for d in 0..3 {
                v[d] -= a[row * m + k] * x[k][d];
            }
        }
        x[row] = v.map(|t| t / a[row * m + row]);
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud() -> Vec<DVec3> {
        (0..20).map(|i| DVec3::new((i as f64 * 1.7).sin(), (i as f64 * 0.9).cos(), (i as f64 * 0.31).sin())).collect()
    }

    /// Through every point; an affine map is reproduced everywhere (its bending
    /// energy is zero, so the kernel weights vanish); the Jacobian matches finite
    /// differences.
    #[test]
    fn interpolates_and_reproduces_affine_maps() {
        let from = cloud();
        let bent: Vec<DVec3> = from.iter().map(|p| *p + DVec3::new(0.1 * p.y * p.y, 0.0, 0.2 * p.x.sin())).collect();
        let f = ThinPlate::fit(&from, &bent, 0.0).unwrap();
        for (p, q) in from.iter().zip(&bent) {
            assert!(f.apply(*p).distance(*q) < 1e-9);
        }
        let affine = |p: DVec3| {
            DMat3::from_cols(DVec3::new(2.0, 0.1, 0.0), DVec3::Y, DVec3::new(0.3, 0.0, 0.5)) * p
                + DVec3::new(1.0, 2.0, 3.0)
        };
        let g = ThinPlate::fit(&from, &from.iter().map(|&p| affine(p)).collect::<Vec<_>>(), 0.0).unwrap();
        let q = DVec3::new(3.0, -2.0, 0.5);
        assert!(g.apply(q).distance(affine(q)) < 1e-8);
        let h = 1e-6;
        let numeric = DMat3::from_cols(
            (f.apply(q + DVec3::X * h) - f.apply(q - DVec3::X * h)) / (2.0 * h),
            (f.apply(q + DVec3::Y * h) - f.apply(q - DVec3::Y * h)) / (2.0 * h),
            (f.apply(q + DVec3::Z * h) - f.apply(q - DVec3::Z * h)) / (2.0 * h),
        );
        assert!((numeric - f.jacobian(q)).abs().to_cols_array().iter().all(|d| *d < 1e-6));
        let flat: Vec<DVec3> = from.iter().map(|p| DVec3::new(p.x, p.y, 0.0)).collect();
        assert!(ThinPlate::fit(&flat, &flat, 0.0).is_none());
    }
}
