//! Stage 1a': recognising MakeHuman's hm08 base mesh in a user's file, by topology.
//!
//! Every MakeHuman character shares hm08's face connectivity, but not its vertex
//! order once exported: tobj numbers OBJ vertices per object in first-use order,
//! exporters drop the helpers and joint cubes, split UV seams, triangulate or cut
//! the head. So facebake finds the built-in head's faces in the file by their
//! connectivity alone:
//!
//! 1. Vertices are welded by position (glTF splits them at UV seams) and triangle
//!    pairs written one after the other that share an edge are rejoined into quads.
//! 2. For each part of the built-in head (skin, eyes, teeth, tongue) a seed face with
//!    a rare cyclic sequence of vertex valences is picked; every face of the file
//!    with the same sequence is a candidate.
//! 3. From a candidate, the correspondence is propagated across shared edges; a
//!    candidate is accepted when every face of the part maps, one to one, with
//!    consistent vertices. Among several accepted matches (a sphere matches itself
//!    many ways; two eyes match each other) the one nearest the part's place,
//!    carried by the least-squares affine map of the matched skin, wins.
//!
//! The matched vertices become a [`Mesh`] in the built-in head's layout (its groups,
//! hm08 ids, mirror table and weight maps), in the character's own frame; see
//! [`recognise`] for joints, missing parts and units.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::sync::OnceLock;

use glam::{DMat3, DVec3};
use serde::Serialize;

use crate::error::{Error, Result};
use crate::input::mesh::{Group, Mesh};

/// `hm08_index` of a vertex that is not one of the head's hm08 vertices (the rest
/// of a body kept with `--whole-mesh`).
pub const NOT_HM08: u32 = u32::MAX;
const NONE: u32 = u32::MAX;
/// Vertices whose affine map carries a joint or a missing part.
const NEIGHBOURS: usize = 512;
/// How far (decimetres of the built-in head, scaled to the character) a part may lie
/// from where the skin's affine map puts it: a fifth of the head's height.
const NEAR: f64 = 0.5;
/// Seed faces tried per part, rarest signature first.
const SEEDS: usize = 4;
/// Accepted matches compared per part (symmetric parts match themselves many ways).
const MAX_MATCHES: usize = 64;
/// hm08's joint cubes (MakeHuman's own joint positions; base-mesh layout only).
const JOINT_CUBES: [(&str, &str); 9] = [
    ("jaw_pivot", "joint-mouth"),
    ("chin", "joint-jaw"),
    ("eye_L", "joint-l-eye"),
    ("eye_R", "joint-r-eye"),
    ("upperlid_L", "joint-l-upperlid"),
    ("lowerlid_L", "joint-l-lowerlid"),
    ("upperlid_R", "joint-r-upperlid"),
    ("lowerlid_R", "joint-r-lowerlid"),
    ("head", "joint-head"),
];

/// How an hm08 character arrived.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Layout {
    /// MakeHuman's / anny's whole `base.obj`: body, helpers and joint cubes.
    BaseMesh,
    /// A body without helpers (eyes, teeth, tongue separate proxies or absent).
    Body,
    /// The head cut from a body.
    HeadOnly,
}

impl Layout {
    fn describe(self) -> &'static str {
        match self {
            Layout::BaseMesh => "whole hm08 base mesh with helpers and joint cubes",
            Layout::Body => "hm08 body without helpers",
            Layout::HeadOnly => "hm08 head-only cut",
        }
    }
}

/// What [`recognise`] found, for the terminal, the bake report and glTF extras.
#[derive(Debug, Clone, Serialize)]
pub struct Recognition {
    /// The layout recognised.
    pub layout: Layout,
    /// Parts of the built-in head found in the file.
    pub found: Vec<String>,
    /// Parts not in the file: fitted in from the built-in head, carried by the
    /// affine map of the nearest matched skin.
    pub missing: Vec<String>,
    /// Metres per file unit.
    pub unit_m: f64,
    /// `--unit`, or detected from the head height.
    pub unit_from: String,
    /// Head height (the skin's extent along +Y), metres.
    pub head_height_m: f64,
    /// Where the joints came from.
    pub joints_from: String,
    /// Output positions = file positions × `scale_to_m` metres (frame kept: no
    /// rotation, no translation).
    pub scale_to_m: f64,
    /// Whether the whole file is kept (`--whole-mesh`) or only the head region.
    pub whole_mesh: bool,
    /// Vertices of the output mesh.
    pub vertices: usize,
    /// Faces of the output mesh.
    pub faces: usize,
}

