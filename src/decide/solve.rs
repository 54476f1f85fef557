//! `solve`: the muscle rates and jaw angle whose displacement best matches a target
//! shape, the paper's parameter decision done by least squares instead of sliders.
//!
//! Eqs. (1)–(4), and every extension of the default rig, are linear in the
//! contraction k: a pose's muscle displacement is Σ kᵢ fᵢ, fᵢ muscle i's unit field
//! ([`FaceModel::unit_fields`]). A lid part is linear on each sign of k only: at
//! k < 0 it moves −k times its field at k = −1 ([`FaceModel::relax_fields`]), so
//! its rate is two unknowns, a contracting part cᵢ ≥ 0 on the unit field and a
//! relaxing part rᵢ ≥ 0 on that field, kᵢ = cᵢ − rᵢ with at most one of them
//! non-zero (a bound kᵢ ≥ lᵢ with lᵢ < 0 bounds rᵢ ≤ −lᵢ, kᵢ ≤ uᵢ bounds cᵢ).
//! For a fixed jaw angle θ the best rates are a bounded linear least-squares
//! problem,
//!
//! ```text
//!   min ‖t − J(θ) − Σ kᵢ fᵢ‖²   subject to  lᵢ ≤ kᵢ ≤ uᵢ,
//! ```
//!
//! (a lid's kᵢ fᵢ being cᵢ fᵢ + rᵢ gᵢ, gᵢ its field at k = −1), t the target, J(θ)
//! eq. (5)'s jaw field, solved on the normal equations by the
//! bounded-variable active-set method of Stark and Parker ("Bounded-variable least
//! squares: an algorithm and applications", Computational Statistics 10, 1995),
//! which Lawson and Hanson's NNLS (Solving Least Squares Problems, 1974, ch. 23) is
//! the lᵢ = 0, uᵢ = ∞ case of. Where the box's solution has a lid's cᵢ and rᵢ both
//! non-zero (a pose no rate gives), the problem is solved again with each held at 0
//! in turn and the better kept, by branch and bound ([`one_sign_least_squares`]); on
//! a tie the contracting part is kept. Eq. (5) is a rotation, not linear in θ: θ is the one
//! nonlinear unknown, found by a scan and a golden-section search (Kiefer 1953) on
//! the residual of the linear solve.
//!
//! Gaze (the eyes' yaw and pitch, [`crate::model::Eye`]) is a rotation too, and
//! not linear in its angles even when small: a point at r from the eye's centre
//! turned by φ moves by r·sin φ across and r·(1 − cos φ) back. Each eye turns only
//! its own vertices, so its two angles are fitted to what the rest of the solve
//! leaves there, by a scan and Gauss–Newton steps on the rotation's exact
//! derivatives; the two parts alternate until the angles stop changing (one round
//! when, as on every rig, no muscle moves an eyeball).

use glam::{DQuat, DVec3};

use crate::error::{Error, Result};
use crate::model::{Eye, FaceModel, Pose, SparseField};

/// What to solve for.
#[derive(Debug, Clone)]
pub struct Problem {
    /// The unknown rates: each the muscles (indices into the model's muscles) that
    /// contract at it, one muscle or both sides of a kind.
    pub unknowns: Vec<Vec<usize>>,
    /// Per unknown, the smallest and largest rate allowed (`lower ≤ upper`). For an
    /// unknown with a muscle not odd in k ([`crate::model::Muscle::is_odd`]) a lower
    /// bound < 0 bounds its relaxing part (its field at k = −1), an upper bound > 0
    /// its contracting part (its unit field).
    pub bounds: Vec<(f64, f64)>,
    /// The jaw angle's range, degrees; `None` keeps the jaw at rest.
    pub jaw: Option<(f64, f64)>,
    /// Per eye (the character's left, right): whether its yaw and pitch are
    /// unknowns (within ±[`Pose::MAX_MOTION_DEG`]); `false` keeps it looking ahead.
    pub gaze: [bool; 2],
}

