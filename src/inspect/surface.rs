//! Skin surface metrics: triangles (quads split as fans, like [`Mesh::triangles`]),
//! interior edges with their rest dihedral angles, the visible-skin / inner-surface
//! split, and per shape the inverted triangles, creases and largest displacement.

use std::collections::HashMap;

use glam::DVec3;
use serde::Serialize;

use crate::input::mesh::Mesh;

/// The skin's triangles and interior edges, computed once per mesh.
#[derive(Debug, Clone)]
pub struct Surface {
    /// Triangles of the skin faces (fans).
    pub triangles: Vec<[u32; 3]>,
    /// Per triangle: `true` when it is not seen from outside at rest (see [`classify_hidden`]).
    pub hidden: Vec<bool>,
    /// Per triangle: `true` on an inner surface: hidden, or on the rim (sharing a
    /// vertex with a hidden triangle), where the surface turns inwards.
    pub inner: Vec<bool>,
    /// Interior edges: (vertex a, vertex b, triangle left, triangle right).
    pub edges: Vec<Edge>,
    /// Rest normals of the triangles (unit; zero for degenerate ones).
    rest_normals: Vec<DVec3>,
    /// Rest signed dihedral angle of every edge, radians.
    rest_dihedral: Vec<f64>,
}

/// An interior edge shared by exactly two triangles.
#[derive(Debug, Clone, Copy)]
pub struct Edge {
    /// End vertices, `a < b`.
    pub a: u32,
    /// End vertices, `a < b`.
    pub b: u32,
    /// The two triangles.
    pub t: [u32; 2],
}

/// Surface figures of one displacement field.
#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq)]
pub struct SurfaceFigures {
    /// Triangles of the visible skin whose normal turns more than 90° from rest.
    pub inverted_visible: usize,
    /// The same on inner surfaces (mouth cavity, lid rims, nostrils).
    pub inverted_inner: usize,
    /// A vertex of the visible triangle that turned furthest, when one inverted.
    pub inverted_visible_vertex: Option<u32>,
    /// Largest change of an interior edge's dihedral angle, degrees.
    pub crease_max_deg: f64,
    /// 99.9th percentile (nearest rank) of the dihedral changes, degrees.
    pub crease_p999_deg: f64,
    /// A vertex of the edge with the largest crease.
    pub crease_vertex: u32,
    /// Largest displacement of a skin vertex, mesh units.
    pub max_displacement: f64,
    /// Where: the vertex.
    pub max_vertex: u32,
}

fn normal(p: &[DVec3], t: [u32; 3]) -> DVec3 {
    let [a, b, c] = t.map(|i| p[i as usize]);
    (b - a).cross(c - a).normalize_or_zero()
}

/// Signed dihedral angle at edge `e`: the angle between the two triangle normals,
/// positive when the surface folds towards its normals.
fn dihedral(p: &[DVec3], normals: &[DVec3], e: &Edge) -> f64 {
    let (n1, n2) = (normals[e.t[0] as usize], normals[e.t[1] as usize]);
    let axis = (p[e.b as usize] - p[e.a as usize]).normalize_or_zero();
    n1.cross(n2).dot(axis).atan2(n1.dot(n2))
}

impl Surface {
    /// The skin of `mesh` (the `skin` group; all faces when there is none), with the
    /// inner surfaces classified on `rest`.
    pub fn of_skin(mesh: &Mesh) -> Surface {
        let triangles: Vec<[u32; 3]> = mesh.triangles().into_iter().filter(|t| is_skin(mesh, t[0])).collect();
        let hidden = classify_hidden(mesh, &triangles);
        Surface::new(&mesh.positions, triangles, hidden)
    }