impl Recognition {
    /// One line for the terminal.
    pub fn summary(&self, origin: &str) -> String {
        let missing = if self.missing.is_empty() {
            "none".to_string()
        } else {
            format!("{} (fitted in from the built-in head)", self.missing.join(", "))
        };
        format!(
            "{origin}: recognised {}; found {}; missing {missing}; unit {} m ({}), head {:.1} cm; joints {}; output {} ({} vertices, metres, the character's frame)",
            self.layout.describe(),
            self.found.join(", "),
            self.unit_m,
            self.unit_from,
            self.head_height_m * 100.0,
            self.joints_from,
            if self.whole_mesh { "the whole mesh" } else { "the head region" },
            self.vertices,
        )
    }
}

/// Face connectivity with welded vertices.
struct Topo {
    start: Vec<u32>,
    corner: Vec<u32>,
    /// Directed edge (a, b) → (face, corner of a).
    edge: HashMap<(u32, u32), (u32, u32)>,
    valence: Vec<u32>,
    boundary: Vec<bool>,
}

impl Topo {
    fn new(start: Vec<u32>, corner: Vec<u32>, vertices: usize) -> Topo {
        let mut edge = HashMap::with_capacity(corner.len());
        let faces = start.len() - 1;
        for f in 0..faces {
            let c = &corner[start[f] as usize..start[f + 1] as usize];
            for i in 0..c.len() {
                edge.entry((c[i], c[(i + 1) % c.len()])).or_insert((f as u32, i as u32));
            }
        }
        let mut valence = vec![0u32; vertices];
        let mut boundary = vec![false; vertices];
        for &(a, b) in edge.keys() {
            let twin = edge.contains_key(&(b, a));
            if !twin || a < b {
                valence[a as usize] += 1;
                valence[b as usize] += 1;
            }
            if !twin {
                boundary[a as usize] = true;
                boundary[b as usize] = true;
            }
        }
        Topo { start, corner, edge, valence, boundary }
    }

    fn faces(&self) -> usize {
        self.start.len() - 1
    }

    fn face(&self, f: u32) -> &[u32] {
        &self.corner[self.start[f as usize] as usize..self.start[f as usize + 1] as usize]
    }

    /// The face across edge `i` of face `f`, and the corner of that face that holds
    /// edge `i`'s end vertex.
    fn across(&self, f: u32, i: usize) -> Option<(u32, u32)> {
        let c = self.face(f);
        self.edge.get(&(c[(i + 1) % c.len()], c[i])).copied()
    }

    fn signature(&self, f: u32) -> Vec<u32> {
        self.face(f).iter().map(|&v| self.valence[v as usize]).collect()
    }
}

/// The smallest rotation of a cyclic sequence.
fn canonical(s: &[u32]) -> Vec<u32> {
    (0..s.len()).map(|k| s[k..].iter().chain(&s[..k]).copied().collect::<Vec<_>>()).min().unwrap_or_default()
}

/// The built-in head and its connectivity.
struct Reference {
    head: Mesh,
    topo: Topo,
}

fn reference() -> &'static Reference {
    static REF: OnceLock<Reference> = OnceLock::new();
    REF.get_or_init(|| {
        let head = Mesh::builtin_head();
        let topo = Topo::new(head.face_start.clone(), head.corner_vertex.clone(), head.positions.len());
        Reference { head, topo }
    })
}

/// The user's mesh as welded, quad-rejoined connectivity.
struct UserTopo {
    topo: Topo,
    /// Welded vertex → a position in file units.
    position: Vec<DVec3>,
    /// Per topo face: the mesh faces it came from (one, or a rejoined triangle pair)
    /// and the mesh corner of each topo corner.
    corner_source: Vec<u32>,
}

