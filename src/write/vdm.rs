//! Writer: vector displacement maps (VDM), OpenEXR images in the mesh's UV space
//! whose RGB is a target's displacement, for film pipelines that displace by
//! texture.
//!
//! * **UV layout** as glTF's `TEXCOORD_0`: texel (x, y) has its centre at
//!   u = (x + ½)/R, v = (y + ½)/R with v growing downwards (the OBJ's v is 1 − v),
//!   row 0 at the top of the image.
//! * **Values**: each triangle is rasterised in UV space and its texels take the
//!   barycentric blend of its corners' displacements (metres; object space, +Y up,
//!   +Z front), or in **tangent space** (T = ∂P/∂u at rest, orthogonalised to the
//!   vertex normal N, B = N × T; RGB = (d·T, d·B, d·N)).
//! * **Dilation**: texels outside every UV island take the mean of their filled
//!   neighbours, pass after pass (`dilate` texels), so mip-maps and bilinear
//!   filtering do not pull in zeros at the islands' borders.

use std::io::Cursor;
use std::ops::Range;
use std::path::Path;

use exr::prelude::*;
use glam::DVec3;

use crate::error::{Error, Result};
use crate::input::mesh::Mesh;

/// Largest map side, texels.
pub const MAX_RESOLUTION: usize = 8192;

/// The space of the stored vectors.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Space {
    /// Object space: metres along the mesh's X, Y, Z.
    Object,
    /// Tangent space: (d·T, d·B, d·N) at rest.
    Tangent,
}

/// The stored sample type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    /// 32-bit float.
    Float,
    /// 16-bit half float (about 3 significant digits).
    Half,
}

/// A square RGB map.
#[derive(Debug, Clone)]
pub struct Map {
    /// Side, texels.
    pub resolution: usize,
    /// Row-major texels, row 0 at v = 0 (glTF).
    pub texels: Vec<[f32; 3]>,
    /// Which texels lie inside a UV island.
    pub covered: Vec<bool>,
}

/// The UV of each face corner as glTF stores it (v downwards).
fn corner_uv(mesh: &Mesh, c: usize) -> [f64; 2] {
    let [u, v] = mesh.uvs[mesh.corner_uv[c] as usize];
    [u as f64, 1.0 - v as f64]
}

/// Checks that `mesh` has UVs on every face corner.
pub fn check_uvs(mesh: &Mesh) -> Result<()> {
    if mesh.uvs.is_empty() || mesh.corner_uv.len() != mesh.corner_vertex.len() {
        return Err(Error::input(&mesh.origin, "has no UVs on every face corner (`vt`): a VDM needs a UV layout"));
    }
    Ok(())
}

/// Rasterises `values` (one per mesh vertex) over the faces `faces` at `resolution`.
pub fn rasterize(mesh: &Mesh, faces: Range<u32>, values: &[[f32; 3]], resolution: usize) -> Map {
    let r = resolution as f64;
    let mut map = Map {
        resolution,
        texels: vec![[0.0; 3]; resolution * resolution],
        covered: vec![false; resolution * resolution],
    };
    for f in faces.start as usize..faces.end as usize {
        let corners: Vec<usize> = (mesh.face_start[f] as usize..mesh.face_start[f + 1] as usize).collect();
        for i in 1..corners.len().saturating_sub(1) {
            let tri = [corners[0], corners[i], corners[i + 1]];
            // Texel coordinates: centre of texel x at x + ½.
            let p = tri.map(|c| {
                let [u, v] = corner_uv(mesh, c);
                [u * r - 0.5, v * r - 0.5]
            });
            let val = tri.map(|c| values[mesh.corner_vertex[c] as usize]);
            let area = (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]);
            if area.abs() < 1e-12 {
                continue;
            }
            let lo = |k: usize| p.iter().map(|q| q[k]).fold(f64::INFINITY, f64::min).floor().max(0.0) as usize;
            let hi = |k: usize| {
                (p.iter().map(|q| q[k]).fold(f64::NEG_INFINITY, f64::max).ceil().max(0.0) as usize).min(resolution - 1)
            };
            for y in lo(1)..=hi(1) {
                for x in lo(0)..=hi(0) {
                    let (px, py) = (x as f64, y as f64);
                    let w1 = ((px - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (py - p[0][1])) / area;
                    let w2 = ((p[1][0] - p[0][0]) * (py - p[0][1]) - (px - p[0][0]) * (p[1][1] - p[0][1])) / area;
                    let w0 = 1.0 - w1 - w2;
                    if w0 < -1e-9 || w1 < -1e-9 || w2 < -1e-9 {
                        continue;
                    }
                    let t = y * resolution + x;
                    map.texels[t] = [0, 1, 2]
                        .map(|k| (w0 * val[0][k] as f64 + w1 * val[1][k] as f64 + w2 * val[2][k] as f64) as f32);
                    map.covered[t] = true;
                }
            }
        }
    }
    map
}

