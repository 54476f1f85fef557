//! Stage 1a: the face mesh. Loads an OBJ (through `tobj`) into a [`Mesh`] with
//! polygon faces, UVs, named vertex groups and, for the built-in head, the metadata
//! of MakeHuman's hm08 base mesh (original vertex indices, mirror twins, jaw weights,
//! joint positions).
//!
//! Vertex order: `tobj` numbers vertices per OBJ object (`o`/`g`) in order of first
//! use by that object's faces; facebake concatenates the objects. Rig vertex indices
//! refer to that order, which is also the order of every OBJ facebake writes.

use std::collections::BTreeMap;
use std::io::BufReader;
use std::ops::Range;
use std::path::Path;

use glam::{DMat4, DVec3, DVec4};
use serde::Deserialize;

use crate::error::{Error, Result};

/// The built-in head's geometry (MakeHuman hm08, CC0), `assets/head.obj`.
pub const BUILTIN_OBJ: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/head.obj"));
/// The built-in head's metadata, `assets/head.json`.
pub const BUILTIN_META: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/head.json"));

/// A named set of vertices and the faces that use them.
#[derive(Debug, Clone)]
pub struct Group {
    /// Name, e.g. `skin`, `eye_L`, `teeth_lower`.
    pub name: String,
    /// Vertex index range.
    pub vertices: Range<u32>,
    /// Face index range.
    pub faces: Range<u32>,
}

/// The share of a tooth's normal's vertical component its vertex normal keeps
/// ([`Mesh::along_crowns`]).
pub const TEETH_TILT: f64 = 0.25;

/// `n` with [`TEETH_TILT`] of its vertical part, unit length.
fn crown_normal(n: DVec3) -> DVec3 {
    DVec3::new(n.x, TEETH_TILT * n.y, n.z).try_normalize().unwrap_or(n)
}

/// A polygon mesh with UVs and groups. Coordinates in mesh units (see `unit_m`).
#[derive(Debug, Clone)]
pub struct Mesh {
    /// Where it came from (a path or `built-in head`), for messages.
    pub origin: String,
    /// Vertex positions.
    pub positions: Vec<DVec3>,
    /// Texture coordinates (indexed separately from positions).
    pub uvs: Vec<[f32; 2]>,
    /// Start of each face's corners in `corner_vertex` (plus one final end).
    pub face_start: Vec<u32>,
    /// Per face corner: the vertex.
    pub corner_vertex: Vec<u32>,
    /// Per face corner: the UV, when the mesh has UVs.
    pub corner_uv: Vec<u32>,
    /// Groups, one per OBJ object, in file order.
    pub groups: Vec<Group>,
    /// Metres per mesh unit (hm08: 0.1, decimetres).
    pub unit_m: f64,
    /// Per vertex, the index in MakeHuman's hm08 base mesh, when known.
    pub hm08_index: Option<Vec<u32>>,
    /// Per vertex, its mirror twin across the mid-plane x = 0, when known.
    pub mirror: Option<Vec<u32>>,
    /// Named per-vertex weight maps (the built-in head: `jaw`, MakeHuman's jaw-bone
    /// weights, and `jaw_region`, derived from the sculpted `mouth-open` unit).
    pub weight_maps: BTreeMap<String, Vec<f64>>,
    /// Named points (the built-in head: `jaw_pivot`, `eye_L`, …), mesh units.
    pub joints: BTreeMap<String, DVec3>,
}

/// The faces around each vertex ([`Mesh::vertex_faces`]), compressed rows.
#[derive(Debug, Clone)]
pub struct VertexFaces(Rows);

impl VertexFaces {
    /// The faces that use vertex `v`, ascending (a face twice if it lists `v` twice).
    pub fn of(&self, v: u32) -> &[u32] {
        self.0.of(v)
    }
}