    /// A surface from triangles with a given hidden/visible split.
    pub fn new(rest: &[DVec3], triangles: Vec<[u32; 3]>, hidden: Vec<bool>) -> Surface {
        let mut touches_hidden = vec![false; rest.len()];
        for (t, h) in triangles.iter().zip(&hidden) {
            if *h {
                for &v in t {
                    touches_hidden[v as usize] = true;
                }
            }
        }
        let inner = triangles.iter().map(|t| t.iter().any(|&v| touches_hidden[v as usize])).collect();
        let mut by_edge: HashMap<(u32, u32), Vec<u32>> = HashMap::new();
        for (i, t) in triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                by_edge.entry((a.min(b), a.max(b))).or_default().push(i as u32);
            }
        }
        let mut edges: Vec<Edge> = by_edge
            .into_iter()
            .filter(|(_, ts)| ts.len() == 2)
            .map(|((a, b), ts)| Edge { a, b, t: [ts[0], ts[1]] })
            .collect();
        edges.sort_by_key(|e| (e.a, e.b));
        let rest_normals: Vec<DVec3> = triangles.iter().map(|t| normal(rest, *t)).collect();
        let rest_dihedral = edges.iter().map(|e| dihedral(rest, &rest_normals, e)).collect();
        Surface { triangles, hidden, inner, edges, rest_normals, rest_dihedral }
    }

    /// Edges that lie on only one triangle (the open boundary, e.g. the neck cut).
    pub fn boundary_edges(&self) -> Vec<(u32, u32)> {
        let mut count: HashMap<(u32, u32), usize> = HashMap::new();
        for t in &self.triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                *count.entry((a.min(b), a.max(b))).or_default() += 1;
            }
        }
        let mut out: Vec<_> = count.into_iter().filter(|(_, n)| *n == 1).map(|(e, _)| e).collect();
        out.sort();
        out
    }

    /// Edges between a visible and a hidden triangle: the lid and lip margins.
    pub fn margin_edges(&self) -> Vec<(u32, u32)> {
        self.edges
            .iter()
            .filter(|e| self.hidden[e.t[0] as usize] != self.hidden[e.t[1] as usize])
            .map(|e| (e.a, e.b))
            .collect()
    }

    /// Per interior edge, the change of its dihedral angle from rest (degrees, in
    /// [0°, 180°]) and its first vertex, given the triangle normals of a shape.
    fn crease_changes(&self, positions: &[DVec3], normals: &[DVec3]) -> Vec<(f64, u32)> {
        self.edges
            .iter()
            .zip(&self.rest_dihedral)
            .map(|(e, r)| {
                let d = dihedral(positions, normals, e) - r;
                // Wrap into [-π, π]: a fold from +170° to −170° is a 20° change.
                let d = (d + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
                (d.abs().to_degrees(), e.a)
            })
            .collect()
    }

    /// The dihedral-angle change of every interior edge (degrees, edge order) at `positions`.
    pub fn creases(&self, positions: &[DVec3]) -> Vec<f64> {
        let normals: Vec<DVec3> = self.triangles.iter().map(|t| normal(positions, *t)).collect();
        self.crease_changes(positions, &normals).into_iter().map(|c| c.0).collect()
    }

    /// The figures of `positions` (rest + displacement) against rest `rest`.
    pub fn figures(&self, rest: &[DVec3], positions: &[DVec3], skin: &[u32]) -> SurfaceFigures {
        self.figures_by_group(rest, positions, skin, &[], 0).0
    }

    /// [`Surface::figures`], and the creases of each group of edges: `edge_group`
    /// gives every interior edge the groups (below `groups`) it counts in, one or
    /// both of a pair (empty: no groups).
    pub fn figures_by_group(
        &self,
        rest: &[DVec3],
        positions: &[DVec3],
        skin: &[u32],
        edge_group: &[[u8; 2]],
        groups: usize,
    ) -> (SurfaceFigures, Vec<Option<Crease>>) {
        let mut f = SurfaceFigures::default();
        let normals: Vec<DVec3> = self.triangles.iter().map(|t| normal(positions, *t)).collect();
        let mut furthest = 0.0;
        for (i, n) in normals.iter().enumerate() {
            let n0 = self.rest_normals[i];
            if n0 == DVec3::ZERO {
                continue;
            }
            let turn = n.dot(n0);
            if turn < 0.0 {
                if self.inner[i] {
                    f.inverted_inner += 1;
                } else {
                    f.inverted_visible += 1;
                    if turn < furthest {
                        furthest = turn;
                        f.inverted_visible_vertex = Some(self.triangles[i][0]);
                    }
                }
            }
        }
        let mut change = self.crease_changes(positions, &normals);
        let mut by_group: Vec<Vec<(f64, u32)>> = vec![Vec::new(); groups];
        for (c, &[g, h]) in change.iter().zip(edge_group) {
            by_group[g as usize].push(*c);
            if h != g {
                by_group[h as usize].push(*c);
            }
        }
        if let Some(c) = Crease::of(&mut change) {
            (f.crease_max_deg, f.crease_p999_deg, f.crease_vertex) = (c.max_deg, c.p999_deg, c.vertex);
        }
        for &v in skin {
            let d = positions[v as usize].distance(rest[v as usize]);
            if d > f.max_displacement {
                f.max_displacement = d;
                f.max_vertex = v;
            }
        }
        (f, by_group.iter_mut().map(|c| Crease::of(c)).collect())
    }
}

/// The creases of a set of interior edges.
#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq)]
pub struct Crease {
    /// Largest change of an edge's dihedral angle, degrees.
    pub max_deg: f64,
    /// 99.9th percentile (nearest rank) of the changes, degrees.
    pub p999_deg: f64,
    /// A vertex of the edge with the largest change.
    pub vertex: u32,
}