/// Fills texels outside the islands, `passes` texels deep: each empty texel next to
/// filled ones (8-neighbourhood) takes their mean.
pub fn dilate(map: &mut Map, passes: usize) {
    let n = map.resolution as isize;
    for _ in 0..passes {
        let mut filled = Vec::new();
        for y in 0..n {
            for x in 0..n {
                if map.covered[(y * n + x) as usize] {
                    continue;
                }
                let (mut sum, mut count) = ([0.0f64; 3], 0);
                for (dx, dy) in [(-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)] {
                    let (nx, ny) = (x + dx, y + dy);
                    if nx >= 0 && ny >= 0 && nx < n && ny < n && map.covered[(ny * n + nx) as usize] {
                        let v = map.texels[(ny * n + nx) as usize];
                        (0..3).for_each(|k| sum[k] += v[k] as f64);
                        count += 1;
                    }
                }
                if count > 0 {
                    filled.push(((y * n + x) as usize, sum.map(|s| (s / count as f64) as f32)));
                }
            }
        }
        if filled.is_empty() {
            break;
        }
        for (t, v) in filled {
            map.texels[t] = v;
            map.covered[t] = true;
        }
    }
}

/// Bilinear sample at glTF UV (u, v): what a renderer's texture fetch returns.
pub fn sample(map: &Map, u: f64, v: f64) -> [f32; 3] {
    let r = map.resolution as f64;
    let (x, y) = ((u * r - 0.5).clamp(0.0, r - 1.0), (v * r - 0.5).clamp(0.0, r - 1.0));
    let (x0, y0) = (x.floor() as usize, y.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(map.resolution - 1), (y0 + 1).min(map.resolution - 1));
    let (fx, fy) = (x - x0 as f64, y - y0 as f64);
    let at = |x: usize, y: usize| map.texels[y * map.resolution + x];
    [0, 1, 2].map(|k| {
        let top = at(x0, y0)[k] as f64 * (1.0 - fx) + at(x1, y0)[k] as f64 * fx;
        let bottom = at(x0, y1)[k] as f64 * (1.0 - fx) + at(x1, y1)[k] as f64 * fx;
        (top * (1.0 - fy) + bottom * fy) as f32
    })
}

/// Per vertex, the rest tangent frame (T, B, N): T = ∂P/∂u accumulated over the
/// vertex's triangles and orthogonalised to N, B = N × T.
pub fn tangent_frames(mesh: &Mesh) -> Vec<[DVec3; 3]> {
    let normals = mesh.vertex_normals(&mesh.positions);
    let mut tangent = vec![DVec3::ZERO; mesh.positions.len()];
    for f in 0..mesh.face_count() {
        let corners: Vec<usize> = (mesh.face_start[f] as usize..mesh.face_start[f + 1] as usize).collect();
        for i in 1..corners.len().saturating_sub(1) {
            let tri = [corners[0], corners[i], corners[i + 1]];
            let p = tri.map(|c| mesh.positions[mesh.corner_vertex[c] as usize]);
            let uv = tri.map(|c| corner_uv(mesh, c));
            let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
            let (du1, dv1, du2, dv2) =
                (uv[1][0] - uv[0][0], uv[1][1] - uv[0][1], uv[2][0] - uv[0][0], uv[2][1] - uv[0][1]);
            let det = du1 * dv2 - du2 * dv1;
            if det.abs() < 1e-14 {
                continue;
            }
            let t = (e1 * dv2 - e2 * dv1) / det;
            for c in tri {
                tangent[mesh.corner_vertex[c] as usize] += t;
            }
        }
    }
    normals
        .iter()
        .zip(tangent)
        .map(|(&n, t)| {
            let t = (t - n * n.dot(t)).try_normalize().unwrap_or_else(|| n.any_orthonormal_vector());
            [t, n.cross(t), n]
        })
        .collect()
}

/// `displacement` (mesh units, per vertex) as stored: metres, in `space`.
pub fn stored_values(mesh: &Mesh, displacement: &[DVec3], space: Space) -> Vec<[f32; 3]> {
    let metres = displacement.iter().map(|d| *d * mesh.unit_m);
    match space {
        Space::Object => metres.map(|d| d.as_vec3().to_array()).collect(),
        Space::Tangent => {
            let frames = tangent_frames(mesh);
            metres.zip(frames).map(|(d, [t, b, n])| [d.dot(t) as f32, d.dot(b) as f32, d.dot(n) as f32]).collect()
        }
    }
}

