//! Stage 1c: the mouth's interior placed against the lips (docs/MODEL.md "The
//! mouth's interior"), before the rig is resolved, when the rig asks for it
//! ([`MouthInteriorSpec`]).
//!
//! MakeHuman's teeth and tongue proxies bite edge to edge at the lips' meeting line
//! with the tongue's back standing 11 mm above the lower incisors: a mouth that
//! parts shows the tongue, not the teeth. Placed as a mouth holds them:
//!
//! * the upper teeth move down so that their incisal edge is `incisal_display`
//!   below the lips' meeting point: the lower lip covers it while the lips meet,
//!   and it shows as soon as they part or the upper lip rises;
//! * the lower teeth move so that their incisal edge sits `overbite` above and
//!   `overjet` behind the upper one, inside the upper arch;
//! * the tongue moves down with the lower teeth and back or forth so that its tip
//!   is `tongue_behind` behind the lower incisors' edge, and its height is scaled about its lowest point so that its top is `tongue_below`
//!   under the lower incisors' edge (a tongue too tall to flatten to
//!   [`MIN_TONGUE_SCALE`] of its height sinks by the rest): it lies in the floor
//!   of the mouth, inside the lower arch. The jaw turns the lower teeth and the tongue rigidly together
//!   (eq. 5), so the tongue stays under the incisors' edge as the jaw opens.
//!
//! Each part moves rigidly (the tongue also scaled in height), so the meshes keep
//! their shape; the placement is measured from the parts themselves, so placing a
//! placed mouth again changes nothing.

use glam::DVec3;

use crate::error::Result;
use crate::input::facs::Facs;
use crate::input::mesh::Mesh;
use crate::input::rig::{sized_point, MouthInteriorSpec, RigFile};

/// The share of an arch's depth (front to back) in which its incisal edge is
/// looked for, and of its half-width either side of the mid-plane.
const FRONT: f64 = 0.1;
const MIDDLE: f64 = 0.25;
/// The tongue is never flattened below this share of its height.
const MIN_TONGUE_SCALE: f64 = 0.4;

/// Which way an arch's incisal edge faces.
#[derive(Clone, Copy)]
pub enum Edge {
    /// The lowest front point (the upper teeth).
    Down,
    /// The highest front point (the lower teeth).
    Up,
}

/// The incisal edge of the arch `points`: among the points within the front
/// [`FRONT`] of its depth and the middle [`MIDDLE`] of its width, the lowest
/// (`Down`) or highest (`Up`).
pub fn incisal_edge(points: &[DVec3], edge: Edge) -> Option<DVec3> {
    let (lo, hi) = bounds(points)?;
    let mid_x = 0.5 * (lo.x + hi.x);
    let front = points
        .iter()
        .filter(|p| p.z >= hi.z - FRONT * (hi.z - lo.z) && (p.x - mid_x).abs() <= MIDDLE * 0.5 * (hi.x - lo.x));
    match edge {
        Edge::Down => front.min_by(|a, b| a.y.total_cmp(&b.y)),
        Edge::Up => front.max_by(|a, b| a.y.total_cmp(&b.y)),
    }
    .copied()
}

fn bounds(points: &[DVec3]) -> Option<(DVec3, DVec3)> {
    let first = *points.first()?;
    Some(points.iter().fold((first, first), |(lo, hi), p| (lo.min(*p), hi.max(*p))))
}

/// The upper incisors' edge of `mesh` (`teeth_upper`), when it has them.
pub fn upper_edge(mesh: &Mesh) -> Option<DVec3> {
    incisal_edge(group_points(mesh, &mesh.positions, "teeth_upper")?, Edge::Down)
}

/// The lower incisors' edge in `positions` of `mesh` (`teeth_lower`), when it has them.
pub fn lower_edge(mesh: &Mesh, positions: &[DVec3]) -> Option<DVec3> {
    incisal_edge(group_points(mesh, positions, "teeth_lower")?, Edge::Up)
}

fn group_points<'a>(mesh: &Mesh, positions: &'a [DVec3], name: &str) -> Option<&'a [DVec3]> {
    let g = mesh.group(name)?;
    positions.get(g.vertices.start as usize..g.vertices.end as usize).filter(|p| !p.is_empty())
}

fn shift(mesh: &mut Mesh, name: &str, by: DVec3) {
    if let Some(g) = mesh.group(name).cloned() {
        for p in &mut mesh.positions[g.vertices.start as usize..g.vertices.end as usize] {
            *p += by;
        }
    }
}

/// Places the teeth and tongue of `mesh` as `rig`'s `mouth_interior` says (nothing
/// without it); `origin` names the rig in errors.
pub fn place(rig: &RigFile, origin: &str, mesh: &mut Mesh, facs: &Facs) -> Result<()> {
    let Some(spec) = &rig.mouth_interior else { return Ok(()) };
    let (lips, size) = sized_point(rig, origin, mesh, facs, "mouth_interior.lips", &spec.lips)?;
    place_at(mesh, spec, lips, size);
    Ok(())
}

