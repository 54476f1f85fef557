//! Where the mesh joins what the template keeps apart, and the weight maps relaxed
//! across it. The built-in head's lips are two surfaces with the mouth's slit
//! between them, and its jaw region steps from the upper lip (0) to the lower lip
//! (1) across the slit. A mesh whose lips are one surface (a closed mouth, as
//! MediaPipe's face mesh) carries that step across one row of triangles: the jaw's
//! thrust and sideways turn shear the row by the jaw's whole motion, and the
//! corners' triangles turn over. An edge of the mesh *joins* when its two ends land
//! on the fitted template farther apart along the template's surface than
//! [`JOIN_RATIO`] times the edge; the weights within a reach of a joining edge are
//! solved again so that, as nearly as least squares allows, no joining edge steps
//! and every other edge keeps the template's slope (up to [`KEPT_SLOPE`]): the
//! step becomes a slope over that reach, and the jaw region's own shape there
//! stays. The template's own edge is a join too: where the mesh goes on past it
//! (a neck cut lower than the template's, under a chin where the jaw region is
//! still 0.5–0.7), the mesh's vertices beyond the template's reach
//! carry nothing (0), and the weights step from the template's edge to 0 across one
//! row of triangles, which the jaw's drop turns over; relaxed, the weights fall
//! from the template's edge to 0 over the reach beyond it. The vertices on the
//! template keep what they sampled there: a remesh whose neck ring lies a little
//! past the template's keeps the jaw region's own falloff under the chin. On a mesh
//! that joins nothing and lies within the template (the built-in head, any mesh
//! that keeps the slit open) the weights stay as sampled.

use glam::DVec3;
use rayon::prelude::*;

use super::closest::Hit;
use crate::input::mesh::{shortest_paths, vertex_neighbours};

/// An edge joins when its ends lie farther apart along the template than this many
/// times its length. A coarse mesh's edge across a fold the template resolves (the
/// lips' roll, a nostril's rim, the lid's crease) lands up to about 4 times its
/// length apart along the template and joins nothing; closed lips land farther.
pub const JOIN_RATIO: f64 = 4.0;
/// The reach of the relaxation about a joining edge, as a share of the head's
/// height (16 mm on a 315 mm head).
pub const JOIN_REACH: f64 = 0.05;
/// The most passes of the relaxation; it stops sooner when no weight changes by
/// more than [`SETTLED`].
const MAX_PASSES: usize = 20_000;
/// Successive over-relaxation's factor ω (Young 1950): each pass moves a weight
/// ω times the way to the mean of its neighbours' weights plus the differences
/// their edges keep, which converges to the same solution for any ω in (0, 2),
/// in far fewer passes than Gauss–Seidel's ω = 1 on a fine mesh, whose reach
/// spans many rows of vertices.
const OVER_RELAXATION: f64 = 1.9;
const SETTLED: f64 = 1e-9;
/// The steepest slope of the template's weights an edge within the reach keeps, as
/// a share of a unit step spread over the reach: steeper slopes (the lower lip's
/// rise from the slit on the template's fine rows) are cut to it, so the slope and
/// the step spread beside it together stay under what the jaw's thrust and
/// sideways turn fold (MediaPipe's closed lips: with slopes cut at 1, AU30 turns 2
/// triangles over; uncut, AU30 and AU29 turn 7).
const KEPT_SLOPE: f64 = 0.5;

/// The mesh's vertices whose weights are relaxed, and its edges.
pub struct Joins {
    /// Per mesh vertex, whether its weight is relaxed: within the reach of an edge
    /// joining two points of the template, or off the template within the reach of
    /// its edge.
    pub free: Vec<bool>,
    /// Per free vertex, its neighbours and the largest difference of the sampled
    /// weights each edge keeps (0 across a joining edge).
    edges: Vec<(u32, Vec<(u32, f64)>)>,
}