fn user_topo(mesh: &Mesh) -> UserTopo {
    let mut index: HashMap<[u64; 3], u32> = HashMap::new();
    let mut position = Vec::new();
    let weld: Vec<u32> = mesh
        .positions
        .iter()
        .map(|p| {
            *index.entry([p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]).or_insert_with(|| {
                position.push(*p);
                position.len() as u32 - 1
            })
        })
        .collect();
    let mut start = vec![0u32];
    let mut corner = Vec::new();
    let mut corner_source = Vec::new();
    let mut f = 0;
    let n = mesh.face_count();
    let corners = |f: usize| mesh.face_start[f] as usize..mesh.face_start[f + 1] as usize;
    while f < n {
        let a: Vec<usize> = corners(f).collect();
        if a.len() == 3 && f + 1 < n && mesh.face(f + 1).len() == 3 {
            if let Some(quad) = rejoin(mesh, &weld, &a, &corners(f + 1).collect::<Vec<_>>()) {
                corner.extend(quad.iter().map(|&c| weld[mesh.corner_vertex[c] as usize]));
                corner_source.extend(quad.iter().map(|&c| c as u32));
                start.push(corner.len() as u32);
                f += 2;
                continue;
            }
        }
        corner.extend(a.iter().map(|&c| weld[mesh.corner_vertex[c] as usize]));
        corner_source.extend(a.iter().map(|&c| c as u32));
        start.push(corner.len() as u32);
        f += 1;
    }
    UserTopo { topo: Topo::new(start, corner, position.len()), position, corner_source }
}

/// Two triangles (mesh corners) sharing an edge in opposite directions, as a quad's
/// corners in order; `None` when they share no edge.
fn rejoin(mesh: &Mesh, weld: &[u32], a: &[usize], b: &[usize]) -> Option<[usize; 4]> {
    let w = |c: usize| weld[mesh.corner_vertex[c] as usize];
    for i in 0..3 {
        let (p, q) = (w(a[i]), w(a[(i + 1) % 3]));
        for j in 0..3 {
            if w(b[j]) == q && w(b[(j + 1) % 3]) == p {
                let other = b[(j + 2) % 3];
                if [w(a[0]), w(a[1]), w(a[2])].contains(&w(other)) {
                    return None;
                }
                // a = (p, q, r) from corner i; the quad is p, other, q, r.
                return Some([a[i], other, a[(i + 1) % 3], a[(i + 2) % 3]]);
            }
        }
    }
    None
}

/// A part's correspondence: per reference face of the part, the user face and the
/// corner offset (reference corner c ↔ user corner (c + offset) mod n).
type FaceMatch = Vec<(u32, u32)>;

struct Matcher<'a> {
    r: &'a Topo,
    u: &'a Topo,
    vmap: Vec<u32>,
    umap: Vec<u32>,
    face_of: Vec<(u32, u32)>,
    claimed: Vec<bool>,
    taken: Vec<bool>,
    touched_r: Vec<u32>,
    touched_u: Vec<u32>,
    touched_f: Vec<u32>,
}

impl<'a> Matcher<'a> {
    fn new(r: &'a Topo, u: &'a Topo, user_vertices: usize) -> Matcher<'a> {
        Matcher {
            r,
            u,
            vmap: vec![NONE; r.valence.len()],
            umap: vec![NONE; user_vertices],
            face_of: vec![(NONE, 0); r.faces()],
            claimed: vec![false; u.faces()],
            taken: vec![false; user_vertices],
            touched_r: Vec::new(),
            touched_u: Vec::new(),
            touched_f: Vec::new(),
        }
    }

    fn reset(&mut self) {
        for &v in &self.touched_r {
            self.vmap[v as usize] = NONE;
        }
        for &v in &self.touched_u {
            self.umap[v as usize] = NONE;
        }
        for &f in &self.touched_f {
            self.face_of[f as usize] = (NONE, 0);
        }
        self.touched_r.clear();
        self.touched_u.clear();
        self.touched_f.clear();
    }

    fn assign(&mut self, fr: u32, fu: u32, k: u32) -> bool {
        let (cr, cu) = (self.r.face(fr), self.u.face(fu));
        if cr.len() != cu.len() || self.claimed[fu as usize] {
            return false;
        }
        let n = cr.len();
        for (i, &vr) in cr.iter().enumerate() {
            let vu = cu[(i + k as usize) % n];
            if self.taken[vu as usize] {
                return false;
            }
            let (m, back) = (self.vmap[vr as usize], self.umap[vu as usize]);
            if m == NONE && back == NONE {
                self.vmap[vr as usize] = vu;
                self.umap[vu as usize] = vr;
                self.touched_r.push(vr);
                self.touched_u.push(vu);
            } else if m != vu || back != vr {
                return false;
            }
        }
        self.face_of[fr as usize] = (fu, k);
        self.touched_f.push(fr);
        true
    }

    /// Propagates from `seed` ↔ (`fu`, `k`) over the reference faces `part`; the
    /// match when all of them map.
    fn grow(&mut self, part: std::ops::Range<u32>, seed: u32, fu: u32, k: u32) -> Option<FaceMatch> {
        self.reset();
        if !self.assign(seed, fu, k) {
            return None;
        }
        let mut queue = vec![seed];
        while let Some(fr) = queue.pop() {
            let (fu, k) = self.face_of[fr as usize];
            let n = self.r.face(fr).len();
            for i in 0..n {
                let Some((gr, jr)) = self.r.across(fr, i) else { continue };
                if !part.contains(&gr) {
                    continue;
                }
                let (gu, ju) = self.u.across(fu, (i + k as usize) % n)?;
                let m = self.r.face(gr).len() as u32;
                let kg = (ju + m - jr % m) % m;
                match self.face_of[gr as usize] {
                    (NONE, _) => {
                        if !self.assign(gr, gu, kg) {
                            return None;
                        }
                        queue.push(gr);
                    }
                    done if done != (gu, kg) => return None,
                    _ => {}
                }
            }
        }
        part.clone().map(|f| Some(self.face_of[f as usize]).filter(|m| m.0 != NONE)).collect()
    }
}

