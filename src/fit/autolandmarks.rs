//! Landmarks found from the surface alone, for `facebake fit` without (or with only
//! some) `--landmarks` (docs/FIT.md).
//!
//! 1. **Pose.** The mesh's skin is aligned to the built-in head by a similarity
//!    (rotation, scale, translation) found by trimmed closest-point iterations (ICP,
//!    Besl and McKay 1992, each step solved in closed form by Horn 1987). A pair
//!    counts only where the normals agree, so the face cannot land inside out.
//!    Given landmarks (three or more) place the start. Without them, the mesh's
//!    plane of mirror symmetry is found first (the plane that mirrors its surface
//!    onto itself best), and the template's mid-plane is laid on it, its front
//!    turned about the plane's normal in 30° steps, either way up, placed as a whole
//!    head or as a face: 48 starts per plane. Coarse to fine: every start takes
//!    three steps on 150 points a side, the 16 with the lowest capped residual three
//!    more, the six lowest of those go on with 600 points, and the best of those is
//!    refined with 2000; each stops once its steps no longer move it. When a second
//!    pose far from the best fits nearly as well, the fit stops and asks for
//!    landmarks. A mesh the template does not fit (a
//!    sphere, a box) stops here.
//! 2. **Surface.** The aligned template is registered onto the mesh by the same
//!    optimal-step non-rigid ICP as the fit (src/fit/nicp.rs), one correspondence
//!    pass per stiffness, pinned only to the landmarks given.
//! 3. **Points.** Each landmark is its template vertex's registered position, taken
//!    to the mesh's surface. Where the mesh has a feature of its own the point is
//!    moved onto it: the nose tip to the frontmost point near it, nasion and
//!    subnasale to the deepest point of the mid-line above and below the nose.
//!    A landmark's confidence is how well the registration holds around it (the
//!    share of template vertices near it that found the mesh, and their distance);
//!    one with no surface near it is not found.

use glam::{DMat3, DQuat, DVec3};
use rayon::prelude::*;

use super::closest::Surface;
use super::landmarks::{Landmark, LandmarkFile, Point, SET};
use super::similarity::Similarity;
use crate::error::{Error, Result};
use crate::input::mesh::Mesh;

/// A landmark found on the mesh.
#[derive(Debug, Clone)]
pub struct Found {
    /// The landmark.
    pub landmark: &'static Landmark,
    /// Its position on the mesh (mesh units).
    pub position: DVec3,
    /// From 0 (a guess) to 1 (the registration holds all around it).
    pub confidence: f64,
    /// How it was found.
    pub how: &'static str,
}

/// What the search found.
#[derive(Debug, Clone)]
pub struct Finding {
    /// The landmarks found (not those given).
    pub found: Vec<Found>,
    /// The landmarks not found, with the reason.
    pub missing: Vec<(&'static str, String)>,
    /// The pose's capped residual, in template heights.
    pub residual: f64,
}

/// Below this confidence a landmark is reported as one that would help if given.
pub const CONFIDENT: f64 = 0.6;
/// The largest capped residual (template heights) of a pose that makes a face.
pub const FACE_RESIDUAL: f64 = 0.025;
/// Without landmarks, a second pose turned more than this (degrees) from the best
/// whose residual is within [`AMBIGUOUS_RATIO`] of the best's makes the pose
/// ambiguous, and the fit asks for landmarks.
pub const AMBIGUOUS_TURN: f64 = 30.0;
/// See [`AMBIGUOUS_TURN`].
pub const AMBIGUOUS_RATIO: f64 = 1.15;
/// A pose search step that turns the pose by less than this (degrees), and moves
/// and scales it by less than [`SETTLED_SHIFT`] of the head's height, ends it.
const SETTLED_TURN: f64 = 0.005;
/// See [`SETTLED_TURN`].
const SETTLED_SHIFT: f64 = 2e-5;
/// Of the pose search's starts, how many go on after their first steps.
const COARSE_KEPT: usize = 16;

impl Finding {
    /// The table `fit` prints: each landmark found, how and how confidently, and
    /// which would help if given.
    pub fn table(&self) -> String {
        let mut s = format!(
            "landmarks found from the surface (pose residual {:.2} % of the head's height):\n",
            100.0 * self.residual
        );
        s += &format!("  {:<16} {:>10}  {}\n", "landmark", "confidence", "how");
        for f in &self.found {
            s += &format!("  {:<16} {:>9.0} %  {}\n", f.landmark.name, 100.0 * f.confidence, f.how);
        }
        for (name, why) in &self.missing {
            s += &format!("  {name:<16} {:>10}  {why}\n", "not found");
        }
        let help: Vec<&str> = self
            .found
            .iter()
            .filter(|f| f.confidence < CONFIDENT)
            .map(|f| f.landmark.name)
            .chain(self.missing.iter().map(|m| m.0))
            .collect();
        if !help.is_empty() {
            s += &format!("  would help if given (--landmarks): {}\n", help.join(", "));
        }
        s
    }
}

/// Points with normals, for the pose search.
struct Side<'a> {
    /// Sample points and their normals.
    samples: &'a [(DVec3, DVec3)],
    /// The other side's surface.
    surface: &'a Surface,
}

