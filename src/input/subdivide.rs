//! `--subdivide N`: Catmull–Clark subdivision of the polygon mesh, N levels, before
//! the rig is resolved, so a built-in rig applies unchanged to a denser head.
//!
//! Each level makes one face point per face, one edge point per edge and moves every
//! original vertex by the Catmull–Clark rules (interior: (Q + 2R + (n−3)P)/n;
//! boundary: ¾P + ⅛(a + b) of its two boundary neighbours; any other vertex, e.g. on
//! a non-manifold edge, stays). Every polygon of k corners becomes k quads.
//!
//! Vertex order: per group (OBJ object), the group's original vertices in their
//! order, then its face points, then its edge points, so every group stays a
//! contiguous range. Original vertices keep their hm08 id; new ones get
//! [`NOT_HM08`]. Weight maps follow the same stencils as positions; joints stay.
//! The mirror table is carried through the topology (the twin of a face point is the
//! point of the twin face, of an edge point the point of the twin edge), so it stays
//! an involution; where the topology is not symmetric it is dropped and computed
//! from positions when a rig needs it. UVs are carried per face corner, linearly
//! (face-varying), so seams stay seams. Time and memory are linear in the corners.

// A fast hash (aHash) for the edge maps: SipHash was a quarter of a level-4 load.
use ahash::AHashMap as HashMap;
use std::ops::{Add, Mul};

use crate::error::{Error, Result};
use crate::input::hm08::NOT_HM08;
use crate::input::limits::MAX_VERTICES;
use crate::input::mesh::{Group, Mesh};

/// Most levels `--subdivide` accepts (about 1.2 M vertices from the built-in head).
pub const MAX_LEVELS: u8 = 4;

const NONE: u32 = u32::MAX;

/// How an original vertex moves.
#[derive(Clone, Copy, PartialEq)]
enum Rule {
    Interior,
    Boundary,
    Fixed,
}

/// The topology of one level and where its points go in the next.
struct Level {
    /// Per edge, its two end vertices (lower index first).
    edges: Vec<[u32; 2]>,
    /// Per edge, its first two faces (`NONE` when absent) and how many it has.
    edge_faces: Vec<[u32; 2]>,
    edge_face_count: Vec<u32>,
    /// Per corner, the edge from it to the next corner of its face.
    corner_edge: Vec<u32>,
    /// New index of each original vertex, each face point, each edge point.
    vertex_new: Vec<u32>,
    face_new: Vec<u32>,
    edge_new: Vec<u32>,
    rule: Vec<Rule>,
    /// Per original vertex, its edge count.
    valence: Vec<u32>,
    /// The new groups.
    groups: Vec<Group>,
}

/// Subdivides `mesh` `levels` times; errors (naming --subdivide) when the result
/// would exceed [`MAX_VERTICES`] or the groups are not contiguous.
pub fn subdivide(mesh: &Mesh, levels: u8) -> Result<Mesh> {
    if levels > MAX_LEVELS {
        return Err(Error::input("command line", format!("--subdivide {levels}: expected 0 to {MAX_LEVELS}")));
    }
    let mut out = mesh.clone();
    for _ in 0..levels {
        out = once(&out)?;
    }
    Ok(out)
}

