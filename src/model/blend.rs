//! A pose combined as a real-time engine would: Σ k · unit field for the muscles
//! (eqs. 1–4 are linear in k; a lid, linear on each sign of k, by its relax field
//! at k < 0) plus the jaw of eq. (5) by its levers, in float32, in parallel over
//! blocks of vertices.
//!
//! [`Blend`] keeps each muscle's unit field ([`FaceModel::unit_fields`]), the
//! relax fields of those not odd in k ([`FaceModel::relax_fields`]) and the
//! jaw's levers ([`FaceModel::jaw_levers`]) cut into blocks of [`BLOCK`]
//! consecutive vertices: within a block, each muscle's entries as a 16-bit vertex
//! offset and a float32 displacement (14 bytes an entry), and each jaw vertex's
//! offset, ratio index and lever arm r⊥ in float32 (20 bytes). A block's output (12 bytes a vertex)
//! stays in cache while every muscle adds into it, and blocks run on every thread.
//! Float32 changes a displacement by a relative 1e-7 or so, far inside validation's
//! target tolerance (1e-5 of head height): the file stores float32 too.

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use super::FaceModel;

/// Vertices per block: its output, 48 KB, stays in a core's L2 cache.
pub const BLOCK: usize = 4096;

/// One block of [`BLOCK`] vertices (fewer in the last).
#[derive(Debug, Clone, Default)]
struct Block {
    /// Per field with entries here: its index and the end of its entries.
    muscles: Vec<(u16, u32)>,
    /// Entries: vertex offset in the block and unit displacement (mesh units).
    offsets: Vec<u16>,
    units: Vec<Vec3>,
    /// Jaw vertices here: offset, ratio index (`u32::MAX`: rigid, ratio 1; one
    /// less: levelled) and r⊥ (see [`super::JawLevers`]; axis × r⊥ is computed,
    /// not stored).
    jaw: Vec<(u16, u32, Vec3)>,
}

/// Unit fields and jaw levers of a [`FaceModel`], compacted for fast combination.
#[derive(Debug, Clone)]
pub struct Blend {
    /// Vertices of the mesh.
    count: usize,
    /// Muscles of the model (a pose's contraction count).
    muscles: usize,
    /// Per muscle, the index of its relax field (after the unit fields), if any.
    relax: Vec<Option<usize>>,
    /// Per field, its coefficient in the last pose; reused.
    coefficients: Vec<f32>,
    blocks: Vec<Block>,
    /// The jaw's axis (unit) and distinct skin ratios α/θ.
    axis: Vec3,
    ratios: Vec<f64>,
    /// The jaw's level ([`super::jaw::Level`]): the ratio its vertices turn by
    /// about its tip, and the tip's r⊥.
    level: Option<(f64, Vec3)>,
    /// (sin, cos) of each ratio at the last jaw angle; reused.
    turns: Vec<(f32, f32)>,
}

impl Blend {
    /// `model`'s unit and relax fields and jaw levers, cut into blocks. `None`
    /// when a model has more fields than a 16-bit index holds.
    pub fn new(model: &FaceModel) -> Option<Blend> {
        let mut fields = model.unit_fields();
        let relax: Vec<Option<usize>> = model
            .relax_fields()
            .into_iter()
            .map(|field| {
                field.map(|f| {
                    fields.push(f);
                    fields.len() - 1
                })
            })
            .collect();
        u16::try_from(fields.len()).ok()?;
        let count = model.rest.len();
        let mut blocks = vec![Block::default(); count.div_ceil(BLOCK)];
        for (m, field) in fields.iter().enumerate() {
            for (v, d) in field.iter() {
                let block = &mut blocks[v as usize / BLOCK];
                block.offsets.push((v as usize % BLOCK) as u16);
                block.units.push(d.as_vec3());
                let end = block.offsets.len() as u32;
                match block.muscles.last_mut() {
                    Some(last) if last.0 == m as u16 => last.1 = end,
                    _ => block.muscles.push((m as u16, end)),
                }
            }
        }
        let ratios = match model.jaw_levers() {
            Some(levers) => {
                for &(v, ratio, radial, _) in &levers.levers {
                    blocks[v as usize / BLOCK].jaw.push(((v as usize % BLOCK) as u16, ratio, radial.as_vec3()));
                }
                // Vertex order within a block, and the ratios renumbered in order of
                // first use: the output and the (sin, cos) table are read forwards.
                let mut renumbered = vec![u32::MAX; levers.ratios.len()];
                let mut ratios = Vec::with_capacity(levers.ratios.len());
                for block in &mut blocks {
                    block.jaw.sort_unstable_by_key(|j| j.0);
                    for (_, ratio, _) in block.jaw.iter_mut().filter(|j| (j.1 as usize) < levers.ratios.len()) {
                        let new = &mut renumbered[*ratio as usize];
                        if *new == u32::MAX {
                            *new = ratios.len() as u32;
                            ratios.push(levers.ratios[*ratio as usize]);
                        }
                        *ratio = *new;
                    }
                }
                (ratios, levers.level.map(|(ratio, radial, _)| (ratio, radial.as_vec3())))
            }
            None => (Vec::new(), None),
        };
        let (ratios, level) = ratios;
        let axis = model.jaw.as_ref().map_or(Vec3::ZERO, |j| j.axis.as_vec3());
        let (muscles, coefficients) = (model.muscles.len(), vec![0.0; fields.len()]);
        Some(Blend { count, muscles, relax, coefficients, blocks, axis, ratios, level, turns: Vec::new() })
    }

