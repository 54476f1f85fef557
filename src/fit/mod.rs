//! Fitting the built-in rig to another head (`facebake fit`, docs/FIT.md): the
//! built-in head is registered onto the user's mesh and the rig is carried across.
//! One file per step:
//!
//! 1. [`similarity`]: rotation, scale and translation from the landmarks (Horn 1987);
//!    then [`prior`]: the most likely human head shape for the landmarks and the
//!    surface, a morphable model of MakeHuman's identity targets (Blanz & Vetter 1999);
//! 2. [`tps`]: a thin-plate spline through them (Bookstein 1989);
//! 3. [`nicp`]: optimal-step non-rigid ICP of the whole surface (Amberg et al. 2007);
//! 4. [`transfer`]: every point, direction, length, vertex id and weight of the rig
//!    through the resulting warp.
//!
//! [`landmarks`] holds the landmark set and files, [`autolandmarks`] finds them on
//! the surface when they are not given, [`parts`] finds the eyeballs,
//! teeth and tongue, [`closest`] answers closest-point queries, [`report`] measures
//! the registration.

pub mod autolandmarks;
pub mod closest;
pub mod joins;
pub mod landmarks;
pub mod nicp;
pub mod parts;
pub mod prior;
pub mod report;
pub mod similarity;
pub mod tps;
pub mod transfer;

use glam::DVec3;
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::input::facs::Facs;
use crate::input::mesh::Mesh;
use crate::input::rig::RigFile;
use closest::Surface;
use landmarks::LandmarkFile;
use similarity::Similarity;
use tps::ThinPlate;

/// Template space → the mesh's: the similarity, the spline, then per template
/// vertex the registration's affine map, blended over the nearest vertices.
pub struct Warp {
    similarity: Similarity,
    /// The head's rotation: the similarity's that best takes the template's skin
    /// onto where the registration took it (the vertices that found the mesh).
    turn: glam::DQuat,
    /// The template's skin at rest, and where the registration took each vertex.
    surface: Surface,
    deformed: Vec<DVec3>,
    /// Their vertex normals as the rig reads normals, on the registered skin.
    normals: Vec<DVec3>,
    /// How far from the template's surface a point follows it, template units.
    reach: f64,
    spline: ThinPlate,
    /// Per template skin vertex, the shape prior's displacement from rest.
    shape: Vec<DVec3>,
    /// Template skin vertices (rest) and their affine maps.
    rest: Vec<DVec3>,
    affine: Vec<nicp::Affine>,
    /// Blending radius, template units.
    blend: f64,
    /// The template skin vertices the registration matched to the mesh: (rest,
    /// where it took them), the pairs the joints are carried by.
    matched: Vec<(DVec3, DVec3)>,
}

impl Warp {
    /// Where `p` (template space) lands on the mesh: the smooth warp, corrected by
    /// where the registration took the nearest point of the template's surface
    /// (its triangle's corners at the same barycentric coordinates), the correction
    /// fading to nothing at the reach. A template vertex lands where the
    /// registration put it.
    pub fn apply(&self, p: DVec3) -> DVec3 {
        let smooth = self.smooth(p);
        match self.surface.closest(p, self.reach) {
            Some(hit) => {
                let t = self.surface.triangles[hit.triangle as usize];
                let on: DVec3 = (0..3).map(|k| self.deformed[t[k] as usize] * hit.bary[k]).sum();
                smooth + (on - self.smooth(hit.point)) * (1.0 - hit.distance / self.reach)
            }
            None => smooth,
        }
    }

    /// The smooth part of the warp at `p`: the shape prior's displacement, the
    /// similarity and the spline, then the registration's affine maps, each blended
    /// over the eight nearest template vertices by inverse square distance.
    fn smooth(&self, p: DVec3) -> DVec3 {
        let mut near: Vec<(f64, usize)> = Vec::with_capacity(9);
        for (i, r) in self.rest.iter().enumerate() {
            let d = r.distance_squared(p);
            if near.len() < 8 || d < near[near.len() - 1].0 {
                let at = near.partition_point(|n| n.0 <= d);
                near.insert(at, (d, i));
                near.truncate(8);
            }
        }
        let weights: Vec<(f64, usize)> = near.iter().map(|&(d, i)| (1.0 / (d + self.blend * self.blend), i)).collect();
        let total: f64 = weights.iter().map(|w| w.0).sum();
        let shaped = p + weights.iter().map(|&(w, i)| self.shape[i] * w).sum::<DVec3>() / total;
        let q = self.spline.apply(self.similarity.apply(shaped));
        weights.iter().map(|&(w, i)| nicp::apply(&self.affine[i], q) * w).sum::<DVec3>() / total
    }