/// One Catmull–Clark level.
fn once(mesh: &Mesh) -> Result<Mesh> {
    let level = Level::new(mesh)?;
    let total = mesh.positions.len() + mesh.face_count() + level.edges.len();
    let mut face_start = Vec::with_capacity(mesh.corner_vertex.len() + 1);
    let mut corner_vertex = Vec::with_capacity(4 * mesh.corner_vertex.len());
    face_start.push(0u32);
    let has_uv = !mesh.corner_uv.is_empty();
    let mut uvs = mesh.uvs.clone();
    let mut corner_uv = Vec::with_capacity(if has_uv { 4 * mesh.corner_vertex.len() } else { 0 });
    let mut edge_uv: HashMap<(u32, u32, u32), u32> = HashMap::new();
    for f in 0..mesh.face_count() {
        let (s, e) = (mesh.face_start[f] as usize, mesh.face_start[f + 1] as usize);
        let k = e - s;
        let fp = level.face_new[f];
        let face_uv = if has_uv {
            let sum = (s..e).fold([0.0f64; 2], |a, c| {
                let t = mesh.uvs[mesh.corner_uv[c] as usize];
                [a[0] + t[0] as f64, a[1] + t[1] as f64]
            });
            uvs.push([(sum[0] / k as f64) as f32, (sum[1] / k as f64) as f32]);
            uvs.len() as u32 - 1
        } else {
            NONE
        };
        let mut side_uv = |i: usize, uvs: &mut Vec<[f32; 2]>| {
            let (a, b) = (s + i, s + (i + 1) % k);
            let (ta, tb) = (mesh.corner_uv[a], mesh.corner_uv[b]);
            let key = if mesh.corner_vertex[a] < mesh.corner_vertex[b] { (ta, tb) } else { (tb, ta) };
            *edge_uv.entry((level.corner_edge[a], key.0, key.1)).or_insert_with(|| {
                let (p, q) = (mesh.uvs[ta as usize], mesh.uvs[tb as usize]);
                uvs.push([0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])]);
                uvs.len() as u32 - 1
            })
        };
        for i in 0..k {
            let prev = (i + k - 1) % k;
            corner_vertex.extend([
                level.vertex_new[mesh.corner_vertex[s + i] as usize],
                level.edge_new[level.corner_edge[s + i] as usize],
                fp,
                level.edge_new[level.corner_edge[s + prev] as usize],
            ]);
            if has_uv {
                let next_uv = side_uv(i, &mut uvs);
                let prev_uv = side_uv(prev, &mut uvs);
                corner_uv.extend([mesh.corner_uv[s + i], next_uv, face_uv, prev_uv]);
            }
            face_start.push(corner_vertex.len() as u32);
        }
    }
    let hm08_index = mesh.hm08_index.as_ref().map(|h| {
        let mut new = vec![NOT_HM08; total];
        for (v, &id) in h.iter().enumerate() {
            new[level.vertex_new[v] as usize] = id;
        }
        new
    });
    let mirror = mesh.mirror.as_ref().and_then(|m| level.mirror(mesh, m, total));
    Ok(Mesh {
        origin: mesh.origin.clone(),
        positions: level.smooth(mesh, &mesh.positions, total),
        uvs,
        face_start,
        corner_vertex,
        corner_uv,
        groups: level.groups.clone(),
        unit_m: mesh.unit_m,
        hm08_index,
        mirror,
        weight_maps: mesh.weight_maps.iter().map(|(k, w)| (k.clone(), level.smooth(mesh, w, total))).collect(),
        joints: mesh.joints.clone(),
    })
}

impl Level {
    fn new(mesh: &Mesh) -> Result<Level> {
        let n = mesh.positions.len();
        let bad = |m: String| Error::input(&mesh.origin, format!("--subdivide: {m}"));
        let contiguous = mesh.groups.first().is_some_and(|g| g.vertices.start == 0 && g.faces.start == 0)
            && mesh
                .groups
                .windows(2)
                .all(|w| w[0].vertices.end == w[1].vertices.start && w[0].faces.end == w[1].faces.start)
            && mesh
                .groups
                .last()
                .is_some_and(|g| g.vertices.end as usize == n && g.faces.end as usize == mesh.face_count());
        if !contiguous {
            return Err(bad("the mesh's groups do not cover its vertices and faces in order".into()));
        }
        let mut index: HashMap<(u32, u32), u32> = HashMap::with_capacity(mesh.corner_vertex.len() / 2 + 1);
        let mut level = Level {
            edges: Vec::new(),
            edge_faces: Vec::new(),
            edge_face_count: Vec::new(),
            corner_edge: vec![NONE; mesh.corner_vertex.len()],
            vertex_new: vec![NONE; n],
            face_new: vec![NONE; mesh.face_count()],
            edge_new: Vec::new(),
            rule: Vec::new(),
            valence: vec![0; n],
            groups: Vec::with_capacity(mesh.groups.len()),
        };
        let mut next = 0u32;
        for g in &mesh.groups {
            let start = next;
            let first_edge = level.edges.len();
            for v in g.vertices.clone() {
                level.vertex_new[v as usize] = next;
                next += 1;
            }
            for f in g.faces.clone() {
                level.face_new[f as usize] = next;
                next += 1;
                let (s, e) = (mesh.face_start[f as usize] as usize, mesh.face_start[f as usize + 1] as usize);
                for c in s..e {
                    let (a, b) = (mesh.corner_vertex[c], mesh.corner_vertex[if c + 1 == e { s } else { c + 1 }]);
                    let key = (a.min(b), a.max(b));
                    let edge = *index.entry(key).or_insert_with(|| {
                        level.edges.push([key.0, key.1]);
                        level.edge_faces.push([NONE; 2]);
                        level.edge_face_count.push(0);
                        level.edges.len() as u32 - 1
                    });
                    let count = &mut level.edge_face_count[edge as usize];
                    if *count < 2 {
                        level.edge_faces[edge as usize][*count as usize] = f;
                    }
                    *count += 1;
                    level.corner_edge[c] = edge;
                }
            }
            let new_edges = (level.edges.len() - first_edge) as u32;
            level.edge_new.extend(next..next + new_edges);
            next += new_edges;
            level.groups.push(Group {
                name: g.name.clone(),
                vertices: start..next,
                // One quad per corner of the old faces.
                faces: mesh.face_start[g.faces.start as usize]..mesh.face_start[g.faces.end as usize],
            });
            if next as usize > MAX_VERTICES {
                return Err(bad(format!("the subdivided mesh would have over {MAX_VERTICES} vertices")));
            }
        }
        let valence = &mut level.valence;
        let mut faces = vec![0u32; n];
        let mut boundary = vec![0u32; n];
        let mut odd = vec![false; n];
        for (e, &[a, b]) in level.edges.iter().enumerate() {
            for v in [a, b] {
                valence[v as usize] += 1;
                match level.edge_face_count[e] {
                    1 => boundary[v as usize] += 1,
                    2 => {}
                    _ => odd[v as usize] = true,
                }
            }
        }
        for &v in &mesh.corner_vertex {
            faces[v as usize] += 1;
        }
        let valence = &level.valence;
        level.rule = (0..n)
            .map(|v| match (odd[v], boundary[v]) {
                (false, 0) if valence[v] >= 3 && faces[v] == valence[v] => Rule::Interior,
                (false, 2) => Rule::Boundary,
                _ => Rule::Fixed,
            })
            .collect();
        Ok(level)
    }

