//! Step 1: the similarity transform (rotation, uniform scale, translation) that
//! takes the template's landmarks onto the mesh's, in closed form by unit
//! quaternions: B. K. P. Horn, "Closed-form solution of absolute orientation using
//! unit quaternions", J. Opt. Soc. Am. A 4(4), 1987 — the rotation is the
//! eigenvector of the largest eigenvalue of his symmetric 4×4 matrix N (§4), the
//! scale the ratio of the centred point sets' root mean square sizes (§2.D, the
//! symmetric form), the translation the centroids' difference (§2.C).

use glam::{DMat3, DQuat, DVec3};

/// x ↦ scale · rotation · x + translation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Similarity {
    /// Rotation.
    pub rotation: DQuat,
    /// Uniform scale.
    pub scale: f64,
    /// Translation.
    pub translation: DVec3,
}

impl Similarity {
    /// The identity.
    pub const IDENTITY: Similarity = Similarity { rotation: DQuat::IDENTITY, scale: 1.0, translation: DVec3::ZERO };

    /// Applies the transform to a point.
    pub fn apply(&self, p: DVec3) -> DVec3 {
        self.rotation * p * self.scale + self.translation
    }

    /// The linear part as a matrix.
    pub fn matrix(&self) -> DMat3 {
        DMat3::from_quat(self.rotation) * self.scale
    }

    /// The best similarity taking `from[i]` to `to[i]` in the least-squares sense
    /// (Horn 1987); `None` with fewer than three points or when they are collinear.
    pub fn fit(from: &[DVec3], to: &[DVec3]) -> Option<Similarity> {
        let n = from.len().min(to.len());
        if n < 3 {
            return None;
        }
        let (cf, ct) = (from.iter().sum::<DVec3>() / n as f64, to.iter().sum::<DVec3>() / n as f64);
        let (a, b): (Vec<DVec3>, Vec<DVec3>) = (0..n).map(|i| (from[i] - cf, to[i] - ct)).unzip();
        // Horn's M = Σ a bᵀ, S_xy = Σ a_x b_y.
        let mut s = [[0.0; 3]; 3];
        for (p, q) in a.iter().zip(&b) {
            for (i, pi) in p.to_array().iter().enumerate() {
                for (j, qj) in q.to_array().iter().enumerate() {
                    s[i][j] += pi * qj;
                }
            }
        }
        let [[sxx, sxy, sxz], [syx, syy, syz], [szx, szy, szz]] = s;
        let nmat = [
            [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
            [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
            [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
            [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
        ];
        let (values, vectors) = symmetric_eigen4(nmat);
        let (best, second) = {
            let mut order = [0, 1, 2, 3];
            order.sort_by(|&i, &j| values[j].total_cmp(&values[i]));
            (order[0], order[1])
        };
        let size_a: f64 = a.iter().map(|p| p.length_squared()).sum();
        let size_b: f64 = b.iter().map(|p| p.length_squared()).sum();
        // Collinear or coincident points leave the rotation about their line free:
        // N's two largest eigenvalues then coincide.
        if size_a <= 0.0 || size_b <= 0.0 || values[best] - values[second] <= 1e-12 * (size_a * size_b).sqrt() {
            return None;
        }
        let q = vectors[best];
        let rotation = DQuat::from_xyzw(q[1], q[2], q[3], q[0]).normalize();
        let scale = (size_b / size_a).sqrt();
        let translation = ct - rotation * cf * scale;
        Some(Similarity { rotation, scale, translation })
    }
}

/// Eigenvalues and unit eigenvectors of a symmetric 4×4 matrix by cyclic Jacobi
/// rotations (Golub & Van Loan, *Matrix Computations*, §8.5).
#[allow(clippy::needless_range_loop)] // matrix index arithmetic
fn symmetric_eigen4(mut a: [[f64; 4]; 4]) -> ([f64; 4], [[f64; 4]; 4]) {
    let mut v = [[0.0; 4]; 4];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for _sweep in 0..50 {
        let off: f64 = (0..4)
            .flat_map(|i| (0..4).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i][j] * a[i][j])
            .sum();
        if off < 1e-30 {
            break;
        }
        for p in 0..3 {
            for q in p + 1..4 {
                if a[p][q].abs() < 1e-300 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..4 {
                    let (akp, akq) = (a[k][p], a[k][q]);
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for k in 0..4 {
                    let (apk, aqk) = (a[p][k], a[q][k]);
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for row in v.iter_mut() {
                    let (vkp, vkq) = (row[p], row[q]);
                    row[p] = c * vkp - s * vkq;
                    row[q] = s * vkp + c * vkq;
                }
            }
        }
    }
    let values = [a[0][0], a[1][1], a[2][2], a[3][3]];
    let vectors = [0, 1, 2, 3].map(|j| [v[0][j], v[1][j], v[2][j], v[3][j]]);
    (values, vectors)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A known transform is recovered from the points it moved.
    #[test]
    fn recovers_a_known_similarity() {
        let truth = Similarity {
            rotation: DQuat::from_euler(glam::EulerRot::YXZ, 2.1, -0.4, 0.7),
            scale: 37.5,
            translation: DVec3::new(3.0, -120.0, 14.0),
        };
        let from: Vec<DVec3> =
            (0..12).map(|i| DVec3::new((i as f64 * 1.3).sin(), (i as f64 * 0.7).cos(), i as f64 * 0.1)).collect();
        let to: Vec<DVec3> = from.iter().map(|&p| truth.apply(p)).collect();
        let s = Similarity::fit(&from, &to).unwrap();
        for (p, q) in from.iter().zip(&to) {
            assert!(s.apply(*p).distance(*q) < 1e-9 * truth.scale, "{:?} vs {q:?}", s.apply(*p));
        }
        assert!((s.scale - truth.scale).abs() < 1e-9 * truth.scale);
        // A mirror image is not a rotation: the best proper fit leaves a residual.
        let mirrored: Vec<DVec3> = to.iter().map(|q| DVec3::new(-q.x, q.y, q.z)).collect();
        let m = Similarity::fit(&from, &mirrored).unwrap();
        let err: f64 = from.iter().zip(&mirrored).map(|(p, q)| m.apply(*p).distance(*q)).fold(0.0, f64::max);
        assert!(err > 0.1 * truth.scale, "{err}");
        let line: Vec<DVec3> = (0..5).map(|i| DVec3::X * i as f64).collect();
        assert!(Similarity::fit(&line, &line).is_none());
    }
}