/// One sample's capped squared distance, and its pair (distance, mesh point,
/// template point) when it found the other surface facing it.
type Matched = (f64, Option<(f64, DVec3, DVec3)>);

impl Side<'_> {
    /// Each sample moved by `pose` to its closest point on the other surface within
    /// `reach`, kept when that surface faces the sample's normal: the distance times
    /// `to_template` (template units), squared and capped at `cap`, and the pair
    /// (distance, sample, closest point).
    fn matched(&self, pose: &Similarity, reach: f64, cap: f64, to_template: f64) -> Vec<Matched> {
        self.samples
            .par_iter()
            .with_min_len(64)
            .map(|&(p, n)| {
                let hit = self
                    .surface
                    .closest(pose.apply(p), reach)
                    .filter(|h| self.surface.normal(h.triangle).dot(pose.rotation * n) > 0.3);
                let d = hit.map(|h| h.distance * to_template);
                (d.map_or(cap, |d| d.min(cap)).powi(2), hit.zip(d).map(|(h, d)| (d, p, h.point)))
            })
            .collect()
    }
}

/// Mesh → template similarity by trimmed ICP from `start`, matching both ways:
/// mesh points on the template's surface and the template's face on the mesh's.
/// Stops early once a step turns the pose by less than [`SETTLED_TURN`] and moves
/// and scales it by less than [`SETTLED_SHIFT`] of the head's height. Returns it and
/// its capped residual (template units).
fn icp(start: Similarity, mesh: &Side, template: &Side, height: f64, iterations: usize) -> (Similarity, f64) {
    let cap = 0.05 * height;
    let scale_range = (0.5 * start.scale, 2.0 * start.scale);
    let centre = mesh.samples.iter().map(|s| s.0).sum::<DVec3>() / mesh.samples.len().max(1) as f64;
    let mut m = start;
    let mut score = f64::INFINITY;
    let mut settled = false;
    for it in 0..=iterations {
        let reach = if it < 4 { 0.15 * height } else { 0.08 * height };
        let back = inverse(&m);
        let forward = mesh.matched(&m, reach, cap, 1.0);
        // The template's pairs put the mesh point first, as the forward ones do.
        let reverse: Vec<Matched> = template
            .matched(&back, reach * back.scale, cap, m.scale)
            .into_iter()
            .map(|(d2, pair)| (d2, pair.map(|(d, t, hit)| (d, hit, t))))
            .collect();
        let mean = |side: &[Matched]| side.iter().map(|s| s.0).sum::<f64>() / side.len().max(1) as f64;
        score = ((mean(&forward) + mean(&reverse)) / 2.0).sqrt();
        if it == iterations || settled {
            break;
        }
        let mut pairs = Vec::new();
        for side in [forward, reverse] {
            let mut side: Vec<(f64, DVec3, DVec3)> = side.into_iter().filter_map(|s| s.1).collect();
            side.sort_by(|a, b| a.0.total_cmp(&b.0));
            let keep = side.len() * 4 / 5;
            pairs.extend(side.into_iter().take(keep));
        }
        if pairs.len() < 8 {
            break;
        }
        let (from, to): (Vec<DVec3>, Vec<DVec3>) = pairs.iter().map(|p| (p.1, p.2)).unzip();
        match Similarity::fit(&from, &to) {
            Some(mut next) => {
                next.scale = next.scale.clamp(scale_range.0, scale_range.1);
                // The translation for the clamped scale: the pairs' centroids meet.
                let (cf, ct) =
                    (from.iter().sum::<DVec3>() / from.len() as f64, to.iter().sum::<DVec3>() / to.len() as f64);
                next.translation = ct - next.rotation * cf * next.scale;
                settled = next.rotation.angle_between(m.rotation) < SETTLED_TURN.to_radians()
                    && next.apply(centre).distance(m.apply(centre)) < SETTLED_SHIFT * height
                    && (next.scale / m.scale - 1.0).abs() < SETTLED_SHIFT;
                m = next;
            }
            None => break,
        }
    }
    (m, score)
}

