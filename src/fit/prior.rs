//! Between steps 1 and 2: a statistical shape prior, as morphable-model fitting
//! starts (V. Blanz, T. Vetter, "A morphable model for the synthesis of 3D faces",
//! SIGGRAPH 1999). The built-in head's skin may move only along the principal
//! directions of human head shapes, `rest + Σₖ cₖ Dₖ` (Dₖ one standard deviation of component k, made from
//! MakeHuman's identity targets by tools/make_shape_prior.py, assets/ORIGIN.md),
//! with the coefficients c that minimise
//!
//!   E(c) = Σ_landmarks ‖x_l(c) − l'_l‖² / σ²  +  w (L / M) Σ_matched (n'ᵢ · (xᵢ(c) − u'ᵢ))² / σ²  +  Σₖ cₖ²,
//!
//! in the template's space (the mesh's landmarks l and closest points u taken back
//! through the similarity, n' the mesh's normal there): the landmarks point to point,
//! the M skin vertices that find the mesh point to plane (Chen and Medioni 1992), so
//! that the surface says how far out the skin lies and the landmarks and the prior
//! where along it; σ is the expected misfit (a share of the head's height), the last
//! term the squared Mahalanobis distance from the built-in head, which is c = 0 (the prior
//! is uncentred). For fixed correspondences E is quadratic in c: its K × K normal
//! equations are solved by Cholesky, then the similarity is fitted again to the
//! shaped landmarks (Horn 1987) and the correspondences are found again.

use glam::DVec3;
use rayon::prelude::*;

use super::closest::Surface;
use super::similarity::Similarity;
use crate::error::{Error, Result};

/// The built-in prior (tools/make_shape_prior.py).
pub const BUILTIN: &[u8] = include_bytes!(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/shape_prior.bin"));
const MAGIC: &[u8; 4] = b"FBSP";
const VERSION: u32 = 1;
/// Header: magic, version, components, vertices, samples.
const HEADER: usize = 20;
/// The most components a prior may hold.
const MAX_COMPONENTS: usize = 512;

/// Principal directions of head shape over the built-in head's skin vertices.
#[derive(Debug, Clone)]
pub struct ShapePrior {
    components: usize,
    /// Per skin vertex, per component, its displacement at one standard deviation
    /// (template units): `basis[i * components + k]`.
    basis: Vec<DVec3>,
}

impl ShapePrior {
    /// The built-in prior, checked against the built-in head's skin.
    pub fn builtin() -> Result<ShapePrior> {
        let skin = crate::input::mesh::Mesh::builtin_head().group("skin").map_or(0, |g| g.vertices.end as usize);
        ShapePrior::read(BUILTIN, "the built-in shape prior (assets/shape_prior.bin)", skin)
    }

    /// Reads a prior (the layout of tools/make_shape_prior.py) for `vertices` skin
    /// vertices: magic, version and counts checked, every scale finite and positive.
    pub fn read(bytes: &[u8], origin: &str, vertices: usize) -> Result<ShapePrior> {
        let bad = |m: String| Error::input(origin, m);
        if bytes.len() < HEADER || &bytes[..4] != MAGIC {
            return Err(bad("not a shape prior: it does not start with FBSP".into()));
        }
        let word = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().expect("four bytes"));
        let (version, k, v) = (word(4), word(8) as usize, word(12) as usize);
        if version != VERSION {
            return Err(bad(format!("version {version}, this facebake reads version {VERSION}")));
        }
        if !(1..=MAX_COMPONENTS).contains(&k) {
            return Err(bad(format!("{k} components, from 1 to {MAX_COMPONENTS} expected")));
        }
        if v != vertices {
            return Err(bad(format!("it is made for {v} skin vertices, the built-in head has {vertices}")));
        }
        let expected = k.checked_mul(v).and_then(|kv| kv.checked_mul(6)).and_then(|b| b.checked_add(HEADER + 4 * k));
        if expected != Some(bytes.len()) {
            return Err(bad(format!(
                "{} bytes, {} expected for {k} components of {v} vertices",
                bytes.len(),
                expected.map_or("more than can be addressed".into(), |e| e.to_string())
            )));
        }
        let scales: Vec<f64> = (0..k)
            .map(|c| f32::from_le_bytes(bytes[HEADER + 4 * c..][..4].try_into().expect("four bytes")) as f64)
            .collect();
        if let Some(c) = scales.iter().position(|s| !s.is_finite() || *s <= 0.0) {
            return Err(bad(format!("component {c}'s scale is {}, a finite positive number expected", scales[c])));
        }
        let data = &bytes[HEADER + 4 * k..];
        let step = |c: usize, i: usize, axis: usize| {
            let at = 2 * ((c * v + i) * 3 + axis);
            i16::from_le_bytes([data[at], data[at + 1]]) as f64 * scales[c]
        };
        let basis = (0..v)
            .flat_map(|i| (0..k).map(move |c| (c, i)))
            .map(|(c, i)| DVec3::new(step(c, i, 0), step(c, i, 1), step(c, i, 2)))
            .collect();
        Ok(ShapePrior { components: k, basis })
    }

    /// How many skin vertices it is made for.
    pub fn vertices(&self) -> usize {
        self.basis.len() / self.components
    }

    /// How many components it holds.
    pub fn components(&self) -> usize {
        self.components
    }

    /// Skin vertex `i`'s displacement for coefficients `c`.
    pub fn displacement(&self, i: usize, c: &[f64]) -> DVec3 {
        self.basis[i * self.components..][..self.components].iter().zip(c).map(|(d, ck)| *d * *ck).sum()
    }

    /// Every skin vertex's displacement for coefficients `c`.
    pub fn displacements(&self, c: &[f64]) -> Vec<DVec3> {
        (0..self.vertices()).map(|i| self.displacement(i, c)).collect()
    }
}

