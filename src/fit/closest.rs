//! Closest points on a triangle mesh: a uniform grid of triangle bounding boxes,
//! searched in growing shells of cells; the point on a triangle nearest a query is
//! Ericson's region test (C. Ericson, *Real-Time Collision Detection*, 2005, §5.1.5).

use glam::DVec3;

/// Where a query lands on the surface.
#[derive(Debug, Clone, Copy)]
pub struct Hit {
    /// The nearest point.
    pub point: DVec3,
    /// Its triangle.
    pub triangle: u32,
    /// Its barycentric coordinates in that triangle.
    pub bary: [f64; 3],
    /// Its distance from the query.
    pub distance: f64,
}

/// Triangles bucketed by the grid cells their bounding boxes touch.
pub struct Surface {
    /// Corner positions.
    pub positions: Vec<DVec3>,
    /// Triangles as vertex indices.
    pub triangles: Vec<[u32; 3]>,
    lo: DVec3,
    cell: f64,
    dims: [usize; 3],
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Surface {
    /// Indexes `triangles` over `positions` (at most a few cells per triangle: the
    /// cell is twice the mean edge, and the grid at most 128 cells a side).
    pub fn new(positions: Vec<DVec3>, triangles: Vec<[u32; 3]>) -> Surface {
        let (mut lo, mut hi) = (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN));
        for t in &triangles {
            for &v in t {
                lo = lo.min(positions[v as usize]);
                hi = hi.max(positions[v as usize]);
            }
        }
        if triangles.is_empty() {
            (lo, hi) = (DVec3::ZERO, DVec3::ONE);
        }
        let mean_edge =
            triangles.iter().map(|t| positions[t[0] as usize].distance(positions[t[1] as usize])).sum::<f64>()
                / triangles.len().max(1) as f64;
        let extent = (hi - lo).max_element().max(1e-12);
        let cell = (2.0 * mean_edge).max(extent / 128.0).max(1e-12);
        let dims = ((hi - lo) / cell).to_array().map(|d| (d.floor() as usize + 1).min(129));
        let mut pairs = Vec::new();
        for (i, t) in triangles.iter().enumerate() {
            let p = t.map(|v| positions[v as usize]);
            let (a, b) = (p[0].min(p[1]).min(p[2]), p[0].max(p[1]).max(p[2]));
            let (ca, cb) = (Self::cell_of(lo, cell, dims, a), Self::cell_of(lo, cell, dims, b));
            for z in ca[2]..=cb[2] {
                for y in ca[1]..=cb[1] {
                    for x in ca[0]..=cb[0] {
                        pairs.push(((z * dims[1] + y) * dims[0] + x, i as u32));
                    }
                }
            }
        }
        let cells = dims[0] * dims[1] * dims[2];
        let mut start = vec![0u32; cells + 1];
        for (c, _) in &pairs {
            start[c + 1] += 1;
        }
        for c in 0..cells {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut items = vec![0u32; pairs.len()];
        for (c, t) in pairs {
            items[fill[c] as usize] = t;
            fill[c] += 1;
        }
        Surface { positions, triangles, lo, cell, dims, start, items }
    }

    fn cell_of(lo: DVec3, cell: f64, dims: [usize; 3], p: DVec3) -> [usize; 3] {
        let c = ((p - lo) / cell).to_array();
        [0, 1, 2].map(|k| (c[k].max(0.0) as usize).min(dims[k] - 1))
    }

    /// The surface point nearest `q`, if any lies within `reach`.
    pub fn closest(&self, q: DVec3, reach: f64) -> Option<Hit> {
        self.closest_where(q, reach, |_| true)
    }

    /// The point nearest `q` within `reach` on the triangles `allowed` accepts.
    pub fn closest_where(&self, q: DVec3, reach: f64, allowed: impl Fn(u32) -> bool) -> Option<Hit> {
        let c = Self::cell_of(self.lo, self.cell, self.dims, q);
        let mut best: Option<Hit> = None;
        // Distance from q to the grid's box: shells nearer than that hold nothing.
        let outside = (self.lo - q).max(q - (self.lo + DVec3::from(self.dims.map(|d| d as f64)) * self.cell));
        let gap = outside.max(DVec3::ZERO).length();
        let max_shell = self.dims.iter().copied().max().unwrap_or(1);
        for shell in 0..=max_shell {
            // A cell `shell` cells from q's (clamped) cell lies at least
            // (shell - 1) cells away, and no cell is nearer than the grid's box.
            let bound = gap.max((shell as f64 - 1.0) * self.cell);
            if bound > reach || best.is_some_and(|b| b.distance < bound) {
                break;
            }
            let lo = c.map(|x| x as i64 - shell as i64);
            let hi = c.map(|x| x as i64 + shell as i64);
            for z in lo[2].max(0)..=hi[2].min(self.dims[2] as i64 - 1) {
                for y in lo[1].max(0)..=hi[1].min(self.dims[1] as i64 - 1) {
                    // Off the shell's faces in y and z, only its two ends in x.
                    let ends_only = y != lo[1] && y != hi[1] && z != lo[2] && z != hi[2];
                    let (x0, x1) = (lo[0].max(0), hi[0].min(self.dims[0] as i64 - 1));
                    let mut next = x0;
                    while next <= x1 {
                        let x = next;
                        next = if ends_only && x < hi[0] { (x + 1).max(hi[0]) } else { x + 1 };
                        let on_shell = [x, y, z].iter().zip(lo.iter().zip(&hi)).any(|(v, (a, b))| v == a || v == b);
                        if !on_shell {
                            continue;
                        }
                        // Nothing in a cell is nearer than its box.
                        let corner = self.lo + DVec3::new(x as f64, y as f64, z as f64) * self.cell;
                        let gap = (corner - q).max(q - corner - self.cell).max(DVec3::ZERO).length();
                        if gap > reach || best.is_some_and(|b| gap >= b.distance) {
                            continue;
                        }
                        let cell = (z as usize * self.dims[1] + y as usize) * self.dims[0] + x as usize;
                        for &t in &self.items[self.start[cell] as usize..self.start[cell + 1] as usize] {
                            if !allowed(t) {
                                continue;
                            }
                            let tri = self.triangles[t as usize].map(|v| self.positions[v as usize]);
                            let (point, bary) = closest_on_triangle(q, tri);
                            let distance = point.distance(q);
                            if distance <= reach && best.is_none_or(|b| distance < b.distance) {
                                best = Some(Hit { point, triangle: t, bary, distance });
                            }
                        }
                    }
                }
            }
        }
        best
    }

    /// The unit normal of triangle `t` (zero for a degenerate one).
    pub fn normal(&self, t: u32) -> DVec3 {
        let [a, b, c] = self.triangles[t as usize].map(|v| self.positions[v as usize]);
        (b - a).cross(c - a).normalize_or_zero()
    }

    /// Every triangle's unit normal, in triangle order.
    pub fn normals(&self) -> Vec<DVec3> {
        (0..self.triangles.len() as u32).map(|t| self.normal(t)).collect()
    }
}

/// The point of triangle `[a, b, c]` nearest `p`, with its barycentric coordinates.
pub fn closest_on_triangle(p: DVec3, [a, b, c]: [DVec3; 3]) -> (DVec3, [f64; 3]) {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, [1.0, 0.0, 0.0]);
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (b, [0.0, 1.0, 0.0]);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, [1.0 - v, v, 0.0]);
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (c, [0.0, 0.0, 1.0]);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, [1.0 - w, 0.0, w]);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, [0.0, 1.0 - w, w]);
    }
    let denom = 1.0 / (va + vb + vc);
    let (v, w) = (vb * denom, vc * denom);
    (a + ab * v + ac * w, [1.0 - v - w, v, w])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Against a brute-force search over every triangle of a bumpy sheet, and over
    /// the triangles a filter allows.
    #[test]
    fn grid_search_matches_brute_force() {
        let n = 20;
        let positions: Vec<DVec3> = (0..n * n)
            .map(|i| {
                let (x, y) = ((i % n) as f64 / n as f64, (i / n) as f64 / n as f64);
                DVec3::new(x, y, 0.1 * (7.0 * x).sin() * (5.0 * y).cos())
            })
            .collect();
        let mut triangles = Vec::new();
        for y in 0..n - 1 {
            for x in 0..n - 1 {
                let v = (y * n + x) as u32;
                triangles.push([v, v + 1, v + n as u32]);
                triangles.push([v + 1, v + n as u32 + 1, v + n as u32]);
            }
        }
        let s = Surface::new(positions.clone(), triangles.clone());
        for k in 0..200 {
            let f = k as f64;
            let q = DVec3::new((f * 0.37).fract() * 1.4 - 0.2, (f * 0.61).fract() * 1.4 - 0.2, (f * 0.13).sin() * 0.5);
            let brute = triangles
                .iter()
                .map(|t| closest_on_triangle(q, t.map(|v| positions[v as usize])).0.distance(q))
                .fold(f64::MAX, f64::min);
            let hit = s.closest(q, 10.0).unwrap();
            assert!((hit.distance - brute).abs() < 1e-12, "query {k}: grid {} brute {brute}", hit.distance);
            // Only the triangles a filter allows (every third left out).
            let allowed = |t: u32| !t.is_multiple_of(3);
            let brute = (0..triangles.len() as u32)
                .filter(|&t| allowed(t))
                .map(|t| closest_on_triangle(q, triangles[t as usize].map(|v| positions[v as usize])).0.distance(q))
                .fold(f64::MAX, f64::min);
            let some = s.closest_where(q, 10.0, allowed).unwrap();
            assert!(allowed(some.triangle) && (some.distance - brute).abs() < 1e-12, "query {k}: filtered");
            let t = triangles[hit.triangle as usize].map(|v| positions[v as usize]);
            let p = t[0] * hit.bary[0] + t[1] * hit.bary[1] + t[2] * hit.bary[2];
            assert!(p.distance(hit.point) < 1e-12);
        }
        assert!(s.closest(DVec3::new(0.5, 0.5, 3.0), 1.0).is_none());
    }
}