    /// The displacement of every vertex (mesh units) at one contraction per muscle
    /// (`contraction`, in rig order) and the jaw at `jaw_deg`, into `out` (one per
    /// vertex of the mesh). The [`super::Motion`]s and eyes are not included.
    ///
    /// # Panics
    /// When `contraction` or `out` do not have one entry per muscle or vertex.
    pub fn displacements(&mut self, contraction: &[f64], jaw_deg: f64, out: &mut [Vec3]) {
        assert_eq!(contraction.len(), self.muscles, "one contraction per muscle");
        assert_eq!(out.len(), self.count, "one displacement per vertex");
        self.coefficients.fill(0.0);
        for (m, &k) in contraction.iter().enumerate() {
            let (i, k) = match self.relax[m] {
                Some(i) if k < 0.0 => (i, -k),
                _ => (m, k),
            };
            self.coefficients[i] = k as f32;
        }
        let theta = jaw_deg.to_radians();
        if jaw_deg != 0.0 {
            self.ratios
                .par_iter()
                .map(|r| {
                    let (sin, cos) = (theta * r).sin_cos();
                    (sin as f32, cos as f32)
                })
                .collect_into_vec(&mut self.turns);
        }
        let whole = theta.sin_cos();
        let whole = (whole.0 as f32, whole.1 as f32);
        let (turns, axis, coefficients) = (&self.turns, self.axis, &self.coefficients);
        // A levelled vertex moves with the tip (turned by θ) and turns about it.
        let level = self.level.map(|(ratio, tip)| {
            let (sin, cos) = (theta * ratio).sin_cos();
            ((sin as f32, cos as f32), (whole.1 - 1.0) * tip + whole.0 * axis.cross(tip))
        });
        out.par_chunks_mut(BLOCK).zip(&self.blocks).for_each(|(out, block)| {
            out.fill(Vec3::ZERO);
            let mut start = 0;
            for &(m, end) in &block.muscles {
                let range = start..end as usize;
                start = end as usize;
                let k = coefficients[m as usize];
                if k != 0.0 {
                    for (&i, &u) in block.offsets[range.clone()].iter().zip(&block.units[range]) {
                        out[i as usize] += k * u;
                    }
                }
            }
            if jaw_deg != 0.0 {
                for &(i, ratio, radial) in &block.jaw {
                    let ((sin, cos), moved) = match level {
                        Some(l) if ratio == super::LEVELLED => l,
                        _ => (turns.get(ratio as usize).copied().unwrap_or(whole), Vec3::ZERO),
                    };
                    out[i as usize] += moved + (cos - 1.0) * radial + sin * axis.cross(radial);
                }
            }
        });
    }

    /// Bytes held per vertex of the mesh (the blocks' entries and jaw levers).
    pub fn bytes_per_vertex(&self) -> f64 {
        let bytes: usize =
            self.blocks.iter().map(|b| b.muscles.len() * 6 + b.offsets.len() * 14 + b.jaw.len() * 20).sum::<usize>()
                + self.ratios.len() * 8;
        bytes as f64 / self.count.max(1) as f64
    }
}

/// The largest difference between `blend` and `direct` displacements, relative
/// to the largest direct displacement (both per vertex).
pub fn deviation(blend: &[Vec3], direct: &[DVec3]) -> f64 {
    let largest = direct.iter().map(|d| d.length()).fold(0.0, f64::max);
    let worst = blend.iter().zip(direct).map(|(b, d)| (b.as_dvec3() - *d).length()).fold(0.0, f64::max);
    worst / largest.max(f64::MIN_POSITIVE)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::{facs::Facs, mesh::Mesh, rig};
    use crate::model::Pose;

    fn builtin(subdivide: u8) -> FaceModel {
        let mut mesh = Mesh::builtin_head();
        if subdivide > 0 {
            mesh = crate::input::subdivide::subdivide(&mesh, subdivide).unwrap();
        }
        rig::resolve(&rig::RigFile::builtin(), "built-in rig", &mesh, &Facs::builtin()).unwrap()
    }

    #[test]
    fn a_blended_pose_is_the_direct_evaluation_to_float32_rounding() {
        // Level 1 spans several blocks (19,183 vertices), so block edges are crossed.
        for model in [builtin(0), builtin(1)] {
            let mut blend = Blend::new(&model).unwrap();
            let mut out = vec![Vec3::ONE; model.rest.len()];
            for (jaw_deg, scale) in [(0.0, 0.3), (10.0, 0.3), (-2.0, 0.0), (14.4, -0.5)] {
                let mut pose = Pose::neutral(&model);
                for (i, k) in pose.contraction.iter_mut().enumerate() {
                    // Every muscle at its own rate, a few at zero.
                    *k = if i % 7 == 3 { 0.0 } else { scale * (1.0 + 0.02 * i as f64) };
                }
                pose.jaw_deg = jaw_deg;
                blend.displacements(&pose.contraction, jaw_deg, &mut out);
                let direct = model.displacements(&pose);
                let worst = deviation(&out, &direct);
                // float32 rounding of the fields and sums: a few 1e-7 of the largest
                // displacement; validation's target tolerance is 1e-5 of head height.
                assert!(worst <= 1e-6, "{jaw_deg}° ×{scale}: {worst}");
                // Vertices the direct evaluation leaves at rest stay exactly at rest.
                assert!(out.iter().zip(&direct).all(|(b, d)| *d != DVec3::ZERO || *b == Vec3::ZERO));
            }
        }
    }
}
