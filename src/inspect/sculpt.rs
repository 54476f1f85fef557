//! Comparison with MakeHuman's artist-sculpted expression units
//! (`assets/makehuman_units.json`, hm08 vertices of the built-in head, decimetres)
//! through the pairs and regions of `assets/sculpt_pairs.toml`, and with MakeHuman's
//! Face Units pack (`assets/makehuman_faceunits.json`: the 52 ARKit shapes sculpted
//! on the same vertices), each paired with the ARKit target of its name.

use std::collections::BTreeMap;

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::input::mesh::Mesh;

/// The sculpted units, `assets/makehuman_units.json`.
pub const UNITS_JSON: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/makehuman_units.json"));
/// The Face Units pack's ARKit shapes, `assets/makehuman_faceunits.json`.
pub const FACE_UNITS_JSON: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/makehuman_faceunits.json"));
/// The pairs and regions, `assets/sculpt_pairs.toml`.
pub const PAIRS_TOML: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/sculpt_pairs.toml"));
/// Units moving a vertex less than this (metres) do not give it their region.
const REGION_MIN_M: f64 = 5e-5;

/// One AU ↔ unit pair as written in the pairs file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairSpec {
    /// AUs to try, in order.
    #[serde(default)]
    pub aus: Vec<u32>,
    /// Fallback muscle kind (its unit target `M_<kind>[_L|_R]`).
    pub muscle: Option<String>,
    /// The unit, with `{side}` for side-aware pairs.
    pub unit: String,
    /// The region.
    pub region: String,
    /// The Face Units pack's sculpt of the same action (`{Side}`: `Left`, `Right`;
    /// `a+b`: the sum), whose agreement with `unit` — two artists' sculpts of one
    /// action on the same mesh — the report gives beside the pair.
    pub face_unit: Option<String>,
    /// The pair's smallest cosine for the `sculpt` gate, when it is not
    /// [`limits::COSINE`](crate::inspect::limits::COSINE) (a bound the muscles of the
    /// AU's recipe are measured to reach, docs/MODEL.md §2b).
    pub cosine: Option<f64>,
    /// The unit is another action than the AU: the pair is reported, marked "reference
    /// is another action", and not gated.
    #[serde(default)]
    pub another_action: bool,
}

/// The pairs file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairsFile {
    /// `facebake-sculpt-pairs-1`.
    pub format: String,
    /// Region → unit-name prefixes.
    pub regions: BTreeMap<String, Vec<String>>,
    /// The pairs.
    pub pair: Vec<PairSpec>,
}

impl PairsFile {
    /// Parses and checks a pairs file.
    pub fn from_toml(text: &str, origin: &str) -> Result<PairsFile> {
        let f: PairsFile =
            crate::input::parse_toml(text, origin, "facebake-sculpt-pairs-1", |f: &PairsFile| &f.format)?;
        for (i, p) in f.pair.iter().enumerate() {
            if !f.regions.contains_key(&p.region) {
                return Err(Error::input(origin, format!("pair {}: region `{}` is not in [regions]", i + 1, p.region)));
            }
            if p.aus.is_empty() && p.muscle.is_none() {
                return Err(Error::input(origin, format!("pair {}: needs `aus` or `muscle`", i + 1)));
            }
            if let Some(c) = p.cosine.filter(|c| !(-1.0..=1.0).contains(c)) {
                return Err(Error::input(origin, format!("pair {}: cosine {c} must be from -1 to 1", i + 1)));
            }
        }
        Ok(f)
    }

    /// The built-in pairs.
    pub fn builtin() -> PairsFile {
        PairsFile::from_toml(PAIRS_TOML, "assets/sculpt_pairs.toml").expect("built-in pairs are valid")
    }

    /// The region of unit `name`: its longest matching prefix.
    pub fn region_of(&self, name: &str) -> Option<&str> {
        self.regions
            .iter()
            .flat_map(|(r, ps)| ps.iter().map(move |p| (r, p)))
            .filter(|(_, p)| name.starts_with(p.as_str()))
            .max_by_key(|(_, p)| p.len())
            .map(|(r, _)| r.as_str())
    }
}

/// A sculpted unit as a dense displacement field on the mesh.
#[derive(Debug, Clone)]
pub struct Unit {
    /// The unit's name.
    pub name: String,
    /// Its region.
    pub region: Option<String>,
    /// Per mesh vertex, mesh units.
    pub displacement: Vec<DVec3>,
}

impl Unit {
    /// This unit and `other` applied together, named `name`, in this unit's region.
    pub fn plus(&self, other: &Unit, name: String) -> Unit {
        let displacement = self.displacement.iter().zip(&other.displacement).map(|(a, b)| *a + *b).collect();
        Unit { name, region: self.region.clone(), displacement }
    }
}

/// Loads the expression units onto `mesh`; `None` when the mesh is not the built-in
/// head's vertex layout (same vertex count, the skin's rest positions within 0.01 mm).
pub fn units_on(mesh: &Mesh, pairs: &PairsFile) -> Option<Vec<Unit>> {
    // The skin decides: the sculpts move only skin, and a rig may place the teeth
    // and tongue (docs/MODEL.md "The mouth's interior").
    let head = Mesh::builtin_head();
    let skin =
        head.group("skin").map_or(0..head.positions.len(), |g| g.vertices.start as usize..g.vertices.end as usize);
    let same = head.positions.len() == mesh.positions.len()
        && head.positions[skin.clone()]
            .iter()
            .zip(&mesh.positions[skin])
            .all(|(a, b)| (*a * head.unit_m).distance(*b * mesh.unit_m) <= 1e-5);
    same.then(|| pack_on(UNITS_JSON, mesh, pairs))
}