/// The best rates found.
#[derive(Debug, Clone)]
pub struct Solution {
    /// Per unknown (in [`Problem::unknowns`]' order), its rate.
    pub rates: Vec<f64>,
    /// The jaw angle, degrees (0 without a jaw search).
    pub jaw_deg: f64,
    /// Per eye (left, right), its yaw and pitch, degrees (0 for an eye not solved).
    pub gaze_deg: [[f64; 2]; 2],
    /// The target minus the solved shape, per mesh vertex, mesh units.
    pub residual: Vec<DVec3>,
}

/// Largest active-set steps before giving up (each frees or binds one variable).
const MAX_STEPS: usize = 1000;
/// Jaw angles sampled before the golden-section search.
const JAW_SCAN: usize = 24;
/// Golden-section steps: the bracket shrinks to 0.618⁹⁰ ≈ 1e-19 of the scan step.
const JAW_STEPS: usize = 90;
/// Most rounds of the gaze and the rest of the solve, alternating.
const GAZE_ROUNDS: usize = 20;
/// Gaze angles sampled per axis before the Gauss–Newton steps (every 10°).
const GAZE_SCAN: usize = 12;
/// Most Gauss–Newton steps of one eye's angles.
const GAZE_STEPS: usize = 100;
/// Most bounded solves of one branch and bound over the lid parts' signs.
const SIGN_SOLVES: usize = 4096;

/// One variable of the linear solve: an unknown's rate, or one sign of it for an
/// unknown with a muscle not odd in k (a lid part).
struct Part {
    /// Its unknown (index into [`Problem::unknowns`]).
    unknown: usize,
    /// The unknown's rate is Σ `sign` · value over its parts: 1 for a rate or a
    /// contracting part, −1 for a relaxing part (its value −k).
    sign: f64,
    /// Its field at value 1.
    field: SparseField,
    /// Its value's bounds.
    bounds: (f64, f64),
    /// Its name in errors.
    name: String,
}

/// Solves `problem` for `target` (a displacement per mesh vertex, mesh units).
pub fn solve(model: &FaceModel, target: &[DVec3], problem: &Problem) -> Result<Solution> {
    if target.len() != model.rest.len() {
        return Err(Error::input(
            "target",
            format!("{} displacements for a mesh of {} vertices", target.len(), model.rest.len()),
        ));
    }
    if problem.bounds.len() != problem.unknowns.len() {
        return Err(Error::input(
            "solve",
            format!("{} bounds for {} unknowns", problem.bounds.len(), problem.unknowns.len()),
        ));
    }
    let parts = parts(model, problem);
    let gram = gram(&parts.iter().map(|p| &p.field).collect::<Vec<_>>(), target.len());
    let pairs: Vec<(usize, usize)> = (0..parts.len())
        .filter_map(|c| {
            let r = c + 1;
            (r < parts.len() && parts[r].unknown == parts[c].unknown).then_some((c, r))
        })
        .collect();
    let eyes: Vec<(usize, &Eye)> =
        (0..2).filter(|&i| problem.gaze[i]).filter_map(|i| model.eyes[i].as_ref().map(|e| (i, e))).collect();
    let mut gaze_deg = [[0.0; 2]; 2];
    // What the muscles and the jaw move, per vertex (none before the first round).
    let mut rest_of_solve = vec![DVec3::ZERO; target.len()];
    for _ in 0..GAZE_ROUNDS {
        let mut changed = false;
        for &(i, eye) in &eyes {
            let left: Vec<(DVec3, DVec3)> = eye
                .vertices
                .iter()
                .map(|&v| (model.rest[v as usize], target[v as usize] - rest_of_solve[v as usize]))
                .collect();
            let angles = fit_gaze(eye, &left);
            changed |= angles.iter().zip(gaze_deg[i]).any(|(a, b)| (a - b).abs() > 1e-13);
            gaze_deg[i] = angles;
        }
        let mut t = target.to_vec();
        for &(i, eye) in &eyes {
            let turn = eye.rotation(gaze_deg[i][0], gaze_deg[i][1]);
            for &v in &eye.vertices {
                t[v as usize] -= eye.turned(model.rest[v as usize], turn);
            }
        }
        let (theta, rates, residual) = solve_rates(model, &t, problem, &parts, &gram, &pairs)?;
        if !changed || eyes.is_empty() {
            return Ok(Solution { rates, jaw_deg: theta, gaze_deg, residual });
        }
        rest_of_solve = t.iter().zip(&residual).map(|(a, b)| *a - *b).collect();
    }
    Err(Error::input("solve", format!("the gaze did not settle in {GAZE_ROUNDS} rounds")))
}

