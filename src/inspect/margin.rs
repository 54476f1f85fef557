//! Lid and lip margins: the lines where the visible skin turns into an inner
//! surface ([`super::surface::Surface::margin_edges`]), split at their two corners
//! (the vertices of least and greatest x) into an upper and a lower path, and
//! sampled at stations along x.

use std::collections::{BTreeMap, BTreeSet};

use glam::DVec3;

use crate::input::mesh::shortest_paths;

/// A margin split into two paths between its corners.
#[derive(Debug, Clone, PartialEq)]
pub struct Margin {
    /// The corners: least x, greatest x.
    pub corners: [u32; 2],
    /// The upper path (higher mean rest y), corner 0 to corner 1.
    pub upper: Vec<u32>,
    /// The lower path, corner 0 to corner 1.
    pub lower: Vec<u32>,
}

/// Number of stations a margin is sampled at, evenly spaced in rest x strictly
/// between the corners.
pub const STATIONS: usize = 21;

/// Connected groups of edges.
pub fn components(edges: &[(u32, u32)]) -> Vec<Vec<(u32, u32)>> {
    let mut parent: BTreeMap<u32, u32> = BTreeMap::new();
    fn find(parent: &mut BTreeMap<u32, u32>, v: u32) -> u32 {
        let p = *parent.entry(v).or_insert(v);
        if p == v {
            return v;
        }
        let root = find(parent, p);
        parent.insert(v, root);
        root
    }
    for &(a, b) in edges {
        let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
        if ra != rb {
            parent.insert(ra, rb);
        }
    }
    let mut groups: BTreeMap<u32, Vec<(u32, u32)>> = BTreeMap::new();
    for &(a, b) in edges {
        let r = find(&mut parent, a);
        groups.entry(r).or_default().push((a, b));
    }
    groups.into_values().collect()
}

/// Mean rest position of the vertices of `edges`.
pub fn centroid(rest: &[DVec3], edges: &[(u32, u32)]) -> DVec3 {
    let vs: BTreeSet<u32> = edges.iter().flat_map(|&(a, b)| [a, b]).collect();
    vs.iter().map(|&v| rest[v as usize]).sum::<DVec3>() / vs.len().max(1) as f64
}

/// Shortest path (rest lengths) from `from` to `to` avoiding `banned`.
fn shortest(
    rest: &[DVec3],
    adj: &BTreeMap<u32, Vec<u32>>,
    from: u32,
    to: u32,
    banned: &BTreeSet<u32>,
) -> Option<Vec<u32>> {
    let mut previous: BTreeMap<u32, u32> = BTreeMap::new();
    let mut found = false;
    let edges = |v: u32| adj.get(&v).into_iter().flatten().copied().filter(|w| !banned.contains(w));
    shortest_paths(rest, edges, &[(from, 0.0)], f64::INFINITY, |v, _, p| {
        if let Some(p) = p {
            previous.insert(v, p);
        }
        found = v == to;
        found
    });
    if !found {
        return None;
    }
    let mut path = vec![to];
    while let Some(&p) = previous.get(path.last().expect("non-empty")) {
        path.push(p);
    }
    path.reverse();
    Some(path)
}

/// Splits a margin at its corners; `None` when it is not a loop through both corners.
///
/// A margin may touch itself: where a few visible triangles reach into a mouth's
/// corner, the line round them meets the lip line at a vertex (four margin edges
/// there), and every path between the corners passes that vertex. The two paths then
/// share those vertices (never an edge), and between two shared vertices the higher
/// stretch goes to the upper path.
pub fn split(rest: &[DVec3], edges: &[(u32, u32)]) -> Option<Margin> {
    let mut adj: BTreeMap<u32, Vec<u32>> = BTreeMap::new();
    for &(a, b) in edges {
        adj.entry(a).or_default().push(b);
        adj.entry(b).or_default().push(a);
    }
    let x = |v: &&u32| rest[**v as usize].x;
    let c0 = *adj.keys().min_by(|a, b| x(a).total_cmp(&x(b)))?;
    let c1 = *adj.keys().max_by(|a, b| x(a).total_cmp(&x(b)))?;
    if c0 == c1 {
        return None;
    }
    let first = shortest(rest, &adj, c0, c1, &BTreeSet::new())?;
    let interior: BTreeSet<u32> = first[1..first.len() - 1].iter().copied().collect();
    // The second path may not reuse the first one's vertices nor its edge c0–c1.
    let mut adj2 = adj.clone();
    if first.len() == 2 {
        adj2.entry(c0).or_default().retain(|&w| w != c1);
    }
    let mean_y = |p: &[u32]| p.iter().map(|&v| rest[v as usize].y).sum::<f64>() / p.len() as f64;
    if let Some(second) = shortest(rest, &adj2, c0, c1, &interior) {
        let (upper, lower) = if mean_y(&first) >= mean_y(&second) { (first, second) } else { (second, first) };
        return Some(Margin { corners: [c0, c1], upper, lower });
    }
    // The margin touches itself: a second path without the first one's edges.
    for w in first.windows(2) {
        adj2.entry(w[0]).or_default().retain(|&v| v != w[1]);
        adj2.entry(w[1]).or_default().retain(|&v| v != w[0]);
    }
    let second = shortest(rest, &adj2, c0, c1, &BTreeSet::new())?;
    // The vertices both paths pass, in the first one's order; the second must pass
    // them in the same order for its stretches to pair with the first one's.
    let on_second: BTreeSet<u32> = second.iter().copied().collect();
    let shared: Vec<u32> = first.iter().copied().filter(|v| on_second.contains(v)).collect();
    let on_first: BTreeSet<u32> = first.iter().copied().collect();
    if second.iter().copied().filter(|v| on_first.contains(v)).ne(shared.iter().copied()) {
        return None;
    }
    let stretches = |path: &[u32]| -> Vec<Vec<u32>> {
        let mut out = Vec::new();
        let mut start = 0;
        for (i, v) in path.iter().enumerate().skip(1) {
            if on_second.contains(v) && on_first.contains(v) {
                out.push(path[start..=i].to_vec());
                start = i;
            }
        }
        out
    };
    let (mut upper, mut lower) = (vec![c0], vec![c0]);
    for (a, b) in stretches(&first).into_iter().zip(stretches(&second)) {
        let (u, l) = if mean_y(&a) >= mean_y(&b) { (a, b) } else { (b, a) };
        upper.extend_from_slice(&u[1..]);
        lower.extend_from_slice(&l[1..]);
    }
    Some(Margin { corners: [c0, c1], upper, lower })
}

