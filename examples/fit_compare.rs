//! Compares a fitted rig's shapes with the native hm08 rig's on the same
//! MakeHuman character (tools/fit_crowd.py): every target of every set, at each
//! remeshed skin vertex, against the native rig read at that vertex's closest
//! point on the native head (moved by the remesh's transform): its equations
//! evaluated there (first), and its vertices' displacements interpolated there
//! (in brackets; `FIT_SAMPLED` set makes that the first). docs/FIT.md says how
//! each reads the native rig. Prints one line per character: per target RMS and
//! max difference as a share of that target's largest displacement, and how many
//! targets pass (RMS ≤ 5 %, max ≤ 15 %); exit 1 if any fails, or, with MEDIAN
//! (a share, e.g. 0.12), if the median per-target RMS is over it. With
//! `FIT_CORRESPONDENCE` set, it also fits HEAD again from HEAD.lm.toml and prints how
//! far the built-in head's registered skin vertices lie from the character's own
//! vertices of the same hm08 ids (median and 90th percentile, mm). With `FIT_OWN`
//! set, it compares instead the rig fitted from HEAD.lm.toml with those own
//! vertices in place of the registration (what carrying the rig loses by
//! itself), and writes that rig to the path `FIT_OWN` names, if any. `FIT_POINTS`
//! prints where the rig's points, the jaw and the eyes landed against the native
//! rig's; `FIT_WHERE=FILE` appends every target's per-vertex readings to FILE.
//!
//!   cargo run --release --example fit_compare -- NATIVE.obj HEAD.obj HEAD.rig.toml HEAD.json [MEDIAN]

use std::path::PathBuf;