/// The prior's fit's settings.
#[derive(Debug, Clone)]
pub struct Settings {
    /// σ, the expected misfit of a landmark or of the skin, a share of the head's height.
    pub noise: f64,
    /// w, the skin's total weight against the landmarks'.
    pub surface: f64,
    /// Rounds of correspondences, coefficients and similarity.
    pub rounds: usize,
    /// Farthest a skin vertex's correspondence may be, a share of the head's height.
    pub reach: f64,
}

impl Default for Settings {
    fn default() -> Settings {
        Settings { noise: 0.0025, surface: 1.0, rounds: 6, reach: 0.04 }
    }
}

/// What the template is shaped into before the spline.
#[derive(Debug, Clone)]
pub struct Shaped {
    /// The coefficients, in standard deviations.
    pub coefficients: Vec<f64>,
    /// The similarity from the shaped template to the mesh.
    pub similarity: Similarity,
    /// Per skin vertex, its displacement from rest (template units).
    pub displacement: Vec<DVec3>,
}

/// The built-in head's skin and the mesh the prior is fitted between.
pub struct Problem<'a> {
    /// The template's skin at rest, and its triangles.
    pub rest: &'a [DVec3],
    pub triangles: &'a [[u32; 3]],
    /// The template's head height (its units).
    pub height: f64,
    /// Template skin vertices pinned to points of the mesh.
    pub landmarks: &'a [(u32, DVec3)],
    /// The mesh's surface, and the triangles a correspondence may not land on.
    pub surface: &'a Surface,
    pub rejected: &'a [bool],
}