/// Items grouped by row in compressed rows (one offset per row): the faces around
/// each vertex, the file or glTF copies of each mesh vertex.
#[derive(Debug, Clone)]
pub struct Rows {
    start: Vec<u32>,
    item: Vec<u32>,
}

impl Rows {
    /// `rows` rows holding each `(row, item)` pair's item, in the pairs' order
    /// within a row; every row < `rows`.
    pub fn new<I: Iterator<Item = (u32, u32)> + Clone>(rows: usize, pairs: I) -> Rows {
        let mut start = vec![0u32; rows + 1];
        for (r, _) in pairs.clone() {
            start[r as usize + 1] += 1;
        }
        for i in 0..rows {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        let mut item = vec![0u32; start[rows] as usize];
        for (r, x) in pairs {
            item[fill[r as usize] as usize] = x;
            fill[r as usize] += 1;
        }
        Rows { start, item }
    }

    /// The items of row `r`.
    pub fn of(&self, r: u32) -> &[u32] {
        &self.item[self.start[r as usize] as usize..self.start[r as usize + 1] as usize]
    }
}

#[derive(Deserialize)]
struct HeadMeta {
    format: String,
    unit_m: f64,
    vertex_count: usize,
    hm08_index: Vec<u32>,
    mirror: Vec<u32>,
    jaw_weight: Vec<(u32, f64)>,
    jaw_region: Vec<(u32, f64)>,
    joints: BTreeMap<String, [f64; 3]>,
}

/// The first `v` coordinate of `text` beyond ±[`MAX_COORDINATE`](crate::input::limits::MAX_COORDINATE)
/// or not a finite number, told as written (the reader's float32 turns 1e308 into
/// infinity).
fn coordinate_as_written(text: &str) -> Option<String> {
    use crate::input::limits::{show, MAX_COORDINATE};
    let mut v = 0;
    for (n, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        if words.next() != Some("v") {
            continue;
        }
        v += 1;
        for word in words.take(3) {
            let x: f64 = word.parse().unwrap_or(f64::NAN);
            let what = if !x.is_finite() {
                "is a non-finite coordinate".to_string()
            } else if x.abs() > MAX_COORDINATE {
                format!("lies beyond ±{MAX_COORDINATE} units")
            } else {
                continue;
            };
            let value = if x.is_finite() { show(x) } else { word.to_string() };
            return Some(format!("OBJ `v` line {v} (line {} of the file): {value} {what}", n + 1));
        }
    }
    None
}

impl Mesh {
    /// Metres per unit of the built-in head and its assets (hm08 decimetres).
    pub const BUILTIN_UNIT_M: f64 = 0.1;

    /// The built-in head: MakeHuman hm08's head, decimetres, +Y up, face to +Z.
    pub fn builtin_head() -> Mesh {
        let mut mesh = Mesh::from_obj_text(BUILTIN_OBJ, "built-in head", Mesh::BUILTIN_UNIT_M)
            .expect("built-in head.obj is valid");
        mesh.attach_meta(BUILTIN_META).expect("built-in head.json matches head.obj");
        mesh
    }

    /// Loads an OBJ file; `unit_m` is metres per file unit.
    pub fn from_obj_file(path: &Path, unit_m: f64) -> Result<Mesh> {
        let text = crate::input::limits::read_text(path, crate::input::limits::MAX_OBJ_BYTES)?;
        Mesh::from_obj_text(&text, &path.display().to_string(), unit_m)
    }

    /// A mesh with no vertices or faces yet, for the readers to fill.
    pub(crate) fn empty(origin: &str, unit_m: f64) -> Mesh {
        Mesh {
            origin: origin.to_string(),
            positions: Vec::new(),
            uvs: Vec::new(),
            face_start: vec![0],
            corner_vertex: Vec::new(),
            corner_uv: Vec::new(),
            groups: Vec::new(),
            unit_m,
            hm08_index: None,
            mirror: None,
            weight_maps: BTreeMap::new(),
            joints: BTreeMap::new(),
        }
    }