/// The linear solve's variables for `problem`, in unknowns' order: one per unknown,
/// or for an unknown with a muscle not odd in k its contracting part (where its
/// upper bound is > 0 or its lower ≥ 0) then its relaxing part (where its lower
/// bound is < 0), the two of one unknown next to each other.
fn parts(model: &FaceModel, problem: &Problem) -> Vec<Part> {
    let mut parts = Vec::new();
    for (u, ((field, relax), &(lo, hi))) in
        unknown_fields(model, &problem.unknowns).into_iter().zip(&problem.bounds).enumerate()
    {
        let name = unknown_name(model, &problem.unknowns[u]);
        let Some(relax) = relax else {
            parts.push(Part { unknown: u, sign: 1.0, field, bounds: (lo, hi), name });
            continue;
        };
        if hi > 0.0 || lo >= 0.0 {
            parts.push(Part { unknown: u, sign: 1.0, field, bounds: (lo.max(0.0), hi), name: name.clone() });
        }
        if lo < 0.0 {
            let bounds = ((-hi).max(0.0), -lo);
            parts.push(Part { unknown: u, sign: -1.0, field: relax, bounds, name: format!("{name} (k < 0)") });
        }
    }
    parts
}

/// The rates and jaw angle for `target` (the gaze already taken off): a scan and a
/// golden-section search of the jaw angle over the bounded linear solve of `parts`
/// (Gram matrix `gram`; `pairs` the contracting and relaxing parts of one unknown).
fn solve_rates(
    model: &FaceModel,
    target: &[DVec3],
    problem: &Problem,
    parts: &[Part],
    gram: &[f64],
    pairs: &[(usize, usize)],
) -> Result<(f64, Vec<f64>, Vec<DVec3>)> {
    let bounds: Vec<(f64, f64)> = parts.iter().map(|p| p.bounds).collect();
    let names: Vec<&str> = parts.iter().map(|p| p.name.as_str()).collect();
    let mut jaw_buf = Vec::new();
    let mut at = |theta: f64| -> Result<(f64, Vec<f64>, Vec<DVec3>)> {
        let mut t = target.to_vec();
        if theta != 0.0 {
            model.jaw_field(theta, &mut jaw_buf);
            for &(v, d) in &jaw_buf {
                t[v as usize] -= d;
            }
        }
        let b: Vec<f64> = parts.iter().map(|p| p.field.iter().map(|(v, d)| d.dot(t[v as usize])).sum()).collect();
        let x = one_sign_least_squares(gram, &b, &bounds, pairs, &names)?;
        let mut k = vec![0.0; problem.unknowns.len()];
        for (p, &xi) in parts.iter().zip(&x) {
            for (v, d) in p.field.iter() {
                t[v as usize] -= xi * d;
            }
            k[p.unknown] += p.sign * xi;
        }
        let err = t.iter().map(|r| r.length_squared()).sum::<f64>();
        Ok((err, k, t))
    };
    let theta = match problem.jaw {
        Some((lo, hi)) if model.jaw.is_some() && hi > lo => {
            let step = (hi - lo) / JAW_SCAN as f64;
            let mut best = (f64::INFINITY, lo);
            for i in 0..=JAW_SCAN {
                let th = lo + step * i as f64;
                let e = at(th)?.0;
                if e < best.0 {
                    best = (e, th);
                }
            }
            golden_section((best.1 - step).max(lo), (best.1 + step).min(hi), |th| at(th).map(|r| r.0))?
        }
        _ => 0.0,
    };
    let (_, rates, residual) = at(theta)?;
    Ok((theta, rates, residual))
}

