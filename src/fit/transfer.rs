//! Step 4: the rig carried through the registration. Every point of the built-in
//! rig (muscle attachments, ellipse centres, the jaw's pivot, bulge centres) is
//! resolved on the template as the rig reads it, mirrored instances included, and
//! moved by the warp, the joints (eyes, the jaw's pivot) as a MakeHuman character's
//! are carried; every direction (ellipse axes, the jaw's axis, bulge axes) turned
//! with the head, as the rig reads it in every face's frame; every absolute length is sized as the rig sizes a
//! MakeHuman face (`size_by`: the distance of the carried eye joints over the
//! reference);
//! a lid's corners and opening are written as the points where the registration
//! took the template's vertices, on the mesh's surface between its vertices; weight maps (the jaw region as resolved, the
//! `jaw_region` map the masks threshold) are sampled at each mesh vertex's closest
//! point on the fitted template. The result is written as an ordinary rig
//! (docs/RIG.md) in the mesh's own ids, with `mirror = false`: one entry per
//! instance, since the mesh need not be symmetric.

use std::fmt::Write as _;

use glam::{DMat3, DVec3};

use super::Warp;
use crate::error::Result;
use crate::input::facs::Facs;
use crate::input::mesh::Mesh;
use crate::input::rig::{LidPoint, PointSpec, Points, RigFile, Side};
use crate::model::FaceModel;

/// What the carried rig needs from the fit.
pub struct Carry<'a> {
    /// The built-in rig and its resolution on the template.
    pub rig: &'a RigFile,
    /// The template (the built-in head).
    pub template: &'a Mesh,
    /// The built-in rig resolved on the template.
    pub model: &'a FaceModel,
    /// Template → mesh.
    pub warp: &'a Warp,
    /// The user's mesh.
    pub mesh: &'a Mesh,
    /// Template parts the mesh has (`eye_L`, `teeth_lower`, …).
    pub has: &'a dyn Fn(&str) -> bool,
    /// Per side (`L`, `R`), whether the eye's opening is closed skin with no
    /// eyeball behind it: its lid parts are left out.
    pub lids_closed: &'a dyn Fn(&str) -> bool,
    /// Per mesh vertex, the template's value of a per-vertex field at its closest
    /// point on the fitted template (None off the template).
    pub sample: &'a dyn Fn(&[f64]) -> Vec<Option<f64>>,
}

fn f(x: f64) -> String {
    format!("{x:?}")
}
fn v3(p: DVec3) -> String {
    format!("[{}, {}, {}]", f(p.x), f(p.y), f(p.z))
}
fn xyz(p: DVec3) -> String {
    format!("{{ xyz = {} }}", v3(p))
}
fn names(groups: &[String]) -> String {
    format!("[{}]", groups.iter().map(|g| format!("\"{g}\"")).collect::<Vec<_>>().join(", "))
}
fn word<T: serde::Serialize>(x: &T) -> String {
    serde_json::to_value(x).ok().and_then(|v| v.as_str().map(str::to_string)).unwrap_or_default()
}

/// The sides an entry places and, per side, whether it is the mirror image.
fn instances(side: Side, paired: bool) -> Vec<(&'static str, bool)> {
    match (side, paired) {
        (Side::L, true) => vec![("L", false), ("R", true)],
        (Side::R, true) => vec![("R", false), ("L", true)],
        _ => vec![("mid", false)],
    }
}

fn mirror_axis(a: DVec3, which: char, mirrored: bool) -> DVec3 {
    match (mirrored, which) {
        (false, _) => a,
        // As the rig mirrors sphincter axes (docs/RIG.md §7): x̂ reflected and negated, ŷ reflected.
        (true, 'x') => DVec3::new(a.x, -a.y, -a.z),
        (true, _) => DVec3::new(-a.x, a.y, a.z),
    }
}

/// Side-suffixed names swap on the mirrored instance (`eye_L` ↔ `eye_R`).
fn side_name(name: &str, mirrored: bool) -> String {
    match (mirrored, super::landmarks::mirror_name(name)) {
        (true, Some(m)) => m,
        _ => name.to_string(),
    }
}

