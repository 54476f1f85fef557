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

/// Directions the rest mesh is looked at from to find the visible skin: the 26
/// neighbours of a cube's centre (faces, edges and corners).
fn view_directions() -> Vec<DVec3> {
    let mut out = Vec::new();
    for x in -1..=1 {
        for y in -1..=1 {
            for z in -1..=1 {
                if (x, y, z) != (0, 0, 0) {
                    out.push(DVec3::new(x as f64, y as f64, z as f64).normalize());
                }
            }
        }
    }
    out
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
    let seen: Vec<Vec<usize>> = view_directions()
        .par_iter()
        .map(|&dir| {
            let up = if dir.y.abs() > 0.9 { DVec3::Z } else { DVec3::Y };
            let right = up.cross(dir).normalize();
            let up = dir.cross(right);
            let n = VIEW_PIXELS;
            let scale = n as f64 / (2.0 * radius);
            let project = |q: DVec3| {
                let r = q - centre;
                (r.dot(right) * scale + n as f64 / 2.0, r.dot(up) * scale + n as f64 / 2.0, r.dot(dir))
            };
            let mut depth = vec![f64::NEG_INFINITY; n * n];
            let mut owner = vec![u32::MAX; n * n];
            for (id, t) in tris.iter().enumerate() {
                let [a, b, c] = t.map(|i| project(p[i as usize]));
                let area = (b.0 - a.0) * (c.1 - a.1) - (b.1 - a.1) * (c.0 - a.0);
                if area.abs() < 1e-12 {
                    continue;
                }
                let x0 = a.0.min(b.0).min(c.0).floor().max(0.0) as usize;
                let x1 = (a.0.max(b.0).max(c.0).ceil() as usize).min(n - 1);
                let y0 = a.1.min(b.1).min(c.1).floor().max(0.0) as usize;
                let y1 = (a.1.max(b.1).max(c.1).ceil() as usize).min(n - 1);
                for y in y0..=y1 {
                    for x in x0..=x1 {
                        let Some(z) = depth_at(a, b, c, area, x as f64 + 0.5, y as f64 + 0.5) else {
                            continue;
                        };
                        let k = y * n + x;
                        if z > depth[k] {
                            depth[k] = z;
                            owner[k] = id as u32;
                        }
                    }
                }
            }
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

/// The depth at pixel centre (px, py) of the screen triangle a, b, c (x, y, z; twice
/// its signed area `area`), or `None` outside it.
pub(crate) fn depth_at(
    a: (f64, f64, f64),
    b: (f64, f64, f64),
    c: (f64, f64, f64),
    area: f64,
    px: f64,
    py: f64,
) -> Option<f64> {
    let w0 = ((b.0 - px) * (c.1 - py) - (b.1 - py) * (c.0 - px)) / area;
    let w1 = ((c.0 - px) * (a.1 - py) - (c.1 - py) * (a.0 - px)) / area;
    let w2 = 1.0 - w0 - w1;
    (w0 >= 0.0 && w1 >= 0.0 && w2 >= 0.0).then_some(w0 * a.2 + w1 * b.2 + w2 * c.2)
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
