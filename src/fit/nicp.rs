//! Step 3: optimal-step non-rigid ICP (B. Amberg, S. Romdhani, T. Vetter, "Optimal
//! Step Nonrigid ICP Algorithms for Surface Registration", CVPR 2007). Every
//! template vertex vᵢ carries an affine map Xᵢ (4 × 3, acting on [x y z 1]); for a
//! stiffness α taken down a schedule, the cost of their eq. (5)
//!
//!   E(X) = Σ_edges α² ‖G (Xᵢ − Xⱼ)‖²  +  Σᵢ wᵢ² ‖vᵢᵀ Xᵢ − uᵢ‖²  +  β² Σ_landmarks ‖vₗᵀ Xₗ − lₗ‖²,
//!
//! G = diag(1, 1, 1, γ), uᵢ the closest point of the mesh to the deformed vertex
//! among the triangles whose normals agree with the vertex's within 45° (at most
//! five times as far as the nearest), and wᵢ its reliability (0 past a reach, across a
//! mesh boundary, or with no such triangle, §4.1), is minimised exactly for fixed
//! correspondences (their eq. 12, the normal equations here) and correspondences
//! are found again until X settles (their Algorithm 1). In the loosest stages a
//! share of each match counts only along the mesh's normal (point to plane, Chen and
//! Medioni 1992), so that the stiffness, not the closest point, decides where along
//! the surface a vertex sits. The data term also holds
//! the reverse matches: each mesh vertex's closest point on the deformed template
//! (normals within 45°, off both boundaries) pulls that triangle's corners by the gap, shared by their
//! barycentric weights, so that the template fills the mesh's creases (lids, the
//! mouth's corners, the nostrils) instead of bridging them. The sparse symmetric
//! positive definite system is solved by conjugate gradients with a 4 × 4 block
//! Jacobi preconditioner (Saad, *Iterative Methods for Sparse Linear Systems*,
//! 2003, Alg. 9.1), warm-started from the previous X.

use glam::{DMat4, DVec3, DVec4};
use rayon::prelude::*;

use super::closest::Surface;

/// Per vertex, the affine map's four rows: p ↦ x·r₀ + y·r₁ + z·r₂ + r₃.
pub type Affine = [DVec3; 4];

/// The identity affine map.
pub const IDENTITY: Affine = [DVec3::X, DVec3::Y, DVec3::Z, DVec3::ZERO];

/// Applies an affine map.
pub fn apply(x: &Affine, p: DVec3) -> DVec3 {
    x[0] * p.x + x[1] * p.y + x[2] * p.z + x[3]
}

/// The stiffness schedule and weights, for a template normalised to unit height.
#[derive(Debug, Clone)]
pub struct Schedule {
    /// α, from stiff to loose.
    pub stiffness: Vec<f64>,
    /// β at each α (held as the template loosens, so that it does not slide along
    /// the surface away from the landmarks).
    pub landmark: Vec<f64>,
    /// γ: how much translation counts against rotation and skew.
    pub gamma: f64,
    /// Correspondence passes per α at most.
    pub passes: usize,
    /// Farthest a correspondence may be, in template heights, at the first and last α.
    pub reach: [f64; 2],
    /// Least cosine between the normals of a template vertex and the triangle it matches.
    pub facing: f64,
    /// The reverse matches' total weight against the template's matches.
    pub reverse: f64,
    /// Share of a template vertex's match that counts only along the mesh's normal
    /// there (point to plane), at each α: the vertex may slide along the surface
    /// as the stiffness asks, instead of being held to its closest point.
    pub plane: Vec<f64>,
}

impl Default for Schedule {
    fn default() -> Schedule {
        Schedule {
            stiffness: vec![50.0, 20.0, 10.0, 5.0, 2.5, 1.5, 1.0, 0.7, 0.5],
            landmark: vec![30.0; 9],
            gamma: 1.0,
            passes: 3,
            reach: [0.04, 0.015],
            facing: std::f64::consts::FRAC_1_SQRT_2,
            reverse: 1.0,
            plane: vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.7, 0.8, 0.8],
        }
    }
}

