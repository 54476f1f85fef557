//! Mouth figures: the lip margin (the visible/inner margin nearest to the teeth and
//! tongue), lips crossing each other along it, teeth or tongue vertices that come
//! out in front of the lip surface, and what the front camera sees through the
//! lips' opening ([`Interior`]: upper teeth, lower teeth, tongue, cavity).

use glam::DVec3;
use serde::Serialize;

use super::margin::{self, Margin};
use super::surface::Surface;
use crate::input::mesh::Mesh;
use crate::render::ortho::OrthoView;

/// Lips overlapping by more than this (metres) cross.
const CROSSING_M: f64 = 1e-4;
/// A tooth this far (metres) in front of the lip surface has come through it.
const IN_FRONT_M: f64 = 5e-5;

/// Pixels per side of the front view of the mouth (0.2 mm on the built-in head).
const VIEW_PIXELS: usize = 320;
/// The view's half-side, in mouth widths (corner to corner), about a centre
/// [`VIEW_DROP`] widths below the lips' centre: room for the jaw's widest opening.
const VIEW_HALF: f64 = 0.65;
const VIEW_DROP: f64 = 0.15;
/// The opening is read between the corners and [`OPENING_ABOVE`] widths above the
/// upper lip's highest margin point (the upper lip's rise, not the nostrils).
const OPENING_ABOVE: f64 = 0.25;

/// What a front-view pixel shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Seen {
    /// Skin seen from outside at rest: the lips and the face round them.
    Skin,
    /// Skin not seen from outside at rest (the mouth's lining), or nothing.
    Cavity,
    UpperTeeth,
    LowerTeeth,
    Tongue,
}

/// The front camera's view of the mouth's opening in one shape: the pixels where
/// the first surface hit is not the outer skin, and their shares by what they show.
#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq)]
pub struct Interior {
    /// Area of the opening, mm² (front view, orthographic).
    pub opening_mm2: f64,
    /// Share of the opening showing the upper teeth, 0–1.
    pub upper_teeth: f64,
    /// Share showing the lower teeth.
    pub lower_teeth: f64,
    /// Share showing the tongue.
    pub tongue: f64,
    /// Share showing the mouth's lining or nothing (the dark of the mouth).
    pub cavity: f64,
    /// The height of the highest pixel of the opening showing the tongue above the
    /// lower incisors' edge (the highest front point of `teeth_lower` in this
    /// shape), mm (negative: the tongue stays below the edge; none: no tongue seen
    /// or no lower teeth).
    pub tongue_above_teeth_mm: Option<f64>,
}

/// The front view of the mouth: its triangles with what each shows, and the pixel
/// rectangle where the opening is read.
#[derive(Debug, Clone)]
struct FrontView {
    triangles: Vec<[u32; 3]>,
    seen: Vec<Seen>,
    centre: DVec3,
    radius: f64,
    /// Pixel columns and rows (rows up) of the opening's window.
    columns: std::ops::Range<usize>,
    rows: std::ops::Range<usize>,
    /// The lower teeth's vertices (`teeth_lower`), whose incisal edge the tongue's
    /// top is measured against.
    lower_teeth: std::ops::Range<usize>,
}

/// The mouth, found on the rest mesh.
#[derive(Debug, Clone)]
pub struct Mouth {
    /// The lip margin.
    pub margin: Margin,
    /// Visible skin triangles around the mouth (within one mouth width of the
    /// margin's centre).
    lips: Vec<[u32; 3]>,
    /// Teeth and tongue vertices, and whether each is in front of the lips at rest.
    inside: Vec<(u32, bool)>,
    /// The front camera's view of the opening.
    front: FrontView,
}

/// Figures of the mouth in one shape.
#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq)]
pub struct MouthFigures {
    /// Largest overlap of the lower lip margin above the upper one, mm (0 = none).
    pub lip_overlap_mm: f64,
    /// Stations where the lips cross (overlap > 0.1 mm).
    pub lip_crossings: usize,
    /// Teeth or tongue vertices in front of the lip surface (not so at rest).
    pub teeth_in_front: usize,
    /// What the front camera sees through the opening.
    pub interior: Interior,
}

