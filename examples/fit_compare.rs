//! Compares a fitted rig's shapes with the native hm08 rig's on the same
//! MakeHuman character (tools/fit_crowd.sh): every target of every set, sampled
//! at each remeshed skin vertex's closest point on the native head (moved by the
//! remesh's transform). Prints one line per character: per target RMS and max
//! difference as a share of that target's largest displacement, and how many
//! targets pass (RMS ≤ 5 %, max ≤ 15 %); exit 1 if any fails, or, with MEDIAN
//! (a share, e.g. 0.12), if the median per-target RMS is over it. With
//! `FIT_CORRESPONDENCE` set, it also fits HEAD again from HEAD.lm.toml and prints how
//! far the built-in head's registered skin vertices lie from the character's own
//! vertices of the same hm08 ids (median and 90th percentile, mm).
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
    let file = RigFile::from_toml(&std::fs::read_to_string(&args[2]).unwrap(), &args[2]).unwrap();
    file.name_groups(&mut mesh, &args[2]).unwrap();
    let fitted = rig::resolve(&file, &args[2], &mesh, facs).unwrap();
    let move_point = |p: DVec3| rot * p * scale + shift;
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
    let b = targets::plan(&fitted, facs, &TargetSet::ALL, jaw).unwrap();
    let (mut pass, mut worst_rms, mut worst_max, mut rows) =
        (0, (0.0, String::new()), (0.0, String::new()), Vec::new());
    let mut failures = Vec::new();
    for ((name, _, pa), (name_b, _, pb)) in a.iter().zip(&b) {
        assert_eq!(name, name_b);
        let (dn, df) = (native.model.displacements(pa), fitted.displacements(pb));
        let largest = skin.vertices.clone().map(|v| dn[v as usize].length()).fold(0.0, f64::max) * scale;
        if largest < 1e-4 * height {
            continue;
        }
        let diffs: Vec<(f64, f64)> = hits
            .iter()
            .map(|(u, h)| {
                let t = tri[h.triangle as usize];
                let d = (0..3).map(|k| dn[t[k] as usize] * h.bary[k]).sum::<DVec3>();
                let d = rot * d * scale;
                let f = df[*u as usize];
                (d.distance(f), d.length().max(f.length()))
            })
            .collect();
        let moving: Vec<f64> = diffs.iter().filter(|d| d.1 > 0.01 * largest).map(|d| d.0).collect();
        let rms = (moving.iter().map(|d| d * d).sum::<f64>() / moving.len().max(1) as f64).sqrt() / largest;
        let max = diffs.iter().map(|d| d.0).fold(0.0, f64::max) / largest;
        if rms <= 0.05 && max <= 0.15 {
            pass += 1;
        } else {
            failures.push(format!("{name} {:.1}/{:.1}", 100.0 * rms, 100.0 * max));
        }
        if rms > worst_rms.0 {
            worst_rms = (rms, name.clone());
        }
        if max > worst_max.0 {
            worst_max = (max, name.clone());
        }
        rows.push(rms);
    }
    rows.sort_by(f64::total_cmp);
    let median = rows.get(rows.len() / 2).copied().unwrap_or(0.0);
    println!(
        "{}\t{} vertices\t{pass}/{} targets pass\tmedian rms {:.2} %\tworst rms {:.2} % ({})\tworst max {:.2} % ({})",
        args[1],
        mesh.positions.len(),
        rows.len(),
        100.0 * median,
        100.0 * worst_rms.0,
        worst_rms.1,
        100.0 * worst_max.0,
        worst_max.1
    );
    if !failures.is_empty() {
        println!("  failing (rms %/max %): {}", failures.join(", "));
    }
    let failed = match median_bound {
        Some(bound) => median > bound,
        None => !failures.is_empty(),
    };
    if failed {
        std::process::exit(1);
    }
}