impl Carry<'_> {
    /// One of a lid's pair, as a point on the mesh.
    fn lid_point(&self, points: &Points, at: &str, p: LidPoint, mirrored: bool) -> Result<String> {
        let spec = match p {
            LidPoint::Vertex(v) => PointSpec { vertex: Some(v), ..Default::default() },
            LidPoint::Xyz(xyz) => PointSpec { xyz: Some(xyz), ..Default::default() },
        };
        Ok(v3(self.point(points, at, &spec, mirrored)?.0))
    }

    fn point(&self, points: &Points, at: &str, p: &PointSpec, mirrored: bool) -> Result<(DVec3, DMat3)> {
        let q = points.point(at, p, mirrored)?;
        // Directions are the rig's in the head's frame, as on every MakeHuman face:
        // turned with the head.
        let turn = self.warp.turn;
        let j = DMat3::from_quat(turn);
        if p.joint.is_some() || p.sphere.is_some() {
            // Off the skin (a joint, an eyeball's centre): carried as a MakeHuman
            // character's joints are, as the eyes' joints are, its offset turned with
            // the head and sized as the rig sizes the face.
            let bare = PointSpec { joint: p.joint.clone(), sphere: p.sphere.clone(), ..Default::default() };
            let at_joint = points.point(at, &bare, mirrored)?;
            let on = self.warp.joint(at_joint);
            if p.offset == [0.0; 3] {
                return Ok((on, j));
            }
            return Ok((on + turn * (q - at_joint) * (self.size(points)? / points.size()), j));
        }
        let offset = p.normal_offset != 0.0 || p.offset != [0.0; 3];
        let blend = match (p.vertex, &p.vertices) {
            (Some(v), _) => vec![(v, 1.0)],
            (_, Some(list)) => list.clone(),
            _ => Vec::new(),
        };
        let ids = blend
            .iter()
            .map(|&(v, w)| Ok((points.vertex(at, v, mirrored)? as usize, w)))
            .collect::<Result<Vec<_>>>()?;
        let total: f64 = ids.iter().map(|b| b.1).sum();
        if !offset || ids.is_empty() || ids.iter().any(|&(v, _)| v >= self.warp.deformed.len()) || total <= 0.0 {
            return Ok((self.warp.apply(q), j));
        }
        // Off the surface by the rig's offsets: as the rig reads them on any head, from
        // where the registration took the vertices, along its normal there, and the
        // fixed offset turned with the head, both sized as the rig sizes the face.
        let on = ids.iter().map(|&(v, w)| self.warp.deformed[v] * w).sum::<DVec3>() / total;
        let normal = ids.iter().map(|&(v, w)| self.warp.normals[v] * w).sum::<DVec3>().normalize_or_zero();
        let bare = PointSpec { vertex: p.vertex, vertices: p.vertices.clone(), ..Default::default() };
        let fixed = PointSpec { offset: p.offset, ..bare.clone() };
        let shift = points.point(at, &fixed, mirrored)? - points.point(at, &bare, mirrored)?;
        let size = self.size(points)?;
        let turned = turn * shift * (size / points.size());
        Ok((on + normal * (p.normal_offset * size) + turned, j))
    }

    /// The factor on the rig's absolute lengths: its `size_by` joints (the eyes'
    /// distance), read where the warp takes them, as the rig sizes every MakeHuman
    /// face; without size_by, the template's.
    fn size(&self, points: &Points) -> Result<f64> {
        Ok(match &self.rig.size_by {
            Some(by) => {
                let joint = |name: &str| PointSpec { joint: Some(name.to_string()), ..Default::default() };
                let (a, _) = self.point(points, "size_by", &joint(&by.joints[0]), false)?;
                let (b, _) = self.point(points, "size_by", &joint(&by.joints[1]), false)?;
                a.distance(b) / by.reference
            }
            None => points.size(),
        })
    }

    /// A point as the carried rig writes it: the mesh's own eyeball sphere when
    /// the template's is read and the mesh has that eye, else coordinates.
    fn point_text(&self, points: &Points, at: &str, p: &PointSpec, mirrored: bool) -> Result<(String, DMat3)> {
        let (q, j) = self.point(points, at, p, mirrored)?;
        if let Some(s) = &p.sphere {
            let name = side_name(s, mirrored);
            if (self.has)(&name) && p.offset == [0.0; 3] {
                return Ok((format!("{{ sphere = \"{name}\" }}"), j));
            }
        }
        Ok((xyz(q), j))
    }

    /// The carried rig's text and the notes on what was left out.
    pub fn rig_text(&self, facs: &Facs, name: &str) -> Result<(String, Vec<String>)> {
        let rig = self.rig;
        let points = Points::new(rig, "built-in rig", self.template, facs)?;
        let size = self.size(&points)?;
        let paired = |kind: &str| facs.muscle(kind).is_some_and(|k| k.paired);
        let mut notes = Vec::new();
        let mut out = String::new();
        let _ = writeln!(out, "# Fitted by `facebake fit` from the built-in rig ({}); docs/FIT.md.", rig.name);
        let _ =
            writeln!(out, "# Points in mesh units, vertex ids of the mesh; one entry per instance (mirror = false).");
        let _ = writeln!(
            out,
            "format = \"facebake-rig-1\"\nname = \"{}\"\nvertex_ids = \"mesh\"\nmirror = false\n",
            name.replace('"', "'")
        );
        // The head's directions: the template's +Y and +Z turned with the head.
        let turn = self.warp.turn;
        let _ = writeln!(out, "frame = {{ up = {}, front = {} }}\n", v3(turn * DVec3::Y), v3(turn * DVec3::Z));
        for m in &rig.masks {
            let _ = writeln!(
                out,
                "[[mask]]\nname = \"{}\"\ngroups = {}\nweight_map = \"{}\"",
                m.name,
                names(&m.groups),
                m.weight_map
            );
            if m.min.is_finite() {
                let _ = writeln!(out, "min = {}", f(m.min));
            }
            if m.max.is_finite() {
                let _ = writeln!(out, "max = {}", f(m.max));
            }
            out.push('\n');
        }
        for (i, s) in rig.linear.iter().enumerate() {
            for (side, mirrored) in instances(s.side, paired(&s.muscle)) {
                let at = format!("linear[{i}] ({})", s.muscle);
                let (v1, _) = self.point_text(&points, &format!("{at}.v1"), &s.v1, mirrored)?;
                let (v2, _) = self.point_text(&points, &format!("{at}.v2"), &s.v2, mirrored)?;
                let _ = writeln!(
                    out,
                    "[[linear]]\nmuscle = \"{}\"\nside = \"{side}\"\nv1 = {v1}\nv2 = {v2}\nhalf_angle_deg = {}\nrs = {}\nrf = {}\nscale = {}\nfalloff = \"{}\"\ngroups = {}\n",
                    s.muscle, f(s.half_angle_deg), f(s.rs), f(s.rf), f(s.scale), word(&s.falloff), names(&s.groups)
                );
            }
        }
        // Muscles with an instance left out, and those placed.
        let (mut left_out, mut placed) = (std::collections::BTreeSet::new(), std::collections::BTreeSet::new());
        for (i, s) in rig.sphincters.iter().enumerate() {
            for (side, mirrored) in instances(s.side, paired(&s.muscle)) {
                if s.direction == crate::model::Direction::Lid && (self.lids_closed)(side) {
                    left_out.insert(s.muscle.as_str());
                    notes.push(format!(
                        "lid `{}` {side} left out: the eye's opening is closed skin, with no eyeball behind it",
                        s.muscle
                    ));
                    continue;
                }
                placed.insert(s.muscle.as_str());
                let at = format!("sphincter[{i}] ({})", s.muscle);
                let (centre, j) = self.point_text(&points, &format!("{at}.centre"), &s.centre, mirrored)?;
                let (x, y) = (
                    mirror_axis(DVec3::from(s.x_axis).normalize(), 'x', mirrored),
                    mirror_axis(DVec3::from(s.y_axis).normalize(), 'y', mirrored),
                );
                let (jx, jy) = (j * x, j * y);
                let x2 = jx.normalize();
                let y2 = (jy - x2 * jy.dot(x2)).normalize();
                let lx = if s.corners.is_some() { s.lx } else { s.lx * size };
                let ly = if s.opening.is_some() { s.ly } else { s.ly * size };
                let _ = writeln!(
                    out,
                    "[[sphincter]]\nmuscle = \"{}\"\nside = \"{side}\"\ncentre = {centre}\nx_axis = {}\ny_axis = {}\nlx = {}\nly = {}\npart = \"{}\"\ndepth = [{}, {}]\nscale = {}\ncore = {}\ndirection = \"{}\"\nfalloff = \"{}\"\nprotrude = {}\nopens = {}\ngroups = {}",
                    s.muscle, v3(x2), v3(y2), f(lx), f(ly), word(&s.part), f(s.depth[0] * size), f(s.depth[1] * size),
                    f(s.scale), f(s.core * size), word(&s.direction), word(&s.falloff), f(s.protrude), s.opens, names(&s.groups)
                );
                if s.direction == crate::model::Direction::Lid {
                    let _ = writeln!(
                        out,
                        "lid_line = {}\nlid_sag = {}\npress = {}\npress_fade = {}\npress_power = {}",
                        f(s.lid_line * size),
                        f(s.lid_sag * size),
                        f(s.press * size),
                        f(s.press_fade),
                        f(s.press_power)
                    );
                }
                // On the mirrored side the corners' roles keep their order (inner, outer).
                if let Some([a, b]) = s.corners {
                    let (a, b) =
                        (self.lid_point(&points, &at, a, mirrored)?, self.lid_point(&points, &at, b, mirrored)?);
                    let _ = writeln!(out, "corners = [{a}, {b}]\nwrap = [{}, {}]", f(s.wrap[0]), f(s.wrap[1]));
                    if s.corner_tilt {
                        let _ = writeln!(out, "corner_tilt = true\ntilt_share = {}", f(s.tilt_share));
                    }
                    if s.edge_rings > 0 {
                        let _ = writeln!(out, "edge_rings = {}", s.edge_rings);
                    }
                    if s.margin_reach > 0.0 {
                        let _ = writeln!(out, "margin_reach = {}", f(s.margin_reach));
                    }
                }
                if let Some([a, b]) = s.opening {
                    let (a, b) =
                        (self.lid_point(&points, &at, a, mirrored)?, self.lid_point(&points, &at, b, mirrored)?);
                    let _ = writeln!(out, "opening = [{a}, {b}]");
                }
                out.push('\n');
            }
        }
        for (i, b) in rig.bulges.iter().enumerate() {
            if let Some(g) = b.groups.iter().find(|g| !(self.has)(g) && !rig.masks.iter().any(|m| &m.name == *g)) {
                notes.push(format!("bulge `{}` left out: the mesh has no `{g}`", b.muscle));
                continue;
            }
            for (side, mirrored) in instances(b.side, paired(&b.muscle)) {
                let at = format!("bulge[{i}] ({})", b.muscle);
                let (centre, j) = self.point_text(&points, &format!("{at}.centre"), &b.centre, mirrored)?;
                let _ = writeln!(
                    out,
                    "[[bulge]]\nmuscle = \"{}\"\nside = \"{side}\"\ncentre = {centre}\nradius = {}\nscale = {}\ngroups = {}",
                    b.muscle, f(b.radius * size), f(b.scale * size), names(&b.groups)
                );
                if let Some(a) = b.axis {
                    let a = DVec3::from(a).normalize();
                    let a = if mirrored { DVec3::new(-a.x, a.y, a.z) } else { a };
                    let _ = writeln!(out, "axis = {}", v3((j * a).normalize()));
                }
                out.push('\n');
            }
        }
        // Additions and recruits name a muscle left out on every side no more.
        let gone = |m: &str| left_out.contains(m) && !placed.contains(m);
        for a in &rig.action_units {
            let adds: Vec<String> =
                a.add.iter().filter(|(k, _)| !gone(k)).map(|(k, v)| format!("{k} = {}", f(*v))).collect();
            let _ = writeln!(out, "[[action_unit]]\nau = {}\nadd = {{ {} }}\n", a.au, adds.join(", "));
        }
        for r in rig.recruits.iter().filter(|r| !gone(&r.muscle)) {
            let adds: Vec<String> =
                r.add.iter().filter(|(k, _)| !gone(k)).map(|(k, v)| format!("{k} = {}", f(*v))).collect();
            let _ = writeln!(out, "[[recruit]]\nmuscle = \"{}\"\nadd = {{ {} }}\n", r.muscle, adds.join(", "));
        }
        for e in &rig.eyes {
            for (side, mirrored) in instances(e.side, true) {
                let groups: Vec<String> = e.groups.iter().map(|g| side_name(g, mirrored)).collect();
                if let Some(g) = groups.iter().find(|g| !(self.has)(g)) {
                    notes.push(format!("eye {side} (gaze) left out: the mesh has no `{g}`"));
                    continue;
                }
                // The mesh's own eyeball centre, and the template's joint where it
                // lies from the template's eyeball (0.01 mm on the built-in head).
                let at = format!("eye ({side}).centre");
                let (joint, _) = self.point(&points, &at, &e.centre, mirrored)?;
                let ball = PointSpec { sphere: Some(groups[0].clone()), ..Default::default() };
                let ball = self.warp.joint(points.point(&at, &ball, false)?);
                let offset = joint - ball;
                let _ = writeln!(
                    out,
                    "[[eye]]\nside = \"{side}\"\ncentre = {{ sphere = \"{}\", offset = {} }}\ngroups = {}\n",
                    groups[0],
                    v3(offset),
                    names(&groups)
                );
            }
        }
        if let (Some(j), Some(jaw)) = (&rig.jaw, &self.model.jaw) {
            let (pivot, jac) = self.point(&points, "jaw.pivot", &j.pivot, false)?;
            let axis = jac * DVec3::from(j.axis).normalize();
            let rigid: Vec<String> = j.rigid_groups.iter().filter(|g| (self.has)(g)).cloned().collect();
            for g in j.rigid_groups.iter().filter(|g| !(self.has)(g)) {
                notes.push(format!("jaw: the mesh has no `{g}` to turn with it"));
            }
            let _ = writeln!(
                out,
                "[jaw]\npivot = {}\naxis = {}\nl = {}\nL = {}\nweight_map = \"jaw_follow\"\ngroups = {}\nrigid_groups = {}",
                xyz(pivot), v3(axis.normalize()), f(j.l * size), f(j.big_l * size), names(&j.groups), names(&rigid)
            );
            let level: Vec<String> = j.level_groups.iter().filter(|g| rigid.contains(g)).cloned().collect();
            if !level.is_empty() {
                let _ = writeln!(out, "level_groups = {}\nlevel = {}", names(&level), f(j.level));
            }
            if let Some(d) = &j.d_origin {
                let _ = writeln!(out, "d_origin = {}", xyz(self.point(&points, "jaw.d_origin", d, false)?.0));
            }
            if let Some(seal) = &j.seal {
                let (c, _) = self.point(&points, "jaw.seal.centre", &seal.centre, false)?;
                let _ = writeln!(
                    out,
                    "seal = {{ centre = {}, lx = {}, ly = {} }}",
                    xyz(c),
                    f(seal.lx * size),
                    f(seal.ly * size)
                );
            }
            out.push('\n');
            // The region as the template resolves it (weight map, still skin,
            // smoothing, reach), carried whole: smoothing again on another mesh's
            // edges would spread it by that mesh's density.
            let mut follow = vec![0.0; self.template.positions.len()];
            for &(v, w) in &jaw.region {
                follow[v as usize] = w;
            }
            self.weight_map(&mut out, "jaw_follow", &follow);
        }
        for m in rig.masks.iter().map(|m| &m.weight_map).collect::<std::collections::BTreeSet<_>>() {
            if let Some(w) = self.template.weight_maps.get(m) {
                self.weight_map(&mut out, m, w);
            }
        }
        Ok((out, notes))
    }

    fn weight_map(&self, out: &mut String, name: &str, template: &[f64]) {
        let sampled = (self.sample)(template);
        let pairs: Vec<String> = sampled
            .iter()
            .enumerate()
            .filter_map(|(v, w)| w.filter(|w| *w != 0.0).map(|w| format!("[{v}, {}]", f((w * 1e6).round() / 1e6))))
            .collect();
        let _ = writeln!(out, "[[weight_map]]\nname = \"{name}\"\nvalues = [");
        for chunk in pairs.chunks(8) {
            let _ = writeln!(out, "  {},", chunk.join(", "));
        }
        let _ = writeln!(out, "]\n");
    }
}