/// The mouth of `mesh`: needs a `teeth_upper`, `teeth_lower` or `tongue` group.
pub fn find(mesh: &Mesh, surface: &Surface, margins: &[Vec<(u32, u32)>]) -> Option<Mouth> {
    let rest = &mesh.positions;
    let inner_parts: Vec<u32> = ["teeth_upper", "teeth_lower", "tongue"]
        .iter()
        .filter_map(|g| mesh.group(g))
        .flat_map(|g| g.vertices.clone())
        .collect();
    if inner_parts.is_empty() {
        return None;
    }
    let mid = inner_parts.iter().map(|&v| rest[v as usize]).sum::<DVec3>() / inner_parts.len() as f64;
    let comp = margins
        .iter()
        .min_by(|a, b| margin::centroid(rest, a).distance(mid).total_cmp(&margin::centroid(rest, b).distance(mid)))?;
    let margin = margin::split(rest, comp)?;
    let centre = margin::centroid(rest, comp);
    let width = rest[margin.corners[0] as usize].distance(rest[margin.corners[1] as usize]);
    // Lip triangles that can cover a tooth: visible, within one mouth width of the
    // margin's centre, overlapping (in x, y) the teeth and tongue grown by half a width.
    let (lo, hi) = inner_parts
        .iter()
        .fold((DVec3::MAX, DVec3::MIN), |(lo, hi), &v| (lo.min(rest[v as usize]), hi.max(rest[v as usize])));
    let (lo, hi) = (lo - 0.5 * width, hi + 0.5 * width);
    let lips: Vec<[u32; 3]> = surface
        .triangles
        .iter()
        .zip(&surface.hidden)
        .filter(|(t, hidden)| {
            !**hidden
                && t.iter().all(|&v| rest[v as usize].distance(centre) < width)
                && t.iter().any(|&v| {
                    let p = rest[v as usize];
                    (lo.x..=hi.x).contains(&p.x) && (lo.y..=hi.y).contains(&p.y)
                })
        })
        .map(|(t, _)| *t)
        .collect();
    let front = FrontView::of(mesh, surface, &margin, centre, width);
    let mut mouth = Mouth { margin, lips, inside: inner_parts.iter().map(|&v| (v, false)).collect(), front };
    let at_rest = mouth.in_front(rest, IN_FRONT_M / mesh.unit_m);
    mouth.inside.iter_mut().zip(at_rest).for_each(|(entry, r)| entry.1 = r);
    Some(mouth)
}

/// The skin vertices of the mouth's lining in `mesh`: those whose every skin
/// triangle is hidden at rest (not seen from outside) within two mouth widths of
/// the lips' margin, and below the top of the upper lip's reach; empty without a
/// mouth. The previews colour them as the mouth's dark inside.
pub fn lining(mesh: &Mesh) -> Vec<u32> {
    let surface = Surface::of_skin(mesh);
    let margins = margin::components(&surface.margin_edges());
    let Some(mouth) = find(mesh, &surface, &margins) else { return Vec::new() };
    let rest = &mesh.positions;
    let m = &mouth.margin;
    let width = rest[m.corners[0] as usize].distance(rest[m.corners[1] as usize]);
    let centre = m.upper.iter().chain(&m.lower).map(|&v| rest[v as usize]).sum::<DVec3>()
        / (m.upper.len() + m.lower.len()).max(1) as f64;
    let top = m.upper.iter().map(|&v| rest[v as usize].y).fold(f64::MIN, f64::max) + OPENING_ABOVE * width;
    // 0: no skin triangle, 1: only hidden ones, 2: a visible one.
    let mut state = vec![0u8; rest.len()];
    for (t, hidden) in surface.triangles.iter().zip(&surface.hidden) {
        for &v in t {
            let s = &mut state[v as usize];
            *s = if !*hidden { 2 } else { (*s).max(1) };
        }
    }
    (0..rest.len() as u32)
        .filter(|&v| {
            let p = rest[v as usize];
            state[v as usize] == 1 && p.distance(centre) < 2.0 * width && p.y < top
        })
        .collect()
}