impl Crease {
    /// The creases of `changes` (degrees, first vertex), reordered; `None` when empty.
    fn of(changes: &mut [(f64, u32)]) -> Option<Crease> {
        let last = changes.len().checked_sub(1)?;
        let (_, &mut (max_deg, vertex), _) = changes.select_nth_unstable_by(last, |a, b| a.0.total_cmp(&b.0));
        let k = percentile_rank(changes.len(), 0.999);
        let p999_deg = changes.select_nth_unstable_by(k, |a, b| a.0.total_cmp(&b.0)).1 .0;
        Some(Crease { max_deg, p999_deg, vertex })
    }

    /// The larger of each figure (the vertex of the larger maximum).
    pub fn worst(self, other: Crease) -> Crease {
        let (max_deg, vertex) =
            if other.max_deg > self.max_deg { (other.max_deg, other.vertex) } else { (self.max_deg, self.vertex) };
        Crease { max_deg, vertex, p999_deg: self.p999_deg.max(other.p999_deg) }
    }
}

/// Index of the nearest-rank percentile `q` (0–1) in a sorted list of `n` ≥ 1 values:
/// the smallest value with at least `q·n` values at or below it.
pub fn percentile_rank(n: usize, q: f64) -> usize {
    ((q * n as f64).ceil() as usize).clamp(1, n) - 1
}

/// Pixels per side of each visibility view.
const VIEW_PIXELS: usize = 512;
/// A triangle is visible when it wins at least this many pixels of some view.
const VISIBLE_PIXELS: usize = 2;

/// Which skin triangles are hidden: those not seen, at rest, from any of
/// 26 directions around the head (orthographic id buffers of 512² pixels with every
/// part — eyeballs, teeth, tongue — as an occluder; seen = owns at least two
/// pixels of a view it faces, its outer side told by the skin's winding, read from
/// the sign of the volume it encloses). The mouth cavity behind closed lips, the lid
/// rims tucked behind the lid margins against the eyeball, the insides of the
/// nostrils, and the mouth's floor and the eye sockets seen from behind through the
/// open neck are not seen; the rest of the skin is. Works on any closed-enough mesh
/// wound either way; on a mesh without the occluding parts, rims that touch nothing
/// count as visible.
pub fn classify_hidden(mesh: &Mesh, skin: &[[u32; 3]]) -> Vec<bool> {
    use crate::render::ortho::{cube_directions, OrthoView};
    use rayon::prelude::*;
    let p = &mesh.positions;
    // Skin triangles first so ids < skin.len() are skin.
    let tris: Vec<[u32; 3]> =
        skin.iter().copied().chain(mesh.triangles().into_iter().filter(|t| !is_skin(mesh, t[0]))).collect();
    let (lo, hi) = mesh.bounds(None);
    let centre = 0.5 * (lo + hi);
    let radius = 0.5 * (hi - lo).length();
    // Which way the skin's triangles wind outwards: the sign of the volume they
    // enclose about the centre (positive for counter-clockwise seen from outside),
    // so a mesh wound the other way is read the same.
    let volume: f64 = skin
        .iter()
        .map(|&[a, b, c]| {
            let [a, b, c] = [a, b, c].map(|i| p[i as usize] - centre);
            a.dot(b.cross(c))
        })
        .sum();
    let outward = if volume < 0.0 { -1.0 } else { 1.0 };
    // Each skin triangle's outer side (area-weighted), for every view.
    let facing: Vec<DVec3> = skin
        .iter()
        .map(|&[a, b, c]| {
            let [a, b, c] = [a, b, c].map(|i| p[i as usize]);
            outward * (b - a).cross(c - a)
        })
        .collect();
    let seen: Vec<Vec<usize>> = cube_directions()
        .par_iter()
        .map(|&dir| {
            let owner = OrthoView::new(dir, centre, radius, VIEW_PIXELS).rasterize(p, &tris).owner;
            // A pixel counts for the skin triangle that owns it only when the triangle
            // faces the view: skin seen from behind (the mouth's floor through the
            // open neck) is not visible skin.
            let faces_view: Vec<bool> = facing.iter().map(|n| n.dot(dir) > 0.0).collect();
            let mut count = vec![0usize; skin.len()];
            for &o in &owner {
                if (o as usize) < skin.len() && faces_view[o as usize] {
                    count[o as usize] += 1;
                }
            }
            count
        })
        .collect();
    (0..skin.len()).map(|i| seen.iter().all(|c| c[i] < VISIBLE_PIXELS)).collect()
}

fn is_skin(mesh: &Mesh, v: u32) -> bool {
    mesh.group("skin").is_none_or(|g| g.vertices.contains(&v))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_percentile() {
        assert_eq!(percentile_rank(1, 0.999), 0);
        assert_eq!(percentile_rank(1000, 0.999), 998);
        assert_eq!(percentile_rank(1001, 0.999), 999);
        assert_eq!(percentile_rank(10, 0.5), 4);
    }
}
