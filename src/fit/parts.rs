//! The mesh's parts: which group is the skin, which are the eyeballs, teeth and
//! tongue. Named in the landmark file, else found: a group named as the template
//! names it, the eyeballs as the groups that fit a sphere (within 8 % of its radius,
//! of 0.02-0.08 head heights) on either side of the face, the teeth and tongue by
//! their names (`teeth`/`tooth` with `upper`/`lower`, `tongue`).

use std::collections::BTreeMap;

use glam::DVec3;

use crate::input::mesh::{fit_sphere, Mesh};

/// Template part name → the mesh group that plays it.
pub type Parts = BTreeMap<String, String>;

/// The mesh's parts: `named` first (the landmark file's), then found. `left`
/// says whether a point lies on the face's left side (+x of the template).
pub fn find(mesh: &Mesh, named: &Parts, left: impl Fn(DVec3) -> bool) -> Parts {
    let mut parts = named.clone();
    let taken = |parts: &Parts, g: &str| parts.values().any(|v| v == g);
    for part in super::landmarks::PARTS {
        if !parts.contains_key(part) && mesh.group(part).is_some() && !taken(&parts, part) {
            parts.insert(part.to_string(), part.to_string());
        }
    }
    if !parts.contains_key("skin") {
        if let Some(g) = mesh.groups.iter().filter(|g| !taken(&parts, &g.name)).max_by_key(|g| g.vertices.len()) {
            parts.insert("skin".into(), g.name.clone());
        }
    }
    let height = mesh.bounds(None).1.y - mesh.bounds(None).0.y;
    for g in &mesh.groups {
        if taken(&parts, &g.name) || g.vertices.len() < 12 {
            continue;
        }
        let name = g.name.to_ascii_lowercase();
        let pts = &mesh.positions[g.vertices.start as usize..g.vertices.end as usize];
        let sphere = fit_sphere(pts).filter(|&(c, r)| {
            let worst = pts.iter().map(|p| (p.distance(c) - r).abs()).fold(0.0, f64::max);
            worst <= 0.08 * r && (0.02 * height..=0.08 * height).contains(&r)
        });
        let part = if let Some((c, _)) = sphere {
            if left(c) {
                "eye_L"
            } else {
                "eye_R"
            }
        } else if name.contains("tongue") {
            "tongue"
        } else if (name.contains("teeth") || name.contains("tooth")) && name.contains("upper") {
            "teeth_upper"
        } else if (name.contains("teeth") || name.contains("tooth")) && name.contains("lower") {
            "teeth_lower"
        } else {
            continue;
        };
        parts.entry(part.to_string()).or_insert_with(|| g.name.clone());
    }
    parts
}