/// The yaw and pitch (degrees, within ±[`Pose::MAX_MOTION_DEG`]) that turn `eye`'s
/// vertices (rest position, wanted displacement) nearest to their displacements:
/// the best of a 10° grid, then Gauss–Newton steps with the rotation's derivatives
/// (∂/∂yaw R q = ŷ × R q; ∂/∂pitch R q = −R_y (x̂ × R_x q)), halved while they do
/// not lower the error.
fn fit_gaze(eye: &Eye, points: &[(DVec3, DVec3)]) -> [f64; 2] {
    let limit = Pose::MAX_MOTION_DEG;
    let err = |a: [f64; 2]| -> f64 {
        let turn = eye.rotation(a[0], a[1]);
        points.iter().map(|&(p, d)| (d - eye.turned(p, turn)).length_squared()).sum()
    };
    let step = 2.0 * limit / GAZE_SCAN as f64;
    let grid = (0..=GAZE_SCAN).map(|i| -limit + step * i as f64);
    let mut best = ([0.0, 0.0], err([0.0, 0.0]));
    for yaw in grid.clone() {
        for pitch in grid.clone() {
            let e = err([yaw, pitch]);
            if e < best.1 {
                best = ([yaw, pitch], e);
            }
        }
    }
    let (mut a, mut e) = best;
    let deg = 1f64.to_radians();
    for _ in 0..GAZE_STEPS {
        let (yaw_turn, pitch_turn) =
            (DQuat::from_rotation_y(a[0].to_radians()), DQuat::from_rotation_x(-a[1].to_radians()));
        let turn = yaw_turn * pitch_turn;
        // Normal equations of the linearised residual, 2×2.
        let (mut jtj, mut jtr) = ([0.0; 3], [0.0; 2]);
        for &(p, d) in points {
            let q = p - eye.centre;
            let r = d - eye.turned(p, turn);
            let dy = DVec3::Y.cross(turn * q) * deg;
            let dp = -(yaw_turn * DVec3::X.cross(pitch_turn * q)) * deg;
            jtj = [jtj[0] + dy.dot(dy), jtj[1] + dy.dot(dp), jtj[2] + dp.dot(dp)];
            jtr = [jtr[0] + dy.dot(r), jtr[1] + dp.dot(r)];
        }
        let det = jtj[0] * jtj[2] - jtj[1] * jtj[1];
        if det <= 0.0 {
            break;
        }
        let delta = [(jtj[2] * jtr[0] - jtj[1] * jtr[1]) / det, (jtj[0] * jtr[1] - jtj[1] * jtr[0]) / det];
        let mut scale = 1.0;
        let moved = loop {
            let next = [(a[0] + scale * delta[0]).clamp(-limit, limit), (a[1] + scale * delta[1]).clamp(-limit, limit)];
            let en = err(next);
            if en <= e {
                break Some((next, en));
            }
            scale /= 2.0;
            if scale < 1e-6 {
                break None;
            }
        };
        let Some((next, en)) = moved else { break };
        let size = (next[0] - a[0]).abs().max((next[1] - a[1]).abs());
        (a, e) = (next, en);
        if size < 1e-13 {
            break;
        }
    }
    a
}

/// An unknown's name: its muscle's, or the kind of the muscles moving together.
pub fn unknown_name(model: &FaceModel, muscles: &[usize]) -> String {
    match muscles {
        [one] => model.muscles[*one].name.clone(),
        more => model.muscles[more[0]].kind.clone(),
    }
}

/// Each unknown's fields: at rate 1, the sum of its muscles' unit fields; and at
/// rate −1 where that is not minus the first (it has a muscle not odd in k,
/// [`FaceModel::relax_fields`]; `None` for the others), the sum of its muscles'
/// fields at k = −1.
pub fn unknown_fields(model: &FaceModel, unknowns: &[Vec<usize>]) -> Vec<(SparseField, Option<SparseField>)> {
    let all = model.unit_fields();
    let relax = model.relax_fields();
    unknowns
        .iter()
        .map(|muscles| {
            let unit = summed(muscles.iter().flat_map(|&i| all[i].iter()));
            let relaxed = muscles.iter().any(|&i| relax[i].is_some()).then(|| {
                summed(muscles.iter().flat_map(|&i| match &relax[i] {
                    Some(field) => field.iter().collect::<Vec<_>>(),
                    None => all[i].iter().map(|(v, d)| (v, -d)).collect(),
                }))
            });
            (unit, relaxed)
        })
        .collect()
}