/// Fits the prior's coefficients and the similarity, starting from `start` (the
/// similarity of the template at rest).
pub fn fit(prior: &ShapePrior, problem: &Problem, start: Similarity, settings: &Settings) -> Shaped {
    let (k, n) = (prior.components, problem.rest.len());
    let facing = super::nicp::Schedule::default().facing;
    let normals = problem.surface.normals();
    let sigma2 = (settings.noise * problem.height).powi(2);
    let mut c = vec![0.0; k];
    let mut sim = start;
    let shape = |c: &[f64]| -> Vec<DVec3> { (0..n).map(|i| problem.rest[i] + prior.displacement(i, c)).collect() };
    let similarity = |shaped: &[DVec3], previous: Similarity| {
        let from: Vec<DVec3> = problem.landmarks.iter().map(|(i, _)| shaped[*i as usize]).collect();
        let to: Vec<DVec3> = problem.landmarks.iter().map(|(_, q)| *q).collect();
        Similarity::fit(&from, &to).unwrap_or(previous)
    };
    for _ in 0..settings.rounds {
        let shaped = shape(&c);
        sim = similarity(&shaped, sim);
        let back = sim.rotation.inverse();
        let to_template = |q: DVec3| back * (q - sim.translation) / sim.scale;
        let vertex_normals = super::nicp::normals(&shaped, problem.triangles);
        let reach = settings.reach * problem.height * sim.scale;
        // (vertex, closest point and the mesh's normal there, template space).
        let matches: Vec<(usize, DVec3, DVec3)> = (0..n)
            .into_par_iter()
            .filter_map(|i| {
                let p = sim.apply(shaped[i]);
                let hit = super::nicp::facing_closest(
                    problem.surface,
                    &normals,
                    p,
                    sim.rotation * vertex_normals[i],
                    reach,
                    facing,
                )?;
                let t = hit.triangle as usize;
                (!problem.rejected[t]).then(|| (i, to_template(hit.point), back * normals[t]))
            })
            .collect();
        // The normal equations: Σ w a aᵀ + I, Σ w a b, row by row.
        let mut gram = vec![0.0; k * k];
        let mut rhs = vec![0.0; k];
        let mut row = vec![0.0; k];
        let mut add = |row: &[f64], b: f64, w: f64| {
            for a in 0..k {
                rhs[a] += w * row[a] * b;
                for (g, r) in gram[a * k..][..k].iter_mut().zip(row) {
                    *g += w * row[a] * r;
                }
            }
        };
        let landmark_weight = 1.0 / sigma2;
        for &(i, q) in problem.landmarks {
            let i = i as usize;
            let goal = to_template(q) - problem.rest[i];
            for axis in 0..3 {
                for (r, d) in row.iter_mut().zip(&prior.basis[i * k..][..k]) {
                    *r = d[axis];
                }
                add(&row, goal[axis], landmark_weight);
            }
        }
        let skin_weight = settings.surface * problem.landmarks.len() as f64 / matches.len().max(1) as f64 / sigma2;
        for &(i, q, normal) in &matches {
            for (r, d) in row.iter_mut().zip(&prior.basis[i * k..][..k]) {
                *r = normal.dot(*d);
            }
            add(&row, normal.dot(q - problem.rest[i]), skin_weight);
        }
        for a in 0..k {
            gram[a * k + a] += 1.0;
        }
        // Σ w a aᵀ + I is positive definite: the factor exists.
        if let Ok(l) = crate::decide::solve::cholesky(&gram, k) {
            c = crate::decide::solve::cholesky_solve(&l, k, &rhs);
        }
    }
    let shaped = shape(&c);
    let similarity = similarity(&shaped, sim);
    Shaped { displacement: prior.displacements(&c), coefficients: c, similarity }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::mesh::Mesh;

    fn skin() -> (Vec<DVec3>, Vec<[u32; 3]>, f64) {
        let head = Mesh::builtin_head();
        let n = head.group("skin").unwrap().vertices.end as usize;
        let tri = super::super::triangles_of(&head, Some("skin"));
        (head.positions[..n].to_vec(), tri, head.head_height())
    }

    /// The built-in asset loads; a corrupted copy is refused with its reason, never a panic.
    #[test]
    fn the_loader_checks_the_asset() {
        let (rest, _, _) = skin();
        let prior = ShapePrior::builtin().unwrap();
        assert!((1..=MAX_COMPONENTS).contains(&prior.components()));
        assert!(prior.basis.iter().all(|d| d.is_finite()));
        let message = |bytes: &[u8], vertices: usize| ShapePrior::read(bytes, "p.bin", vertices).unwrap_err().message();
        assert!(message(&BUILTIN[..10], rest.len()).contains("FBSP"));
        assert!(message(&BUILTIN[..BUILTIN.len() - 2], rest.len()).contains("bytes"));
        assert!(message(BUILTIN, rest.len() + 1).contains("skin vertices"));
        let mut version = BUILTIN.to_vec();
        version[4] = 9;
        assert!(message(&version, rest.len()).contains("version 9"));
        let mut huge = BUILTIN.to_vec();
        huge[8..12].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(message(&huge, rest.len()).contains("components"));
        let mut nan = BUILTIN.to_vec();
        nan[HEADER..HEADER + 4].copy_from_slice(&f32::NAN.to_le_bytes());
        assert!(message(&nan, rest.len()).contains("scale"));
        let mut negative = BUILTIN.to_vec();
        negative[HEADER..HEADER + 4].copy_from_slice(&(-1.0f32).to_le_bytes());
        assert!(message(&negative, rest.len()).contains("scale"));
    }

    /// The built-in head deformed by known coefficients of the prior itself, turned,
    /// scaled and moved, gives those coefficients back; the head itself gives c = 0.
    #[test]
    fn known_coefficients_are_recovered() {
        let (rest, tri, height) = skin();
        let prior = ShapePrior::builtin().unwrap();
        let k = prior.components();
        let truth: Vec<f64> = (0..k).map(|i| if i < 8 { 1.5 * ((i as f64 * 2.3).sin()) } else { 0.0 }).collect();
        let turn = Similarity {
            rotation: glam::DQuat::from_euler(glam::EulerRot::YXZ, 0.7, -0.3, 0.2),
            scale: 37.0,
            translation: DVec3::new(5.0, -20.0, 3.0),
        };
        let shaped: Vec<DVec3> =
            rest.iter().enumerate().map(|(i, p)| turn.apply(*p + prior.displacement(i, &truth))).collect();
        let surface = Surface::new(shaped.clone(), tri.clone());
        let rejected = super::super::touches_boundary(&tri, shaped.len());
        let landmarks: Vec<(u32, DVec3)> =
            (0..rest.len() as u32).step_by(120).map(|i| (i, shaped[i as usize])).collect();
        let problem = Problem {
            rest: &rest,
            triangles: &tri,
            height,
            landmarks: &landmarks,
            surface: &surface,
            rejected: &rejected,
        };
        let from: Vec<DVec3> = landmarks.iter().map(|(i, _)| rest[*i as usize]).collect();
        let to: Vec<DVec3> = landmarks.iter().map(|(_, q)| *q).collect();
        let start = Similarity::fit(&from, &to).unwrap();
        let size = |f: &dyn Fn(usize) -> DVec3| {
            ((0..rest.len()).map(|i| f(i).length_squared()).sum::<f64>() / rest.len() as f64).sqrt()
        };
        let want = size(&|i| prior.displacement(i, &truth));
        // With a small misfit expected the data decide: the large components come
        // back, and the shape within 1 % of the deformation.
        let sharp = Settings { noise: 1e-4, rounds: 10, ..Settings::default() };
        let got = fit(&prior, &problem, start, &sharp);
        for (i, (c, want)) in got.coefficients.iter().zip(&truth).enumerate().take(8) {
            assert!((c - want).abs() < 0.01, "component {i}: {c} against {want}");
        }
        let off = size(&|i| got.displacement[i] - prior.displacement(i, &truth));
        assert!(off < 0.01 * want, "{off} off a deformation of {want}");
        assert!((got.similarity.scale - turn.scale).abs() < 1e-4 * turn.scale);
        // With the default the prior's term pulls c towards 0 a little: the shape is
        // still within a tenth of the deformation.
        let pulled = fit(&prior, &problem, start, &Settings::default());
        let off = size(&|i| pulled.displacement[i] - prior.displacement(i, &truth));
        assert!(off < 0.1 * want, "{off} off a deformation of {want}");
        let own = Surface::new(rest.clone(), tri.clone());
        let pins: Vec<(u32, DVec3)> = landmarks.iter().map(|(i, _)| (*i, rest[*i as usize])).collect();
        let same = Problem { landmarks: &pins, surface: &own, ..problem };
        let identity = fit(&prior, &same, Similarity::IDENTITY, &Settings::default());
        assert!(identity.coefficients.iter().all(|c| c.abs() < 1e-9), "{:?}", identity.coefficients);
    }
}
