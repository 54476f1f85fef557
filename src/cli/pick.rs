//! `facebake view --pick HEAD`: what the landmark picking page reads and how its
//! save is checked and written (the server is src/cli/view.rs, the page
//! tools/viewer/pick.js, the landmark set src/fit/landmarks.rs, docs/FIT.md).
//!
//! The head is loaded as `fit` loads it, so a vertex index on the page is the one
//! `fit --landmarks` reads. The page gets it as [`MESH_PATH`] (the binary layout of
//! [`mesh_bin`]), the built-in head with each landmark's reference vertex as
//! [`REFERENCE_PATH`], and the set, the points so far and the save token as
//! [`STATE_PATH`]. `POST` [`SAVE_PATH`] takes `{"points": [["name", vertex], …]}`:
//! every name must be of the set and given once, every vertex a skin vertex of the
//! head; then the landmark file is written atomically to `-o`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use glam::DVec3;
use serde::Deserialize;

use crate::error::{Error, Result};
use crate::fit::landmarks::{LandmarkFile, Point, MIN_POINTS, PARTS, SET};
use crate::input::mesh::Mesh;

/// The head as loaded.
pub const MESH_PATH: &str = "/pick/mesh.bin";
/// The built-in head, where each landmark's reference vertex is.
pub const REFERENCE_PATH: &str = "/pick/reference.bin";
/// The set, the points so far, the save token.
pub const STATE_PATH: &str = "/pick/state.json";
/// Where the page posts the points.
pub const SAVE_PATH: &str = "/pick/save";
/// Largest save body taken, bytes (thirty names and indices take about 1 KiB).
pub const MAX_BODY: usize = 16 * 1024;
/// The header that must carry the page's token on a save.
pub const TOKEN_HEADER: &str = "x-facebake-token";

/// Where each landmark of the set is, as the page tells the person picking.
pub const WHERE: [(&str, &str); 30] = [
    ("forehead", "On the mid-line, two thirds of the way up from the brows to the hairline."),
    ("nasion", "The deepest point of the nose's bridge, between the eyes."),
    ("nose_tip", "Pronasale: the frontmost point of the nose."),
    ("subnasale", "Where the column between the nostrils meets the upper lip."),
    ("upper_lip", "Labrale superius: the upper lip's edge on the mid-line."),
    ("lower_lip", "Labrale inferius: the lower lip's edge on the mid-line."),
    ("chin", "Pogonion: the frontmost point of the chin."),
    ("menton", "The lowest point of the chin, under it."),
    ("brow_inner_L", "The inner end of the face's left brow, above the inner eye corner."),
    ("brow_inner_R", "The inner end of the face's right brow, above the inner eye corner."),
    ("brow_outer_L", "The outer end of the face's left brow."),
    ("brow_outer_R", "The outer end of the face's right brow."),
    ("eye_inner_L", "Endocanthion: the inner corner of the face's left eye, where the lids meet."),
    ("eye_inner_R", "Endocanthion: the inner corner of the face's right eye, where the lids meet."),
    ("eye_outer_L", "Exocanthion: the outer corner of the face's left eye."),
    ("eye_outer_R", "Exocanthion: the outer corner of the face's right eye."),
    ("upper_lid_L", "The middle of the face's left upper lid margin, above the pupil."),
    ("upper_lid_R", "The middle of the face's right upper lid margin, above the pupil."),
    ("lower_lid_L", "The middle of the face's left lower lid margin, below the pupil."),
    ("lower_lid_R", "The middle of the face's right lower lid margin, below the pupil."),
    ("ala_L", "Alare: the outermost point of the face's left nostril wing."),
    ("ala_R", "Alare: the outermost point of the face's right nostril wing."),
    ("mouth_corner_L", "Cheilion: the face's left corner of the mouth, where the lips meet."),
    ("mouth_corner_R", "Cheilion: the face's right corner of the mouth, where the lips meet."),
    ("cheek_L", "Zygion: the widest point of the face's left cheek bone."),
    ("cheek_R", "Zygion: the widest point of the face's right cheek bone."),
    ("jaw_angle_L", "Gonion: the corner of the jaw below the face's left ear."),
    ("jaw_angle_R", "Gonion: the corner of the jaw below the face's right ear."),
    ("tragus_L", "The small flap in front of the face's left ear canal."),
    ("tragus_R", "The small flap in front of the face's right ear canal."),
];