/// The field of `terms` (vertex, displacement), summed per vertex.
fn summed(terms: impl Iterator<Item = (u32, DVec3)>) -> SparseField {
    let mut terms: Vec<(u32, DVec3)> = terms.collect();
    terms.sort_by_key(|t| t.0);
    let mut field = SparseField::default();
    for run in terms.chunk_by(|a, b| a.0 == b.0) {
        field.vertices.push(run[0].0);
        field.displacement.push(run.iter().fold(DVec3::ZERO, |s, t| s + t.1));
    }
    field
}

/// Of `fields`, the indices of those that are not (numerically) a mix of earlier
/// ones: a column whose part orthogonal to the earlier kept ones is below 1e-5 of
/// its length is left out (pivoted Gram–Schmidt on the Gram matrix, by Cholesky).
pub fn independent(fields: &[&SparseField], vertices: usize) -> Vec<usize> {
    let g = gram(fields, vertices);
    let m = fields.len();
    let mut keep: Vec<usize> = Vec::new();
    // Rows of the Cholesky factor of the kept columns' Gram matrix.
    let mut l: Vec<Vec<f64>> = Vec::new();
    for i in 0..m {
        let row: Vec<f64> = (0..keep.len())
            .scan(Vec::new(), |done: &mut Vec<f64>, j| {
                let s = g[i * m + keep[j]] - (0..j).map(|k| done[k] * l[j][k]).sum::<f64>();
                done.push(s / l[j][j]);
                Some(s / l[j][j])
            })
            .collect();
        let pivot = g[i * m + i] - row.iter().map(|x| x * x).sum::<f64>();
        if g[i * m + i] > 0.0 && pivot > 1e-10 * g[i * m + i] {
            let mut r = row;
            r.push(pivot.sqrt());
            l.push(r);
            keep.push(i);
        }
    }
    keep
}

/// The minimum of `f` on [a, b] by golden-section search.
fn golden_section(mut a: f64, mut b: f64, mut f: impl FnMut(f64) -> Result<f64>) -> Result<f64> {
    let r = (5f64.sqrt() - 1.0) / 2.0;
    let (mut c, mut d) = (b - r * (b - a), a + r * (b - a));
    let (mut fc, mut fd) = (f(c)?, f(d)?);
    for _ in 0..JAW_STEPS {
        if fc <= fd {
            (b, d, fd) = (d, c, fc);
            c = b - r * (b - a);
            fc = f(c)?;
        } else {
            (a, c, fc) = (c, d, fd);
            d = a + r * (b - a);
            fd = f(d)?;
        }
    }
    Ok(if fc <= fd { c } else { d })
}