impl Mouth {
    /// Which of the teeth and tongue vertices lie more than `eps` in front (+z) of a
    /// front-facing lip triangle covering them in the view from the front.
    fn in_front(&self, p: &[DVec3], eps: f64) -> Vec<bool> {
        // Front-facing lip triangles with their (x, y) bounds, once per shape.
        let lips: Vec<([DVec3; 3], f64, DVec3, DVec3)> = self
            .lips
            .iter()
            .filter_map(|t| {
                let [a, b, c] = t.map(|i| p[i as usize]);
                let area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
                // Triangles facing away from the front view (or edge-on) cannot hide a tooth.
                (area > 0.0).then(|| ([a, b, c], area, a.min(b).min(c), a.max(b).max(c)))
            })
            .collect();
        self.inside
            .iter()
            .map(|&(v, _)| {
                let q = p[v as usize];
                lips.iter().any(|([a, b, c], area, lo, hi)| {
                    if q.x < lo.x || q.x > hi.x || q.y < lo.y || q.y > hi.y || q.z < lo.z + eps {
                        return false;
                    }
                    let w0 = ((b.x - q.x) * (c.y - q.y) - (b.y - q.y) * (c.x - q.x)) / area;
                    let w1 = ((c.x - q.x) * (a.y - q.y) - (c.y - q.y) * (a.x - q.x)) / area;
                    let w2 = 1.0 - w0 - w1;
                    w0 >= 0.0 && w1 >= 0.0 && w2 >= 0.0 && q.z > w0 * a.z + w1 * b.z + w2 * c.z + eps
                })
            })
            .collect()
    }

    /// The figures of `positions`.
    pub fn figures(&self, rest: &[DVec3], positions: &[DVec3], unit_m: f64) -> MouthFigures {
        let m = &self.margin;
        let (x0, x1) = (rest[m.corners[0] as usize].x, rest[m.corners[1] as usize].x);
        let up = margin::stations(rest, positions, &m.upper, x0, x1);
        let lo = margin::stations(rest, positions, &m.lower, x0, x1);
        let mut f = MouthFigures::default();
        for (a, b) in up.iter().zip(&lo) {
            if let (Some(a), Some(b)) = (a, b) {
                let overlap = (b.y - a.y) * unit_m;
                if overlap > 0.0 {
                    f.lip_overlap_mm = f.lip_overlap_mm.max(overlap * 1000.0);
                }
                if overlap > CROSSING_M {
                    f.lip_crossings += 1;
                }
            }
        }
        f.interior = self.front.interior(positions, unit_m);
        f.teeth_in_front = self
            .in_front(positions, IN_FRONT_M / unit_m)
            .iter()
            .zip(&self.inside)
            .filter(|(now, (_, at_rest))| **now && !at_rest)
            .count();
        f
    }
}