/// The registration's result.
#[derive(Debug, Clone)]
pub struct Registration {
    /// Per template vertex, its affine map (in the caller's coordinates).
    pub affine: Vec<Affine>,
    /// Per template vertex, where it went.
    pub deformed: Vec<DVec3>,
    /// Per template vertex, whether it found the mesh in the last pass.
    pub matched: Vec<bool>,
    /// Per template vertex, its distance to the mesh in the last pass (∞ unmatched).
    pub distance: Vec<f64>,
}

/// Registers `template` (positions and triangles, already roughly on the mesh)
/// onto `target`. `landmarks` pins template vertices to target points;
/// `usable` leaves template vertices out of the data term (e.g. inside the mouth);
/// `rejected[t]` marks target triangles a correspondence may not land on (the
/// mesh's boundary).
pub fn register(
    template: &[DVec3],
    triangles: &[[u32; 3]],
    target: &Surface,
    rejected: &[bool],
    landmarks: &[(u32, DVec3)],
    usable: &[bool],
    schedule: &Schedule,
) -> Registration {
    let n = template.len();
    // Normalised coordinates: centred, unit height, so that γ = 1 weighs a unit of
    // translation like a unit of the linear part across the head.
    let (lo, hi) =
        template.iter().fold((DVec3::splat(f64::MAX), DVec3::splat(f64::MIN)), |(a, b), p| (a.min(*p), b.max(*p)));
    let (centre, h) = ((lo + hi) / 2.0, (hi - lo).max_element().max(1e-300));
    let v: Vec<DVec4> = template.iter().map(|p| ((*p - centre) / h).extend(1.0)).collect();
    let lm: Vec<(usize, DVec3)> = landmarks.iter().map(|&(i, q)| (i as usize, (q - centre) / h)).collect();
    let neighbours = crate::input::mesh::vertex_neighbours(triangles, n, |_| true);
    let mut x: Vec<Affine> = vec![IDENTITY; n];
    let mut matched = vec![false; n];
    let mut distance = vec![f64::INFINITY; n];
    let stages = schedule.stiffness.len();
    let facing = schedule.facing;
    let target_normals = target.normals();
    // The mesh's vertices for the reverse matches (off its boundary; at most one per
    // template vertex), with their normals, and the template's boundary, where a
    // reverse match may not land.
    let mut mesh_normal = vec![DVec3::ZERO; target.positions.len()];
    for (t, tri) in target.triangles.iter().enumerate().filter(|(t, _)| !rejected[*t]) {
        for &k in tri {
            mesh_normal[k as usize] += target_normals[t];
        }
    }
    let mesh_vertices: Vec<usize> = (0..target.positions.len()).filter(|&k| mesh_normal[k] != DVec3::ZERO).collect();
    let stride = mesh_vertices.len().div_ceil(n).max(1);
    let mesh_vertices: Vec<(DVec3, DVec3)> = mesh_vertices
        .iter()
        .step_by(stride)
        .map(|&k| ((target.positions[k] - centre) / h, mesh_normal[k].normalize()))
        .collect();
    let template_edge = super::touches_boundary(triangles, n);
    let reverse = schedule.reverse * usable.iter().filter(|u| **u).count() as f64 / mesh_vertices.len().max(1) as f64;
    for (stage, (&alpha, &beta)) in schedule.stiffness.iter().zip(&schedule.landmark).enumerate() {
        let t = if stages > 1 { stage as f64 / (stages - 1) as f64 } else { 1.0 };
        let reach = schedule.reach[0] + (schedule.reach[1] - schedule.reach[0]) * t;
        for _ in 0..schedule.passes {
            let deformed: Vec<DVec3> = (0..n).map(|i| apply(&x[i], v[i].truncate())).collect();
            let normals = normals(&deformed, triangles);
            // Correspondences: closest points on the mesh (in the caller's units).
            let found: Vec<Option<(DVec3, f64, DVec3)>> = (0..n)
                .into_par_iter()
                .map(|i| {
                    if !usable[i] {
                        return None;
                    }
                    let q = deformed[i] * h + centre;
                    let hit = facing_closest(target, &target_normals, q, normals[i], reach * h, facing)?;
                    let t = hit.triangle as usize;
                    (!rejected[t]).then(|| ((hit.point - centre) / h, hit.distance, target_normals[t]))
                })
                .collect();
            for i in 0..n {
                matched[i] = found[i].is_some();
                distance[i] = found[i].map_or(f64::INFINITY, |f| f.1);
            }
            let plane = schedule.plane.get(stage).copied().unwrap_or(0.0);
            let data: Vec<(f64, DVec3)> =
                (0..n).map(|i| found[i].map_or((0.0, DVec3::ZERO), |(u, _, _)| (1.0 - plane, u))).collect();
            let along: Vec<(f64, DVec3, f64)> = (0..n)
                .map(|i| found[i].map_or((0.0, DVec3::ZERO, 0.0), |(u, _, normal)| (plane, normal, normal.dot(u))))
                .collect();
            let mut weight: Vec<f64> = data.iter().map(|d| d.0).collect();
            let mut goal: Vec<DVec3> = data.iter().map(|d| d.1).collect();
            if reverse > 0.0 {
                let fitted = Surface::new(deformed.clone(), triangles.to_vec());
                let fitted_normals = fitted.normals();
                let hits: Vec<Option<(usize, [f64; 3], DVec3)>> = mesh_vertices
                    .par_iter()
                    .map(|&(p, normal)| {
                        let hit = facing_closest(&fitted, &fitted_normals, p, normal, reach, facing)?;
                        let t = hit.triangle as usize;
                        let inside = !template_edge[t] && triangles[t].iter().all(|&k| usable[k as usize]);
                        inside.then_some((t, hit.bary, p - hit.point))
                    })
                    .collect();
                for (t, bary, gap) in hits.into_iter().flatten() {
                    for (&k, b) in triangles[t].iter().zip(bary) {
                        let (i, w) = (k as usize, b * reverse);
                        if w > 0.0 {
                            goal[i] = (goal[i] * weight[i] + (deformed[i] + gap) * w) / (weight[i] + w);
                            weight[i] += w;
                        }
                    }
                }
            }
            for &(i, q) in &lm {
                // A landmark joins its vertex's data term: w u + β l over w + β.
                let b2 = beta * beta;
                goal[i] = (goal[i] * weight[i] + q * b2) / (weight[i] + b2);
                weight[i] += b2;
            }
            let before = x.clone();
            solve(&mut x, &v, &neighbours, &weight, &goal, &along, alpha, schedule.gamma);
            let change = (0..n)
                .map(|i| (apply(&x[i], v[i].truncate()) - apply(&before[i], v[i].truncate())).length_squared())
                .sum::<f64>()
                / n as f64;
            if change.sqrt() < 1e-4 {
                break;
            }
        }
    }
    // Back to the caller's coordinates: p ↦ X(normalise(p)) h + c.
    let affine: Vec<Affine> = x
        .iter()
        .map(|r| {
            let m = [r[0], r[1], r[2]];
            let t = r[3] * h + centre - (m[0] * centre.x + m[1] * centre.y + m[2] * centre.z);
            [m[0], m[1], m[2], t]
        })
        .collect();
    let deformed = (0..n).map(|i| apply(&affine[i], template[i])).collect();
    Registration { affine, deformed, matched, distance }
}

