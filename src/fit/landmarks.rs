//! The landmark set and landmark files (`--landmarks LM.toml`, docs/FIT.md).
//!
//! Thirty points a person can find on any face, after the anthropometric
//! landmarks of L. G. Farkas, *Anthropometry of the Head and Face* (1994): on the
//! mid-line forehead, nasion, pronasale (nose tip), subnasale, labrale superius and
//! inferius (the lips' midpoints), pogonion (chin) and menton; on each side the
//! brow's inner and outer end, endocanthion and exocanthion (the eye's corners), the
//! upper and lower lid's midpoint, alare, cheilion (the mouth's corner), zygion
//! (cheek), gonion (the jaw's angle) and tragion. Each is an hm08 vertex of the
//! built-in head, picked with tools/pick_vertex.py (the frontmost skin vertex at
//! the point; the mid-line ones as extremes of the mid-line: the nose tip the
//! frontmost, nasion and subnasale the deepest above and below it; gonion the corner
//! of the jaw, where the skin turns from the jaw's side to under its lower border);
//! the right side's are the left's mirror twins in hm08's mirror table.

use std::collections::BTreeMap;
use std::path::Path;

use glam::DVec3;
use serde::Deserialize;

use crate::error::{Error, Result};
use crate::input::mesh::Mesh;

/// A named landmark: its hm08 vertex on the built-in head and its face region.
#[derive(Debug, Clone, Copy)]
pub struct Landmark {
    /// Name used in landmark files.
    pub name: &'static str,
    /// hm08 vertex of the built-in head.
    pub hm08: u32,
    /// Face region it stands for in the registration report.
    pub region: &'static str,
}

const fn lm(name: &'static str, hm08: u32, region: &'static str) -> Landmark {
    Landmark { name, hm08, region }
}

/// The landmark set.
pub const SET: [Landmark; 30] = [
    lm("forehead", 983, "forehead"),
    lm("nasion", 132, "nose"),
    lm("nose_tip", 297, "nose"),
    lm("subnasale", 605, "nose"),
    lm("upper_lip", 466, "mouth"),
    lm("lower_lip", 495, "mouth"),
    lm("chin", 5162, "chin"),
    lm("menton", 991, "chin"),
    lm("brow_inner_L", 6983, "brows"),
    lm("brow_inner_R", 208, "brows"),
    lm("brow_outer_L", 6999, "brows"),
    lm("brow_outer_R", 225, "brows"),
    lm("eye_inner_L", 7796, "eyes"),
    lm("eye_inner_R", 1104, "eyes"),
    lm("eye_outer_L", 7755, "eyes"),
    lm("eye_outer_R", 1063, "eyes"),
    lm("upper_lid_L", 6785, "eyes"),
    lm("upper_lid_R", 1, "eyes"),
    lm("lower_lid_L", 11479, "eyes"),
    lm("lower_lid_R", 4861, "eyes"),
    lm("ala_L", 7086, "nose"),
    lm("ala_R", 324, "nose"),
    lm("mouth_corner_L", 7184, "mouth"),
    lm("mouth_corner_R", 424, "mouth"),
    lm("cheek_L", 11812, "cheeks"),
    lm("cheek_R", 5201, "cheeks"),
    lm("jaw_angle_L", 7481, "jaw"),
    lm("jaw_angle_R", 762, "jaw"),
    lm("tragus_L", 7572, "ears"),
    lm("tragus_R", 867, "ears"),
];

/// The fewest landmarks a fit takes (the similarity needs three, the spline four
/// off one plane; eight keep one bad point from deciding the fit).
pub const MIN_POINTS: usize = 8;

/// The landmark's mirror name (`eye_inner_L` ↔ `eye_inner_R`), if it has one.
pub fn mirror_name(name: &str) -> Option<String> {
    name.strip_suffix("_L").map(|s| format!("{s}_R")).or_else(|| name.strip_suffix("_R").map(|s| format!("{s}_L")))
}

/// A landmark on the user's mesh: a vertex index or a position (mesh units).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(untagged)]
pub enum Point {
    /// A vertex of the mesh.
    Vertex(u32),
    /// A position.
    Xyz([f64; 3]),
}

/// A landmark file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LandmarkFile {
    /// Always `facebake-landmarks-1`.
    pub format: String,
    /// Landmark name → its point on the mesh.
    #[serde(default)]
    pub points: BTreeMap<String, Point>,
    /// The template's parts by the mesh's group names: `skin`, `eye_L`, `eye_R`,
    /// `teeth_upper`, `teeth_lower`, `tongue`.
    #[serde(default)]
    pub parts: BTreeMap<String, String>,
}