/// A least-squares affine map from `from` to `to`: `to ≈ a (from − cf) + ct`.
#[derive(Debug, Clone, Copy)]
struct Affine {
    a: DMat3,
    cf: DVec3,
    ct: DVec3,
}

impl Affine {
    fn fit(pairs: &[(DVec3, DVec3)]) -> Option<Affine> {
        let n = pairs.len() as f64;
        let cf = pairs.iter().map(|p| p.0).sum::<DVec3>() / n;
        let ct = pairs.iter().map(|p| p.1).sum::<DVec3>() / n;
        let (mut sxx, mut syx) = (DMat3::ZERO, DMat3::ZERO);
        for (f, t) in pairs {
            let (x, y) = (*f - cf, *t - ct);
            sxx += DMat3::from_cols(x * x.x, x * x.y, x * x.z);
            syx += DMat3::from_cols(y * x.x, y * x.y, y * x.z);
        }
        let det = sxx.determinant();
        (det.is_finite() && det.abs() > 1e-18 * sxx.to_cols_array().iter().map(|v| v.abs()).sum::<f64>().powi(3))
            .then(|| Affine { a: syx * sxx.inverse(), cf, ct })
            .filter(|m| m.a.is_finite())
    }

    fn apply(&self, p: DVec3) -> DVec3 {
        self.a * (p - self.cf) + self.ct
    }
}