/// The Gram matrix Gᵢⱼ = Σ_v fᵢ(v)·fⱼ(v), row-major.
fn gram(fields: &[&SparseField], vertices: usize) -> Vec<f64> {
    let m = fields.len();
    let mut g = vec![0.0; m * m];
    let mut dense = vec![DVec3::ZERO; vertices];
    for i in 0..m {
        fields[i].iter().for_each(|(v, d)| dense[v as usize] = d);
        for j in i..m {
            let s: f64 = fields[j].iter().map(|(v, d)| d.dot(dense[v as usize])).sum();
            g[i * m + j] = s;
            g[j * m + i] = s;
        }
        fields[i].iter().for_each(|(v, _)| dense[v as usize] = DVec3::ZERO);
    }
    g
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Bound {
    Lower,
    Upper,
    Free,
}

/// min ½ xᵀGx − bᵀx subject to the bounds, by the bounded-variable active-set
/// method (Stark and Parker 1995) on the normal equations. `names` name the
/// unknowns in the error raised when free ones are linearly dependent.
pub fn bounded_least_squares(g: &[f64], b: &[f64], bounds: &[(f64, f64)], names: &[&str]) -> Result<Vec<f64>> {
    let m = b.len();
    let mut x: Vec<f64> = bounds.iter().map(|&(lo, hi)| 0f64.clamp(lo, hi)).collect();
    let mut state: Vec<Bound> = bounds
        .iter()
        .zip(&x)
        .map(|(&(lo, hi), &xi)| match () {
            _ if xi == lo => Bound::Lower,
            _ if xi == hi => Bound::Upper,
            _ => Bound::Free,
        })
        .collect();
    let scale = b.iter().fold(0f64, |s, v| s.max(v.abs())).max(f64::MIN_POSITIVE);
    let tol = 1e-13 * scale;
    for _ in 0..MAX_STEPS {
        // Solve on the free set, stepping back to the box as often as it leaves it.
        loop {
            let free: Vec<usize> = (0..m).filter(|&i| state[i] == Bound::Free).collect();
            if free.is_empty() {
                break;
            }
            let z = free_solution(g, b, &x, &free, names)?;
            let mut alpha = 1.0;
            let mut hit = None;
            for (&i, &zi) in free.iter().zip(&z) {
                let (lo, hi) = bounds[i];
                let (step, side) = match () {
                    _ if zi < lo => ((x[i] - lo) / (x[i] - zi), Bound::Lower),
                    _ if zi > hi => ((hi - x[i]) / (zi - x[i]), Bound::Upper),
                    _ => continue,
                };
                if step < alpha {
                    (alpha, hit) = (step.max(0.0), Some((i, side)));
                }
            }
            for (&i, &zi) in free.iter().zip(&z) {
                x[i] += alpha * (zi - x[i]);
            }
            let Some((i, side)) = hit else { break };
            state[i] = side;
            x[i] = if side == Bound::Lower { bounds[i].0 } else { bounds[i].1 };
            for &i in &free {
                let (lo, hi) = bounds[i];
                let span = (hi - lo).abs().max(1.0);
                if x[i] <= lo + 1e-14 * span {
                    (x[i], state[i]) = (lo, Bound::Lower);
                } else if x[i] >= hi - 1e-14 * span {
                    (x[i], state[i]) = (hi, Bound::Upper);
                }
            }
        }
        // The bound variable whose gradient most wants it back inside, if any.
        let w = |i: usize| b[i] - (0..m).map(|j| g[i * m + j] * x[j]).sum::<f64>();
        let pick = (0..m)
            .filter(|&i| bounds[i].0 < bounds[i].1)
            .filter_map(|i| match state[i] {
                Bound::Lower if w(i) > tol => Some((i, w(i))),
                Bound::Upper if w(i) < -tol => Some((i, -w(i))),
                _ => None,
            })
            .max_by(|a, b| a.1.total_cmp(&b.1));
        match pick {
            Some((i, _)) => state[i] = Bound::Free,
            None => return Ok(x),
        }
    }
    Err(Error::input("solve", format!("the bounded least squares did not settle in {MAX_STEPS} steps")))
}

/// [`bounded_least_squares`] with, for each of `pairs` (a lid unknown's contracting
/// and relaxing parts, both bounded below by 0), at most one of the two non-zero.
/// Where the box's solution has both, the problem is solved again with the relaxing
/// part held at 0, then with the contracting part held at 0 (depth first, branch and
/// bound: a box solution is a lower bound on its branches' objective, so a branch
/// whose box solution is no better than the best found is not followed). A solution
/// replaces the best found only when its objective is lower by more than 1e-12 of
/// it, so on a tie the contracting part is kept.
pub fn one_sign_least_squares(
    g: &[f64],
    b: &[f64],
    bounds: &[(f64, f64)],
    pairs: &[(usize, usize)],
    names: &[&str],
) -> Result<Vec<f64>> {
    let mut best: Option<(f64, Vec<f64>)> = None;
    let mut solves = 0;
    let mut open = vec![bounds.to_vec()];
    // A stack: the branch holding the relaxing part is pushed last, so taken first.
    while let Some(bounds) = open.pop() {
        solves += 1;
        if solves > SIGN_SOLVES {
            return Err(Error::input(
                "solve",
                format!("the lid parts' signs did not settle in {SIGN_SOLVES} bounded solves"),
            ));
        }
        let x = bounded_least_squares(g, b, &bounds, names)?;
        let m = b.len();
        let f: f64 = (0..m).map(|i| x[i] * (0.5 * (0..m).map(|j| g[i * m + j] * x[j]).sum::<f64>() - b[i])).sum();
        if best.as_ref().is_some_and(|(fb, _)| f >= fb - 1e-12 * fb.abs()) {
            continue;
        }
        match pairs.iter().find(|&&(c, r)| x[c] > 0.0 && x[r] > 0.0) {
            None => best = Some((f, x)),
            Some(&(c, r)) => {
                for held in [c, r] {
                    let mut branch = bounds.clone();
                    branch[held] = (0.0, 0.0);
                    open.push(branch);
                }
            }
        }
    }
    Ok(best.expect("the first box solution is a branch or the best").1)
}

/// The free variables' solution of G x = b with the bound ones held, by Cholesky
/// with one step of iterative refinement.
fn free_solution(g: &[f64], b: &[f64], x: &[f64], free: &[usize], names: &[&str]) -> Result<Vec<f64>> {
    let m = b.len();
    let n = free.len();
    let rhs: Vec<f64> = free
        .iter()
        .map(|&i| b[i] - (0..m).filter(|j| !free.contains(j)).map(|j| g[i * m + j] * x[j]).sum::<f64>())
        .collect();
    let a: Vec<f64> = free.iter().flat_map(|&i| free.iter().map(move |&j| g[i * m + j])).collect();
    let l = cholesky(&a, n).map_err(|k| {
        Error::input(
            "solve",
            format!(
                "muscle `{}` moves the skin as a mix of the others being solved for, so its rate is not \
                 determined; leave it out (--muscles) or solve for fewer muscles",
                names[free[k]]
            ),
        )
    })?;
    let mut z = cholesky_solve(&l, n, &rhs);
    let r: Vec<f64> = (0..n).map(|i| rhs[i] - (0..n).map(|j| a[i * n + j] * z[j]).sum::<f64>()).collect();
    let dz = cholesky_solve(&l, n, &r);
    z.iter_mut().zip(dz).for_each(|(zi, d)| *zi += d);
    Ok(z)
}

/// The lower-triangular Cholesky factor of the n×n matrix `a`; `Err(k)` when pivot
/// k is not clearly positive (the matrix is singular or nearly so).
pub(crate) fn cholesky(a: &[f64], n: usize) -> std::result::Result<Vec<f64>, usize> {
    let largest = (0..n).map(|i| a[i * n + i]).fold(0f64, f64::max);
    let mut l = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..=i {
            let s: f64 = a[i * n + j] - (0..j).map(|k| l[i * n + k] * l[j * n + k]).sum::<f64>();
            if i == j {
                if s <= 1e-12 * largest || s <= 0.0 {
                    return Err(i);
                }
                l[i * n + i] = s.sqrt();
            } else {
                l[i * n + j] = s / l[j * n + j];
            }
        }
    }
    Ok(l)
}