    /// Where a joint `p` (template space, off the skin) lands: by the least-squares
    /// affine map of the matched template skin vertices nearest it, from rest to
    /// where the registration took them, as a MakeHuman character's joints are
    /// carried from the built-in head by its matched vertices (src/input/hm08.rs).
    pub fn joint(&self, p: DVec3) -> DVec3 {
        crate::input::hm08::carry_point(&self.matched, p).unwrap_or_else(|| self.apply(p))
    }
}

/// A finished fit: the rig's text and the registration report.
pub struct Fit {
    /// The carried rig, TOML (docs/RIG.md).
    pub rig: String,
    /// The registration report.
    pub report: report::Report,
    /// Where the registration took each of the built-in head's skin vertices, mesh units.
    pub registered: Vec<DVec3>,
}

/// Skin triangles of `mesh`'s group `skin` (all faces when `None`).
fn triangles_of(mesh: &Mesh, group: Option<&str>) -> Vec<[u32; 3]> {
    let range = group.and_then(|g| mesh.group(g)).map(|g| g.faces.clone());
    let faces = range.unwrap_or(0..mesh.face_count() as u32);
    faces
        .flat_map(|f| {
            let c = mesh.face(f as usize);
            (1..c.len().saturating_sub(1)).map(move |i| [c[0], c[i], c[i + 1]]).collect::<Vec<_>>()
        })
        .collect()
}