/// The points of `path` at the rest-x stations, moved to `positions`: each station
/// is found on the first rest segment spanning its x and keeps its parameter there.
pub fn stations(rest: &[DVec3], positions: &[DVec3], path: &[u32], x0: f64, x1: f64) -> Vec<Option<DVec3>> {
    (1..=STATIONS)
        .map(|i| {
            let xs = x0 + (x1 - x0) * i as f64 / (STATIONS + 1) as f64;
            path.windows(2).find_map(|w| {
                let (a, b) = (rest[w[0] as usize].x, rest[w[1] as usize].x);
                if (a - xs) * (b - xs) > 0.0 || a == b {
                    return None;
                }
                let s = (xs - a) / (b - a);
                Some(positions[w[0] as usize].lerp(positions[w[1] as usize], s))
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hexagon_splits_at_its_corners() {
        // Loop 0-1-2-3-4-5: corners 0 (x = -2) and 3 (x = 2); 1, 2 above, 4, 5 below.
        let rest = vec![
            DVec3::new(-2.0, 0.0, 0.0),
            DVec3::new(-1.0, 1.0, 0.0),
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(2.0, 0.0, 0.0),
            DVec3::new(1.0, -1.0, 0.0),
            DVec3::new(-1.0, -1.0, 0.0),
        ];
        let edges = [(0, 1), (1, 2), (2, 3), (3, 4), (4, 5), (5, 0)];
        assert_eq!(components(&edges).len(), 1);
        let m = split(&rest, &edges).unwrap();
        assert_eq!(m.corners, [0, 3]);
        assert_eq!(m.upper, [0, 1, 2, 3]);
        assert_eq!(m.lower, [0, 5, 4, 3]);
        let up = stations(&rest, &rest, &m.upper, -2.0, 2.0);
        let lo = stations(&rest, &rest, &m.lower, -2.0, 2.0);
        // The middle station is at x = 0 on the segments y = ±1.
        let mid = STATIONS / 2;
        assert!((up[mid].unwrap() - DVec3::new(0.0, 1.0, 0.0)).length() < 1e-12);
        assert!((lo[mid].unwrap() - DVec3::new(0.0, -1.0, 0.0)).length() < 1e-12);
    }

    #[test]
    fn a_margin_touching_itself_at_a_corner_splits_through_the_touch() {
        // A lip line 0 (x = -3) … 5 (x = 2) whose left end is a lobe round a few
        // visible triangles: 0-1-3 above and 0-2-3 below meet the main loop at 3
        // (four margin edges there), so every path between the corners passes 3.
        // Above: 3-4-5; below: 3-6-7-5. Listed with the lobe's halves swapped
        // against the main loop's, to be paired by height.
        let rest = vec![
            DVec3::new(-3.0, 0.0, 0.0),
            DVec3::new(-2.5, 0.3, 0.0),
            DVec3::new(-2.5, -0.3, 0.0),
            DVec3::new(-2.0, 0.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
            DVec3::new(2.0, 0.0, 0.0),
            DVec3::new(1.0, -1.0, 0.0),
            DVec3::new(-1.0, -1.0, 0.0),
        ];
        let edges = [(0, 2), (2, 3), (0, 1), (1, 3), (3, 4), (4, 5), (5, 6), (6, 7), (7, 3)];
        assert_eq!(components(&edges).len(), 1);
        let m = split(&rest, &edges).expect("a loop through both corners");
        assert_eq!(m.corners, [0, 5]);
        assert_eq!(m.upper, [0, 1, 3, 4, 5]);
        assert_eq!(m.lower, [0, 2, 3, 7, 6, 5]);
        // Every station has the upper path above the lower one.
        let up = stations(&rest, &rest, &m.upper, -3.0, 2.0);
        let lo = stations(&rest, &rest, &m.lower, -3.0, 2.0);
        for (a, b) in up.iter().zip(&lo) {
            let (a, b) = (a.unwrap(), b.unwrap());
            assert!(a.y >= b.y, "{a} {b}");
        }
        // A line with a dead end is no margin.
        assert!(split(&rest, &[(0, 1), (1, 3), (3, 4), (4, 5)]).is_none());
    }
}