impl FrontView {
    /// The view of the mouth whose lip margin is `margin` (centre `centre`, corners
    /// `width` apart) on the rest mesh: the skin (outer, or lining) within a
    /// view's reach of the centre, and every tooth and tongue triangle.
    fn of(mesh: &Mesh, surface: &Surface, margin: &Margin, centre: DVec3, width: f64) -> FrontView {
        let rest = &mesh.positions;
        let centre = centre - DVec3::Y * VIEW_DROP * width;
        let radius = VIEW_HALF * width;
        let near = |v: u32| {
            let p = rest[v as usize];
            (p.x - centre.x).abs() < 2.0 * radius && (p.y - centre.y).abs() < 2.0 * radius
        };
        let mut triangles = Vec::new();
        let mut seen = Vec::new();
        for (t, hidden) in surface.triangles.iter().zip(&surface.hidden) {
            if t.iter().any(|&v| near(v)) {
                triangles.push(*t);
                seen.push(if *hidden { Seen::Cavity } else { Seen::Skin });
            }
        }
        let all = mesh.triangles();
        for (group, part) in
            [("teeth_upper", Seen::UpperTeeth), ("teeth_lower", Seen::LowerTeeth), ("tongue", Seen::Tongue)]
        {
            let Some(g) = mesh.group(group) else { continue };
            for t in all.iter().filter(|t| g.vertices.contains(&t[0])) {
                triangles.push(*t);
                seen.push(part);
            }
        }
        let view = OrthoView::new(DVec3::Z, centre, radius, VIEW_PIXELS);
        let pixel = |p: DVec3| view.project(p);
        let (x0, x1) = (rest[margin.corners[0] as usize], rest[margin.corners[1] as usize]);
        let top = margin.upper.iter().map(|&v| rest[v as usize].y).fold(f64::MIN, f64::max) + OPENING_ABOVE * width;
        let clamp = |c: f64| (c.max(0.0) as usize).min(VIEW_PIXELS);
        let (left, right) = (pixel(x0).0.min(pixel(x1).0), pixel(x0).0.max(pixel(x1).0));
        let columns = clamp(left.ceil())..clamp(right.floor());
        let rows = 0..clamp(pixel(DVec3::new(centre.x, top, centre.z)).1.floor());
        let lower_teeth =
            mesh.group("teeth_lower").map_or(0..0, |g| g.vertices.start as usize..g.vertices.end as usize);
        FrontView { triangles, seen, centre, radius, columns, rows, lower_teeth }
    }

    /// The front camera's view of the opening in `positions`.
    fn interior(&self, positions: &[DVec3], unit_m: f64) -> Interior {
        let view = OrthoView::new(DVec3::Z, self.centre, self.radius, VIEW_PIXELS);
        let owner = view.rasterize(positions, &self.triangles).owner;
        let at = |col: usize, row: usize| match owner[row * VIEW_PIXELS + col] {
            u32::MAX => Seen::Cavity,
            t => self.seen[t as usize],
        };
        let mm = view.pixel_size() * unit_m * 1000.0;
        // The edge's height in pixel rows (rows up, fractional).
        let edge = positions
            .get(self.lower_teeth.clone())
            .and_then(|teeth| crate::input::mouth_interior::incisal_edge(teeth, crate::input::mouth_interior::Edge::Up))
            .map(|e| view.project(e).1);
        tally(self.columns.clone(), self.rows.clone(), at, edge, mm)
    }
}