/// The point of `surface` nearest `q` on a triangle whose normal (of `normals`)
/// agrees with `normal` (cosine over `facing`), within `reach`; when the nearest
/// triangle faces away, the nearest that faces the same way, if it lies at most
/// five times as far (the same sheet across a crease, not another part of the head).
pub(super) fn facing_closest(
    surface: &Surface,
    normals: &[DVec3],
    q: DVec3,
    normal: DVec3,
    reach: f64,
    facing: f64,
) -> Option<super::closest::Hit> {
    let near = surface.closest(q, reach)?;
    if normal.dot(normals[near.triangle as usize]) > facing {
        return Some(near);
    }
    surface.closest_where(q, (5.0 * near.distance).min(reach), |t| normal.dot(normals[t as usize]) > facing)
}

/// Area-weighted vertex normals of a triangle mesh.
pub fn normals(positions: &[DVec3], triangles: &[[u32; 3]]) -> Vec<DVec3> {
    let mut out = vec![DVec3::ZERO; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|v| positions[v as usize]);
        let n = (b - a).cross(c - a);
        for &v in t {
            out[v as usize] += n;
        }
    }
    out.iter().map(|n| n.normalize_or_zero()).collect()
}

/// Conjugate gradient steps per solve at most, and the residual (relative to the
/// right-hand side) at which a solve stops: warm-started, a pass moves X little.
const MAX_ITERATIONS: usize = 100;
const TOLERANCE: f64 = 1e-7;

