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

/// Whether an eye's opening is closed skin: the skin has no edge of its own
/// (a triangle at its boundary) within half the eye's half-width of the opening's
/// centre, the middle of `corners` (inner, outer) and `lids` (upper and lower
/// margin's midpoints), all on the mesh. An eye cut out of the skin has its lid
/// margins as the skin's edge there; a face mask whose eyes are skin drawn across
/// the opening (a scan, a tracking mesh) has none, and its lids have nothing to
/// close over.
pub fn eye_opening_closed(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    at_boundary: &[bool],
    corners: [DVec3; 2],
    lids: [DVec3; 2],
) -> bool {
    let centre = (corners[0] + corners[1] + lids[0] + lids[1]) / 4.0;
    let reach = 0.25 * corners[0].distance(corners[1]);
    !triangles
        .iter()
        .zip(at_boundary)
        .any(|(t, &edge)| edge && t.iter().any(|&v| positions[v as usize].distance(centre) < reach))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grid of the plane z = 0 over [-2, 2]² (cells 0.25 wide), split into
    /// triangles; with `hole`, the four cells round the origin left out.
    fn grid(hole: bool) -> (Vec<DVec3>, Vec<[u32; 3]>) {
        let n = 17u32;
        let positions = (0..n * n).map(|i| DVec3::new((i % n) as f64 * 0.25 - 2.0, (i / n) as f64 * 0.25 - 2.0, 0.0));
        let mut triangles = Vec::new();
        for y in 0..n - 1 {
            for x in 0..n - 1 {
                if hole && (7..9).contains(&x) && (7..9).contains(&y) {
                    continue;
                }
                let a = y * n + x;
                triangles.push([a, a + 1, a + n + 1]);
                triangles.push([a, a + n + 1, a + n]);
            }
        }
        (positions.collect(), triangles)
    }

    #[test]
    fn an_eye_is_closed_only_where_the_skin_has_no_edge_inside_it() {
        let corners = [DVec3::new(-1.0, 0.0, 0.0), DVec3::new(1.0, 0.0, 0.0)];
        let lids = [DVec3::new(0.0, 0.25, 0.0), DVec3::new(0.0, -0.25, 0.0)];
        for hole in [false, true] {
            let (positions, triangles) = grid(hole);
            let edge = super::super::touches_boundary(&triangles, positions.len());
            // The grid's own outer edge lies 2 from the centre, past the reach (0.5).
            assert_eq!(eye_opening_closed(&positions, &triangles, &edge, corners, lids), !hole, "hole = {hole}");
        }
    }
}