/// Recognises hm08 in `user` and returns it in the built-in head's layout (or the
/// whole file with the head first, `whole_mesh`), in decimetres like the built-in
/// head (written in metres), in the character's own frame.
///
/// * Units: `unit` (metres per file unit) when given, else the power of ten that
///   brings the head (the affine map's scale) nearest the built-in head's size.
/// * Joints: the centroids of MakeHuman's joint cubes when the file has them (groups
///   `joint-mouth`, `joint-l-eye`, …, 8 vertices each), else each default joint
///   carried by the least-squares affine map of the 512 nearest matched vertices
///   (so the eye joints follow the eyeballs when they are in the file).
/// * Missing parts (eyes, teeth, tongue not in the file) are fitted in from the
///   built-in head the same way, so the rig has everything it moves.
pub fn recognise(user: &Mesh, unit: Option<f64>, whole_mesh: bool) -> Result<(Mesh, Recognition)> {
    let reference = reference();
    let (head, rt) = (&reference.head, &reference.topo);
    let ut = user_topo(user);
    let mut matcher = Matcher::new(rt, &ut.topo, ut.position.len());
    let mut by_signature: HashMap<Vec<u32>, Vec<u32>> = HashMap::new();
    for f in 0..ut.topo.faces() as u32 {
        by_signature.entry(canonical(&ut.topo.signature(f))).or_default().push(f);
    }
    let mut skin_map: Option<Affine> = None;
    let mut parts: Vec<(&Group, Option<FaceMatch>)> = Vec::new();
    let mut best_skin = 0usize;
    for group in &head.groups {
        let near = skin_map.map(|map| Near { map, radius: NEAR * map.a.determinant().abs().cbrt() });
        let matches = part_matches(&mut matcher, rt, &ut, group, &by_signature, near, &mut best_skin);
        let chosen = choose(&matches, group, head, &ut, rt, near);
        if let Some(m) = &chosen {
            for &(fu, _) in m {
                matcher.claimed[fu as usize] = true;
                for &v in ut.topo.face(fu) {
                    matcher.taken[v as usize] = true;
                }
            }
            if group.name == "skin" {
                skin_map = Affine::fit(&vertex_pairs(m, group, head, &ut, rt));
            }
        }
        if group.name == "skin" && chosen.is_none() {
            return Err(not_hm08(user, best_skin, group.faces.len()));
        }
        parts.push((group, chosen));
    }
    let skin_map = skin_map.ok_or_else(|| not_hm08(user, best_skin, head.groups[0].faces.len()))?;
    // Reference vertex → welded user vertex.
    let mut vmap = vec![NONE; head.positions.len()];
    for (group, m) in &parts {
        for (f, &(fu, k)) in m.iter().flatten().enumerate() {
            let fr = group.faces.start + f as u32;
            let (cr, cu) = (rt.face(fr), ut.topo.face(fu));
            for (i, &vr) in cr.iter().enumerate() {
                vmap[vr as usize] = cu[(i + k as usize) % cu.len()];
            }
        }
    }
    let scale_dm = skin_map.a.determinant().abs().cbrt(); // file units per decimetre
    let (unit_m, unit_from) = match unit {
        Some(u) => (u, "--unit".to_string()),
        None => {
            let raw = 0.1 / scale_dm;
            let u = [1.0, 0.1, 0.01, 0.001]
                .into_iter()
                .min_by(|a: &f64, b: &f64| (raw / a).log10().abs().total_cmp(&(raw / b).log10().abs()))
                .expect("four units");
            (u, "detected from the head size; give --unit to override".to_string())
        }
    };
    let to_dm = unit_m / 0.1;
    let mut out = head.clone();
    out.origin = user.origin.clone();
    let found: Vec<usize> = (0..head.positions.len()).filter(|&v| vmap[v] != NONE).collect();
    for (group, m) in &parts {
        let range = group.vertices.start as usize..group.vertices.end as usize;
        if m.is_some() {
            for v in range {
                out.positions[v] = ut.position[vmap[v] as usize] * to_dm;
            }
        } else {
            let centre = head.positions[range.clone()].iter().sum::<DVec3>() / range.len() as f64;
            let map = local_map(head, &ut, &vmap, &found, centre).unwrap_or(skin_map);
            for v in range {
                out.positions[v] = map.apply(head.positions[v]) * to_dm;
            }
        }
    }
    let (joints, joints_from) = joints(user, head, &ut, &vmap, &found, skin_map, to_dm);
    out.joints = joints;
    set_uvs(&mut out, user, &ut, &parts);
    let head_faces: HashSet<u32> = parts.iter().flat_map(|(_, m)| m.iter().flatten().map(|p| p.0)).collect();
    let layout = classify(&ut.topo, &parts, &head_faces);
    if whole_mesh {
        append_rest(&mut out, user, &ut, &vmap, &head_faces, to_dm);
    }
    let (lo, hi) = out.bounds(Some(out.groups[0].vertices.clone()));
    let recognition = Recognition {
        layout,
        found: parts.iter().filter(|p| p.1.is_some()).map(|p| p.0.name.clone()).collect(),
        missing: parts.iter().filter(|p| p.1.is_none()).map(|p| p.0.name.clone()).collect(),
        unit_m,
        unit_from,
        head_height_m: (hi.y - lo.y) * 0.1,
        joints_from,
        scale_to_m: unit_m,
        whole_mesh,
        vertices: out.positions.len(),
        faces: out.face_count(),
    };
    Ok((out, recognition))
}

fn not_hm08(user: &Mesh, best: usize, total: usize) -> Error {
    Error::input(
        &user.origin,
        format!(
            "not recognised as a MakeHuman (hm08) character: at most {best} of the {total} faces of hm08's head match its connectivity ({} faces read){}; the built-in rig needs an hm08 mesh (whole base mesh, a body, or a head cut at least as large as facebake's; quads, or triangle pairs written one after the other). For another mesh, write a rig with vertex_ids = \"mesh\" (docs/RIG.md) and pass --rig",
            user.face_count(),
            if best * 2 > total { " (a head cut smaller than facebake's, or edited topology?)" } else { "" }
        ),
    )
}