/// The normal equations of E for fixed correspondences,
/// (α² L ⊗ G² + Σ wᵢ vᵢ vᵢᵀ + Σ pᵢ vᵢ vᵢᵀ ⊗ nᵢ nᵢᵀ) X = Σ wᵢ vᵢ uᵢᵀ + Σ pᵢ dᵢ vᵢ nᵢᵀ, by
/// preconditioned conjugate gradients; `along[i]` = (pᵢ, nᵢ, dᵢ) is the point-to-plane
/// term pᵢ (nᵢ · Xᵢᵀvᵢ − dᵢ)².
#[allow(clippy::needless_range_loop, clippy::too_many_arguments)] // matrix index arithmetic
fn solve(
    x: &mut [Affine],
    v: &[DVec4],
    nb: &[Vec<u32>],
    w: &[f64],
    u: &[DVec3],
    along: &[(f64, DVec3, f64)],
    alpha: f64,
    gamma: f64,
) {
    let n = x.len();
    let a2 = alpha * alpha;
    let g2 = DVec4::new(1.0, 1.0, 1.0, gamma * gamma);
    // K applied to X, per vertex.
    let apply_k = |x: &[Affine]| -> Vec<Affine> {
        (0..n)
            .into_par_iter()
            .map(|i| {
                let mut out = [DVec3::ZERO; 4];
                for &j in &nb[i] {
                    for (k, o) in out.iter_mut().enumerate() {
                        *o += (x[i][k] - x[j as usize][k]) * (a2 * g2[k]);
                    }
                }
                let (p, normal, _) = along[i];
                if w[i] > 0.0 || p > 0.0 {
                    let vx = x[i][0] * v[i].x + x[i][1] * v[i].y + x[i][2] * v[i].z + x[i][3] * v[i].w;
                    let pull = vx * w[i] + normal * (p * normal.dot(vx));
                    for (k, o) in out.iter_mut().enumerate() {
                        *o += pull * v[i][k];
                    }
                }
                out
            })
            .collect()
    };
    let b: Vec<Affine> = (0..n)
        .map(|i| {
            let (p, normal, d) = along[i];
            let goal = u[i] * w[i] + normal * (p * d);
            [0, 1, 2, 3].map(|k| goal * v[i][k])
        })
        .collect();
    let precond: Vec<DMat4> = (0..n)
        .map(|i| {
            let d = DMat4::from_diagonal(g2 * (a2 * nb[i].len() as f64) + DVec4::splat(1e-12));
            // The plane term's block, nᵢnᵢᵀ averaged over the three axes.
            let wi = w[i] + along[i].0 / 3.0;
            let vv = DMat4::from_cols(v[i] * v[i].x, v[i] * v[i].y, v[i] * v[i].z, v[i] * v[i].w) * wi;
            (d + vv).inverse()
        })
        .collect();
    let precondition = |r: &[Affine]| -> Vec<Affine> {
        (0..n)
            .map(|i| {
                let m = precond[i];
                let mut out = [DVec3::ZERO; 4];
                for (k, o) in out.iter_mut().enumerate() {
                    for l in 0..4 {
                        *o += r[i][l] * m.col(l)[k];
                    }
                }
                out
            })
            .collect()
    };
    let dot = |a: &[Affine], b: &[Affine]| -> f64 {
        a.iter().zip(b).map(|(p, q)| (0..4).map(|k| p[k].dot(q[k])).sum::<f64>()).sum()
    };
    let axpy = |y: &mut [Affine], s: f64, a: &[Affine]| {
        for (p, q) in y.iter_mut().zip(a) {
            for k in 0..4 {
                p[k] += q[k] * s;
            }
        }
    };
    let kx = apply_k(x);
    let mut r: Vec<Affine> = (0..n).map(|i| [0, 1, 2, 3].map(|k| b[i][k] - kx[i][k])).collect();
    let mut z = precondition(&r);
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    let norm_b = dot(&b, &b).sqrt().max(1e-300);
    for _ in 0..MAX_ITERATIONS {
        if dot(&r, &r).sqrt() <= TOLERANCE * norm_b {
            break;
        }
        let kp = apply_k(&p);
        let step = rz / dot(&p, &kp);
        axpy(x, step, &p);
        axpy(&mut r, -step, &kp);
        z = precondition(&r);
        let rz_next = dot(&r, &z);
        let beta = rz_next / rz;
        rz = rz_next;
        for (pi, zi) in p.iter_mut().zip(&z) {
            for k in 0..4 {
                pi[k] = zi[k] + pi[k] * beta;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sphere(n: usize, r: f64, centre: DVec3) -> (Vec<DVec3>, Vec<[u32; 3]>) {
        let mut pos = Vec::new();
        for i in 0..=n {
            for j in 0..2 * n {
                let (t, p) = (std::f64::consts::PI * i as f64 / n as f64, std::f64::consts::PI * j as f64 / n as f64);
                pos.push(centre + r * DVec3::new(t.sin() * p.cos(), t.cos(), t.sin() * p.sin()));
            }
        }
        let mut tri = Vec::new();
        for i in 0..n {
            for j in 0..2 * n {
                let a = (i * 2 * n + j) as u32;
                let b = (i * 2 * n + (j + 1) % (2 * n)) as u32;
                let (c, d) = (a + 2 * n as u32, b + 2 * n as u32);
                tri.push([a, c, b]);
                tri.push([b, c, d]);
            }
        }
        (pos, tri)
    }

    /// A sphere registered onto a larger, shifted sphere ends on it; on itself
    /// every affine map stays the identity.
    #[test]
    fn registers_a_sphere_onto_another() {
        let (pos, tri) = sphere(16, 1.0, DVec3::ZERO);
        let (tpos, ttri) = sphere(24, 1.08, DVec3::new(0.03, 0.0, 0.0));
        let rejected = vec![false; ttri.len()];
        let target = Surface::new(tpos, ttri);
        let usable = vec![true; pos.len()];
        let reg = register(&pos, &tri, &target, &rejected, &[], &usable, &Schedule::default());
        let worst =
            reg.deformed.iter().map(|p| (p.distance(DVec3::new(0.03, 0.0, 0.0)) - 1.08).abs()).fold(0.0, f64::max);
        assert!(worst < 0.01, "farthest from the target sphere {worst}");
        let own = Surface::new(pos.clone(), tri.clone());
        let same = register(&pos, &tri, &own, &vec![false; tri.len()], &[], &usable, &Schedule::default());
        for (p, q) in pos.iter().zip(&same.deformed) {
            assert!(p.distance(*q) < 1e-9, "{p:?} moved to {q:?}");
        }
    }
}