use facebake::bake::targets::{self, JawSteps, TargetSet};
use facebake::fit::closest::Surface;
use facebake::input::rig::{self, RigFile};
use facebake::input::Inputs;
use glam::{DMat3, DVec3};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if !(4..=5).contains(&args.len()) {
        eprintln!("usage: fit_compare NATIVE.obj HEAD.obj HEAD.rig.toml HEAD.json [MEDIAN]");
        std::process::exit(2);
    }
    let median_bound: Option<f64> = args.get(4).map(|m| m.parse().expect("MEDIAN is a number"));
    let t: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&args[3]).unwrap()).unwrap();
    let scale = t["scale"].as_f64().unwrap();
    let r: Vec<Vec<f64>> = serde_json::from_value(t["rotation"].clone()).unwrap();
    let rot =
        DMat3::from_cols_array(&[r[0][0], r[1][0], r[2][0], r[0][1], r[1][1], r[2][1], r[0][2], r[1][2], r[2][2]]);
    let shift: [f64; 3] = serde_json::from_value(t["translation"].clone()).unwrap();
    let shift = DVec3::from(shift);
    let unit = t["unit_m"].as_f64().unwrap();
    let native = Inputs { mesh: Some(PathBuf::from(&args[0])), ..Default::default() }.load().unwrap();
    let facs = &native.facs;
    let mut mesh = facebake::input::load_mesh(std::path::Path::new(&args[1]), unit).unwrap();
    let move_point = |p: DVec3| rot * p * scale + shift;
    let text = if std::env::var_os("FIT_OWN").is_some() {
        // The character's own vertices of the same hm08 ids, moved, in place of the registration.
        let lm = std::path::Path::new(&args[1]).with_extension("lm.toml");
        let marks = facebake::fit::landmarks::LandmarkFile::read(&lm).unwrap();
        let template = facebake::input::mesh::Mesh::builtin_head();
        let (ids, own_ids) = (template.hm08_index.as_ref().unwrap(), native.mesh.hm08_index.as_ref().unwrap());
        let at: std::collections::HashMap<u32, usize> = own_ids.iter().enumerate().map(|(i, &h)| (h, i)).collect();
        let skin = template.group("skin").unwrap().vertices.end as usize;
        let known: Vec<Option<DVec3>> =
            ids[..skin].iter().map(|h| at.get(h).map(|&i| move_point(native.mesh.positions[i]))).collect();
        let prior = facebake::fit::prior::ShapePrior::builtin().unwrap();
        let fit = facebake::fit::fit_with(&mesh, &marks, &lm.display().to_string(), facs, Some(&known), Some(&prior))
            .unwrap();
        if let Some(path) = std::env::var_os("FIT_OWN") {
            if !path.is_empty() {
                std::fs::write(path, &fit.rig).unwrap();
            }
        }
        fit.rig
    } else {
        std::fs::read_to_string(&args[2]).unwrap()
    };
    let file = RigFile::from_toml(&text, &args[2]).unwrap();
    file.name_groups(&mut mesh, &args[2]).unwrap();
    let fitted = rig::resolve(&file, &args[2], &mesh, facs).unwrap();
    let skin = native.mesh.group("skin").unwrap().clone();
    let tri: Vec<[u32; 3]> =
        native.mesh.triangles().into_iter().filter(|t| t.iter().all(|v| skin.vertices.contains(v))).collect();
    let surface = Surface::new(native.mesh.positions.iter().map(|&p| move_point(p)).collect(), tri.clone());
    let height = native.mesh.head_height() * scale;
    let own = mesh.group("skin").unwrap().vertices.clone();
    let hits: Vec<(u32, facebake::fit::closest::Hit)> =
        own.filter_map(|u| surface.closest(mesh.positions[u as usize], 0.01 * height).map(|h| (u, h))).collect();
    eprintln!(
        "{} of {} skin vertices on the native head; native head {:.1} units",
        hits.len(),
        mesh.group("skin").unwrap().vertices.len(),
        height
    );
    if std::env::var_os("FIT_CORRESPONDENCE").is_some() {
        let lm = std::path::Path::new(&args[1]).with_extension("lm.toml");
        let marks = facebake::fit::landmarks::LandmarkFile::read(&lm).unwrap();
        let registered = facebake::fit::fit(&mesh, &marks, &lm.display().to_string(), facs).unwrap().registered;
        let template = facebake::input::mesh::Mesh::builtin_head();
        let (ids, own_ids) = (template.hm08_index.as_ref().unwrap(), native.mesh.hm08_index.as_ref().unwrap());
        let at: std::collections::HashMap<u32, usize> = own_ids.iter().enumerate().map(|(i, &h)| (h, i)).collect();
        let remeshed = Surface::new(mesh.positions.clone(), {
            let g = mesh.group("skin").unwrap().faces.clone();
            g.flat_map(|f| {
                let c = mesh.face(f as usize).to_vec();
                (1..c.len() - 1).map(move |i| [c[0], c[i], c[i + 1]])
            })
            .collect()
        });
        // Only where the remesh has the character's surface (it ends at the neck).
        let rest = &template.positions[..registered.len()];
        let regions = facebake::fit::report::template_regions(
            rest,
            |h| rest[ids.iter().position(|&i| i == h).unwrap()],
            template.head_height(),
        );
        let pairs: Vec<(f64, &str)> = registered
            .iter()
            .enumerate()
            .filter_map(|(i, p)| {
                let truth = move_point(native.mesh.positions[*at.get(&ids[i])?]);
                remeshed.closest(truth, 0.01 * height)?;
                if let Some(path) = std::env::var_os("FIT_DUMP") {
                    use std::io::Write;
                    let mut f = std::fs::OpenOptions::new().append(true).create(true).open(path).unwrap();
                    let r = rest[i];
                    let e = (p - truth) * unit * 1000.0;
                    writeln!(f, "{i} {} {} {} {} {} {} {}", r.x, r.y, r.z, e.x, e.y, e.z, regions[i]).unwrap();
                }
                Some((p.distance(truth) * unit * 1000.0, regions[i]))
            })
            .collect();
        let mut names: Vec<&str> = pairs.iter().map(|p| p.1).collect();
        names.sort();
        names.dedup();
        for name in names {
            let mut e: Vec<f64> = pairs.iter().filter(|p| p.1 == name).map(|p| p.0).collect();
            e.sort_by(f64::total_cmp);
            eprintln!(
                "correspondence in the {name}: {} vertices, median {:.2} mm, 90th percentile {:.2} mm",
                e.len(),
                e[e.len() / 2],
                e[e.len() * 9 / 10]
            );
        }
        let mut errors: Vec<f64> = pairs.iter().map(|p| p.0).collect();
        errors.sort_by(f64::total_cmp);
        eprintln!(
            "correspondence: {} vertices, median {:.2} mm, 90th percentile {:.2} mm",
            errors.len(),
            errors[errors.len() / 2],
            errors[errors.len() * 9 / 10]
        );
    }
    // Where the rig's points landed: each muscle's points against the native rig's, moved.
    let mut point_errors = Vec::new();
    for (m, n) in fitted.muscles.iter().zip(&native.model.muscles) {
        use facebake::model::Shape;
        let pairs = match (&m.shape, &n.shape) {
            (Shape::Linear(a), Shape::Linear(b)) => vec![(a.v1, b.v1), (a.v2, b.v2)],
            (Shape::Sphincter(a), Shape::Sphincter(b)) => vec![(a.centre, b.centre)],
            (Shape::Bulge(a), Shape::Bulge(b)) => vec![(a.centre, b.centre)],
            _ => vec![],
        };
        for (a, b) in pairs {
            point_errors.push((a.distance(move_point(b)) * unit * 1000.0, m.name.clone()));
        }
        if let (Shape::Sphincter(a), Shape::Sphincter(b)) = (&m.shape, &n.shape) {
            if std::env::var_os("FIT_POINTS").is_some() {
                eprintln!(
                    "{} lx {:.4} vs {:.4} ly {:.4} vs {:.4} scale {:.4} vs {:.4}",
                    m.name,
                    a.lx,
                    b.lx * scale,
                    a.ly,
                    b.ly * scale,
                    a.scale,
                    b.scale * scale
                );
            }
        }
    }
    if let (Some(a), Some(b), true) = (&fitted.jaw, &native.model.jaw, std::env::var_os("FIT_POINTS").is_some()) {
        let mm = unit * 1000.0;
        eprintln!(
            "jaw pivot {:.2} mm off, axis {:.2}° off, l {:.3} vs {:.3}, L {:.3} vs {:.3} mm",
            a.pivot.distance(move_point(b.pivot)) * mm,
            a.axis.angle_between(rot * b.axis).to_degrees(),
            a.l * mm,
            b.l * scale * mm,
            a.big_l * mm,
            b.big_l * scale * mm
        );
        for (e, n) in fitted.eyes.iter().zip(&native.model.eyes) {
            if let (Some(e), Some(n)) = (e, n) {
                eprintln!("eye centre {:.2} mm off", e.centre.distance(move_point(n.centre)) * mm);
            }
        }
    }
    point_errors.sort_by(|a, b| a.0.total_cmp(&b.0));
    if std::env::var_os("FIT_POINTS").is_some() {
        for (e, n) in &point_errors {
            eprintln!("{n} {e:.2} mm");
        }
    }
    eprintln!(
        "rig points: median {:.2} mm, worst {:.2} mm ({})",
        point_errors[point_errors.len() / 2].0,
        point_errors.last().unwrap().0,
        point_errors.last().unwrap().1
    );
    let jaw = JawSteps { max_deg: 20.0, count: 4 };
    let a = targets::plan(&native.model, facs, &TargetSet::ALL, jaw).unwrap();
    // Where the native lips touch (the jaw region steps from the upper lip's 0 to
    // the lower lip's 1 across the slit), a remesh vertex on the lips' line lies
    // on both: the other lip's closest point within 0.25 % of the head's height
    // is read too (`others`: hit index, that point).
    let region: std::collections::HashMap<u32, f64> =
        native.model.jaw.iter().flat_map(|j| j.region.iter().copied()).collect();
    let follows = |t: &[u32; 3]| t.iter().any(|v| region.get(v).is_some_and(|w| *w >= 0.5));
    let sides: Vec<(Surface, Vec<usize>)> = [true, false]
        .into_iter()
        .map(|side| {
            let ids: Vec<usize> = (0..tri.len()).filter(|&i| follows(&tri[i]) == side).collect();
            (Surface::new(surface.positions.clone(), ids.iter().map(|&i| tri[i]).collect()), ids)
        })
        .collect();
    let others: Vec<(usize, facebake::fit::closest::Hit)> = hits
        .iter()
        .enumerate()
        .filter_map(|(j, (u, h))| {
            let (other, ids) = &sides[usize::from(follows(&tri[h.triangle as usize]))];
            let mut o = other.closest(mesh.positions[*u as usize], 0.0025 * height)?;
            o.triangle = ids[o.triangle as usize] as u32;
            Some((j, o))
        })
        .collect();
    let points: Vec<(u32, facebake::fit::closest::Hit)> =
        hits.iter().copied().chain(others.iter().map(|&(j, o)| (hits[j].0, o))).collect();
    let field =
        at_points(&native.model, &tri, &points, |u| rot.inverse() * (mesh.positions[u as usize] - shift) / scale);
    let mut readings: Vec<Vec<usize>> = (0..hits.len()).map(|j| vec![2 * j, 2 * j + 1]).collect();
    for (k, &(j, _)) in others.iter().enumerate() {
        readings[j].extend([2 * (hits.len() + k), 2 * (hits.len() + k) + 1]);
    }
    let b = targets::plan(&fitted, facs, &TargetSet::ALL, jaw).unwrap();
    // Per target, against the native rig's equations at the remesh's points (the
    // field), and against its vertices' displacements interpolated there (sampled).
    let mut scores = [Score::default(), Score::default()];
    for ((name, _, pa), (name_b, _, pb)) in a.iter().zip(&b) {
        assert_eq!(name, name_b);
        let (dn, df) = (native.model.displacements(pa), fitted.displacements(pb));
        let largest = skin.vertices.clone().map(|v| dn[v as usize].length()).fold(0.0, f64::max) * scale;
        if largest < 1e-4 * height {
            continue;
        }
        let dp = field.displacements(pa);
        let interpolated = |h: &facebake::fit::closest::Hit| {
            let t = tri[h.triangle as usize];
            (0..3).map(|k| dn[t[k] as usize] * h.bary[k]).sum::<DVec3>()
        };
        // Of the field's readings at a point on a triangle the native rig's zones
        // cross, or on the lips' line, the one nearer the fitted rig's.
        let nearer = |j: usize, u: u32| {
            let f = rot.inverse() * df[u as usize] / scale;
            let read = |r: &usize| dp[native.model.rest.len() + r];
            readings[j].iter().map(read).min_by(|a, b| a.distance(f).total_cmp(&b.distance(f))).unwrap_or_default()
        };
        let truths: [Vec<DVec3>; 2] = [
            hits.iter().enumerate().map(|(j, (u, _))| nearer(j, *u)).collect(),
            hits.iter().map(|(_, h)| interpolated(h)).collect(),
        ];
        for (score, truth) in scores.iter_mut().zip(&truths) {
            let diffs: Vec<(f64, f64)> = hits
                .iter()
                .zip(truth)
                .map(|((u, _), d)| {
                    let d = rot * *d * scale;
                    let f = df[*u as usize];
                    (d.distance(f), d.length().max(f.length()))
                })
                .collect();
            score.add(name, &diffs, largest);
        }
        if let Some(path) = std::env::var_os("FIT_WHERE") {
            // Per remesh vertex: where it lies on the native head (its units), the
            // native vertex nearest its closest point, its distance from the head, the
            // field's, the fitted and the interpolated displacements (shares of the
            // largest), and the farthest corner of its native triangle.
            use std::io::Write;
            let mut out = std::fs::OpenOptions::new().append(true).create(true).open(path).unwrap();
            let back = rot.inverse();
            for (j, &(u, h)) in hits.iter().enumerate() {
                let t = tri[h.triangle as usize];
                let k = (0..3).max_by(|&a, &b| h.bary[a].total_cmp(&h.bary[b])).unwrap();
                let p = back * (mesh.positions[u as usize] - shift) / scale;
                let reach = (0..3).map(|k| native.mesh.positions[t[k] as usize].distance(p)).fold(0.0, f64::max);
                let unit = largest / scale;
                let (d, f, i) = (truths[0][j] / unit, back * df[u as usize] / scale / unit, truths[1][j] / unit);
                writeln!(
                    out,
                    "{name} {u} {} {} {} {} {} {} {} {} {} {} {} {} {} {} {reach}",
                    p.x,
                    p.y,
                    p.z,
                    t[k],
                    h.distance / scale,
                    d.x,
                    d.y,
                    d.z,
                    f.x,
                    f.y,
                    f.z,
                    i.x,
                    i.y,
                    i.z
                )
                .unwrap();
            }
        }
    }
    let sampled = std::env::var_os("FIT_SAMPLED").is_some();
    let [main, other] = if sampled { [&scores[1], &scores[0]] } else { [&scores[0], &scores[1]] };
    println!(
        "{}\t{} vertices\t{}\t({} {})",
        args[1],
        mesh.positions.len(),
        main.line(),
        if sampled { "against the field:" } else { "interpolated:" },
        other.line().replace('\t', ", ")
    );
    if !main.failures.is_empty() {
        println!("  failing (rms %/max %): {}", main.failures.join(", "));
    }
    let failed = match median_bound {
        Some(bound) => main.median() > bound,
        None => !main.failures.is_empty(),
    };
    if failed {
        std::process::exit(1);
    }
}