/// The parts a fit looks for.
pub const PARTS: [&str; 6] = ["skin", "eye_L", "eye_R", "teeth_upper", "teeth_lower", "tongue"];

impl LandmarkFile {
    /// Reads and checks a landmark file against the set (names, at least
    /// [`MIN_POINTS`]).
    pub fn read(path: &Path) -> Result<LandmarkFile> {
        let file = Self::read_some(path)?;
        if file.points.len() < MIN_POINTS {
            return Err(Error::input(
                path.display().to_string(),
                format!(
                    "{} landmarks given: a fit needs at least {MIN_POINTS} of the set (docs/FIT.md)",
                    file.points.len()
                ),
            ));
        }
        Ok(file)
    }

    /// Reads and checks a landmark file's names, however few points it gives
    /// (the rest are found on the mesh: src/fit/autolandmarks.rs).
    pub fn read_some(path: &Path) -> Result<LandmarkFile> {
        let origin = path.display().to_string();
        let text = crate::input::read_text(path)?;
        let file: LandmarkFile =
            crate::input::parse_toml(&text, &origin, "facebake-landmarks-1", |f: &LandmarkFile| &f.format)?;
        for name in file.points.keys() {
            if !SET.iter().any(|l| l.name == name) {
                let names: Vec<&str> = SET.iter().map(|l| l.name).collect();
                return Err(Error::input(
                    &origin,
                    format!("points.{name}: not a landmark; the set is: {}", names.join(", ")),
                ));
            }
        }
        for part in file.parts.keys() {
            if !PARTS.contains(&part.as_str()) {
                return Err(Error::input(
                    &origin,
                    format!("parts.{part}: not a part; expected one of {}", PARTS.join(", ")),
                ));
            }
        }
        Ok(file)
    }

    /// Each given landmark's position on `mesh`: a vertex index in range, a
    /// position finite and within `reach` of the mesh's surface (`distance` gives a
    /// point's distance to it). Errors name the file (`origin`) and the landmark.
    pub fn positions(
        &self,
        origin: &str,
        mesh: &Mesh,
        reach: f64,
        distance: impl Fn(DVec3) -> f64,
    ) -> Result<Vec<(&'static Landmark, DVec3)>> {
        SET.iter()
            .filter_map(|l| self.points.get(l.name).map(|p| (l, p)))
            .map(|(l, p)| {
                let at = |m: String| Error::input(origin, format!("points.{}: {m}", l.name));
                let q = match *p {
                    Point::Vertex(v) => *mesh
                        .positions
                        .get(v as usize)
                        .ok_or_else(|| at(format!("vertex {v} out of range (mesh has {} vertices)", mesh.positions.len())))?,
                    Point::Xyz(x) => DVec3::from(x),
                };
                if !q.is_finite() {
                    return Err(at("position is not finite".into()));
                }
                let d = distance(q);
                if d > reach {
                    return Err(at(format!(
                        "{:?} lies {d:.4} units off the mesh's skin (more than {reach:.4}, 2 % of its height): give a point on the surface",
                        q.to_array()
                    )));
                }
                Ok((l, q))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every landmark is a skin vertex of the built-in head, and each right-side
    /// point is its left twin's mirror image (x negated).
    #[test]
    fn the_set_sits_on_the_built_in_head_and_is_symmetric() {
        let head = Mesh::builtin_head();
        let ids = head.hm08_index.as_ref().unwrap();
        let skin = head.group("skin").unwrap().vertices.clone();
        let at = |h: u32| ids.iter().position(|&i| i == h).map(|i| i as u32);
        for l in &SET {
            let v = at(l.hm08).unwrap_or_else(|| panic!("{} is not on the head", l.name));
            assert!(skin.contains(&v), "{} is not skin", l.name);
            let p = head.positions[v as usize];
            match mirror_name(l.name) {
                Some(twin) => {
                    let t = SET.iter().find(|m| m.name == twin).unwrap();
                    let q = head.positions[at(t.hm08).unwrap() as usize];
                    assert!(p.distance(DVec3::new(-q.x, q.y, q.z)) < 1e-6, "{} and {twin}", l.name);
                    assert!(if l.name.ends_with("_L") { p.x > 0.0 } else { p.x < 0.0 }, "{} on its side", l.name);
                }
                None => assert!(p.x.abs() < 1e-9, "{} on the mid-line", l.name),
            }
        }
    }
}