pub(crate) fn cholesky_solve(l: &[f64], n: usize, b: &[f64]) -> Vec<f64> {
    let mut y = vec![0.0; n];
    for i in 0..n {
        y[i] = (b[i] - (0..i).map(|k| l[i * n + k] * y[k]).sum::<f64>()) / l[i * n + i];
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        x[i] = (y[i] - (i + 1..n).map(|k| l[k * n + i] * x[k]).sum::<f64>()) / l[i * n + i];
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_unbounded_solution_is_the_normal_equations() {
        // G = [[2, 1], [1, 3]], b = [3, 5]: x = G⁻¹ b = [4/5, 7/5] (by hand: det 5).
        let g = [2.0, 1.0, 1.0, 3.0];
        let x = bounded_least_squares(&g, &[3.0, 5.0], &[(-10.0, 10.0); 2], &["a", "b"]).unwrap();
        assert!((x[0] - 0.8).abs() < 1e-14 && (x[1] - 1.4).abs() < 1e-14, "{x:?}");
    }

    #[test]
    fn bounds_bind_and_the_rest_re_solves() {
        // Same G, b; x₁ ≤ 1 binds: x₀ = (3 − 1·1)/2 = 1; the gradient at x₁ wants more.
        let g = [2.0, 1.0, 1.0, 3.0];
        let x = bounded_least_squares(&g, &[3.0, 5.0], &[(-10.0, 10.0), (0.0, 1.0)], &["a", "b"]).unwrap();
        assert!((x[0] - 1.0).abs() < 1e-14 && x[1] == 1.0, "{x:?}");
        // Non-negative: b = [−1, 5] → unconstrained x₀ = (−3 − 5)/5 < 0 binds at 0,
        // then x₁ = 5/3.
        let x = bounded_least_squares(&g, &[-1.0, 5.0], &[(0.0, 10.0); 2], &["a", "b"]).unwrap();
        assert!(x[0] == 0.0 && (x[1] - 5.0 / 3.0).abs() < 1e-14, "{x:?}");
    }

    #[test]
    fn dependent_unknowns_are_named() {
        // Two identical columns: G singular.
        let g = [1.0, 1.0, 1.0, 1.0];
        let err = bounded_least_squares(&g, &[1.0, 1.0], &[(-1.0, 1.0); 2], &["upper_lid", "levator"]).unwrap_err();
        assert!(err.to_string().contains("`levator`"), "{err}");
    }

    #[test]
    fn a_lid_rate_is_one_sign_of_two_parts() {
        // Two parts of one lid unknown in the plane: contracting f₊ = (1, 0), relaxing
        // f₋ = (−1, 1); G = [[1, −1], [−1, 2]], b = (f₊·t, f₋·t), G⁻¹ = [[2, 1], [1, 1]].
        let (g, pair, names) = ([1.0, -1.0, -1.0, 2.0], [(0, 1)], ["lid", "lid (k < 0)"]);
        let solve = |g: &[f64], b: [f64; 2], want: [f64; 2]| {
            let x = one_sign_least_squares(g, &b, &[(0.0, 1.0); 2], &pair, &names).unwrap();
            // One part exactly 0, the other the hand-computed value.
            assert!(x.iter().zip(want).all(|(x, w)| if w == 0.0 { *x == 0.0 } else { (x - w).abs() < 1e-15 }), "{x:?}");
        };
        // t = 0.4 f₋, a rate of −0.4: the box's solution G⁻¹ b = (0, 0.4) already.
        solve(&g, [-0.4, 0.8], [0.0, 0.4]);
        // t = (0, 1): the box's solution (1, 1) is both at once; held to one sign,
        // c = 0 leaves |t|² = 1, r = (f₋·t)/|f₋|² = 1/2 leaves 1/2: the relaxing wins.
        solve(&g, [0.0, 1.0], [0.0, 0.5]);
        // f₊ = (1, 1), f₋ = (−1, 1), t = (0, 1): box (1/2, 1/2); each sign alone
        // leaves 1/2 (c = r = 1/2): a tie keeps the contracting part.
        solve(&[2.0, 0.0, 0.0, 2.0], [1.0, 1.0], [0.5, 0.0]);
    }

    #[test]
    fn a_negative_lid_rate_is_recovered_exactly() {
        use crate::input::{facs::Facs, mesh::Mesh, rig};
        let model =
            rig::resolve(&rig::RigFile::builtin(), "built-in rig", &Mesh::builtin_head(), &Facs::builtin()).unwrap();
        let at = |name: &str| model.muscle_index(name).unwrap();
        // The upper lid relaxed beside the levator (the two lift the lid along one
        // surface, with another push out of the face), the lower lid and a cheek.
        let truth = [
            (at("orbicularis_oculi_upper_L"), -0.3, (-0.5, 1.0)),
            (at("levator_palpebrae_superioris_L"), 0.1, (0.0, 0.5)),
            (at("orbicularis_oculi_lower_L"), 0.2, (-0.5, 1.0)),
            (at("zygomaticus_major_L"), -0.15, (-0.2, 0.3)),
        ];
        let mut pose = Pose::neutral(&model);
        truth.iter().for_each(|&(m, k, _)| pose.contraction[m] = k);
        let problem = Problem {
            unknowns: truth.iter().map(|t| vec![t.0]).collect(),
            bounds: truth.iter().map(|t| t.2).collect(),
            jaw: None,
            gaze: [false; 2],
        };
        let s = solve(&model, &model.displacements(&pose), &problem).unwrap();
        for (&(m, k, _), got) in truth.iter().zip(&s.rates) {
            assert!((got - k).abs() < 1e-9, "{}: {got} vs {k}", model.muscles[m].name);
        }
        let left = s.residual.iter().map(|r| r.length()).fold(0.0, f64::max);
        assert!(left < 1e-12, "residual {left}");
    }

    #[test]
    fn golden_section_finds_a_parabola_s_vertex() {
        let x = golden_section(-1.0, 3.0, |t| Ok((t - 1.234_567).powi(2))).unwrap();
        assert!((x - 1.234_567).abs() < 1e-7, "{x}");
    }
}