/// The mesh's planes of near mirror symmetry through `centre`, best first: their
/// normals and residuals (the mean distance, capped at a tenth of `size`, of the
/// `samples` mirrored in the plane from the mesh's surface). Normals are searched
/// over 400 directions of a hemisphere (a Fibonacci lattice), then refined in
/// shrinking steps; the planes kept lie 30° or more apart, with a residual under
/// twice the best's.
fn symmetry_planes(samples: &[(DVec3, DVec3)], surface: &Surface, centre: DVec3, size: f64) -> Vec<(DVec3, f64)> {
    let cap = 0.1 * size;
    let score = |n: DVec3| {
        samples
            .iter()
            .map(|&(p, _)| {
                let q = p - n * (2.0 * (p - centre).dot(n));
                surface.closest(q, cap).map_or(cap, |h| h.distance)
            })
            .sum::<f64>()
            / samples.len().max(1) as f64
    };
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let count = 400;
    let mut scored: Vec<(DVec3, f64)> = (0..count)
        .into_par_iter()
        .map(|i| {
            let z = 1.0 - (i as f64 + 0.5) / count as f64;
            let r = (1.0 - z * z).sqrt();
            let n = DVec3::new(r * (golden * i as f64).cos(), r * (golden * i as f64).sin(), z);
            (n, score(n))
        })
        .collect();
    scored.sort_by(|a, b| a.1.total_cmp(&b.1));
    let mut planes: Vec<(DVec3, f64)> = Vec::new();
    for &(n, e) in &scored {
        let far = planes.iter().all(|p| p.0.dot(n).abs() < 30f64.to_radians().cos());
        if far && planes.len() < 3 && planes.first().is_none_or(|b| e < 2.0 * b.1) {
            planes.push((n, e));
        }
    }
    // Each refined by steps about two axes across it, halving from 4°.
    planes
        .into_par_iter()
        .map(|(mut n, mut e)| {
            let mut step = 4f64.to_radians();
            for _ in 0..64 {
                if step < 0.1f64.to_radians() {
                    break;
                }
                let u = n.any_orthonormal_vector();
                let v = n.cross(u);
                let mut moved = false;
                for axis in [u, v, -u, -v] {
                    let m = DQuat::from_axis_angle(axis, step) * n;
                    let f = score(m);
                    if f < e {
                        (n, e, moved) = (m, f, true);
                    }
                }
                if !moved {
                    step *= 0.5;
                }
            }
            (n, e)
        })
        .collect()
}

/// The inverse of a similarity.
fn inverse(m: &Similarity) -> Similarity {
    let rotation = m.rotation.inverse();
    let scale = 1.0 / m.scale;
    Similarity { rotation, scale, translation: -(rotation * m.translation) * scale }
}