    /// Parses OBJ text; `origin` names it in errors.
    pub fn from_obj_text(text: &str, origin: &str, unit_m: f64) -> Result<Mesh> {
        let options =
            tobj::LoadOptions { single_index: false, triangulate: false, ignore_points: true, ignore_lines: true };
        let (models, _) = tobj::load_obj_buf(&mut BufReader::new(text.as_bytes()), &options, |_| {
            Err(tobj::LoadError::MaterialParseError)
        })
        .map_err(|e| Error::input(origin, format!("not a readable OBJ file: {e}")))?;
        let mut mesh = Mesh::empty(origin, unit_m);
        for model in &models {
            mesh.append_model(model);
        }
        mesh.check().map_err(|m| Error::input(origin, coordinate_as_written(text).unwrap_or(m)))?;
        Ok(mesh)
    }

    fn append_model(&mut self, model: &tobj::Model) {
        let m = &model.mesh;
        let vbase = self.positions.len() as u32;
        let tbase = self.uvs.len() as u32;
        let fbase = self.face_count() as u32;
        self.positions.extend(m.positions.chunks_exact(3).map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)));
        self.uvs.extend(m.texcoords.chunks_exact(2).map(|t| [t[0], t[1]]));
        let arities: Vec<u32> =
            if m.face_arities.is_empty() { vec![3; m.indices.len() / 3] } else { m.face_arities.clone() };
        let mut corner = 0usize;
        for arity in arities {
            for c in corner..corner + arity as usize {
                self.corner_vertex.push(vbase + m.indices[c]);
                if let Some(t) = m.texcoord_indices.get(c) {
                    self.corner_uv.push(tbase + t);
                }
            }
            corner += arity as usize;
            self.face_start.push(self.corner_vertex.len() as u32);
        }
        self.groups.push(Group {
            name: model.name.clone(),
            vertices: vbase..self.positions.len() as u32,
            faces: fbase..self.face_count() as u32,
        });
    }

    pub(crate) fn check(&self) -> std::result::Result<(), String> {
        if self.positions.is_empty() || self.face_count() == 0 {
            return Err("the OBJ has no faces; expected a polygon mesh".into());
        }
        if let Some(i) = self.positions.iter().position(|p| !p.is_finite()) {
            let p = self.positions[i];
            return Err(format!(
                "vertex {} (OBJ `v` line {}) has a non-finite coordinate ({}, {}, {})",
                i,
                i + 1,
                p.x,
                p.y,
                p.z
            ));
        }
        use crate::input::limits::{MAX_COORDINATE, MAX_VERTICES};
        if self.positions.len() > MAX_VERTICES {
            return Err(format!("{} vertices: at most {MAX_VERTICES} are accepted", self.positions.len()));
        }
        if let Some(i) = self.positions.iter().position(|p| p.abs().max_element() > MAX_COORDINATE) {
            return Err(format!("vertex {i} (OBJ `v` line {}) lies beyond ±{MAX_COORDINATE} units", i + 1));
        }
        let (lo, hi) = self.bounds(None);
        let extent = hi - lo;
        if extent.to_array().iter().filter(|e| **e > 0.0).count() < 2 || self.head_height() <= 0.0 {
            return Err(format!(
                "the mesh is a point or a line, or has no height (extent {:?} units, height of the skin {}); expected a head",
                extent.to_array(),
                self.head_height()
            ));
        }
        if !self.corner_uv.is_empty() && self.corner_uv.len() != self.corner_vertex.len() {
            return Err("some faces have UVs and others do not; expected all or none".into());
        }
        if !(self.unit_m > 0.0 && self.unit_m.is_finite()) {
            return Err(format!("unit {} m is not a positive length", self.unit_m));
        }
        Ok(())
    }

    fn attach_meta(&mut self, text: &str) -> Result<()> {
        let bad = |m: String| Error::input("head.json", m);
        let meta: HeadMeta = serde_json::from_str(text).map_err(|e| bad(e.to_string()))?;
        let n = self.positions.len();
        if meta.format != "facebake-head-1"
            || meta.vertex_count != n
            || meta.hm08_index.len() != n
            || meta.mirror.len() != n
        {
            return Err(bad(format!("metadata is for {} vertices, the mesh has {n}", meta.vertex_count)));
        }
        for (name, sparse) in [("jaw", meta.jaw_weight), ("jaw_region", meta.jaw_region)] {
            let mut dense = vec![0.0; n];
            for (i, w) in sparse {
                *dense.get_mut(i as usize).ok_or_else(|| bad(format!("{name} vertex {i} out of range")))? = w;
            }
            self.weight_maps.insert(name.into(), dense);
        }
        self.unit_m = meta.unit_m;
        self.hm08_index = Some(meta.hm08_index);
        self.mirror = Some(meta.mirror);
        self.joints = meta.joints.into_iter().map(|(k, v)| (k, DVec3::from(v))).collect();
        Ok(())
    }

    /// Number of polygons.
    pub fn face_count(&self) -> usize {
        self.face_start.len() - 1
    }

    /// The vertices of face `f`.
    pub fn face(&self, f: usize) -> &[u32] {
        &self.corner_vertex[self.face_start[f] as usize..self.face_start[f + 1] as usize]
    }

    /// The group called `name`.
    pub fn group(&self, name: &str) -> Option<&Group> {
        self.groups.iter().find(|g| g.name == name)
    }

    /// The group vertex `v` belongs to.
    pub fn group_of(&self, v: u32) -> Option<&Group> {
        self.groups.iter().find(|g| g.vertices.contains(&v))
    }

    /// Axis-aligned bounds of the vertices in `range` (all vertices when `None`).
    pub fn bounds(&self, range: Option<Range<u32>>) -> (DVec3, DVec3) {
        let r = range.unwrap_or(0..self.positions.len() as u32);
        self.positions[r.start as usize..r.end as usize]
            .iter()
            .fold((DVec3::splat(f64::MAX), DVec3::splat(f64::MIN)), |(lo, hi), p| (lo.min(*p), hi.max(*p)))
    }

    /// Height of the head (the skin group, else all vertices) in mesh units.
    pub fn head_height(&self) -> f64 {
        let (lo, hi) = self.bounds(self.group("skin").map(|g| g.vertices.clone()));
        hi.y - lo.y
    }

    /// Triangles of the polygon faces (fans), for normals and rendering.
    pub fn triangles(&self) -> Vec<[u32; 3]> {
        (0..self.face_count())
            .flat_map(|f| {
                let c = self.face(f);
                (1..c.len().saturating_sub(1)).map(move |i| [c[0], c[i], c[i + 1]])
            })
            .collect()
    }

    /// Area-weighted vertex normals of the polygon faces at `positions`, the teeth's
    /// along their crowns ([`Mesh::along_crowns`]).
    pub fn vertex_normals(&self, positions: &[DVec3]) -> Vec<DVec3> {
        let mut n = vec![DVec3::ZERO; positions.len()];
        for f in 0..self.face_count() {
            let fnorm = self.face_normal(f, |v| positions[v as usize]);
            for &v in self.face(f) {
                n[v as usize] += fnorm;
            }
        }
        let mut n: Vec<DVec3> = n.iter().map(|v| v.try_normalize().unwrap_or(DVec3::Y)).collect();
        for g in self.groups.iter().filter(|g| g.name.starts_with("teeth")) {
            for v in g.vertices.clone() {
                if let Some(x) = n.get_mut(v as usize) {
                    *x = crown_normal(*x);
                }
            }
        }
        n
    }

    /// The normal `n` of vertex `v` as [`Mesh::vertex_normals`] gives it: a tooth's
    /// along its crown. hm08's arches are slabs about 3 mm thick whose smooth
    /// normals turn down (upper) or up (lower) over the rounded biting edge, so lit
    /// from above the visible face of the upper incisors goes dark and the lower
    /// teeth flare white; a crown's edge is a millimetre, its face looks out along
    /// the arch: a tooth keeps [`TEETH_TILT`] of its normal's vertical part.
    pub fn along_crowns(&self, v: u32, n: DVec3) -> DVec3 {
        if self.groups.iter().any(|g| g.name.starts_with("teeth") && g.vertices.contains(&v)) {
            crown_normal(n)
        } else {
            n
        }
    }

    /// The area-weighted normal of face `f` (not normalised), Newell's method:
    /// robust for non-planar quads.
    pub fn face_normal(&self, f: usize, position: impl Fn(u32) -> DVec3) -> DVec3 {
        let c = self.face(f);
        let mut fnorm = DVec3::ZERO;
        for i in 0..c.len() {
            let a = position(c[i]);
            let b = position(c[(i + 1) % c.len()]);
            fnorm += DVec3::new((a.y - b.y) * (a.z + b.z), (a.z - b.z) * (a.x + b.x), (a.x - b.x) * (a.y + b.y));
        }
        fnorm
    }

    /// The faces around every vertex, ascending.
    pub fn vertex_faces(&self) -> VertexFaces {
        let corners = (0..self.face_count() as u32).flat_map(|f| self.face(f as usize).iter().map(move |&v| (v, f)));
        VertexFaces(Rows::new(self.positions.len(), corners))
    }

    /// The normal of vertex `v` alone at `position`, exactly as
    /// [`Mesh::vertex_normals`] computes it for the whole mesh (same faces, same
    /// order): where a pose moves a few vertices, only the normals of the vertices
    /// sharing a face with them change.
    pub fn vertex_normal(&self, faces: &VertexFaces, v: u32, position: impl Fn(u32) -> DVec3) -> DVec3 {
        self.along_crowns(v, Mesh::vertex_normal_of(faces, v, |f| self.face_normal(f as usize, &position)))
    }

    /// [`Mesh::vertex_normal`] from the normals of the faces around `v`
    /// ([`Mesh::face_normal`] of each, by face index), for callers that compute
    /// each face's normal once for all its vertices (then [`Mesh::along_crowns`]).
    pub fn vertex_normal_of(faces: &VertexFaces, v: u32, mut face_normal: impl FnMut(u32) -> DVec3) -> DVec3 {
        let mut n = DVec3::ZERO;
        for &f in faces.of(v) {
            n += face_normal(f);
        }
        n.try_normalize().unwrap_or(DVec3::Y)
    }

    /// The mirror twin of each vertex: the built-in table when present, else the
    /// nearest vertex to (−x, y, z), which must lie within `tolerance` mesh units
    /// (the lowest y, then the lowest index, among equally near ones). Vertices are
    /// binned in a hash grid of `tolerance`-sized cells, so each look-up reads the
    /// 27 cells around the mirrored point: linear in the vertex count.
    pub fn mirror_table(&self, tolerance: f64) -> Result<Vec<u32>> {
        if let Some(m) = &self.mirror {
            return Ok(m.clone());
        }
        let cell_size = tolerance.max(f64::MIN_POSITIVE);
        let cell = |p: DVec3| (p / cell_size).floor().to_array().map(|c| c as i64);
        let mut order: Vec<u32> = (0..self.positions.len() as u32).collect();
        order.sort_by_key(|&i| cell(self.positions[i as usize]));
        let mut cells: std::collections::HashMap<[i64; 3], (usize, usize)> = std::collections::HashMap::new();
        for (k, &i) in order.iter().enumerate() {
            cells.entry(cell(self.positions[i as usize])).and_modify(|r| r.1 = k + 1).or_insert((k, k + 1));
        }
        let near = |target: DVec3| {
            let c = cell(target);
            let mut best: Option<(f64, f64, u32)> = None;
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        let Some(&(a, b)) = cells.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) else { continue };
                        for &j in &order[a..b] {
                            let q = self.positions[j as usize];
                            let key = (q.distance(target), q.y, j);
                            if !best.is_some_and(|b| b <= key) {
                                best = Some(key);
                            }
                        }
                    }
                }
            }
            best.filter(|b| b.0 <= tolerance).map(|b| b.2)
        };
        self.positions
            .iter()
            .enumerate()
            .map(|(i, p)| {
                near(DVec3::new(-p.x, p.y, p.z)).ok_or_else(|| Error::input(&self.origin, format!("vertex {i} at {p:?} has no mirror twin within {tolerance} units; the mesh must be symmetric about x = 0 to mirror a rig")))
            })
            .collect()
    }
}