/// Where a part should be: the skin's affine map, and how far from it a match may lie
/// (file units).
#[derive(Clone, Copy)]
struct Near {
    map: Affine,
    radius: f64,
}

fn centroid(points: impl Iterator<Item = DVec3>) -> DVec3 {
    let (sum, n) = points.fold((DVec3::ZERO, 0usize), |(s, n), p| (s + p, n + 1));
    sum / n.max(1) as f64
}

/// All accepted matches of one part, from its rarest seeds; after the skin, only
/// candidates near where the skin puts the seed.
fn part_matches(
    matcher: &mut Matcher,
    rt: &Topo,
    user: &UserTopo,
    group: &Group,
    by_signature: &HashMap<Vec<u32>, Vec<u32>>,
    near: Option<Near>,
    best: &mut usize,
) -> Vec<FaceMatch> {
    let ut = &user.topo;
    let head = &reference().head;
    let mut count: HashMap<Vec<u32>, usize> = HashMap::new();
    let interior = |f: u32| rt.face(f).iter().all(|&v| !rt.boundary[v as usize]);
    for f in group.faces.clone().filter(|&f| interior(f)) {
        *count.entry(canonical(&rt.signature(f))).or_default() += 1;
    }
    let mut seeds: Vec<u32> = group.faces.clone().filter(|&f| interior(f)).collect();
    seeds.sort_by_key(|&f| {
        let s = canonical(&rt.signature(f));
        (count[&s], by_signature.get(&s).map_or(0, Vec::len), f)
    });
    let mut matches = Vec::new();
    for &seed in seeds.iter().take(SEEDS) {
        let sig = rt.signature(seed);
        let Some(candidates) = by_signature.get(&canonical(&sig)) else { continue };
        let expected = near.map(|n| n.map.apply(centroid(rt.face(seed).iter().map(|&v| head.positions[v as usize]))));
        for &fu in candidates {
            if let (Some(n), Some(e)) = (near, expected) {
                if centroid(ut.face(fu).iter().map(|&v| user.position[v as usize])).distance(e) > n.radius {
                    continue;
                }
            }
            let us = ut.signature(fu);
            for k in 0..us.len() as u32 {
                if (0..sig.len()).any(|i| us[(i + k as usize) % us.len()] != sig[i]) {
                    continue;
                }
                match matcher.grow(group.faces.clone(), seed, fu, k) {
                    Some(m) => {
                        *best = group.faces.len();
                        if !matches.contains(&m) {
                            matches.push(m);
                        }
                    }
                    None => *best = (*best).max(matcher.touched_f.len()),
                }
                if matches.len() >= MAX_MATCHES {
                    return matches;
                }
            }
        }
        if !matches.is_empty() && group.name == "skin" {
            break;
        }
    }
    matches
}

fn vertex_pairs(m: &FaceMatch, group: &Group, head: &Mesh, ut: &UserTopo, rt: &Topo) -> Vec<(DVec3, DVec3)> {
    let mut pairs = Vec::new();
    for (f, &(fu, k)) in m.iter().enumerate() {
        let (cr, cu) = (rt.face(group.faces.start + f as u32), ut.topo.face(fu));
        for (i, &vr) in cr.iter().enumerate() {
            pairs.push((head.positions[vr as usize], ut.position[cu[(i + k as usize) % cu.len()] as usize]));
        }
    }
    pairs
}

/// The match nearest the part's place (carried by the skin's affine map), when it
/// lies within the radius on average; the skin itself takes the first match.
fn choose(
    matches: &[FaceMatch],
    group: &Group,
    head: &Mesh,
    ut: &UserTopo,
    rt: &Topo,
    near: Option<Near>,
) -> Option<FaceMatch> {
    let Some(Near { map: skin, radius }) = near else { return matches.first().cloned() };
    matches
        .iter()
        .map(|m| {
            let pairs = vertex_pairs(m, group, head, ut, rt);
            let err = pairs.iter().map(|(r, u)| skin.apply(*r).distance(*u)).sum::<f64>() / pairs.len() as f64;
            (m, err)
        })
        .filter(|(_, err)| *err <= radius)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(m, _)| m.clone())
}