    /// A per-vertex quantity (position, weight) at the next level's vertices.
    fn smooth<T>(&self, mesh: &Mesh, old: &[T], total: usize) -> Vec<T>
    where
        T: Copy + Default + Add<Output = T> + Mul<f64, Output = T>,
    {
        let mut new = vec![T::default(); total];
        let n = old.len();
        let mut face_sum = vec![T::default(); n];
        for f in 0..mesh.face_count() {
            let c = mesh.face(f);
            let p = c.iter().fold(T::default(), |a, &v| a + old[v as usize]) * (1.0 / c.len() as f64);
            new[self.face_new[f] as usize] = p;
            for &v in c {
                face_sum[v as usize] = face_sum[v as usize] + p;
            }
        }
        let mut mid_sum = vec![T::default(); n];
        let mut boundary_sum = vec![T::default(); n];
        for (e, &[a, b]) in self.edges.iter().enumerate() {
            let (pa, pb) = (old[a as usize], old[b as usize]);
            let mid = (pa + pb) * 0.5;
            new[self.edge_new[e] as usize] = match (self.edge_face_count[e], self.edge_faces[e]) {
                (2, [f, g]) => {
                    (pa + pb + new[self.face_new[f as usize] as usize] + new[self.face_new[g as usize] as usize]) * 0.25
                }
                _ => mid,
            };
            for (v, other) in [(a, pb), (b, pa)] {
                mid_sum[v as usize] = mid_sum[v as usize] + mid;
                if self.edge_face_count[e] == 1 {
                    boundary_sum[v as usize] = boundary_sum[v as usize] + other;
                }
            }
        }
        for (v, &p) in old.iter().enumerate() {
            let k = self.valence[v] as f64;
            new[self.vertex_new[v] as usize] = match self.rule[v] {
                Rule::Interior => (face_sum[v] * (1.0 / k) + mid_sum[v] * (2.0 / k) + p * (k - 3.0)) * (1.0 / k),
                Rule::Boundary => p * 0.75 + boundary_sum[v] * 0.125,
                Rule::Fixed => p,
            };
        }
        new
    }

    /// The next level's mirror table from this level's `mirror`, or `None` where the
    /// topology is not symmetric.
    fn mirror(&self, mesh: &Mesh, mirror: &[u32], total: usize) -> Option<Vec<u32>> {
        let mut edge_of: HashMap<(u32, u32), u32> = HashMap::with_capacity(self.edges.len());
        for (e, &[a, b]) in self.edges.iter().enumerate() {
            edge_of.insert((a, b), e as u32);
        }
        let twin_edge = |[a, b]: [u32; 2]| {
            let (ma, mb) = (*mirror.get(a as usize)?, *mirror.get(b as usize)?);
            edge_of.get(&(ma.min(mb), ma.max(mb))).copied()
        };
        let mut new = vec![NONE; total];
        for (v, &m) in mirror.iter().enumerate() {
            new[self.vertex_new[v] as usize] = *self.vertex_new.get(m as usize)?;
        }
        for (e, &ends) in self.edges.iter().enumerate() {
            new[self.edge_new[e] as usize] = self.edge_new[twin_edge(ends)? as usize];
        }
        for f in 0..mesh.face_count() {
            let c = mesh.face(f);
            let e = twin_edge([c[0], c[1]])? as usize;
            let want: Vec<u32> = c.iter().map(|&v| mirror[v as usize]).collect();
            let twin = self.edge_faces[e].into_iter().filter(|&g| g != NONE).find(|&g| {
                let d = mesh.face(g as usize);
                d.len() == want.len() && want.iter().all(|v| d.contains(v))
            })?;
            new[self.face_new[f] as usize] = self.face_new[twin as usize];
        }
        new.iter().enumerate().all(|(i, &m)| m != NONE && new[m as usize] as usize == i).then_some(new)
    }
}