/// Per triangle, whether it touches the mesh's boundary (an edge of one face).
fn touches_boundary(triangles: &[[u32; 3]], vertices: usize) -> Vec<bool> {
    let mut count: ahash::AHashMap<(u32, u32), u32> = ahash::AHashMap::new();
    for t in triangles {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            *count.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    let mut edge = vec![false; vertices];
    for ((a, b), n) in count {
        if n == 1 {
            edge[a as usize] = true;
            edge[b as usize] = true;
        }
    }
    triangles.iter().map(|t| t.iter().any(|&v| edge[v as usize])).collect()
}

/// Fits the built-in rig to `mesh` (from `origin`) through the landmarks of `file`
/// (read from `lm_origin`), starting from the built-in shape prior.
pub fn fit(mesh: &Mesh, file: &LandmarkFile, lm_origin: &str, facs: &Facs) -> Result<Fit> {
    let prior = prior::ShapePrior::builtin()?;
    fit_with(mesh, file, lm_origin, facs, None, Some(&prior))
}

/// As [`fit`], with a correspondence known beforehand in place of where the
/// registration took the template's skin vertices: `known[i]` is template skin
/// vertex `i`'s position on the mesh (mesh units), None where it is not known
/// (an error unless there is one entry per template skin vertex).
/// It measures what carrying the rig loses by itself, with the registration's
/// error taken away (`examples/fit_compare`, docs/FIT.md). Without `prior` the
/// registration starts from the built-in head's own shape (for heads that are not
/// human-proportioned).
pub fn fit_with(
    mesh: &Mesh,
    file: &LandmarkFile,
    lm_origin: &str,
    facs: &Facs,
    known: Option<&[Option<DVec3>]>,
    prior: Option<&prior::ShapePrior>,
) -> Result<Fit> {
    let started = std::time::Instant::now();
    let template = Mesh::builtin_head();
    let skin_range = template.group("skin").expect("built-in skin").vertices.clone();
    let n = skin_range.end as usize;
    let rest: Vec<DVec3> = template.positions[..n].to_vec();
    let t_tri: Vec<[u32; 3]> = triangles_of(&template, Some("skin"));
    let t_height = template.head_height();
    if let Some(known) = known.filter(|k| k.len() != n) {
        return Err(Error::input(
            &mesh.origin,
            format!("the known correspondence has {} positions, the built-in head's skin {n} vertices", known.len()),
        ));
    }
    let hm08 = template.hm08_index.as_ref().expect("built-in hm08 table");
    let head_index = |h: u32| hm08.iter().position(|&i| i == h).expect("landmark on the head") as u32;

    // The mesh's skin and its surface.
    let named = parts::find(mesh, &file.parts, |_| true);
    let skin_group = named.get("skin").cloned();
    let u_tri = triangles_of(mesh, skin_group.as_deref());
    let (lo, hi) = mesh.bounds(skin_group.as_deref().and_then(|g| mesh.group(g)).map(|g| g.vertices.clone()));
    let extent = (hi - lo).max_element();
    let surface = Surface::new(mesh.positions.clone(), u_tri.clone());
    let rejected = touches_boundary(&u_tri, mesh.positions.len());
    let marks = file.positions(lm_origin, mesh, 0.02 * extent, |q| {
        surface.closest(q, f64::INFINITY).map_or(f64::INFINITY, |h| h.distance)
    })?;
    let from: Vec<DVec3> = marks.iter().map(|(l, _)| rest[head_index(l.hm08) as usize]).collect();
    let to: Vec<DVec3> = marks.iter().map(|(_, q)| *q).collect();

    // 1. Similarity, with the checks that catch swapped sides and non-faces.
    let rms = |s: &Similarity, to: &[DVec3]| {
        (from.iter().zip(to).map(|(p, q)| s.apply(*p).distance_squared(*q)).sum::<f64>() / from.len() as f64).sqrt()
    };
    let bad = |m: String| Error::input(lm_origin, m);
    let sim = Similarity::fit(&from, &to).ok_or_else(|| bad("the landmarks lie on one line".into()))?;
    let height = sim.scale * t_height;
    let off = rms(&sim, &to) / height;
    if off > 0.05 {
        let swapped: Vec<DVec3> = marks
            .iter()
            .map(|(l, q)| {
                landmarks::mirror_name(l.name)
                    .and_then(|m| marks.iter().find(|(k, _)| k.name == m))
                    .map_or(*q, |(_, p)| *p)
            })
            .collect();
        let better = Similarity::fit(&from, &swapped).map(|s| rms(&s, &swapped) / (s.scale * t_height));
        if better.is_some_and(|b| b < 0.5 * off && b < 0.05) {
            return Err(bad(format!(
                "the landmarks' left and right are swapped: as given they are {:.1} % of the head's height off a face, with _L and _R exchanged {:.1} % (_L is the face's own left, the viewer's right when it faces you)",
                100.0 * off,
                100.0 * better.unwrap_or(0.0)
            )));
        }
        let worst = marks
            .iter()
            .zip(&from)
            .max_by(|a, b| sim.apply(*a.1).distance(a.0 .1).total_cmp(&sim.apply(*b.1).distance(b.0 .1)))
            .map_or("", |m| m.0 .0.name);
        return Err(bad(format!(
            "the landmarks do not make a face: after the best rotation, scale and shift they are {:.1} % of the head's height off the built-in head's (at most 5 %; the worst is {worst})",
            100.0 * off
        )));
    }

    // The shape prior: the template shaped like the head, and the similarity again.
    let pins: Vec<(u32, DVec3)> = marks.iter().map(|(l, q)| (head_index(l.hm08), *q)).collect();
    let (sim, shape) = match prior {
        Some(prior) if prior.vertices() != n => {
            return Err(Error::input(
                "the shape prior",
                format!("it is made for {} skin vertices, the built-in head has {n}", prior.vertices()),
            ))
        }
        Some(prior) => {
            let problem = prior::Problem {
                rest: &rest,
                triangles: &t_tri,
                height: t_height,
                landmarks: &pins,
                surface: &surface,
                rejected: &rejected,
            };
            let shaped = prior::fit(prior, &problem, sim, &prior::Settings::default());
            (shaped.similarity, shaped.displacement)
        }
        None => (sim, vec![DVec3::ZERO; n]),
    };
    let shaped: Vec<DVec3> = rest.iter().zip(&shape).map(|(p, d)| *p + *d).collect();

    // 2. The spline through the landmarks.
    let aligned: Vec<DVec3> = pins.iter().map(|(i, _)| sim.apply(shaped[*i as usize])).collect();
    let spline = ThinPlate::fit(&aligned, &to, 0.0).ok_or_else(|| bad("the landmarks lie in one plane".into()))?;
    let start: Vec<DVec3> = shaped.par_iter().map(|p| spline.apply(sim.apply(*p))).collect();

    // 3. Non-rigid ICP of the whole skin.
    let usable = vec![true; n];
    let mut reg = nicp::register(&start, &t_tri, &surface, &rejected, &pins, &usable, &nicp::Schedule::default());
    for ((p, m), k) in reg.deformed.iter_mut().zip(&mut reg.matched).zip(known.unwrap_or_default()) {
        // A known position counts as matched; one not known stays the registration's.
        *p = k.unwrap_or(*p);
        *m |= k.is_some();
    }
    if reg.deformed.iter().any(|p| !p.is_finite()) {
        return Err(Error::input(&mesh.origin, "the fit diverged: the registration left the template non-finite"));
    }
    let mut registered = template.positions.clone();
    registered[..n].copy_from_slice(&reg.deformed);
    let matched: Vec<(DVec3, DVec3)> =
        rest.iter().zip(&reg.deformed).zip(&reg.matched).filter(|p| *p.1).map(|((a, b), _)| (*a, *b)).collect();
    let (kept, moved): (Vec<DVec3>, Vec<DVec3>) = matched.iter().copied().unzip();
    let turn = Similarity::fit(&kept, &moved).map_or(sim.rotation, |s| s.rotation);
    let warp = Warp {
        turn,
        surface: Surface::new(rest.clone(), t_tri.clone()),
        deformed: reg.deformed.clone(),
        normals: template.vertex_normals(&registered)[..n].to_vec(),
        reach: 0.03 * t_height,
        similarity: sim,
        spline,
        shape,
        rest: rest.clone(),
        affine: reg.affine.clone(),
        blend: 0.01 * t_height,
        matched,
    };

    // The report, and the verdict on divergence.
    let regions = report::template_regions(&rest, |h| rest[head_index(h) as usize], t_height);
    // Template vertices the landmarks placed past the mesh's edge or far from its
    // surface (a face mask ends in front of the ears) count with the head's rest: a region the
    // mesh does not have is absent, not diverged.
    let regions: Vec<&str> = regions
        .iter()
        .zip(&start)
        .map(|(r, p)| match surface.closest(*p, 0.05 * height) {
            Some(h) if !rejected[h.triangle as usize] => *r,
            _ => "head",
        })
        .collect();
    let lm_errors: Vec<(String, f64)> = marks
        .iter()
        .map(|(l, q)| (l.name.to_string(), warp.apply(rest[head_index(l.hm08) as usize]).distance(*q)))
        .collect();
    let found = parts::find(mesh, &file.parts, |c| {
        // Left of the face: the template's +x, through the similarity's inverse.
        (sim.rotation.inverse() * (c - sim.translation)).x > 0.0
    });
    let missing: Vec<String> =
        landmarks::PARTS.iter().filter(|p| !found.contains_key(**p)).map(|p| p.to_string()).collect();
    let mut report = report::Report::new(
        &mesh.origin,
        mesh.unit_m,
        height,
        &regions,
        &reg.distance,
        &lm_errors,
        &found,
        missing,
        file,
    );
    if let Some(region) = report.diverged() {
        return Err(Error::input(
            &mesh.origin,
            format!("the fit diverged in the {region}: the template does not find the mesh's surface there ({}); check the landmarks and that the mesh is a head", report.region_summary(&region)),
        ));
    }

    // 4. The rig, carried.
    let rig = RigFile::builtin();
    let model = crate::input::rig::resolve(&rig, "built-in rig", &template, facs)?;
    let fitted = Surface::new(reg.deformed.clone(), t_tri.clone());
    let reach = 0.03 * height;
    let hits: Vec<Option<closest::Hit>> = (0..mesh.positions.len())
        .into_par_iter()
        .map(|v| {
            let in_skin =
                skin_group.as_deref().and_then(|g| mesh.group(g)).is_none_or(|g| g.vertices.contains(&(v as u32)));
            if in_skin {
                fitted.closest(mesh.positions[v], reach)
            } else {
                None
            }
        })
        .collect();
    // Where the mesh joins what the template keeps apart (closed lips over the
    // mouth's slit), the sampled weights are relaxed into a slope.
    let joined = joins::Joins::new(&hits, &reg.deformed, &t_tri, &mesh.positions, &u_tri, joins::JOIN_REACH * height);
    let sample = |values: &[f64]| -> Vec<Option<f64>> {
        joined.relax(
            hits.iter()
                .map(|h| {
                    h.map(|h| {
                        let t = t_tri[h.triangle as usize];
                        (0..3).map(|k| values[t[k] as usize] * h.bary[k]).sum()
                    })
                })
                .collect(),
        )
    };
    let has = |part: &str| found.contains_key(part);
    // Eyes without an eyeball whose opening is skin drawn across (no edge of the
    // skin between the lids): their lids have nothing to close over, and fold.
    let on_mesh = |name: &str| {
        let l = landmarks::SET.iter().find(|l| l.name == name).expect("in the set");
        let p = warp.apply(rest[head_index(l.hm08) as usize]);
        surface.closest(p, f64::INFINITY).map_or(p, |h| h.point)
    };
    let closed: Vec<&str> = ["L", "R"]
        .into_iter()
        .filter(|side| {
            let at = |what: &str| on_mesh(&format!("{what}_{side}"));
            !has(&format!("eye_{side}"))
                && parts::eye_opening_closed(
                    &mesh.positions,
                    &u_tri,
                    &rejected,
                    [at("eye_inner"), at("eye_outer")],
                    [at("upper_lid"), at("lower_lid")],
                )
        })
        .collect();
    let lids_closed = |side: &str| closed.contains(&side);
    let carry = transfer::Carry {
        rig: &rig,
        template: &template,
        model: &model,
        warp: &warp,
        mesh,
        has: &has,
        lids_closed: &lids_closed,
        sample: &sample,
    };
    let name = format!("hm08 default fitted to {}", mesh.origin);
    let (body, notes) = carry.rig_text(facs, &name)?;
    report.notes = notes;
    report.seconds = started.elapsed().as_secs_f64();
    let rig = format!("{body}{}", report.rig_table());
    Ok(Fit { rig, report, registered: reg.deformed })
}