/// Per-target scores: RMS over the moving vertices and the largest difference,
/// as shares of the target's largest displacement.
#[derive(Default)]
struct Score {
    rows: Vec<f64>,
    pass: usize,
    worst_rms: (f64, String),
    worst_max: (f64, String),
    failures: Vec<String>,
}

impl Score {
    /// One target's differences (distance, larger of the two displacements' lengths).
    fn add(&mut self, name: &str, diffs: &[(f64, f64)], largest: f64) {
        let moving: Vec<f64> = diffs.iter().filter(|d| d.1 > 0.01 * largest).map(|d| d.0).collect();
        let rms = (moving.iter().map(|d| d * d).sum::<f64>() / moving.len().max(1) as f64).sqrt() / largest;
        let max = diffs.iter().map(|d| d.0).fold(0.0, f64::max) / largest;
        if rms <= 0.05 && max <= 0.15 {
            self.pass += 1;
        } else {
            self.failures.push(format!("{name} {:.1}/{:.1}", 100.0 * rms, 100.0 * max));
        }
        if rms > self.worst_rms.0 {
            self.worst_rms = (rms, name.to_string());
        }
        if max > self.worst_max.0 {
            self.worst_max = (max, name.to_string());
        }
        self.rows.push(rms);
    }

    fn median(&self) -> f64 {
        let mut rows = self.rows.clone();
        rows.sort_by(f64::total_cmp);
        rows.get(rows.len() / 2).copied().unwrap_or(0.0)
    }