/// Loads the Face Units pack onto `mesh`, which must be the built-in head's layout
/// (as [`units_on`] found it).
pub fn face_units_on(mesh: &Mesh, pairs: &PairsFile) -> Vec<Unit> {
    pack_on(FACE_UNITS_JSON, mesh, pairs)
}

/// The sculpts of a built-in pack (`{name: [[head vertex, dx, dy, dz], …]}`,
/// decimetres) on `mesh`, in the built-in head's layout.
fn pack_on(json: &str, mesh: &Mesh, pairs: &PairsFile) -> Vec<Unit> {
    let raw: BTreeMap<String, Vec<(u32, f64, f64, f64)>> =
        serde_json::from_str(json).expect("a built-in sculpt pack is valid");
    let scale = Mesh::BUILTIN_UNIT_M / mesh.unit_m;
    raw.into_iter()
        .map(|(name, entries)| {
            let mut d = vec![DVec3::ZERO; mesh.positions.len()];
            for (i, x, y, z) in entries {
                if let Some(slot) = d.get_mut(i as usize) {
                    *slot = DVec3::new(x, y, z) * scale;
                }
            }
            Unit { region: pairs.region_of(&name).map(str::to_string), name, displacement: d }
        })
        .collect()
}

/// The sum of the sculpts named `names` (`a+b`), or `None` when one is missing.
pub fn sum_of(sculpts: &[Unit], names: &str) -> Option<Unit> {
    let mut parts = names.split('+').map(|n| sculpts.iter().find(|u| u.name == n));
    let first = parts.next()??.clone();
    parts.try_fold(first, |sum, u| Some(sum.plus(u?, names.to_string())))
}

/// Per vertex, the region of the unit that moves it most (`None`: no unit moves it
/// by 0.05 mm or more).
pub fn vertex_regions(units: &[Unit], unit_m: f64) -> Vec<Option<String>> {
    let n = units.first().map_or(0, |u| u.displacement.len());
    (0..n)
        .map(|v| {
            units
                .iter()
                .map(|u| (u, u.displacement[v].length()))
                .filter(|(_, d)| d * unit_m >= REGION_MIN_M)
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .and_then(|(u, _)| u.region.clone())
        })
        .collect()
}

/// How a displacement field compares with a sculpted one.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct Similarity {
    /// Cosine similarity of the fields: Σ a·b / (‖a‖ ‖b‖) over the vertices.
    pub cosine: f64,
    /// Region overlap: Σ |a||b| / (‖a‖ ‖b‖), the cosine of the magnitude fields —
    /// 1 when both move the same vertices in the same proportions.
    pub overlap: f64,
    /// Direction agreement: Σ a·b / Σ |a||b|, the per-vertex cosine of directions
    /// weighted by |a||b|. cosine = overlap × direction.
    pub direction: f64,
    /// Magnitude ratio ‖a‖ / ‖b‖ (RMS over the vertices; ours over the sculpt's).
    pub ratio: f64,
}

/// Compares field `ours` with `sculpt` over the vertices they share.
pub fn compare(ours: &[DVec3], sculpt: &[DVec3]) -> Similarity {
    let (mut dot, mut mag, mut aa, mut bb) = (0.0, 0.0, 0.0, 0.0);
    for (a, b) in ours.iter().zip(sculpt) {
        dot += a.dot(*b);
        mag += a.length() * b.length();
        aa += a.length_squared();
        bb += b.length_squared();
    }
    let norms = (aa * bb).sqrt();
    let div = |x: f64, y: f64| if y > 0.0 { x / y } else { 0.0 };
    Similarity {
        cosine: div(dot, norms),
        overlap: div(mag, norms),
        direction: div(dot, mag),
        ratio: div(aa.sqrt(), bb.sqrt()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regions_take_the_longest_prefix() {
        let p = PairsFile::builtin();
        assert_eq!(p.region_of("mouth-open"), Some("jaw"));
        assert_eq!(p.region_of("mouth-compression"), Some("mouth"));
        assert_eq!(p.region_of("eyebrows-left-down"), Some("brows"));
        assert_eq!(p.region_of("eye-left-slit"), Some("eyes"));
        // The Face Units pack's names: "eyebrows-…" stays a brow, not an eye.
        for (unit, region) in [
            ("browDownLeft", "brows"),
            ("eyeBlinkLeft", "eyes"),
            ("cheekSquintRight", "eyes"),
            ("noseSneerLeft", "nose"),
            ("mouthSmileLeft", "mouth"),
            ("cheekPuff", "mouth"),
            ("mouthClose", "jaw"),
            ("jawOpen", "jaw"),
            ("tongueOut", "jaw"),
        ] {
            assert_eq!(p.region_of(unit), Some(region), "{unit}");
        }
        assert_eq!(p.region_of("eyebrows-right-up"), Some("brows"));
    }

    #[test]
    fn overlap_times_direction_is_the_cosine() {
        let a = [DVec3::new(1.0, 0.0, 0.0), DVec3::new(0.0, 2.0, 0.0), DVec3::ZERO];
        let b = [DVec3::new(1.0, 1.0, 0.0), DVec3::ZERO, DVec3::new(0.0, 0.0, 3.0)];
        let s = compare(&a, &b);
        // Hand-computed: a·b = 1, Σ|a||b| = √2, ‖a‖ = √5, ‖b‖ = √11.
        assert!((s.cosine - 1.0 / 55f64.sqrt()).abs() < 1e-12);
        assert!((s.overlap - 2f64.sqrt() / 55f64.sqrt()).abs() < 1e-12);
        assert!((s.direction - 1.0 / 2f64.sqrt()).abs() < 1e-12);
        assert!((s.cosine - s.overlap * s.direction).abs() < 1e-12);
        assert!((s.ratio - (5.0f64 / 11.0).sqrt()).abs() < 1e-12);
    }
}
