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

use glam::DVec3;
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

impl Mesh {
    /// The built-in head: MakeHuman hm08's head, decimetres, +Y up, face to +Z.
    pub fn builtin_head() -> Mesh {
        let mut mesh = Mesh::from_obj_text(BUILTIN_OBJ, "built-in head", 0.1).expect("built-in head.obj is valid");
        mesh.attach_meta(BUILTIN_META).expect("built-in head.json matches head.obj");
        mesh
    }

    /// Loads an OBJ file; `unit_m` is metres per file unit.
    pub fn from_obj_file(path: &Path, unit_m: f64) -> Result<Mesh> {
        let text = crate::input::limits::read_text(path, crate::input::limits::MAX_OBJ_BYTES)?;
        Mesh::from_obj_text(&text, &path.display().to_string(), unit_m)
    }

    /// Parses OBJ text; `origin` names it in errors.
    pub fn from_obj_text(text: &str, origin: &str, unit_m: f64) -> Result<Mesh> {
        let options =
            tobj::LoadOptions { single_index: false, triangulate: false, ignore_points: true, ignore_lines: true };
        let (models, _) = tobj::load_obj_buf(&mut BufReader::new(text.as_bytes()), &options, |_| {
            Err(tobj::LoadError::MaterialParseError)
        })
        .map_err(|e| Error::input(origin, format!("not a readable OBJ file: {e}")))?;
        let mut mesh = Mesh {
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
        };
        for model in &models {
            mesh.append_model(model);
        }
        mesh.check().map_err(|m| Error::input(origin, m))?;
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

    fn check(&self) -> std::result::Result<(), String> {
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

    /// Area-weighted vertex normals of the polygon faces at `positions`.
    pub fn vertex_normals(&self, positions: &[DVec3]) -> Vec<DVec3> {
        let mut n = vec![DVec3::ZERO; positions.len()];
        for f in 0..self.face_count() {
            let c = self.face(f);
            // Newell's method: robust for non-planar quads.
            let mut fnorm = DVec3::ZERO;
            for i in 0..c.len() {
                let a = positions[c[i] as usize];
                let b = positions[c[(i + 1) % c.len()] as usize];
                fnorm += DVec3::new((a.y - b.y) * (a.z + b.z), (a.z - b.z) * (a.x + b.x), (a.x - b.x) * (a.y + b.y));
            }
            for &v in c {
                n[v as usize] += fnorm;
            }
        }
        n.iter().map(|v| v.try_normalize().unwrap_or(DVec3::Y)).collect()
    }

    /// The mirror twin of each vertex: the built-in table when present, else the
    /// nearest vertex to (−x, y, z), which must lie within `tolerance` mesh units.
    pub fn mirror_table(&self, tolerance: f64) -> Result<Vec<u32>> {
        if let Some(m) = &self.mirror {
            return Ok(m.clone());
        }
        let mut order: Vec<u32> = (0..self.positions.len() as u32).collect();
        order.sort_by(|a, b| self.positions[*a as usize].y.total_cmp(&self.positions[*b as usize].y));
        let ys: Vec<f64> = order.iter().map(|&i| self.positions[i as usize].y).collect();
        let mut out = Vec::with_capacity(self.positions.len());
        for (i, p) in self.positions.iter().enumerate() {
            let target = DVec3::new(-p.x, p.y, p.z);
            let lo = ys.partition_point(|&y| y < p.y - tolerance);
            let hi = ys.partition_point(|&y| y <= p.y + tolerance);
            let best = order[lo..hi]
                .iter()
                .map(|&j| (j, self.positions[j as usize].distance(target)))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .filter(|(_, d)| *d <= tolerance)
                .ok_or_else(|| Error::input(&self.origin, format!("vertex {i} at {p:?} has no mirror twin within {tolerance} units; the mesh must be symmetric about x = 0 to mirror a rig")))?;
            out.push(best.0);
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