impl Joins {
    /// The joins of the mesh (`positions`, skin `triangles`, each vertex's `hits` on
    /// the fitted template: `fitted` positions, `template` triangles), relaxed
    /// within `reach` (mesh units).
    pub fn new(
        hits: &[Option<Hit>],
        fitted: &[DVec3],
        template: &[[u32; 3]],
        positions: &[DVec3],
        triangles: &[[u32; 3]],
        reach: f64,
    ) -> Joins {
        let t_neighbours = vertex_neighbours(template, fitted.len(), |_| true);
        let neighbours = vertex_neighbours(triangles, positions.len(), |_| true);
        let corners = |h: &Hit| template[h.triangle as usize].map(|c| (c, fitted[c as usize].distance(h.point)));
        // Whether an edge between two points of the template joins.
        let apart = |a: usize, b: u32| {
            let (Some(ha), Some(hb)) = (hits[a], hits[b as usize]) else { return false };
            if ha.triangle == hb.triangle {
                return false;
            }
            let bound = JOIN_RATIO * positions[a].distance(positions[b as usize]);
            // Triangles that share an edge are neighbours on the template's surface:
            // the way between the two points is the straight one across that edge,
            // not round by a corner (on a mesh finer than the template, far the
            // longer). Triangles that share only a corner (the lips' at the mouth's
            // corner) are measured round it.
            let (ta, tb) = (template[ha.triangle as usize], template[hb.triangle as usize]);
            if ta.iter().filter(|c| tb.contains(c)).count() == 2 && ha.point.distance(hb.point) <= bound {
                return false;
            }
            let goal = corners(&hb);
            let mut apart = true;
            let edges = |v: u32| t_neighbours[v as usize].iter().copied();
            shortest_paths(fitted, edges, &corners(&ha), bound, |v, d, _| {
                let met = goal.iter().any(|&(c, to)| c == v && d + to <= bound);
                apart &= !met;
                met
            });
            apart
        };
        // Each edge once (from its lower end), those that join.
        let joined: ahash::AHashSet<(u32, u32)> = (0..positions.len())
            .into_par_iter()
            .flat_map_iter(|a| {
                neighbours[a]
                    .iter()
                    .filter(move |&&b| b as usize > a)
                    .filter(move |&&b| apart(a, b))
                    .map(move |&b| (a as u32, b))
                    .collect::<Vec<_>>()
            })
            .collect::<Vec<_>>()
            .into_iter()
            .collect();
        let ends: Vec<(u32, f64)> = joined.iter().flat_map(|&(a, b)| [(a, 0.0), (b, 0.0)]).collect();
        let off = |v: u32| hits[v as usize].is_none();
        // The template's edge: the mesh's vertices off the template beside one on it.
        let past: Vec<(u32, f64)> = (0..positions.len() as u32)
            .filter(|&v| off(v) && neighbours[v as usize].iter().any(|&n| !off(n)))
            .map(|v| (v, 0.0))
            .collect();
        let mut free = vec![false; positions.len()];
        let mut mark = |v: u32, _: f64, _: Option<u32>| {
            free[v as usize] = true;
            false
        };
        shortest_paths(positions, |v| neighbours[v as usize].iter().copied(), &ends, reach, &mut mark);
        let beyond = |v: u32| neighbours[v as usize].iter().copied().filter(move |&n| off(n));
        shortest_paths(positions, beyond, &past, reach, &mut mark);
        let steepest = KEPT_SLOPE / reach;
        let edges = (0..positions.len() as u32)
            .filter(|&v| free[v as usize])
            .map(|v| {
                let most = |n: u32| {
                    let joins = joined.contains(&(v.min(n), v.max(n)));
                    if joins {
                        0.0
                    } else {
                        steepest * positions[v as usize].distance(positions[n as usize])
                    }
                };
                (v, neighbours[v as usize].iter().map(|&n| (n, most(n))).collect())
            })
            .collect();
        Joins { free, edges }
    }