/// Per vertex below `vertices`, the vertices it shares an edge of `triangles` with
/// (sorted, each once), over the edges whose both ends `keep` accepts.
pub fn vertex_neighbours(triangles: &[[u32; 3]], vertices: usize, keep: impl Fn(u32) -> bool) -> Vec<Vec<u32>> {
    let mut out: Vec<Vec<u32>> = vec![Vec::new(); vertices];
    for t in triangles {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            if (a as usize) < vertices && (b as usize) < vertices && keep(a) && keep(b) {
                out[a as usize].push(b);
                out[b as usize].push(a);
            }
        }
    }
    for n in &mut out {
        n.sort_unstable();
        n.dedup();
    }
    out
}

/// Shortest paths along edges (Dijkstra; each edge as long as the distance between
/// its ends' `positions`) from the `starts` (vertex, initial distance), no farther
/// than `bound`. `neighbours` gives a vertex's edges. Each vertex is settled once, in
/// order of distance (ties by vertex id), and `settled(vertex, distance, previous)`
/// is called with the vertex it was reached from (`None` for a start); returning true
/// stops the search.
pub fn shortest_paths<I: IntoIterator<Item = u32>>(
    positions: &[DVec3],
    neighbours: impl Fn(u32) -> I,
    starts: &[(u32, f64)],
    bound: f64,
    mut settled: impl FnMut(u32, f64, Option<u32>) -> bool,
) {
    /// A queue entry: least distance first, then least vertex.
    struct Entry(f64, u32);
    impl PartialEq for Entry {
        fn eq(&self, other: &Self) -> bool {
            self.cmp(other).is_eq()
        }
    }
    impl Eq for Entry {}
    impl PartialOrd for Entry {
        fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
            Some(self.cmp(other))
        }
    }
    impl Ord for Entry {
        fn cmp(&self, other: &Self) -> std::cmp::Ordering {
            other.0.total_cmp(&self.0).then(other.1.cmp(&self.1))
        }
    }
    let mut best: ahash::AHashMap<u32, (f64, Option<u32>)> = ahash::AHashMap::new();
    let mut queue = std::collections::BinaryHeap::new();
    for &(v, d) in starts {
        if d <= bound && best.get(&v).is_none_or(|&(b, _)| d < b) {
            best.insert(v, (d, None));
            queue.push(Entry(d, v));
        }
    }
    while let Some(Entry(d, v)) = queue.pop() {
        let (b, previous) = best[&v];
        if d > b {
            continue;
        }
        if settled(v, d, previous) {
            return;
        }
        for n in neighbours(v) {
            let e = d + positions[v as usize].distance(positions[n as usize]);
            if e <= bound && best.get(&n).is_none_or(|&(b, _)| e < b) {
                best.insert(n, (e, Some(v)));
                queue.push(Entry(e, n));
            }
        }
    }
}