/// A mesh as the page draws and picks it, little-endian: `FBPK`, then u32 vertex
/// count, triangle count and skin triangle count, then f32 x y z per vertex (mesh
/// units), then u32 corners per triangle, the skin's triangles first.
pub fn mesh_bin(mesh: &Mesh, skin: Option<&str>) -> Vec<u8> {
    let faces = skin.and_then(|g| mesh.group(g)).map_or(0..mesh.face_count() as u32, |g| g.faces.clone());
    let fan = |f: u32| {
        let c = mesh.face(f as usize);
        (1..c.len().saturating_sub(1)).map(move |i| [c[0], c[i], c[i + 1]])
    };
    let on_skin: Vec<[u32; 3]> = faces.clone().flat_map(fan).collect();
    let rest: Vec<[u32; 3]> = (0..mesh.face_count() as u32).filter(|f| !faces.contains(f)).flat_map(fan).collect();
    let mut out = Vec::with_capacity(16 + 12 * mesh.positions.len() + 12 * (on_skin.len() + rest.len()));
    out.extend_from_slice(b"FBPK");
    for n in [mesh.positions.len(), on_skin.len() + rest.len(), on_skin.len()] {
        out.extend_from_slice(&(n as u32).to_le_bytes());
    }
    for p in &mesh.positions {
        for c in p.to_array() {
            out.extend_from_slice(&(c as f32).to_le_bytes());
        }
    }
    for t in on_skin.iter().chain(&rest) {
        for v in t {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

/// The picking session: the head, the points so far, where they are saved.
pub struct Picker {
    head: String,
    output: PathBuf,
    unit_m: f64,
    /// The skin's group, if the head has groups.
    skin_group: Option<String>,
    /// Per vertex, whether it is on the skin.
    skin: Vec<bool>,
    positions: Vec<DVec3>,
    mesh: Vec<u8>,
    reference: Vec<u8>,
    /// Per landmark of the set, its vertex on the built-in head.
    reference_vertex: Vec<u32>,
    /// The parts the starting file named, written back on save.
    parts: BTreeMap<String, String>,
    points: Mutex<BTreeMap<String, u32>>,
    notes: Vec<String>,
    token: String,
}

/// A save as the page posts it.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Save {
    points: Vec<(String, u64)>,
}

impl Picker {
    /// The session on `mesh` (read from `head`), saving to `output`, starting from
    /// the landmark file `start` when given.
    pub fn new(head: &Path, mesh: Mesh, output: PathBuf, start: Option<&Path>) -> Result<Picker> {
        let file = match start {
            Some(p) => Some((p.display().to_string(), read_start(p)?)),
            None => None,
        };
        let parts = file.as_ref().map(|(_, f)| f.parts.clone()).unwrap_or_default();
        let skin_group = crate::fit::parts::find(&mesh, &parts, |_| true).get("skin").cloned();
        let range = skin_group.as_deref().and_then(|g| mesh.group(g)).map(|g| g.vertices.clone());
        let skin: Vec<bool> =
            (0..mesh.positions.len() as u32).map(|v| range.as_ref().is_none_or(|r| r.contains(&v))).collect();
        let mut points = BTreeMap::new();
        let mut notes = Vec::new();
        if let Some((origin, f)) = &file {
            for (name, p) in &f.points {
                let at = |m: String| Error::input(origin, format!("points.{name}: {m}"));
                let v = match *p {
                    Point::Vertex(v) if (v as usize) < mesh.positions.len() => v,
                    Point::Vertex(v) => {
                        return Err(at(format!(
                            "vertex {v} out of range (the head has {} vertices)",
                            mesh.positions.len()
                        )))
                    }
                    Point::Xyz(x) => {
                        let q = DVec3::from(x);
                        if !q.is_finite() {
                            return Err(at("position is not finite".into()));
                        }
                        let v =
                            nearest_skin(&mesh.positions, &skin, q).ok_or_else(|| at("the head has no skin".into()))?;
                        notes.push(format!(
                            "{name} was a position; shown at its nearest skin vertex {v}, saved as that vertex"
                        ));
                        v
                    }
                };
                if !skin[v as usize] {
                    return Err(at(format!(
                        "vertex {v} is not on the skin ({})",
                        skin_group.as_deref().unwrap_or("?")
                    )));
                }
                points.insert(name.clone(), v);
            }
        }
        let builtin = Mesh::builtin_head();
        let hm08 = builtin.hm08_index.as_ref().expect("built-in hm08 table");
        let reference_vertex = SET
            .iter()
            .map(|l| hm08.iter().position(|&i| i == l.hm08).expect("landmark on the built-in head") as u32)
            .collect();
        Ok(Picker {
            head: head.display().to_string(),
            output,
            unit_m: mesh.unit_m,
            mesh: mesh_bin(&mesh, skin_group.as_deref()),
            reference: mesh_bin(&builtin, Some("skin")),
            skin_group,
            skin,
            positions: mesh.positions,
            reference_vertex,
            parts,
            points: Mutex::new(points),
            notes,
            token: format!("{}{}", crate::write::atomic::random_suffix(), crate::write::atomic::random_suffix()),
        })
    }

    /// The head, [`mesh_bin`]'s layout.
    pub fn mesh(&self) -> &[u8] {
        &self.mesh
    }

    /// The built-in head, [`mesh_bin`]'s layout.
    pub fn reference(&self) -> &[u8] {
        &self.reference
    }

    /// What a save must carry in [`TOKEN_HEADER`].
    pub fn token(&self) -> &str {
        &self.token
    }

    /// The page's state: the head, the set (name, region, description, reference
    /// vertex), the points so far, notes, the token.
    pub fn state_json(&self) -> Vec<u8> {
        let set: Vec<serde_json::Value> = SET
            .iter()
            .zip(&self.reference_vertex)
            .map(|(l, r)| {
                serde_json::json!({
                    "name": l.name,
                    "region": l.region,
                    "where": WHERE.iter().find(|w| w.0 == l.name).map_or("", |w| w.1),
                    "reference": r,
                })
            })
            .collect();
        let points = self.points.lock().map(|p| p.clone()).unwrap_or_default();
        let state = serde_json::json!({
            "format": "facebake-pick-1",
            "head": self.head,
            "output": self.output.display().to_string(),
            "unit_m": self.unit_m,
            "skin": self.skin_group,
            "min_points": MIN_POINTS,
            "set": set,
            "points": points,
            "parts": self.parts,
            "notes": self.notes,
            "token": self.token,
        });
        serde_json::to_vec(&state).expect("state serialises")
    }

    /// Checks a posted body, writes the landmark file and returns what the page
    /// shows; or the status and why (nothing written).
    pub fn save(&self, body: &[u8]) -> std::result::Result<String, (&'static str, String)> {
        let points = self.check(body).map_err(|m| ("400 Bad Request", m))?;
        let text = self.landmark_text(&points);
        crate::write::atomic::write_bytes(&self.output, text.as_bytes())
            .map_err(|e| ("500 Internal Server Error", e.to_string()))?;
        let n = points.len();
        if let Ok(mut held) = self.points.lock() {
            *held = points;
        }
        let json = serde_json::json!({ "saved": self.output.display().to_string(), "points": n });
        Ok(json.to_string())
    }

    /// The points of a posted body, each name of the set and given once, each
    /// vertex on the head's skin.
    fn check(&self, body: &[u8]) -> std::result::Result<BTreeMap<String, u32>, String> {
        if body.len() > MAX_BODY {
            return Err(format!("body of {} bytes: at most {MAX_BODY}", body.len()));
        }
        let text = std::str::from_utf8(body).map_err(|_| "body is not UTF-8".to_string())?;
        let save: Save = serde_json::from_str(text)
            .map_err(|e| format!("body: {e} (expected {{\"points\": [[\"name\", vertex], …]}})"))?;
        if save.points.is_empty() {
            return Err("points: none given; place at least one landmark".into());
        }
        let mut points = BTreeMap::new();
        for (name, v) in save.points {
            let shown: String = name.chars().take(40).collect::<String>().escape_debug().to_string();
            if !SET.iter().any(|l| l.name == name) {
                return Err(format!("points: `{shown}` is not a landmark of the set (docs/FIT.md)"));
            }
            let vertex = usize::try_from(v).ok().filter(|&v| v < self.skin.len()).ok_or_else(|| {
                format!("points.{name}: vertex {v} out of range (the head has {} vertices)", self.skin.len())
            })?;
            if !self.skin[vertex] {
                return Err(format!(
                    "points.{name}: vertex {vertex} is not on the skin ({})",
                    self.skin_group.as_deref().unwrap_or("?")
                ));
            }
            if points.insert(name.clone(), vertex as u32).is_some() {
                return Err(format!("points.{name}: given twice"));
            }
        }
        Ok(points)
    }

    /// The landmark file (`facebake-landmarks-1`): the points in the set's order,
    /// and the parts the starting file named.
    pub fn landmark_text(&self, points: &BTreeMap<String, u32>) -> String {
        let head = Path::new(&self.head).file_name().map_or(self.head.clone(), |n| n.to_string_lossy().into_owned());
        let head: String = head.chars().filter(|c| !c.is_control()).collect();
        let mut s = format!(
            "# Landmarks on {head}, picked with `facebake view --pick` (docs/FIT.md).\n# {} of {}; vertex indices of the head as `facebake fit` loads it.\nformat = \"facebake-landmarks-1\"\n\n[points]\n",
            points.len(),
            SET.len()
        );
        for l in &SET {
            if let Some(v) = points.get(l.name) {
                let p = self.positions[*v as usize];
                s += &format!("{} = {v:<8} # at {:.5} {:.5} {:.5}\n", l.name, p.x, p.y, p.z);
            }
        }
        if !self.parts.is_empty() {
            s += "\n[parts]\n";
            for (part, group) in &self.parts {
                s += &format!("{part} = {}\n", toml::Value::String(group.clone()));
            }
        }
        s
    }
}

/// The nearest skin vertex to `q`.
fn nearest_skin(positions: &[DVec3], skin: &[bool], q: DVec3) -> Option<u32> {
    (0..positions.len())
        .filter(|&v| skin[v])
        .min_by(|&a, &b| positions[a].distance_squared(q).total_cmp(&positions[b].distance_squared(q)))
        .map(|v| v as u32)
}

/// A landmark file to start from: its format, names of the set and parts (any
/// number of points, so a partly picked file can be edited on).
fn read_start(path: &Path) -> Result<LandmarkFile> {
    let origin = path.display().to_string();
    let text = crate::input::read_text(path)?;
    let file: LandmarkFile =
        crate::input::parse_toml(&text, &origin, "facebake-landmarks-1", |f: &LandmarkFile| &f.format)?;
    if let Some(name) = file.points.keys().find(|n| !SET.iter().any(|l| l.name == n.as_str())) {
        return Err(Error::input(&origin, format!("points.{name}: not a landmark of the set (docs/FIT.md)")));
    }
    if let Some(part) = file.parts.keys().find(|p| !PARTS.contains(&p.as_str())) {
        return Err(Error::input(&origin, format!("parts.{part}: not a part; expected one of {}", PARTS.join(", "))));
    }
    Ok(file)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_landmark_has_its_description() {
        for l in &SET {
            assert_eq!(WHERE.iter().filter(|w| w.0 == l.name).count(), 1, "{}", l.name);
        }
        assert!(WHERE.iter().all(|w| SET.iter().any(|l| l.name == w.0)));
    }

    /// The binary mesh holds the head's vertices in its own order and the skin's
    /// triangles first.
    #[test]
    fn mesh_bin_keeps_the_vertex_order() {
        let head = Mesh::builtin_head();
        let bin = mesh_bin(&head, Some("skin"));
        let word = |i: usize| u32::from_le_bytes(bin[i..i + 4].try_into().unwrap());
        let (nv, nt, ns) = (word(4) as usize, word(8) as usize, word(12) as usize);
        assert_eq!(&bin[..4], b"FBPK");
        assert_eq!(nv, head.positions.len());
        assert_eq!(nt, head.triangles().len());
        assert_eq!(bin.len(), 16 + 12 * nv + 12 * nt);
        for v in [0, 1234, nv - 1] {
            let x = f32::from_le_bytes(bin[16 + 12 * v..20 + 12 * v].try_into().unwrap());
            assert_eq!(x, head.positions[v].x as f32);
        }
        let skin = head.group("skin").unwrap().vertices.clone();
        let corners = 16 + 12 * nv;
        for t in 0..nt {
            let v = word(corners + 12 * t);
            assert_eq!(skin.contains(&v), t < ns, "triangle {t}");
        }
    }
}