    /// `sampled` (one weight per mesh vertex, None off the template) with each free
    /// vertex's weight solved so that along every edge at it the weights differ as
    /// the sampled ones do (cut to [`KEPT_SLOPE`]), and across a joining edge and an
    /// edge off the template by nothing, as nearly as least squares allows (the
    /// others kept; successive over-relaxation to convergence). The step a join
    /// carries is spread over the reach, and the template's slopes there are kept
    /// (the jaw region's falloff down the chin, the still upper lip's edge); where
    /// nothing joins, the weights stay as sampled. A vertex off the template counts
    /// as 0, as the rig reads a vertex a weight map does not list; within the reach
    /// of the template's edge it takes the blend of its neighbours.
    pub fn relax(&self, sampled: Vec<Option<f64>>) -> Vec<Option<f64>> {
        let mut values = sampled.clone();
        // Per free vertex, its neighbours and the difference each edge keeps.
        let edges: Vec<(usize, Vec<(usize, f64)>)> = self
            .edges
            .iter()
            .map(|(v, near)| {
                let v = *v as usize;
                values[v] = Some(values[v].unwrap_or(0.0));
                let kept = |n: usize, most: f64| match (sampled[v], sampled[n]) {
                    (Some(x), Some(y)) => (x - y).min(most).max(-most),
                    _ => 0.0,
                };
                (v, near.iter().map(|&(n, most)| (n as usize, kept(n as usize, most))).collect())
            })
            .collect();
        for _ in 0..MAX_PASSES {
            let mut change = 0.0f64;
            for (v, near) in &edges {
                let total: f64 = near.iter().map(|&(n, d)| values[n].unwrap_or(0.0) + d).sum();
                let old = values[*v].unwrap_or(0.0);
                let step = OVER_RELAXATION * (total / near.len().max(1) as f64 - old);
                change = change.max(step.abs());
                values[*v] = Some(old + step);
            }
            if change <= SETTLED {
                break;
            }
        }
        values
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::closest::Surface;

    /// A strip of `n` × 3 vertices, 1 apart in x and y, at height z.
    fn grid(n: u32, rows: u32, y0: f64, z: f64) -> Sheet {
        let p = (0..rows).flat_map(|j| (0..n).map(move |i| DVec3::new(i as f64, y0 + j as f64, z))).collect();
        let mut t = Vec::new();
        for j in 0..rows - 1 {
            for i in 0..n - 1 {
                let v = j * n + i;
                t.extend([[v, v + 1, v + n], [v + 1, v + n + 1, v + n]]);
            }
        }
        (p, t)
    }

    /// The template: two sheets, y 0..2 (weight 0) and y 3..5 (weight 1), apart
    /// along a slit, joined far away by a wall down at z = -20. The mesh: one sheet
    /// y 0..5 across the slit.
    /// Positions and triangles.
    type Sheet = (Vec<DVec3>, Vec<[u32; 3]>);

    fn slit() -> (Sheet, Vec<f64>, Sheet) {
        let n = 12;
        let (mut tp, mut tt) = grid(n, 3, 0.0, 0.0);
        let (up, ut) = grid(n, 3, 3.0, 0.0);
        let off = tp.len() as u32;
        tp.extend(up);
        tt.extend(ut.iter().map(|t| t.map(|v| v + off)));
        // The wall: from the lower sheet's row y = 2 down and back up to y = 3.
        let wall: Vec<DVec3> = (0..n).map(|i| DVec3::new(i as f64, 2.5, -20.0)).collect();
        let w0 = tp.len() as u32;
        tp.extend(wall);
        for i in 0..n - 1 {
            let (a, b) = (2 * n + i, off + i);
            tt.extend([
                [a, a + 1, w0 + i],
                [a + 1, w0 + i + 1, w0 + i],
                [w0 + i, w0 + i + 1, b],
                [w0 + i + 1, b + 1, b],
            ]);
        }
        let weight: Vec<f64> = (0..tp.len() as u32).map(|v| if v >= off && v < w0 { 1.0 } else { 0.0 }).collect();
        ((tp, tt), weight, grid(n, 6, 0.0, 0.0))
    }

    fn carried(
        template: &[DVec3],
        tt: &[[u32; 3]],
        weight: &[f64],
        mesh: &[DVec3],
        mt: &[[u32; 3]],
    ) -> (Joins, Vec<f64>) {
        let (joins, relaxed) = carried_within(template, tt, weight, mesh, mt, 10.0);
        (joins, relaxed.into_iter().map(|w| w.expect("on the template")).collect())
    }

    /// [`carried`] with the mesh's vertices matched within `reach` of the template.
    fn carried_within(
        template: &[DVec3],
        tt: &[[u32; 3]],
        weight: &[f64],
        mesh: &[DVec3],
        mt: &[[u32; 3]],
        reach: f64,
    ) -> (Joins, Vec<Option<f64>>) {
        let surface = Surface::new(template.to_vec(), tt.to_vec());
        let hits: Vec<Option<Hit>> = mesh.iter().map(|&p| surface.closest(p, reach)).collect();
        let sampled = hits
            .iter()
            .map(|h| h.map(|h| (0..3).map(|k| weight[tt[h.triangle as usize][k] as usize] * h.bary[k]).sum()))
            .collect();
        let joins = Joins::new(&hits, template, tt, mesh, mt, 1.5);
        let relaxed = joins.relax(sampled);
        (joins, relaxed)
    }

    #[test]
    fn a_mesh_past_the_templates_edge_gets_a_slope_to_nothing() {
        // The template: a sheet y 0..2 with weight 1 up to its edge. The mesh goes
        // on to y = 7; its rows past y = 2 lie beyond the reach (0.5) and carry 0.
        let n = 12;
        let (tp, tt) = grid(n, 3, 0.0, 0.0);
        let weight = vec![1.0; tp.len()];
        let (mp, mt) = grid(n, 8, 0.0, 0.0);
        let (joins, w) = carried_within(&tp, &tt, &weight, &mp, &mt, 0.5);
        let at = |i: u32, j: u32| w[(j * n + i) as usize];
        for i in 0..n {
            let column: Vec<f64> = (0..8).map(|j| at(i, j).unwrap_or(0.0)).collect();
            // Rows 0–2, on the template, keep what they sampled; rows 3 and 4, off
            // it within the relaxation's reach (1.5) of row 3, are free; row 5 on,
            // past the reach, listed as nothing.
            assert!((0..3).all(|j| at(i, j) == Some(1.0)), "{column:?}");
            assert!((5..8).all(|j| at(i, j).is_none()), "{column:?}");
            assert!(column.windows(2).all(|p| p[1] <= p[0] + 1e-9), "monotone: {column:?}");
            assert!(column.windows(2).all(|p| p[0] - p[1] <= 0.5), "no step over 1/2: {column:?}");
        }
        // Away from the strip's ends, close to linear from 1 (row 2) to 0 (row 5).
        for j in 3..5 {
            let mid = at(5, j).expect("free");
            assert!((mid - (1.0 - (j - 2) as f64 / 3.0)).abs() < 0.05, "row {j}: {mid}");
        }
        assert_eq!(joins.free.iter().filter(|&&f| f).count(), 2 * n as usize);
    }

    #[test]
    fn a_join_and_the_templates_edge_relax_together() {
        // The slit's template, and a mesh across it that goes on past the upper
        // sheet's edge (y = 5) to y = 10: the rows y = 6 on are off the template
        // (reach 0.5). Rows 1–4 are freed by the slit's join, rows 6 and 7 by the
        // edge; row 5 is kept at its sampled 1, row 8 on carries nothing.
        let ((tp, tt), weight, _) = slit();
        let n = 12;
        let (mp, mt) = grid(n, 11, 0.0, 0.0);
        let (joins, w) = carried_within(&tp, &tt, &weight, &mp, &mt, 0.5);
        for i in 0..n {
            let column: Vec<f64> = (0..11).map(|j| w[(j * n + i) as usize].unwrap_or(0.0)).collect();
            assert_eq!(column[0], 0.0, "{column:?}");
            assert_eq!(column[5], 1.0, "{column:?}");
            assert!((8..11).all(|j| w[(j * n + i) as usize].is_none()), "{column:?}");
            assert!(column[..6].windows(2).all(|p| p[1] >= p[0] - 1e-9), "rising to the edge: {column:?}");
            assert!(column[5..].windows(2).all(|p| p[1] <= p[0] + 1e-9), "falling past it: {column:?}");
            assert!(column.windows(2).all(|p| (p[1] - p[0]).abs() <= 0.5), "no step over 1/2: {column:?}");
        }
        assert_eq!(joins.free.iter().filter(|&&f| f).count(), 6 * n as usize);
    }

    #[test]
    fn a_mesh_across_the_slit_gets_a_slope_not_a_step() {
        let ((tp, tt), weight, (mp, mt)) = slit();
        let (joins, w) = carried(&tp, &tt, &weight, &mp, &mt);
        let n = 12;
        // Sampled, the rows y = 2 and y = 3 carry 0 and 1: a step of 1 across an
        // edge of 1. Relaxed, the column's weights rise monotonically from 0 to 1
        // and no edge steps by more than half of it.
        for i in 0..n {
            let column: Vec<f64> = (0..6).map(|j| w[(j * n + i) as usize]).collect();
            assert_eq!(column[0], 0.0, "outside the reach, kept: {column:?}");
            assert_eq!(column[5], 1.0, "{column:?}");
            assert!(column.windows(2).all(|p| p[1] >= p[0] - 1e-9), "monotone: {column:?}");
            assert!(column.windows(2).all(|p| p[1] - p[0] <= 0.5), "no step over 1/2: {column:?}");
        }
        // Rows 1..4 are free, rows 0 and 5 kept at 0 and 1; away from the strip's
        // ends the harmonic blend is close to linear across it: row j near j / 5.
        for j in 1..5 {
            let mid = w[(j * n + 5) as usize];
            assert!((mid - j as f64 / 5.0).abs() < 0.05, "row {j}: {mid}");
        }
        assert!(joins.free.iter().filter(|&&f| f).count() == 4 * n as usize);
    }

    /// The slit's step with a bump of `height` on the lower sheet's middle row
    /// (x 4..=7), relaxed: the bump's rise on the mesh's row 1, which the reach
    /// frees (the mean over the bump's columns less that over columns 1, 2, 9, 10).
    fn bump_kept(height: f64) -> f64 {
        let ((tp, tt), step, (mp, mt)) = slit();
        let n = 12;
        let bump = |v: usize| if v / n as usize == 1 && (4..=7).contains(&(v % n as usize)) { height } else { 0.0 };
        let weight: Vec<f64> = step.iter().enumerate().map(|(v, w)| w + bump(v)).collect();
        let (joins, w) = carried(&tp, &tt, &weight, &mp, &mt);
        assert!(joins.free[n as usize + 5]);
        let mean = |cols: &[usize]| cols.iter().map(|&i| w[n as usize + i]).sum::<f64>() / cols.len() as f64;
        mean(&[4, 5, 6, 7]) - mean(&[1, 2, 9, 10])
    }

    #[test]
    fn the_templates_slopes_are_kept_across_the_reach_up_to_the_steepest() {
        // A bump of 0.2 inside the reach, whose edges rise 0.2 (under the steepest
        // kept, KEPT_SLOPE / reach = 1/3 per unit): kept, where the harmonic blend
        // of the rows outside the reach (no bump) would flatten it to nothing.
        let kept = bump_kept(0.2);
        assert!((kept - 0.2).abs() < 0.05, "{kept}");
        // A bump of 1 rises faster than a join's step spread over the reach could
        // turn over: each edge keeps at most a third of it, the row under half.
        let steep = bump_kept(1.0);
        assert!(steep > 0.2 && steep < 0.5, "{steep}");
    }

    #[test]
    fn the_template_on_itself_joins_nothing() {
        let ((tp, tt), weight, _) = slit();
        let (joins, w) = carried(&tp, &tt, &weight, &tp, &tt);
        assert!(joins.free.iter().all(|&f| !f));
        assert_eq!(w, weight);
    }
}