/// Writes `map` as an RGB OpenEXR image (lossless ZIP compression), atomically.
pub fn write(path: &Path, map: &Map, precision: Precision, name: &str) -> Result<()> {
    let size = (map.resolution, map.resolution);
    let at = |p: Vec2<usize>| map.texels[p.y() * map.resolution + p.x()];
    let mut bytes = Cursor::new(Vec::new());
    let attributes = LayerAttributes::named(name);
    let result = match precision {
        Precision::Float => Image::from_layer(Layer::new(
            size,
            attributes,
            Encoding::SMALL_LOSSLESS,
            SpecificChannels::rgb(|p: Vec2<usize>| {
                let [r, g, b] = at(p);
                (r, g, b)
            }),
        ))
        .write()
        .to_buffered(&mut bytes),
        Precision::Half => Image::from_layer(Layer::new(
            size,
            attributes,
            Encoding::SMALL_LOSSLESS,
            SpecificChannels::rgb(|p: Vec2<usize>| {
                let [r, g, b] = at(p);
                (f16::from_f32(r), f16::from_f32(g), f16::from_f32(b))
            }),
        ))
        .write()
        .to_buffered(&mut bytes),
    };
    result.map_err(|e| Error::input(path.display(), format!("EXR encoding failed: {e}")))?;
    crate::write::atomic::write_bytes(path, &bytes.into_inner())
}

/// Reads an RGB(A) EXR written by [`write()`] back into a map (any sample type).
pub fn read(path: &Path) -> Result<Map> {
    let image = read_first_rgba_layer_from_file(
        path,
        |res, _| (res.width(), res.height(), vec![[0f32; 3]; res.width() * res.height()]),
        |px: &mut (usize, usize, Vec<[f32; 3]>), pos, (r, g, b, _a): (f32, f32, f32, f32)| {
            let w = px.0;
            px.2[pos.y() * w + pos.x()] = [r, g, b];
        },
    )
    .map_err(|e| Error::input(path.display(), format!("not a readable EXR: {e}")))?;
    let (w, h, texels) = image.layer_data.channel_data.pixels;
    if w != h {
        return Err(Error::input(path.display(), format!("{w} x {h}: a VDM is square")));
    }
    Ok(Map { resolution: w, covered: vec![true; texels.len()], texels })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One quad over the whole UV square with values linear in UV: every texel is
    /// the plane's value at its centre, and bilinear sampling anywhere inside
    /// reproduces it.
    #[test]
    fn linear_values_are_reproduced() {
        let text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\no skin\nf 1/1 2/2 3/3 4/4\n";
        let mesh = Mesh::from_obj_text(text, "quad", 1.0).unwrap();
        // Value = (u, v_gltf, 2u - v_gltf) at each corner.
        let values: Vec<[f32; 3]> = mesh
            .uvs
            .iter()
            .map(|&[u, v]| {
                let vg = 1.0 - v;
                [u, vg, 2.0 * u - vg]
            })
            .collect();
        let map = rasterize(&mesh, 0..1, &values, 16);
        assert!(map.covered.iter().all(|&c| c));
        for (u, v) in [(0.5, 0.5), (0.1, 0.9), (0.37, 0.61)] {
            let s = sample(&map, u, v);
            let want = [u, v, 2.0 * u - v];
            for k in 0..3 {
                assert!((s[k] as f64 - want[k]).abs() < 1e-6, "{s:?} vs {want:?}");
            }
        }
    }

    #[test]
    fn dilation_fills_a_ring_per_pass() {
        let mut map = Map { resolution: 5, texels: vec![[0.0; 3]; 25], covered: vec![false; 25] };
        map.texels[12] = [1.0, 2.0, 3.0];
        map.covered[12] = true;
        dilate(&mut map, 1);
        assert_eq!(map.covered.iter().filter(|&&c| c).count(), 9);
        assert_eq!(map.texels[6], [1.0, 2.0, 3.0]);
        assert!(!map.covered[0]);
        dilate(&mut map, 5);
        assert!(map.covered.iter().all(|&c| c) && map.texels[0] == [1.0, 2.0, 3.0]);
    }

    #[test]
    fn tangent_frames_are_orthonormal_and_follow_u() {
        let text = "v 0 0 0\nv 2 0 0\nv 2 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\no skin\nf 1/1 2/2 3/3 4/4\n";
        let mesh = Mesh::from_obj_text(text, "quad", 1.0).unwrap();
        for [t, b, n] in tangent_frames(&mesh) {
            assert!((t - DVec3::X).length() < 1e-12, "T along +u = +X: {t}");
            assert!((n - DVec3::Z).length() < 1e-12);
            assert!((b - n.cross(t)).length() < 1e-12);
        }
    }
}