/// Finds the landmarks of the set on `mesh`'s skin (`skin_triangles`) that are
/// not in `given` (landmark, position on the mesh). Errors when the template does
/// not fit the mesh (not a face).
pub fn find(mesh: &Mesh, skin_triangles: &[[u32; 3]], given: &[(&'static Landmark, DVec3)]) -> Result<Finding> {
    let template = Mesh::builtin_head();
    let n = template.group("skin").expect("built-in skin").vertices.end as usize;
    let rest: Vec<DVec3> = template.positions[..n].to_vec();
    let t_tri = super::triangles_of(&template, Some("skin"));
    let t_height = template.head_height();
    let hm08 = template.hm08_index.as_ref().expect("built-in hm08 table");
    let index_of = |l: &Landmark| hm08.iter().position(|&i| i == l.hm08).expect("landmark on the head");
    let t_surface = Surface::new(rest.clone(), t_tri.clone());

    // The mesh's skin vertices, with normals, evenly thinned.
    let normals = super::nicp::normals(&mesh.positions, skin_triangles);
    let mut used = vec![false; mesh.positions.len()];
    skin_triangles.iter().flatten().for_each(|&v| used[v as usize] = true);
    let skin: Vec<u32> = (0..mesh.positions.len() as u32).filter(|&v| used[v as usize]).collect();
    let not_face = |why: String| {
        Error::input(&mesh.origin, format!("the built-in head could not be placed on it (it may not be a face): {why}; give --landmarks LM.toml with at least nose_tip, eye_inner_L, eye_inner_R and menton (docs/FIT.md)"))
    };
    if skin.len() < 50 {
        return Err(not_face(format!("its skin has {} vertices", skin.len())));
    }
    let thin = |count: usize| -> Vec<(DVec3, DVec3)> {
        let stride = (skin.len() / count).max(1);
        skin.iter().step_by(stride).map(|&v| (mesh.positions[v as usize], normals[v as usize])).collect()
    };
    let (coarse, medium, fine) = (thin(150), thin(600), thin(2000));
    let centre_rms = |pts: &mut dyn Iterator<Item = DVec3>| {
        let pts: Vec<DVec3> = pts.collect();
        let c = pts.iter().sum::<DVec3>() / pts.len().max(1) as f64;
        (c, (pts.iter().map(|p| p.distance_squared(c)).sum::<f64>() / pts.len().max(1) as f64).sqrt())
    };
    let (m_centre, m_rms) = centre_rms(&mut fine.iter().map(|s| s.0));
    if !(m_rms.is_finite() && m_rms > 0.0) {
        return Err(not_face("its skin has no extent".into()));
    }
    let surface = Surface::new(mesh.positions.clone(), skin_triangles.to_vec());
    // The template's face: the skin in front of the tragi, between menton and the
    // forehead landmark, which every head and face mask has.
    let at = |name: &str| rest[index_of(SET.iter().find(|l| l.name == name).expect("in the set"))];
    let (front, low, high) = (at("tragus_L").z, at("menton").y, at("forehead").y);
    let t_normals = super::nicp::normals(&rest, &t_tri);
    let face: Vec<(DVec3, DVec3)> = (0..n)
        .filter(|&i| rest[i].z > front && rest[i].y > low && rest[i].y < high)
        .map(|i| (rest[i], t_normals[i]))
        .collect();
    let thin_face =
        |count: usize| -> Vec<(DVec3, DVec3)> { face.iter().step_by((face.len() / count).max(1)).copied().collect() };
    let (face_coarse, face_medium, face_fine) = (thin_face(150), thin_face(500), thin_face(1500));
    let (mesh_coarse, template_coarse) =
        (Side { samples: &coarse, surface: &t_surface }, Side { samples: &face_coarse, surface: &surface });
    let (mesh_medium, template_medium) =
        (Side { samples: &medium, surface: &t_surface }, Side { samples: &face_medium, surface: &surface });
    let (mesh_fine, template_fine) =
        (Side { samples: &fine, surface: &t_surface }, Side { samples: &face_fine, surface: &surface });

    // 1. The pose.
    let pose = if given.len() >= 3 {
        let (from, to): (Vec<DVec3>, Vec<DVec3>) = given.iter().map(|(l, q)| (*q, rest[index_of(l)])).unzip();
        let start =
            Similarity::fit(&from, &to).ok_or_else(|| not_face("the landmarks given lie on one line".into()))?;
        icp(start, &mesh_fine, &template_fine, t_height, 20)
    } else {
        // The template placed as a whole head, and as the face seen from the front,
        // its mid-plane on the mesh's plane of symmetry, turned about that plane's
        // normal in 30° steps, either way up.
        let whole = centre_rms(&mut rest.iter().copied());
        let front_face = centre_rms(&mut face.iter().map(|f| f.0));
        let planes = symmetry_planes(&coarse, &surface, m_centre, m_rms);
        if planes.is_empty() {
            return Err(not_face("it has no plane of symmetry".into()));
        }
        let starts: Vec<Similarity> = planes
            .iter()
            .flat_map(|&(normal, _)| {
                let across = normal.any_orthonormal_vector();
                [normal, -normal].into_iter().flat_map(move |left| {
                    (0..12).flat_map(move |k| {
                        let turn = DQuat::from_axis_angle(normal, k as f64 * std::f64::consts::PI / 6.0);
                        let front = turn * across;
                        // Template → mesh: +x to `left`, +z to `front`.
                        let q = DQuat::from_mat3(&DMat3::from_cols(left, front.cross(left), front));
                        [whole, front_face].map(|(c, rms)| {
                            let rotation = q.inverse();
                            let scale = rms / m_rms;
                            Similarity { rotation, scale, translation: c - rotation * m_centre * scale }
                        })
                    })
                })
            })
            .collect();
        // Every start a few steps, the best [`COARSE_KEPT`] a few more.
        let first: Vec<(Similarity, f64)> =
            starts.par_iter().map(|s| icp(*s, &mesh_coarse, &template_coarse, t_height, 3)).collect();
        let mut order: Vec<usize> = (0..first.len()).collect();
        order.sort_by(|&a, &b| first[a].1.total_cmp(&first[b].1));
        let tried: Vec<(Similarity, f64)> = order
            .par_iter()
            .take(COARSE_KEPT)
            .map(|&i| icp(first[i].0, &mesh_coarse, &template_coarse, t_height, 3))
            .collect();
        let mut order: Vec<usize> = (0..tried.len()).collect();
        order.sort_by(|&a, &b| tried[a].1.total_cmp(&tried[b].1));
        let mut refined: Vec<(Similarity, f64)> =
            order.par_iter().take(6).map(|&i| icp(tried[i].0, &mesh_medium, &template_medium, t_height, 25)).collect();
        refined.sort_by(|a, b| a.1.total_cmp(&b.1));
        let best = refined[0];
        // Another pose, turned far from the best, that fits nearly as well: the
        // surface alone cannot tell them apart.
        if let Some(other) =
            refined.iter().find(|r| r.0.rotation.angle_between(best.0.rotation) > AMBIGUOUS_TURN.to_radians())
        {
            if other.1 < AMBIGUOUS_RATIO * best.1 && best.1 / t_height <= 1.5 * FACE_RESIDUAL {
                return Err(Error::input(
                    &mesh.origin,
                    format!(
                        "the built-in head fits it in two poses {:.0}° apart about as well ({:.2} % and {:.2} % of the head's height): the surface alone does not say which way the face looks; give --landmarks LM.toml with nose_tip, eye_inner_L, eye_inner_R and menton (docs/FIT.md)",
                        other.0.rotation.angle_between(best.0.rotation).to_degrees(),
                        100.0 * best.1 / t_height,
                        100.0 * other.1 / t_height
                    ),
                ));
            }
        }
        // The best, taken further down its basin.
        icp(best.0, &mesh_fine, &template_fine, t_height, 40)
    };
    let (to_template, residual) = (pose.0, pose.1 / t_height);
    if residual > FACE_RESIDUAL {
        return Err(not_face(format!(
            "the built-in head fits its surface no closer than {:.1} % of the head's height (a face fits within {:.1} %)",
            100.0 * residual,
            100.0 * FACE_RESIDUAL
        )));
    }
    let to_mesh = inverse(&to_template);

    // 2. The surface: the aligned template registered onto the mesh.
    let start: Vec<DVec3> = rest.iter().map(|p| to_mesh.apply(*p)).collect();
    let rejected = super::touches_boundary(skin_triangles, mesh.positions.len());
    let pins: Vec<(u32, DVec3)> = given.iter().map(|(l, q)| (index_of(l) as u32, *q)).collect();
    // One correspondence pass per stiffness: the points need the registration near
    // them, and the fit registers again, pinned to them.
    let schedule = super::nicp::Schedule { passes: 1, ..Default::default() };
    let reg = super::nicp::register(&start, &t_tri, &surface, &rejected, &pins, &vec![true; n], &schedule);

    // 3. The points.
    let height = to_mesh.scale * t_height;
    let axis = |v: DVec3| (to_mesh.rotation * v).normalize();
    let (left, up, forward) = (axis(DVec3::X), axis(DVec3::Y), axis(DVec3::Z));
    let mut found: Vec<Found> = Vec::new();
    let mut missing = Vec::new();
    let near = 0.03 * t_height;
    for l in SET.iter().filter(|l| !given.iter().any(|g| g.0.name == l.name)) {
        let v = index_of(l);
        let around: Vec<usize> = (0..n).filter(|&i| rest[i].distance(rest[v]) < near).collect();
        let hit: Vec<f64> = around.iter().filter(|&&i| reg.matched[i]).map(|&i| reg.distance[i]).collect();
        let share = hit.len() as f64 / around.len().max(1) as f64;
        let Some(on) = surface.closest(reg.deformed[v], 0.03 * height) else {
            missing.push((l.name, "no surface of the mesh near where it belongs".to_string()));
            continue;
        };
        if share < 0.5 {
            missing.push((
                l.name,
                format!("the mesh has little surface there ({:.0} % of the template found it)", 100.0 * share),
            ));
            continue;
        }
        let off = hit.iter().sum::<f64>() / hit.len().max(1) as f64 / height;
        let confidence = share * (-off / 0.005).exp();
        found.push(Found { landmark: l, position: on.point, confidence, how: "registration" });
    }
    // The mesh's own features, where it has them.
    let mid = |f: &Found| f.position;
    let nose = found.iter().position(|f| f.landmark.name == "nose_tip");
    if let Some(k) = nose {
        let at = mid(&found[k]);
        if let Some(&v) =
            skin.iter().filter(|&&v| mesh.positions[v as usize].distance(at) < 0.04 * height).max_by(|&&a, &&b| {
                mesh.positions[a as usize].dot(forward).total_cmp(&mesh.positions[b as usize].dot(forward))
            })
        {
            found[k].position = mesh.positions[v as usize];
            found[k].how = "frontmost point of the nose";
        }
    }
    let tip = found
        .iter()
        .find(|f| f.landmark.name == "nose_tip")
        .map(mid)
        .or_else(|| given.iter().find(|g| g.0.name == "nose_tip").map(|g| g.1));
    if let Some(tip) = tip {
        for (name, above, how) in [
            ("nasion", true, "deepest mid-line point above the nose"),
            ("subnasale", false, "deepest mid-line point below the nose tip"),
        ] {
            let Some(k) = found.iter().position(|f| f.landmark.name == name) else { continue };
            let at = found[k].position;
            let plane = tip.dot(left);
            let deepest = skin
                .iter()
                .map(|&v| mesh.positions[v as usize])
                .filter(|p| p.distance(at) < 0.03 * height && (p.dot(left) - plane).abs() < 0.006 * height)
                .filter(|p| if above { p.dot(up) > tip.dot(up) } else { p.dot(up) < tip.dot(up) })
                .min_by(|a, b| a.dot(forward).total_cmp(&b.dot(forward)));
            if let Some(p) = deepest {
                found[k].position = p;
                found[k].how = how;
            }
        }
    }
    Ok(Finding { found, missing, residual })
}

/// `file`'s landmarks completed by those found on `mesh` (`origin` names the
/// landmark file in errors), and what was found. With no file, every landmark is
/// found.
pub fn complete(mesh: &Mesh, file: Option<&LandmarkFile>, origin: &str) -> Result<(LandmarkFile, Finding)> {
    let empty =
        LandmarkFile { format: "facebake-landmarks-1".into(), points: Default::default(), parts: Default::default() };
    let file = file.unwrap_or(&empty);
    let named = super::parts::find(mesh, &file.parts, |_| true);
    let skin_group = named.get("skin").cloned();
    let triangles = super::triangles_of(mesh, skin_group.as_deref());
    let surface = Surface::new(mesh.positions.clone(), triangles.clone());
    let extent = {
        let (lo, hi) = mesh.bounds(skin_group.as_deref().and_then(|g| mesh.group(g)).map(|g| g.vertices.clone()));
        (hi - lo).max_element()
    };
    let given = file.positions(origin, mesh, 0.02 * extent, |q| {
        surface.closest(q, f64::INFINITY).map_or(f64::INFINITY, |h| h.distance)
    })?;
    let finding = find(mesh, &triangles, &given)?;
    let mut points = file.points.clone();
    for f in &finding.found {
        points.insert(f.landmark.name.to_string(), Point::Xyz(f.position.to_array()));
    }
    Ok((LandmarkFile { format: file.format.clone(), points, parts: file.parts.clone() }, finding))
}

/// A landmark file's text (docs/FIT.md): its points as written, positions as exact decimals.
pub fn to_toml(file: &LandmarkFile) -> String {
    let mut s = "format = \"facebake-landmarks-1\"\n\n[points]\n".to_string();
    for l in &SET {
        match file.points.get(l.name) {
            Some(Point::Vertex(v)) => s += &format!("{} = {v}\n", l.name),
            Some(Point::Xyz([x, y, z])) => s += &format!("{} = [{x:?}, {y:?}, {z:?}]\n", l.name),
            None => {}
        }
    }
    if !file.parts.is_empty() {
        s += "\n[parts]\n";
        for (k, v) in &file.parts {
            s += &format!("{k} = {}\n", toml::Value::String(v.clone()));
        }
    }
    s
}