/// The affine map of the matched vertices nearest `centre` (reference positions).
fn local_map(head: &Mesh, ut: &UserTopo, vmap: &[u32], found: &[usize], centre: DVec3) -> Option<Affine> {
    nearest_map(found.iter().map(|&v| (head.positions[v], ut.position[vmap[v] as usize])).collect(), centre)
}

/// The least-squares affine map of the [`NEIGHBOURS`] pairs (from, to) whose `from`
/// lies nearest `centre`; None with fewer than 8 or a degenerate set.
fn nearest_map(pairs: Vec<(DVec3, DVec3)>, centre: DVec3) -> Option<Affine> {
    let mut near: Vec<(f64, (DVec3, DVec3))> = pairs.into_iter().map(|p| (p.0.distance_squared(centre), p)).collect();
    let k = NEIGHBOURS.min(near.len());
    if k < 8 {
        return None;
    }
    near.select_nth_unstable_by(k - 1, |a, b| a.0.total_cmp(&b.0));
    let pairs: Vec<(DVec3, DVec3)> = near[..k].iter().map(|n| n.1).collect();
    Affine::fit(&pairs)
}

/// Where `centre` lands, carried as a character's joints are carried from the
/// built-in head: by the least-squares affine map of the [`NEIGHBOURS`] pairs
/// (from, to) nearest it. None with fewer than 8 pairs or a degenerate set.
pub fn carry_point(pairs: &[(DVec3, DVec3)], centre: DVec3) -> Option<DVec3> {
    nearest_map(pairs.to_vec(), centre).map(|m| m.apply(centre))
}

fn joints(
    user: &Mesh,
    head: &Mesh,
    ut: &UserTopo,
    vmap: &[u32],
    found: &[usize],
    skin: Affine,
    to_dm: f64,
) -> (BTreeMap<String, DVec3>, String) {
    let cube = |name: &str| {
        let g = user.group(name).filter(|g| g.vertices.len() == 8)?;
        Some(user.positions[g.vertices.start as usize..g.vertices.end as usize].iter().sum::<DVec3>() / 8.0)
    };
    let cubes: Option<Vec<(&str, DVec3)>> = JOINT_CUBES.iter().map(|&(j, c)| Some((j, cube(c)?))).collect();
    if let Some(cubes) = cubes {
        let joints = cubes.into_iter().map(|(j, p)| (j.to_string(), p * to_dm)).collect();
        return (joints, "from MakeHuman's joint cubes".into());
    }
    // The teeth and tongue are left out: a rig may place them against the lips
    // (`[mouth_interior]`), so a file facebake wrote holds them elsewhere than the
    // built-in head, while the skin and eyes are where MakeHuman puts them.
    let interior = |v: usize| {
        head.group_of(v as u32).is_some_and(|g| matches!(g.name.as_str(), "teeth_upper" | "teeth_lower" | "tongue"))
    };
    let found: Vec<usize> = found.iter().copied().filter(|&v| !interior(v)).collect();
    let joints = head
        .joints
        .iter()
        .map(|(name, &p)| {
            let map = local_map(head, ut, vmap, &found, p).unwrap_or(skin);
            (name.clone(), map.apply(p) * to_dm)
        })
        .collect();
    (joints, "carried from the built-in head by the local affine map of the nearest matched vertices".into())
}

/// UVs from the file (through the matched corners) when it has them; else none.
fn set_uvs(out: &mut Mesh, user: &Mesh, ut: &UserTopo, parts: &[(&Group, Option<FaceMatch>)]) {
    if user.corner_uv.is_empty() {
        out.uvs.clear();
        out.corner_uv.clear();
        return;
    }
    let offset = user.uvs.len() as u32;
    let mut uvs = user.uvs.clone();
    uvs.extend(&out.uvs);
    for (group, m) in parts {
        for f in group.faces.clone() {
            let (s, e) = (out.face_start[f as usize] as usize, out.face_start[f as usize + 1] as usize);
            match m {
                Some(m) => {
                    let (fu, k) = m[(f - group.faces.start) as usize];
                    let cs = ut.topo.start[fu as usize] as usize;
                    let n = e - s;
                    for i in 0..n {
                        out.corner_uv[s + i] = user.corner_uv[ut.corner_source[cs + (i + k as usize) % n] as usize];
                    }
                }
                None => out.corner_uv[s..e].iter_mut().for_each(|c| *c += offset),
            }
        }
    }
    out.uvs = uvs;
}