    fn line(&self) -> String {
        format!(
            "{}/{} targets pass\tmedian rms {:.2} %\tworst rms {:.2} % ({})\tworst max {:.2} % ({})",
            self.pass,
            self.rows.len(),
            100.0 * self.median(),
            100.0 * self.worst_rms.0,
            self.worst_rms.1,
            100.0 * self.worst_max.0,
            self.worst_max.1
        )
    }
}

/// The native model with the remesh's points added as vertices past its own
/// (`points(u)`, native units), two per hit: each evaluates the rig's equations at
/// that point. Which muscles a point belongs to (masks, groups and zones as the
/// native rig resolved them) the native rig says only at its vertices: the first
/// of the two belongs where any corner of its native triangle does, the second
/// where all do. A lid's mesh-measured falloff and the jaw region's weight are
/// interpolated over the corners.
fn at_points(
    model: &facebake::model::FaceModel,
    tri: &[[u32; 3]],
    hits: &[(u32, facebake::fit::closest::Hit)],
    points: impl Fn(u32) -> DVec3,
) -> facebake::model::FaceModel {
    let mut out = model.clone();
    let n = model.rest.len() as u32;
    out.rest.extend(hits.iter().flat_map(|(u, _)| [points(*u); 2]));
    for m in &mut out.muscles {
        let index: std::collections::HashMap<u32, usize> =
            m.vertices.iter().enumerate().map(|(i, &v)| (v, i)).collect();
        let (weighted, closing) = (!m.weights.is_empty(), !m.closing.is_empty());
        for (j, (_, h)) in hits.iter().enumerate() {
            let t = tri[h.triangle as usize];
            let inside = t.iter().filter(|v| index.contains_key(v)).count();
            // A per-vertex falloff (the lid's, and its closing one) interpolated
            // over the corners the muscle takes.
            let at = |falloff: &[f64]| {
                let (mut w, mut total) = (0.0, 0.0);
                for (c, b) in t.iter().zip(h.bary) {
                    if let Some(&i) = index.get(c) {
                        w += b * falloff.get(i).copied().unwrap_or(0.0);
                        total += b;
                    }
                }
                if total > 0.0 {
                    w / total
                } else {
                    w
                }
            };
            let (w, wc) = (at(&m.weights), at(&m.closing));
            for (second, belongs) in [(0, inside > 0), (1, inside == 3)] {
                if belongs {
                    m.vertices.push(n + 2 * j as u32 + second);
                    if weighted {
                        m.weights.push(w);
                    }
                    if closing {
                        m.closing.push(wc);
                    }
                }
            }
        }
    }
    if let Some(jaw) = &mut out.jaw {
        let region: std::collections::HashMap<u32, f64> = jaw.region.iter().copied().collect();
        for (j, (_, h)) in hits.iter().enumerate() {
            let t = tri[h.triangle as usize];
            let w: f64 = (0..3).map(|c| h.bary[c] * region.get(&t[c]).copied().unwrap_or(0.0)).sum();
            if w > 0.0 {
                jaw.region.push((n + 2 * j as u32, w));
                jaw.region.push((n + 2 * j as u32 + 1, w));
            }
        }
    }
    out
}