/// The [`Interior`] of a front view whose pixel (column, row; rows up) shows
/// `at(column, row)`, over `columns` × `rows`, pixels `mm` wide, with the lower
/// incisors' edge at pixel row `edge` (fractional: a pixel's centre is its row + ½).
fn tally(
    columns: std::ops::Range<usize>,
    rows: std::ops::Range<usize>,
    at: impl Fn(usize, usize) -> Seen,
    edge: Option<f64>,
    mm: f64,
) -> Interior {
    let mut count = [0usize; 4];
    let mut tongue_top: Option<usize> = None;
    for col in columns {
        for row in rows.clone() {
            let k = match at(col, row) {
                Seen::Skin => continue,
                Seen::UpperTeeth => 0,
                Seen::LowerTeeth => 1,
                Seen::Tongue => {
                    tongue_top = tongue_top.max(Some(row));
                    2
                }
                Seen::Cavity => 3,
            };
            count[k] += 1;
        }
    }
    // The top of the highest tongue pixel.
    let above = tongue_top.zip(edge).map(|(t, e)| (t as f64 + 1.0 - e) * mm);
    let total = count.iter().sum::<usize>();
    let share = |k: usize| if total > 0 { count[k] as f64 / total as f64 } else { 0.0 };
    Interior {
        opening_mm2: total as f64 * mm * mm,
        upper_teeth: share(0),
        lower_teeth: share(1),
        tongue: share(2),
        cavity: share(3),
        tongue_above_teeth_mm: above,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_opening_of_known_bands_tallies_its_shares() {
        // A 40 × 30 pixel window, 0.5 mm pixels: rows 0-9 skin (the lower lip),
        // 10-13 lower teeth, 10-11 tongue in the middle 20 columns instead (its top
        // two rows below the teeth's top), 14-21 cavity, 22-25 upper teeth, 26-29
        // skin (the upper lip).
        let at = |col: usize, row: usize| match row {
            0..=9 | 26.. => Seen::Skin,
            10..=11 if (10..30).contains(&col) => Seen::Tongue,
            10..=13 => Seen::LowerTeeth,
            14..=21 => Seen::Cavity,
            _ => Seen::UpperTeeth,
        };
        // The lower incisors' edge at the top of row 13.
        let f = tally(0..40, 0..30, at, Some(14.0), 0.5);
        let open = 40.0 * 16.0;
        assert!((f.opening_mm2 - open * 0.25).abs() < 1e-9, "{}", f.opening_mm2);
        assert!((f.upper_teeth - 4.0 * 40.0 / open).abs() < 1e-12);
        assert!((f.tongue - 2.0 * 20.0 / open).abs() < 1e-12);
        assert!((f.lower_teeth - (4.0 * 20.0 + 2.0 * 20.0) / open).abs() < 1e-12);
        assert!((f.cavity - 8.0 * 40.0 / open).abs() < 1e-12);
        // The tongue's top (the top of row 11) is 2 rows (1 mm) below the edge.
        assert_eq!(f.tongue_above_teeth_mm, Some(-1.0));
        // A tongue lifted to row 16, over the teeth in the middle columns: 1.5 mm above.
        let lifted =
            |col: usize, row: usize| if (10..30).contains(&col) && row == 16 { Seen::Tongue } else { at(col, row) };
        assert_eq!(tally(0..40, 0..30, lifted, Some(14.0), 0.5).tongue_above_teeth_mm, Some(1.5));
        // No lower teeth, or no tongue seen: none.
        let tongue_low = |_: usize, r: usize| if r < 5 { Seen::Tongue } else { Seen::Skin };
        assert_eq!(tally(0..4, 0..30, tongue_low, None, 1.0).tongue_above_teeth_mm, None);
        assert_eq!(tally(0..4, 0..30, |_, _| Seen::Cavity, Some(3.0), 1.0).tongue_above_teeth_mm, None);
    }

    #[test]
    fn a_front_view_of_a_slot_sees_what_lies_behind_it() {
        use crate::input::mesh::Mesh;
        // A plate (the lips) 40 × 30 mm at z = 0 with a 20 × 10 mm slot, and behind
        // it (z = -5 mm) a plate of tongue covering the slot's lower 4 mm: seen from
        // the front, the slot is 200 mm², 40 % tongue, 60 % nothing (cavity).
        let obj = "o skin\n\
            v -20 -15 0\nv 20 -15 0\nv 20 15 0\nv -20 15 0\n\
            v -10 -5 0\nv 10 -5 0\nv 10 5 0\nv -10 5 0\n\
            f 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n\
            o tongue\nv -15 -8 -5\nv 15 -8 -5\nv 15 -1 -5\nv -15 -1 -5\nf 9 10 11 12\n";
        let mesh = Mesh::from_obj_text(obj, "slot", 0.001).unwrap();
        let triangles = mesh.triangles();
        let skin = triangles.iter().filter(|t| t[0] < 8).count();
        let seen: Vec<Seen> = (0..triangles.len()).map(|i| if i < skin { Seen::Skin } else { Seen::Tongue }).collect();
        let view = FrontView {
            triangles,
            seen,
            centre: DVec3::ZERO,
            radius: 14.0,
            columns: 0..VIEW_PIXELS,
            rows: 0..VIEW_PIXELS,
            lower_teeth: 0..0,
        };
        let f = view.interior(&mesh.positions, mesh.unit_m);
        // One pixel is 0.09 mm: the slot's edges are resolved to a pixel row each side.
        assert!((f.opening_mm2 - 200.0).abs() < 200.0 * 0.03, "{}", f.opening_mm2);
        assert!((f.tongue - 0.4).abs() < 0.02, "{}", f.tongue);
        assert!((f.cavity - 0.6).abs() < 0.02, "{}", f.cavity);
        assert_eq!(f.upper_teeth + f.lower_teeth, 0.0);
    }
}