/// [`place`] with the lips' meeting point `lips` and the length factor `size`.
fn place_at(mesh: &mut Mesh, spec: &MouthInteriorSpec, lips: DVec3, size: f64) {
    // The upper incisors' edge at the lips' height less the display; where the
    // mesh has no upper teeth, the lower ones are placed against that edge.
    let upper = upper_edge(mesh);
    let upper_to = DVec3::new(0.0, lips.y - spec.incisal_display * size, upper.map_or(lips.z, |u| u.z));
    if let Some(u) = upper {
        shift(mesh, "teeth_upper", DVec3::new(0.0, upper_to.y - u.y, 0.0));
    }
    let mut lower_by = DVec3::ZERO;
    if let Some(l) = lower_edge(mesh, &mesh.positions) {
        let to = upper_to + DVec3::new(0.0, spec.overbite * size, -spec.overjet * size);
        lower_by = DVec3::new(0.0, to.y - l.y, to.z - l.z);
        shift(mesh, "teeth_lower", lower_by);
    }
    let Some(g) = mesh.group("tongue").cloned() else { return };
    let range = g.vertices.start as usize..g.vertices.end as usize;
    let Some(edge) = lower_edge(mesh, &mesh.positions) else { return };
    let Some(tip) = mesh.positions[range.clone()].iter().map(|p| p.z).reduce(f64::max) else { return };
    shift(mesh, "tongue", DVec3::new(0.0, lower_by.y, edge.z - spec.tongue_behind * size - tip));
    let Some((lo, hi)) = bounds(&mesh.positions[range.clone()]) else { return };
    let top = edge.y - spec.tongue_below * size;
    if hi.y > top && hi.y > lo.y {
        let scale = ((top - lo.y) / (hi.y - lo.y)).max(MIN_TONGUE_SCALE);
        // A tongue too tall to flatten that far sinks by the rest, so that its top
        // is `tongue_below` under the edge on every character.
        let sink = (lo.y + scale * (hi.y - lo.y) - top).max(0.0);
        for p in &mut mesh.positions[range] {
            p.y = lo.y + scale * (p.y - lo.y) - sink;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::rig::RigFile;

    fn placed() -> (Mesh, MouthInteriorSpec, f64) {
        let rig = RigFile::builtin();
        let spec = rig.mouth_interior.clone().expect("the built-in rig places the mouth's interior");
        let mut mesh = Mesh::builtin_head();
        place(&rig, "built-in rig", &mut mesh, &Facs::builtin()).unwrap();
        (mesh, spec, 1.0)
    }

    #[test]
    fn the_incisal_edges_sit_where_the_spec_puts_them() {
        let (mesh, spec, size) = placed();
        let rest = Mesh::builtin_head();
        let lips = [678usize, 521].map(|v| rest.positions[v]).iter().sum::<DVec3>() / 2.0;
        // The lips did not move; the upper edge is the display below them, the
        // lower edge the overbite above and the overjet behind the upper one.
        assert_eq!(mesh.positions[678], rest.positions[678]);
        let u = upper_edge(&mesh).unwrap();
        let l = lower_edge(&mesh, &mesh.positions).unwrap();
        assert!((u.y - (lips.y - spec.incisal_display * size)).abs() < 1e-12, "{u} {lips}");
        assert!((l.y - u.y - spec.overbite * size).abs() < 1e-12);
        assert!((u.z - l.z - spec.overjet * size).abs() < 1e-12);
        // Rigid: every pair of upper-teeth vertices keeps its distance.
        let g = mesh.group("teeth_upper").unwrap().vertices.clone();
        let (a, b) = (g.start as usize, g.end as usize - 1);
        let d = |m: &Mesh| m.positions[a].distance(m.positions[b]);
        assert!((d(&mesh) - d(&rest)).abs() < 1e-12);
    }

    #[test]
    fn a_tongue_too_tall_to_flatten_sinks_to_its_place() {
        // The built-in tongue stretched to 4× its height about its lowest point:
        // flattening it to the least share leaves its top above the place, so it sinks.
        let rig = RigFile::builtin();
        let spec = rig.mouth_interior.clone().unwrap();
        let mut mesh = Mesh::builtin_head();
        let range = {
            let g = mesh.group("tongue").unwrap();
            g.vertices.start as usize..g.vertices.end as usize
        };
        let (lo, hi) = bounds(&mesh.positions[range.clone()]).unwrap();
        for p in &mut mesh.positions[range.clone()] {
            p.y = lo.y + 4.0 * (p.y - lo.y);
        }
        let tall = 4.0 * (hi.y - lo.y);
        place(&rig, "built-in rig", &mut mesh, &Facs::builtin()).unwrap();
        let edge = lower_edge(&mesh, &mesh.positions).unwrap();
        let (lo2, hi2) = bounds(&mesh.positions[range]).unwrap();
        assert!((hi2.y - (edge.y - spec.tongue_below)).abs() < 1e-12, "top {} edge {}", hi2.y, edge.y);
        assert!((hi2.y - lo2.y - MIN_TONGUE_SCALE * tall).abs() < 1e-12, "flattened to the least share only");
    }

    #[test]
    fn placing_twice_changes_nothing() {
        let (mut mesh, spec, size) = placed();
        let once = mesh.positions.clone();
        let lips = [678usize, 521].map(|v| mesh.positions[v]).iter().sum::<DVec3>() / 2.0;
        place_at(&mut mesh, &spec, lips, size);
        for (v, (a, b)) in once.iter().zip(&mesh.positions).enumerate() {
            assert!(a.distance(*b) < 1e-12, "vertex {v}: {a} {b}");
        }
    }
}