/// Base mesh (many small helper/joint-cube components), body, or head-only.
fn classify(ut: &Topo, parts: &[(&Group, Option<FaceMatch>)], head_faces: &HashSet<u32>) -> Layout {
    let n = ut.valence.len();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }
    for f in 0..ut.faces() as u32 {
        let c = ut.face(f);
        for w in c.windows(2) {
            let (a, b) = (find(&mut parent, w[0]), find(&mut parent, w[1]));
            parent[a as usize] = b;
        }
    }
    let mut faces_in: HashMap<u32, usize> = HashMap::new();
    for f in 0..ut.faces() as u32 {
        *faces_in.entry(find(&mut parent, ut.face(f)[0])).or_default() += 1;
    }
    let skin = parts[0].1.as_ref().expect("skin matched");
    let skin_root = find(&mut parent, ut.face(skin[0].0)[0]);
    let matched_roots: HashSet<u32> = head_faces
        .iter()
        .map(|&f| ut.face(f)[0])
        .collect::<Vec<_>>()
        .into_iter()
        .map(|v| find(&mut parent, v))
        .collect();
    let others = faces_in.keys().filter(|r| !matched_roots.contains(r)).count();
    if faces_in[&skin_root] * 2 < skin.len() * 3 {
        Layout::HeadOnly
    } else if others >= 30 {
        Layout::BaseMesh
    } else {
        Layout::Body
    }
}

/// Appends every file vertex and face not in the head (welded duplicates of head
/// vertices become the head vertex), as group `body`.
fn append_rest(out: &mut Mesh, user: &Mesh, ut: &UserTopo, vmap: &[u32], head_faces: &HashSet<u32>, to_dm: f64) {
    let mut index = vec![NONE; ut.position.len()];
    for (v, &u) in vmap.iter().enumerate() {
        if u != NONE {
            index[u as usize] = v as u32;
        }
    }
    let (v0, f0) = (out.positions.len() as u32, out.face_count() as u32);
    let with_uv = !out.corner_uv.is_empty();
    for f in (0..ut.topo.faces() as u32).filter(|f| !head_faces.contains(f)) {
        let (s, e) = (ut.topo.start[f as usize] as usize, ut.topo.start[f as usize + 1] as usize);
        for c in s..e {
            let w = ut.topo.corner[c] as usize;
            if index[w] == NONE {
                index[w] = out.positions.len() as u32;
                out.positions.push(ut.position[w] * to_dm);
            }
            out.corner_vertex.push(index[w]);
            if with_uv {
                out.corner_uv.push(user.corner_uv[ut.corner_source[c] as usize]);
            }
        }
        out.face_start.push(out.corner_vertex.len() as u32);
    }
    let n = out.positions.len();
    out.groups.push(Group { name: "body".into(), vertices: v0..n as u32, faces: f0..out.face_count() as u32 });
    if let Some(h) = &mut out.hm08_index {
        h.resize(n, NOT_HM08);
    }
    if let Some(m) = &mut out.mirror {
        m.extend(v0..n as u32);
    }
    for w in out.weight_maps.values_mut() {
        w.resize(n, 0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn canonical_is_the_smallest_rotation() {
        assert_eq!(canonical(&[5, 4, 3, 4]), [3, 4, 5, 4]);
        assert_eq!(canonical(&[4, 4, 4, 4]), [4, 4, 4, 4]);
    }

    #[test]
    fn consecutive_triangles_of_a_quad_are_rejoined_in_order() {
        // The fan of quad (0 1 2 3): (0 1 2), (0 2 3).
        let text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n";
        let mesh = Mesh::from_obj_text(text, "fan.obj", 1.0).unwrap();
        let ut = user_topo(&mesh);
        assert_eq!(ut.topo.faces(), 1);
        let quad = canonical(ut.topo.face(0));
        assert_eq!(quad, [0, 1, 2, 3]);
        // Two triangles that share only a vertex stay triangles.
        let text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 2 0 0\nv 2 1 0\nf 1 2 3\nf 2 4 5\n";
        let ut = user_topo(&Mesh::from_obj_text(text, "two.obj", 1.0).unwrap());
        assert_eq!(ut.topo.faces(), 2);
    }
}