/// Least-squares sphere through `points` (algebraic fit: |p|² = 2c·p + d, about
/// the points' mean for conditioning).
pub fn fit_sphere(points: &[DVec3]) -> Option<(DVec3, f64)> {
    let mean = points.iter().sum::<DVec3>() / points.len().max(1) as f64;
    let mut ata = DMat4::ZERO;
    let mut atb = DVec4::ZERO;
    for p in points.iter().map(|p| *p - mean) {
        let row = DVec4::new(2.0 * p.x, 2.0 * p.y, 2.0 * p.z, 1.0);
        ata += DMat4::from_cols(row * row.x, row * row.y, row * row.z, row * row.w);
        atb += row * p.length_squared();
    }
    if ata.determinant().abs() < 1e-300 {
        return None;
    }
    let s = ata.inverse() * atb;
    let c = s.truncate();
    let r2 = s.w + c.length_squared();
    (r2 > 0.0 && r2.is_finite()).then(|| (c + mean, r2.sqrt()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shortest_paths_on_a_grid_are_manhattan_and_stop_at_the_bound() {
        // A 5 × 5 grid of unit squares, each split by one diagonal edge of length √2.
        let n = 5u32;
        let positions: Vec<DVec3> = (0..n * n).map(|i| DVec3::new((i % n) as f64, (i / n) as f64, 0.0)).collect();
        let triangles: Vec<[u32; 3]> = (0..n - 1)
            .flat_map(|y| (0..n - 1).map(move |x| (x, y)))
            .flat_map(|(x, y)| {
                let v = y * n + x;
                [[v, v + 1, v + n + 1], [v, v + n + 1, v + n]]
            })
            .collect();
        let neighbours = vertex_neighbours(&triangles, positions.len(), |_| true);
        let edges = |v: u32| neighbours[v as usize].iter().copied();
        let mut reached = vec![None; positions.len()];
        shortest_paths(&positions, edges, &[(0, 0.0)], 3.0, |v, d, p| {
            reached[v as usize] = Some((d, p));
            false
        });
        for (v, r) in reached.iter().enumerate() {
            let (x, y) = ((v as u32 % n) as f64, (v as u32 / n) as f64);
            // Along the diagonal then straight: min(x,y)·√2 + |x − y|.
            let exact = x.min(y) * 2f64.sqrt() + (x - y).abs();
            match r {
                Some((d, _)) => assert!((d - exact).abs() < 1e-12 && exact <= 3.0, "vertex {v}: {d} vs {exact}"),
                None => assert!(exact > 3.0, "vertex {v} at {exact} not reached"),
            }
        }
        // Each vertex's predecessor is one edge nearer the start.
        for (v, r) in reached.iter().enumerate() {
            if let Some((d, Some(p))) = r {
                let (dp, _) = reached[*p as usize].expect("the predecessor was settled");
                assert!((dp + positions[v].distance(positions[*p as usize]) - d).abs() < 1e-12);
            }
        }
        // Stopping at a vertex settles nothing farther.
        let mut last = 0.0;
        shortest_paths(&positions, edges, &[(0, 0.0)], f64::INFINITY, |v, d, _| {
            last = d;
            v == 6
        });
        assert!((last - 2f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn sphere_fit_recovers_centre_and_radius() {
        let c = DVec3::new(0.3, 7.2, 1.1);
        let pts: Vec<DVec3> = (0..40)
            .map(|i| {
                let (t, p) = (i as f64 * 0.7, i as f64 * 1.3);
                c + 0.15 * DVec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos())
            })
            .collect();
        let (fc, r) = fit_sphere(&pts).unwrap();
        assert!((fc - c).length() < 1e-9 && (r - 0.15).abs() < 1e-9, "{fc:?} {r}");
    }

    const QUAD: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\no a\nf 1/1 2/2 3/3 4/4\n";

    #[test]
    fn loads_a_quad_with_uvs_and_a_group() {
        let m = Mesh::from_obj_text(QUAD, "quad.obj", 1.0).unwrap();
        assert_eq!(m.positions.len(), 4);
        assert_eq!(m.face(0), &[0, 1, 2, 3]);
        assert_eq!(m.corner_uv, [0, 1, 2, 3]);
        assert_eq!(m.triangles(), [[0, 1, 2], [0, 2, 3]]);
        assert_eq!(m.group("a").unwrap().vertices, 0..4);
        let n = m.vertex_normals(&m.positions);
        assert!(n.iter().all(|n| (*n - DVec3::Z).length() < 1e-12));
    }

    #[test]
    fn broken_obj_and_nan_are_input_errors() {
        let e = Mesh::from_obj_text("v 0 0 0\nf 1 2 3\n", "bad.obj", 1.0).unwrap_err();
        assert!(e.to_string().starts_with("bad.obj: "), "{e}");
        let e = Mesh::from_obj_text("v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "nan.obj", 1.0).unwrap_err();
        assert!(e.to_string().contains("non-finite"), "{e}");
        assert_eq!(e.exit_code(), 2);
        assert!(Mesh::from_obj_text("", "empty.obj", 1.0).is_err());
    }

    #[test]
    fn builtin_head_keeps_hm08_order_and_mirror() {
        let m = Mesh::builtin_head();
        let hm = m.hm08_index.as_ref().unwrap();
        let mirror = m.mirror.as_ref().unwrap();
        for (i, p) in m.positions.iter().enumerate() {
            let q = m.positions[mirror[i] as usize];
            assert!((q - DVec3::new(-p.x, p.y, p.z)).length() < 1e-3, "vertex {i} (hm08 {})", hm[i]);
            assert_eq!(mirror[mirror[i] as usize] as usize, i);
        }
        for g in ["skin", "eye_L", "eye_R", "teeth_upper", "teeth_lower", "tongue"] {
            assert!(m.group(g).is_some(), "group {g}");
        }
        let h = m.head_height() * m.unit_m;
        assert!((0.2..0.3).contains(&h), "head height {h} m");
    }

    #[test]
    fn computed_mirror_matches_the_hm08_table() {
        let mut m = Mesh::builtin_head();
        let table = m.mirror.take().unwrap();
        let computed = m.mirror_table(1e-3).unwrap();
        let same = table.iter().zip(&computed).filter(|(a, b)| a == b).count();
        assert!(same as f64 >= 0.99 * table.len() as f64, "{same} of {}", table.len());
    }

    #[test]
    fn one_vertex_normal_is_the_whole_mesh_normal() {
        let m = Mesh::builtin_head();
        let posed: Vec<DVec3> =
            m.positions.iter().enumerate().map(|(i, p)| *p + DVec3::new(0.0, 0.01 * (i % 7) as f64, 0.0)).collect();
        let all = m.vertex_normals(&posed);
        let faces = m.vertex_faces();
        for (v, n) in all.iter().enumerate() {
            assert_eq!(m.vertex_normal(&faces, v as u32, |u| posed[u as usize]), *n, "vertex {v}");
            assert!(faces.of(v as u32).iter().all(|&f| m.face(f as usize).contains(&(v as u32))));
        }
    }

    #[test]
    fn hash_grid_mirror_is_the_brute_force_nearest_twin() {
        let mut m = Mesh::builtin_head();
        m.mirror = None;
        let tolerance = 1e-3;
        let grid = m.mirror_table(tolerance).unwrap();
        for (i, p) in m.positions.iter().enumerate() {
            let target = DVec3::new(-p.x, p.y, p.z);
            let (j, d) = m
                .positions
                .iter()
                .enumerate()
                .map(|(j, q)| (j as u32, q.distance(target)))
                .min_by(|a, b| {
                    a.1.total_cmp(&b.1).then(m.positions[a.0 as usize].y.total_cmp(&m.positions[b.0 as usize].y))
                })
                .unwrap();
            assert!(d <= tolerance);
            assert_eq!(grid[i], j, "vertex {i}");
        }
        let mut lopsided = m.clone();
        lopsided.positions[0].x += 0.01;
        let e = lopsided.mirror_table(tolerance).unwrap_err();
        assert!(e.to_string().contains("no mirror twin"), "{e}");
    }
}
