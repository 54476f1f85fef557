//! `facebake inspect`: a quality report for a rig on a mesh.
//!
//! Every shape a user can get — the targets `bake` writes, the basic expressions,
//! the Table 2 emotions, the worst sample of every clip — is measured on the skin
//! ([`surface`]: inverted triangles on the visible skin and on inner surfaces,
//! creases, largest displacement; [`eyes`]: lid gap, lids inside the eyeball, eye
//! corners; [`mouth`]: lips crossing, teeth in front of the lips) and, where an AU
//! has a sculpted counterpart, compared with MakeHuman's units ([`sculpt`]). The
//! sculpted units are measured the same way as the reference, and [`Gate`]s turn
//! the figures into pass/fail. docs/INSPECT.md
//! documents every figure and gate.

pub mod eyes;
pub mod margin;
pub mod mouth;
pub mod sculpt;
pub mod surface;

use std::borrow::Cow;
use std::collections::BTreeMap;

use glam::{DMat3, DVec3};
use rayon::prelude::*;
use serde::Serialize;

use crate::bake::{self, targets, Settings};
use crate::error::Result;
use crate::input::mesh::Mesh;
use crate::input::Loaded;
use crate::model::pose::PoseBuilder;
use crate::model::{Frame, Pose};
use eyes::{Eye, EyeFigures};
use mouth::{Mouth, MouthFigures};
use sculpt::{PairsFile, Similarity, Unit};
use surface::{Crease, Surface, SurfaceFigures};

/// A check that turns figures into pass/fail.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Gate {
    /// No inverted visible-skin triangle in any shape.
    Visible,
    /// Inner-surface inversions no more than the matching sculpted unit.
    Inner,
    /// Crease max and p99.9 no more than the sculpted units of the same region.
    Crease,
    /// Cosine ≥ 0.7 and magnitude ratio 0.67–1.5 for every AU–unit pair.
    Sculpt,
    /// The blink target closes the lids (gap ≤ 0.5 mm) without entering the eyeball.
    Blink,
    /// Eye corners move ≤ 1 mm in every shape.
    Corners,
    /// The neck boundary is smooth (turns ≤ 30°, steps out of its plane ≤ 1.5 mm).
    Neck,
    /// Every ARKit target against the Face Units pack's shape of its name: cosine ≥
    /// 0.7, ratio 0.67–1.5, inner inversions and creases no more than the sculpt's.
    #[value(name = "faceunits")]
    #[serde(rename = "faceunits")]
    FaceUnits,
    /// The open smiles show upper teeth over ≥ 25 % of the mouth's opening and
    /// tongue over ≤ 20 %; no shape but the tongue's shows tongue over more than half,
    /// or the tongue's top above the lower incisors' edge.
    Mouth,
}

impl Gate {
    /// Every gate.
    pub const ALL: [Gate; 9] = [
        Gate::Visible,
        Gate::Inner,
        Gate::Crease,
        Gate::Sculpt,
        Gate::Blink,
        Gate::Corners,
        Gate::Neck,
        Gate::FaceUnits,
        Gate::Mouth,
    ];

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Gate::Visible => "visible",
            Gate::Inner => "inner",
            Gate::Crease => "crease",
            Gate::Sculpt => "sculpt",
            Gate::Blink => "blink",
            Gate::Corners => "corners",
            Gate::Neck => "neck",
            Gate::FaceUnits => "faceunits",
            Gate::Mouth => "mouth",
        }
    }
}

/// Gate limits.
pub mod limits {
    /// Smallest cosine similarity with the sculpted unit.
    pub const COSINE: f64 = 0.7;
    /// Magnitude ratio range.
    pub const RATIO: (f64, f64) = (0.67, 1.5);
    /// Largest lid gap of a blink, mm.
    pub const BLINK_GAP_MM: f64 = 0.5;
    /// Largest eye-corner motion, mm.
    pub const CORNER_MM: f64 = 1.0;
    /// Largest turning angle of the neck boundary, degrees.
    pub const NECK_TURN_DEG: f64 = 30.0;
    /// Largest step of the neck boundary out of its plane (second difference), mm:
    /// hm08's own edge loops round the neck, smooth but curved, step 0.9–1.3 mm in
    /// height; the old cut across them stepped 10 mm.
    pub const NECK_STEP_MM: f64 = 1.5;
    /// Smallest share of an open smile's opening showing the upper teeth.
    pub const SMILE_UPPER_TEETH: f64 = 0.25;
    /// Largest share of an open smile's opening showing the tongue.
    pub const SMILE_TONGUE: f64 = 0.20;
    /// Largest share of any other shape's opening showing the tongue.
    pub const TONGUE: f64 = 0.5;
    /// Largest height of the tongue seen above the lower incisors' edge in any
    /// shape but the tongue's, mm.
    pub const TONGUE_ABOVE_TEETH_MM: f64 = 0.0;
    /// Openings smaller than this (mm²) are too small for shares.
    pub const OPENING_MM2: f64 = 20.0;
}

/// The kind of the shapes planned for the `mouth` gate alone ([`OPEN_SMILES`] past
/// happiness).
pub const MOUTH_ONLY: &str = "mouth";

/// The open smiles the `mouth` gate reads: Table 3's happiness, AU12 with AU25, and
/// ARKit's smile on a third of its jaw opening (planned by [`inspect`] under these names).
pub const OPEN_SMILES: [&str; 3] = ["EXPR_happiness", "AU12+AU25", "mouthSmile+jawOpen_0.3"];

/// What to inspect.
#[derive(Debug, Clone)]
pub struct InspectOptions {
    /// Target sets, clips and their timing, as for `bake`.
    pub settings: Settings,
    /// AU ↔ sculpted unit pairs and regions.
    pub pairs: PairsFile,
    /// Gates to evaluate.
    pub gates: Vec<Gate>,
}

/// Everything measured on one displacement field.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct Figures {
    /// Inversions, creases, largest displacement.
    #[serde(flatten)]
    pub surface: SurfaceFigures,
    /// Largest displacement, mm.
    pub max_displacement_mm: f64,
    /// The hm08 index of the most displaced vertex, when known.
    pub max_vertex_hm08: Option<u32>,
    /// The hm08 index of a vertex of the visible triangle that turned furthest.
    pub inverted_visible_hm08: Option<u32>,
    /// Per eye (`L`, `R`).
    pub eyes: BTreeMap<String, EyeFigures>,
    /// The mouth, when found.
    pub mouth: Option<MouthFigures>,
    /// Creases per face region, where a shape creases (see [`Geometry::set_regions`]),
    /// when the units apply; not gated.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub crease_by_region: BTreeMap<String, Crease>,
    /// The shape moves both sides of the mid-plane x = 0 (the character's left is +x):
    /// the smaller side's Σ|d|² over the skin is at least a tenth of the larger's.
    /// A bilateral shape without a pair is judged against both-sided references too.
    pub bilateral: bool,
}

/// The `kind` of a reference that sums a left and a right sculpted unit.
pub const BOTH_SIDES: &str = "sculpt, left + right";

/// The `kind` of a reference from MakeHuman's Face Units pack (an ARKit shape; a
/// corrective's reference adds its base's). It is the reference of its own pair
/// only, not of a region.
pub const FACE_UNITS: &str = "Face Units sculpt";

/// The region of edges that no sculpted unit moves.
pub const OTHER_REGION: &str = "other";

fn max_opt(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(x), Some(y)) => Some(x.max(y)),
        (x, y) => x.or(y),
    }
}

impl Figures {
    /// Keeps, figure by figure, the worse of `self` and `other` (for clip samples):
    /// the larger. `at` gets the time of the worst sample of the surface figures.
    fn keep_worst(&mut self, other: &Figures, t: f64, at: &mut BTreeMap<String, f64>) {
        let mut pick = |name: &str, worse: bool| {
            if worse {
                at.insert(name.to_string(), t);
            }
            worse
        };
        self.bilateral |= other.bilateral;
        let (s, o) = (&mut self.surface, &other.surface);
        if pick("inverted_visible", o.inverted_visible > s.inverted_visible) {
            s.inverted_visible = o.inverted_visible;
            s.inverted_visible_vertex = o.inverted_visible_vertex;
            self.inverted_visible_hm08 = other.inverted_visible_hm08;
        }
        if pick("inverted_inner", o.inverted_inner > s.inverted_inner) {
            s.inverted_inner = o.inverted_inner;
        }
        if pick("crease_max_deg", o.crease_max_deg > s.crease_max_deg) {
            s.crease_max_deg = o.crease_max_deg;
            s.crease_vertex = o.crease_vertex;
        }
        if pick("crease_p999_deg", o.crease_p999_deg > s.crease_p999_deg) {
            s.crease_p999_deg = o.crease_p999_deg;
        }
        for (region, c) in &other.crease_by_region {
            let mine = self.crease_by_region.entry(region.clone()).or_insert(*c);
            *mine = mine.worst(*c);
        }
        if pick("max_displacement_mm", o.max_displacement > s.max_displacement) {
            s.max_displacement = o.max_displacement;
            s.max_vertex = o.max_vertex;
            self.max_displacement_mm = other.max_displacement_mm;
            self.max_vertex_hm08 = other.max_vertex_hm08;
        }
        for (side, e) in &other.eyes {
            let mine = self.eyes.entry(side.clone()).or_insert(*e);
            mine.gap_max_mm = max_opt(mine.gap_max_mm, e.gap_max_mm);
            mine.gap_three_quarter_mm = max_opt(mine.gap_three_quarter_mm, e.gap_three_quarter_mm);
            mine.inside = mine.inside.max(e.inside);
            mine.inside_depth_mm = mine.inside_depth_mm.max(e.inside_depth_mm);
            mine.corner_motion_mm = max_opt(mine.corner_motion_mm, e.corner_motion_mm);
        }
        if let (Some(m), Some(o)) = (&mut self.mouth, &other.mouth) {
            m.lip_overlap_mm = m.lip_overlap_mm.max(o.lip_overlap_mm);
            m.lip_crossings = m.lip_crossings.max(o.lip_crossings);
            m.teeth_in_front = m.teeth_in_front.max(o.teeth_in_front);
            if o.interior.tongue > m.interior.tongue {
                m.interior = o.interior;
            }
        }
    }
}

/// One measured shape.
#[derive(Debug, Clone, Serialize)]
pub struct ShapeReport {
    /// Target name (`AU12_lip_corner_puller_L`), `EMO_<emotion>`, the clip name, or
    /// the sculpted unit's name.
    pub name: String,
    /// `muscles`, `facs`, `expressions` (bake's sets), `pair` (made only for a
    /// sculpt pair), `mouth` (made only for the `mouth` gate), `emotion`, `clip` or
    /// `sculpt`.
    pub kind: String,
    /// The face region the shape is judged in (see [`sculpt::vertex_regions`]).
    pub region: Option<String>,
    /// The figures (for a clip: the worst sample per figure).
    pub figures: Figures,
    /// Clips: how many samples, and the time of the worst sample per figure.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub samples: Option<usize>,
    /// Clips: surface figure (inversions, creases, displacement) → time (s) of its
    /// worst sample.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub worst_at: BTreeMap<String, f64>,
}

/// One AU ↔ unit comparison.
#[derive(Debug, Clone, Serialize)]
pub struct PairReport {
    /// Our shape.
    pub shape: String,
    /// The sculpted unit.
    pub unit: String,
    /// The region.
    pub region: String,
    /// Whether the unit is the Face Units pack's (an ARKit target's pair, gated by
    /// `faceunits`), not an expression unit (gated by `sculpt`).
    pub face_unit: bool,
    /// The smallest cosine the `sculpt` gate takes for this pair.
    pub min_cosine: f64,
    /// The unit is another action than the AU (`sculpt_pairs.toml`'s
    /// `another_action`): reported, marked so, and not gated.
    pub another_action: bool,
    /// The figures.
    #[serde(flatten)]
    pub similarity: Similarity,
    /// For an expression unit: the Face Units pack's sculpt of the same action
    /// (`sculpt_pairs.toml`'s `face_unit`) and the cosine between the two sculpts —
    /// how far two artists agree, a yardstick for `cosine`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sculptors: Option<(String, f64)>,
}

/// The neck boundary (the skin's open edges) on the rest mesh.
#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq)]
pub struct NeckFigures {
    /// Number of boundary loops.
    pub loops: usize,
    /// Boundary vertices.
    pub vertices: usize,
    /// Largest turning angle between consecutive boundary edges, degrees.
    pub max_turn_deg: f64,
    /// Largest step out of the loop's plane (Newell's normal n̂): |(p_i − (p_{i−1} + p_{i+1})/2) · n̂|, mm.
    pub max_step_mm: f64,
}

/// The outcome of one gate.
#[derive(Debug, Clone, Serialize)]
pub struct GateReport {
    /// The gate.
    pub gate: Gate,
    /// `pass`, `fail` or `n/a`.
    pub status: String,
    /// Checks made.
    pub checked: usize,
    /// The failing checks, worst first: `shape: figure vs limit`.
    pub failures: Vec<String>,
    /// Why n/a, or what was checked.
    pub note: String,
}

/// What the surface classification found.
#[derive(Debug, Clone, Serialize)]
pub struct Anatomy {
    /// Skin triangles.
    pub triangles: usize,
    /// Of which on inner surfaces.
    pub inner_triangles: usize,
    /// Interior edges.
    pub edges: usize,
    /// Eyes found (`L`, `R`) with their sphere (centre, radius in mm) and whether the
    /// lid opening was found.
    pub eyes: Vec<(String, [f64; 3], f64, bool)>,
    /// Whether a lip margin was found.
    pub mouth: bool,
    /// Whether the mesh has teeth or a tongue (`teeth_upper`, `teeth_lower`, `tongue`).
    pub interior: bool,
    /// Whether the sculpted units apply (the built-in head's layout).
    pub sculpt: bool,
    /// Whether the rig placed the teeth and tongue (`[mouth_interior]`), which the
    /// mouth gate judges.
    pub interior_placed: bool,
}

/// The whole report.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// The mesh.
    pub mesh: String,
    /// The rig.
    pub rig: String,
    /// What was found on the mesh.
    pub anatomy: Anatomy,
    /// Our shapes.
    pub shapes: Vec<ShapeReport>,
    /// MakeHuman's sculpted units, measured the same way.
    pub references: Vec<ShapeReport>,
    /// AU ↔ unit comparisons.
    pub pairs: Vec<PairReport>,
    /// The neck boundary.
    pub neck: NeckFigures,
    /// The chosen gates.
    pub gates: Vec<GateReport>,
}

impl Report {
    /// The gates that failed.
    pub fn failed(&self) -> Vec<Gate> {
        self.gates.iter().filter(|g| g.status == "fail").map(|g| g.gate).collect()
    }
}

/// The fixed geometry of a mesh: computed once, used for every shape.
pub struct Geometry {
    /// The skin surface.
    pub surface: Surface,
    /// Skin vertices.
    pub skin: Vec<u32>,
    /// The eyes.
    pub eyes: Vec<Eye>,
    /// The mouth.
    pub mouth: Option<Mouth>,
    unit_m: f64,
    hm08: Option<Vec<u32>>,
    /// Region names, and per interior edge the regions of its two ends.
    regions: Option<(Vec<String>, Vec<[u8; 2]>)>,
    /// For a head whose frame is not +X left, +Y up, +Z front: the rotation taking
    /// its frame to that one, and the point of its mid-plane that goes to the origin.
    /// Everything is measured on the head so turned (the eye views look from +Z with
    /// +Y up, left is +X).
    upright: Option<(DMat3, DVec3)>,
}

impl Geometry {
    /// Analyses the rest mesh of an upright head (+X left, +Y up, +Z front).
    pub fn of(mesh: &Mesh) -> Geometry {
        Geometry::in_frame(mesh, &Frame::default(), DVec3::ZERO)
    }

    /// Analyses the rest mesh of a head whose rig has `frame`, with `middle` a point
    /// of its mid-plane.
    pub fn in_frame(mesh: &Mesh, frame: &Frame, middle: DVec3) -> Geometry {
        let upright = (*frame != Frame::default())
            .then(|| (DMat3::from_cols(frame.left, frame.up, frame.front).transpose(), middle));
        let turned;
        let mesh = match upright {
            Some((turn, middle)) => {
                let mut m = mesh.clone();
                m.positions.iter_mut().for_each(|p| *p = turn * (*p - middle));
                turned = m;
                &turned
            }
            None => mesh,
        };
        let surface = Surface::of_skin(mesh);
        let skin: Vec<u32> =
            mesh.group("skin").map_or((0..mesh.positions.len() as u32).collect(), |g| g.vertices.clone().collect());
        let margins = margin::components(&surface.margin_edges());
        let eyes = eyes::find(mesh, &surface.triangles, &skin);
        let mouth = mouth::find(mesh, &surface, &margins);
        Geometry {
            surface,
            skin,
            eyes,
            mouth,
            unit_m: mesh.unit_m,
            hm08: mesh.hm08_index.clone(),
            regions: None,
            upright,
        }
    }

    /// Rest positions and displacements as measured: turned upright (see `upright`).
    fn turned<'a>(&self, rest: &'a [DVec3], d: &'a [DVec3]) -> (Cow<'a, [DVec3]>, Cow<'a, [DVec3]>) {
        match self.upright {
            Some((turn, middle)) => (
                Cow::Owned(rest.iter().map(|p| turn * (*p - middle)).collect()),
                Cow::Owned(d.iter().map(|v| turn * *v).collect()),
            ),
            None => (Cow::Borrowed(rest), Cow::Borrowed(d)),
        }
    }

    /// A point measured upright, back in the mesh's own space.
    fn in_mesh(&self, p: DVec3) -> DVec3 {
        self.upright.map_or(p, |(turn, middle)| turn.transpose() * p + middle)
    }

    /// Measures creases per face region from now on (a figure of the report, not a
    /// gate). `vertex_regions` gives the region of the vertices the sculpted units
    /// move; every other skin vertex takes the region of the nearest one (fewest edges
    /// away), and an edge counts in the regions of both its ends. Skin that no path
    /// reaches is [`OTHER_REGION`].
    pub fn set_regions(&mut self, vertex_regions: &[Option<String>]) {
        let mut names: Vec<String> = vertex_regions.iter().flatten().cloned().collect();
        names.push(OTHER_REGION.to_string());
        names.sort();
        names.dedup();
        let n = vertex_regions.len();
        let mut region: Vec<Option<u8>> = (0..n)
            .map(|v| vertex_regions.get(v)?.as_ref().and_then(|r| names.iter().position(|x| x == r)).map(|i| i as u8))
            .collect();
        // Breadth-first from every vertex with a region, one ring at a time.
        let neighbours = crate::input::mesh::vertex_neighbours(&self.surface.triangles, n, |_| true);
        let mut front: Vec<u32> = (0..n as u32).filter(|&v| region[v as usize].is_some()).collect();
        while !front.is_empty() {
            let mut next = Vec::new();
            for v in front {
                for &w in &neighbours[v as usize] {
                    if region[w as usize].is_none() {
                        region[w as usize] = region[v as usize];
                        next.push(w);
                    }
                }
            }
            front = next;
        }
        let other = names.iter().position(|x| x == OTHER_REGION).unwrap_or(0) as u8;
        let edges =
            self.surface.edges.iter().map(|e| [e.a, e.b].map(|v| region[v as usize].unwrap_or(other))).collect();
        self.regions = Some((names, edges));
    }

    /// Measures the displacement field `d` on rest positions `rest`.
    pub fn measure(&self, rest: &[DVec3], d: &[DVec3]) -> Figures {
        let (rest, d) = self.turned(rest, d);
        let (rest, d) = (&rest[..], &d[..]);
        let p: Vec<DVec3> = rest.iter().zip(d).map(|(a, b)| *a + *b).collect();
        let (names, edge_region) = self.regions.as_ref().map_or((&[][..], &[][..]), |(n, e)| (&n[..], &e[..]));
        let (surface, by_region) = self.surface.figures_by_group(rest, &p, &self.skin, edge_region, names.len());
        Figures {
            max_displacement_mm: surface.max_displacement * self.unit_m * 1000.0,
            max_vertex_hm08: self.hm08.as_ref().map(|h| h[surface.max_vertex as usize]),
            inverted_visible_hm08: surface.inverted_visible_vertex.and_then(|v| Some(self.hm08.as_ref()?[v as usize])),
            surface,
            eyes: self.eyes.iter().map(|e| (e.side.to_string(), e.figures(rest, &p, self.unit_m))).collect(),
            mouth: self.mouth.as_ref().map(|m| m.figures(rest, &p, self.unit_m)),
            crease_by_region: names.iter().cloned().zip(by_region).filter_map(|(n, c)| Some((n, c?))).collect(),
            bilateral: self.bilateral(rest, d),
        }
    }

    /// Whether `d` moves both sides of x = 0 (see [`Figures::bilateral`]).
    fn bilateral(&self, rest: &[DVec3], d: &[DVec3]) -> bool {
        let (mut left, mut right) = (0.0, 0.0);
        for &v in &self.skin {
            let (p, m) = (rest[v as usize], d[v as usize].length_squared());
            if p.x > 0.0 {
                left += m;
            } else if p.x < 0.0 {
                right += m;
            }
        }
        left.min(right) > 0.0 && left.min(right) >= 0.1 * left.max(right)
    }

    /// The neck boundary figures of the rest mesh.
    pub fn neck(&self, rest: &[DVec3]) -> NeckFigures {
        let edges = self.surface.boundary_edges();
        let mut f = NeckFigures::default();
        for comp in margin::components(&edges) {
            f.loops += 1;
            let Some(cycle) = walk_cycle(&comp) else { continue };
            f.vertices += cycle.len();
            let n = cycle.len();
            let at = |i: usize| rest[cycle[i % n] as usize];
            // The loop's plane: Newell's normal (the polygon's area vector); a tilted
            // cut is as smooth as a level one, so steps are measured across that plane.
            let plane = (0..n)
                .map(|i| {
                    let (p, q) = (at(i), at(i + 1));
                    DVec3::new((p.y - q.y) * (p.z + q.z), (p.z - q.z) * (p.x + q.x), (p.x - q.x) * (p.y + q.y))
                })
                .sum::<DVec3>()
                .normalize_or(DVec3::Y);
            for i in 0..n {
                let (a, b, c) = (at(i + n - 1), at(i), at(i + 1));
                let turn = (b - a).angle_between(c - b).to_degrees();
                if turn.is_finite() {
                    f.max_turn_deg = f.max_turn_deg.max(turn);
                }
                f.max_step_mm = f.max_step_mm.max((b - 0.5 * (a + c)).dot(plane).abs() * self.unit_m * 1000.0);
            }
        }
        f
    }
}

/// The vertices of a loop of edges in order; `None` when it is not a single cycle.
fn walk_cycle(edges: &[(u32, u32)]) -> Option<Vec<u32>> {
    let mut adj: BTreeMap<u32, Vec<u32>> = BTreeMap::new();
    for &(a, b) in edges {
        adj.entry(a).or_default().push(b);
        adj.entry(b).or_default().push(a);
    }
    if adj.values().any(|n| n.len() != 2) {
        return None;
    }
    let start = *adj.keys().next()?;
    let mut cycle = vec![start];
    let mut prev = start;
    let mut cur = adj[&start][0];
    while cur != start {
        cycle.push(cur);
        let next = if adj[&cur][0] == prev { adj[&cur][1] } else { adj[&cur][0] };
        prev = cur;
        cur = next;
        if cycle.len() > adj.len() {
            return None;
        }
    }
    (cycle.len() == adj.len()).then_some(cycle)
}

/// A shape to measure: name, kind, pose.
struct Planned {
    name: String,
    kind: String,
    pose: Pose,
}

/// An AU–unit pair resolved against the tables and the rig.
struct ResolvedPair {
    /// Our shape: a target name, or `<AU target>_LR` for both sides.
    shape: String,
    pose: Pose,
    unit: String,
    region: String,
    /// Whether the shape is an Action Unit (not the fallback muscle).
    is_au: bool,
    /// Whether the unit is the Face Units pack's sculpt of an ARKit target.
    face_unit: bool,
    /// The Face Units pack's sculpt of the same action (for an expression unit).
    counterpart: Option<String>,
    /// The smallest cosine the `sculpt` gate takes.
    min_cosine: f64,
    /// The unit is another action: reported, not gated.
    another_action: bool,
}

/// The pairs of `pairs` resolved against the tables and the targets `all`.
fn resolve_pairs(l: &Loaded, all: &[(String, targets::TargetSet, Pose)], pairs: &PairsFile) -> Vec<ResolvedPair> {
    let mut out = Vec::new();
    for spec in &pairs.pair {
        let au = spec.aus.iter().find(|a| l.facs.action_unit(**a).is_ok());
        // Names of the candidate targets: the AU's (`AU12_…`, `_L`, `_R`) or the muscle's.
        let prefix = match (au, &spec.muscle) {
            (Some(a), _) => format!("AU{a:02}_"),
            (None, Some(m)) => format!("M_{m}"),
            (None, None) => continue,
        };
        let base: Vec<&(String, targets::TargetSet, Pose)> =
            all.iter().filter(|(n, _, _)| n.starts_with(&prefix) && !n.ends_with("_relax")).collect();
        let left = base.iter().find(|(n, _, _)| n.ends_with("_L"));
        let right = base.iter().find(|(n, _, _)| n.ends_with("_R"));
        let both = base.iter().find(|(n, _, _)| !n.ends_with("_L") && !n.ends_with("_R"));
        // `{side}` / `{Side}`: the expression pack's and the Face Units pack's spelling.
        let sided = |name: &str, side: &str, sculpted: &str| name.replace("{side}", side).replace("{Side}", sculpted);
        let pair = |shape: String, pose: Pose, unit: String, sculpted: &str| ResolvedPair {
            shape,
            pose,
            unit,
            region: spec.region.clone(),
            is_au: au.is_some(),
            face_unit: false,
            counterpart: spec.face_unit.as_ref().map(|f| f.replace("{Side}", sculpted)),
            min_cosine: spec.cosine.unwrap_or(limits::COSINE),
            another_action: spec.another_action,
        };
        if spec.unit.contains("{side}") || spec.unit.contains("{Side}") {
            for (t, side, sculpted) in [(left, "left", "Left"), (right, "right", "Right")] {
                if let Some((n, _, p)) = t.or(both) {
                    out.push(pair(n.clone(), p.clone(), sided(&spec.unit, side, sculpted), sculpted));
                }
            }
        } else if let Some((n, _, p)) = both {
            out.push(pair(n.clone(), p.clone(), spec.unit.clone(), ""));
        } else if let (Some((ln, _, lp)), Some((_, _, rp))) = (left, right) {
            out.push(pair(format!("{}_LR", ln.trim_end_matches("_L")), lp.plus(rp), spec.unit.clone(), ""));
        }
    }
    out
}

/// Inspects the rig of `l` on its mesh.
pub fn inspect(l: &Loaded, o: &InspectOptions) -> Result<Report> {
    let (model, facs, mesh) = (&l.model, &l.facs, &l.mesh);
    let rest = &model.rest;
    // The mid-plane: between the eye joints, or the middle of the mesh.
    let middle = match &model.eyes {
        [Some(l), Some(r)] => 0.5 * (l.centre + r.centre),
        _ => {
            let (lo, hi) = mesh.bounds(None);
            0.5 * (lo + hi)
        }
    };
    let mut geo = Geometry::in_frame(mesh, &model.frame, middle);
    let units = sculpt::units_on(mesh, &o.pairs);
    let regions = units.as_ref().map(|u| sculpt::vertex_regions(u, mesh.unit_m));
    if let Some(r) = &regions {
        geo.set_regions(r);
    }
    let baked = bake::bake(model, facs, mesh, &o.settings)?;
    let all = targets::plan(
        model,
        facs,
        &[targets::TargetSet::Muscles, targets::TargetSet::Facs, targets::TargetSet::Expressions],
        baked.jaw,
    )?;
    let mut pairs = resolve_pairs(l, &all, &o.pairs);

    let mut planned: Vec<Planned> = Vec::new();
    let mut push = |name: &str, kind: &str, pose: &Pose| {
        if !planned.iter().any(|p| p.name == name) {
            planned.push(Planned { name: name.to_string(), kind: kind.to_string(), pose: pose.clone() });
        }
    };
    let selected = targets::plan(model, facs, &o.settings.sets, baked.jaw)?;
    let mut bases: BTreeMap<&str, &str> = BTreeMap::new();
    for (name, set, pose) in &selected {
        // A corrective is judged where it is used: on top of its base.
        let base = set.recipes().and_then(|t| t.shapes.into_iter().find(|s| &s.name == name)).and_then(|s| s.with);
        match base.and_then(|b| selected.iter().find(|(n, _, _)| *n == b)) {
            Some((base, _, base_pose)) => {
                bases.insert(name, base);
                push(name, set.name(), &pose.plus(base_pose))
            }
            None => push(name, set.name(), pose),
        }
    }
    for (name, set, pose) in all.iter().filter(|(_, s, _)| *s == targets::TargetSet::Expressions) {
        push(name, set.name(), pose);
    }
    for p in &pairs {
        push(&p.shape, "pair", &p.pose);
    }
    for (name, pose) in open_smiles(model, facs, baked.jaw)? {
        push(name, MOUTH_ONLY, &pose);
    }
    for e in &facs.emotions {
        push(&format!("EMO_{}", e.id), "emotion", &PoseBuilder::new(model, facs).emotion(&e.id, 1.0)?.build());
    }
    // The ARKit targets and the Face Units pack's shapes of the same name: each pair
    // judged where the target is used, a corrective (mouthClose) on top of its base
    // against the sum of the two sculpts.
    let arkit: Vec<&str> =
        selected.iter().filter(|(_, set, _)| *set == targets::TargetSet::Arkit).map(|(n, _, _)| n.as_str()).collect();
    let face_units = match &units {
        Some(_) => sculpt::face_units_on(mesh, &o.pairs),
        None => Vec::new(),
    };
    let sculpted = |name: &str| face_units.iter().find(|u| u.name == name);
    let mut face_references: Vec<Unit> = Vec::new();
    for name in arkit {
        let Some(unit) = sculpted(name) else { continue };
        let reference = match bases.get(name).and_then(|b| sculpted(b)) {
            Some(base) => unit.plus(base, format!("{} + {}", unit.name, base.name)),
            None => unit.clone(),
        };
        let pose = planned.iter().find(|p| p.name == name).map(|p| p.pose.clone()).expect("every target is planned");
        pairs.push(ResolvedPair {
            shape: name.to_string(),
            pose,
            unit: reference.name.clone(),
            region: reference.region.clone().unwrap_or_else(|| OTHER_REGION.to_string()),
            is_au: false,
            face_unit: true,
            counterpart: None,
            min_cosine: limits::COSINE,
            another_action: false,
        });
        face_references.push(reference);
    }

    // Each planned shape is evaluated once: measured, and compared with the sculpts
    // of its pairs (a pair's shape is planned under its name with the pair's pose).
    let sculpts: Vec<&Unit> = units.iter().flatten().chain(&face_references).chain(&face_units).collect();
    let samples: Vec<(usize, f64)> =
        baked.clips.iter().enumerate().flat_map(|(i, (_, keys))| keys.times.iter().map(move |&t| (i, t))).collect();
    let bar = crate::progress::Bar::new("inspect: shapes and clip samples", (planned.len() + samples.len()) as u64);
    let evaluated: Vec<(Figures, Vec<(usize, Similarity)>)> = planned
        .par_iter()
        .map(|p| {
            let d = model.displacements(&p.pose);
            let similarities = pairs
                .iter()
                .enumerate()
                .filter(|(_, pair)| pair.shape == p.name)
                .filter_map(|(i, pair)| {
                    let unit = sculpts.iter().find(|u| u.name == pair.unit)?;
                    Some((i, sculpt::compare(&d, &unit.displacement)))
                })
                .collect();
            let figures = geo.measure(rest, &d);
            bar.inc();
            (figures, similarities)
        })
        .collect();
    let mut similarity = vec![None; pairs.len()];
    let measured: Vec<Figures> = evaluated
        .into_iter()
        .map(|(f, similarities)| {
            for (i, s) in similarities {
                similarity[i] = Some(s);
            }
            f
        })
        .collect();
    let sampled: Vec<Figures> = samples
        .par_iter()
        .map(|&(i, t)| {
            let figures = geo.measure(rest, &model.displacements(&baked.clips[i].0.pose_at(model, t)));
            bar.inc();
            figures
        })
        .collect();
    drop(bar);

    let region_at = |v: u32| regions.as_ref().and_then(|r| r[v as usize].clone());
    // A shape's region is its expression-unit pair's (a Face Unit does not move it).
    let pair_region = |name: &str| pairs.iter().find(|p| p.shape == name && !p.face_unit).map(|p| p.region.clone());

    let mut shapes: Vec<ShapeReport> = planned
        .iter()
        .zip(measured)
        .map(|(p, f)| ShapeReport {
            region: pair_region(&p.name).or_else(|| region_at(f.surface.max_vertex)),
            name: p.name.clone(),
            kind: p.kind.clone(),
            figures: f,
            samples: None,
            worst_at: BTreeMap::new(),
        })
        .collect();
    for (i, (clip, keys)) in baked.clips.iter().enumerate() {
        let mut worst = geo.measure(rest, &vec![DVec3::ZERO; rest.len()]);
        let mut at = BTreeMap::new();
        for ((_, t), f) in samples.iter().zip(&sampled).filter(|((c, _), _)| *c == i) {
            worst.keep_worst(f, *t, &mut at);
        }
        shapes.push(ShapeReport {
            name: clip.name.clone(),
            kind: "clip".into(),
            region: region_at(worst.surface.max_vertex),
            figures: worst,
            samples: Some(keys.times.len()),
            worst_at: at,
        });
    }

    // The sculpted units, and each left unit plus its right twin (`eye-left-closure`
    // + `eye-right-closure` = `eye-closure (left + right)`), the reference for a
    // shape that moves both sides.
    let singles: Vec<&Unit> = units.iter().flatten().collect();
    let both: Vec<Unit> = singles
        .iter()
        .filter_map(|l| {
            let r = singles.iter().find(|r| r.name == l.name.replacen("-left", "-right", 1) && r.name != l.name)?;
            Some(l.plus(r, format!("{} (left + right)", l.name.replacen("-left", "", 1))))
        })
        .collect();
    let references: Vec<ShapeReport> = singles
        .iter()
        .map(|u| (*u, "sculpt"))
        .chain(both.iter().map(|u| (u, BOTH_SIDES)))
        .chain(face_references.iter().map(|u| (u, FACE_UNITS)))
        .collect::<Vec<_>>()
        .par_iter()
        .map(|&(u, kind)| ShapeReport {
            name: u.name.clone(),
            kind: kind.into(),
            region: u.region.clone(),
            figures: geo.measure(rest, &u.displacement),
            samples: None,
            worst_at: BTreeMap::new(),
        })
        .collect();

    // How far the two packs agree on a pair's action.
    let sculptors = |p: &ResolvedPair| {
        let name = p.counterpart.as_ref()?;
        let unit = units.iter().flatten().find(|u| u.name == p.unit)?;
        Some((
            name.clone(),
            sculpt::compare(&unit.displacement, &sculpt::sum_of(&face_units, name)?.displacement).cosine,
        ))
    };
    let pair_reports: Vec<PairReport> = pairs
        .iter()
        .zip(similarity)
        .filter_map(|(p, similarity)| {
            Some(PairReport {
                shape: p.shape.clone(),
                unit: p.unit.clone(),
                region: p.region.clone(),
                face_unit: p.face_unit,
                min_cosine: p.min_cosine,
                another_action: p.another_action,
                similarity: similarity?,
                sculptors: sculptors(p),
            })
        })
        .collect();

    let neck = geo.neck(rest);
    let anatomy = Anatomy {
        triangles: geo.surface.triangles.len(),
        inner_triangles: geo.surface.inner.iter().filter(|i| **i).count(),
        edges: geo.surface.edges.len(),
        eyes: geo
            .eyes
            .iter()
            .map(|e| {
                let mm = mesh.unit_m * 1000.0;
                (e.side.to_string(), (geo.in_mesh(e.centre) * mm).to_array(), e.radius * mm, e.corners.is_some())
            })
            .collect(),
        mouth: geo.mouth.is_some(),
        interior: ["teeth_upper", "teeth_lower", "tongue"].iter().any(|g| mesh.group(g).is_some()),
        sculpt: units.is_some(),
        interior_placed: l.interior_placed,
    };
    let mut report = Report {
        mesh: mesh.origin.clone(),
        rig: model.name.clone(),
        anatomy,
        shapes,
        references,
        pairs: pair_reports,
        neck,
        gates: Vec::new(),
    };
    let blink: Vec<String> =
        pairs.iter().filter(|p| p.is_au && p.unit.contains("closure")).map(|p| p.shape.clone()).collect();
    report.gates = o.gates.iter().map(|&g| evaluate_gate(g, &report, &blink)).collect();
    Ok(report)
}

/// The poses of [`OPEN_SMILES`] past Table 3's happiness (a target of its own):
/// AU12 + AU25, and `mouthSmileLeft` + `mouthSmileRight` + 0.3 `jawOpen` when the
/// rig resolves the ARKit set.
fn open_smiles(
    model: &crate::model::FaceModel,
    facs: &crate::input::facs::Facs,
    jaw: targets::JawSteps,
) -> Result<Vec<(&'static str, Pose)>> {
    use crate::model::pose::Sides;
    let mut out = Vec::new();
    if facs.action_unit(12).is_ok() && facs.action_unit(25).is_ok() {
        let pose =
            PoseBuilder::new(model, facs).action_unit(12, Sides::Both, 1.0)?.action_unit(25, Sides::Both, 1.0)?;
        out.push((OPEN_SMILES[1], pose.build()));
    }
    // A rig without the muscles of ARKit's recipes has no ARKit smile to read.
    let arkit = targets::plan(model, facs, &[targets::TargetSet::Arkit], jaw).unwrap_or_default();
    let pose = |name: &str| arkit.iter().find(|(n, _, _)| n == name).map(|(_, _, p)| p.clone());
    if let (Some(l), Some(r), Some(open)) = (pose("mouthSmileLeft"), pose("mouthSmileRight"), pose("jawOpen")) {
        out.push((OPEN_SMILES[2], l.plus(&r).plus(&open.scaled(0.3))));
    }
    Ok(out)
}

/// Whether shape `name` is meant to show the tongue (AU19, ARKit's `tongueOut`, the
/// tongue-out shape).
fn shows_tongue(name: &str) -> bool {
    name.starts_with("AU19") || name.to_ascii_lowercase().contains("tongue")
}

fn gate_report(gate: Gate, checked: usize, mut failures: Vec<(f64, String)>, note: String) -> GateReport {
    failures.sort_by(|a, b| b.0.total_cmp(&a.0));
    let status = if checked == 0 {
        "n/a"
    } else if failures.is_empty() {
        "pass"
    } else {
        "fail"
    };
    GateReport { gate, status: status.into(), checked, failures: failures.into_iter().map(|f| f.1).collect(), note }
}

/// Evaluates one gate on the report; `blink` names the blink shapes.
fn evaluate_gate(gate: Gate, r: &Report, blink: &[String]) -> GateReport {
    let mut failures: Vec<(f64, String)> = Vec::new();
    let mut checked = 0;
    // The shapes made for the mouth's gate (combinations no target set holds) are
    // judged by it alone.
    let shapes: Vec<&ShapeReport> = r.shapes.iter().filter(|s| gate == Gate::Mouth || s.kind != MOUTH_ONLY).collect();
    // An unpaired shape's references: the units of its region, and for a shape that
    // moves both sides also the left + right sums.
    let refs_in = |s: &ShapeReport| -> Vec<&ShapeReport> {
        r.references
            .iter()
            .filter(|u| s.region.is_none() || u.region == s.region)
            .filter(|u| u.kind != BOTH_SIDES || s.figures.bilateral)
            .filter(|u| u.kind != FACE_UNITS)
            .collect()
    };
    // An expression unit paired with the shape (a Face Unit is `faceunits`' reference).
    // A shape's own limits come from its expression-unit pair of the same action (an
    // expression unit or the Face Units sculpt it names is measured only as an ARKit
    // target's reference; another action's sculpt sets no limit); else the region's.
    let paired_unit = |name: &str| {
        r.pairs
            .iter()
            .filter(|p| p.shape == name && !p.face_unit && !p.another_action)
            .find_map(|p| r.references.iter().find(|u| u.name == p.unit && u.kind != FACE_UNITS))
    };
    let outside_similarity =
        |s: &Similarity| s.cosine < limits::COSINE || !(limits::RATIO.0..=limits::RATIO.1).contains(&s.ratio);
    let note = match gate {
        Gate::Visible => {
            for s in shapes.iter().copied() {
                checked += 1;
                let n = s.figures.surface.inverted_visible;
                if n > 0 {
                    let at = s.figures.inverted_visible_hm08.map_or(String::new(), |v| format!(" at hm08 {v}"));
                    failures.push((n as f64, format!("{}: {n} inverted visible triangles{at} (limit 0)", s.name)));
                }
            }
            "every shape: inverted visible-skin triangles = 0".to_string()
        }
        Gate::Inner => {
            if r.anatomy.sculpt {
                for s in shapes.iter().copied() {
                    let limit = match paired_unit(&s.name) {
                        Some(u) => u.figures.surface.inverted_inner,
                        None => refs_in(s).iter().map(|u| u.figures.surface.inverted_inner).max().unwrap_or(0),
                    };
                    checked += 1;
                    let n = s.figures.surface.inverted_inner;
                    if n > limit {
                        failures.push((
                            (n - limit) as f64,
                            format!("{}: {n} inverted inner triangles (sculpt limit {limit})", s.name),
                        ));
                    }
                }
            }
            "inner-surface inversions ≤ the paired unit's, else the most of the region's units".to_string()
        }
        Gate::Crease => {
            if r.anatomy.sculpt {
                for s in shapes.iter().copied() {
                    // The paired unit, else every unit of the shape's region.
                    let (refs, region) = match paired_unit(&s.name) {
                        Some(u) => (vec![u], Some(u.name.clone())),
                        None => (refs_in(s), s.region.clone()),
                    };
                    let max = refs.iter().map(|u| u.figures.surface.crease_max_deg).fold(0.0, f64::max);
                    let p999 = refs.iter().map(|u| u.figures.surface.crease_p999_deg).fold(0.0, f64::max);
                    let f = &s.figures.surface;
                    let where_ = region.as_deref().unwrap_or("any region");
                    checked += 1;
                    if f.crease_max_deg > max || f.crease_p999_deg > p999 {
                        failures.push((
                            f.crease_max_deg - max,
                            format!(
                                "{}: crease max {:.1}° p99.9 {:.1}° (sculpted {where_}: {max:.1}°, {p999:.1}°)",
                                s.name, f.crease_max_deg, f.crease_p999_deg
                            ),
                        ));
                    }
                }
            }
            "crease max and p99.9 ≤ the paired unit's, else the largest of the region's units".to_string()
        }
        Gate::Sculpt => {
            for p in r.pairs.iter().filter(|p| !p.face_unit && !p.another_action) {
                checked += 1;
                let s = &p.similarity;
                if s.cosine < p.min_cosine || !(limits::RATIO.0..=limits::RATIO.1).contains(&s.ratio) {
                    failures.push((
                        p.min_cosine - s.cosine,
                        format!(
                            "{} ~ {}: cosine {:.3}, ratio {:.2} (limits ≥ {}, {}–{}){}",
                            p.shape,
                            p.unit,
                            s.cosine,
                            s.ratio,
                            p.min_cosine,
                            limits::RATIO.0,
                            limits::RATIO.1,
                            p.sculptors.as_ref().map_or(String::new(), |(name, c)| format!(
                                "; the unit ~ the Face Units' {name}: {c:.2}"
                            ))
                        ),
                    ));
                }
            }
            let own: Vec<String> = r
                .pairs
                .iter()
                .filter(|p| !p.face_unit && !p.another_action && p.min_cosine != limits::COSINE)
                .map(|p| format!("{} ≥ {}", p.shape, p.min_cosine))
                .collect();
            let others = r.pairs.iter().filter(|p| !p.face_unit && p.another_action).count();
            let mut rule = format!("every AU–unit pair: cosine ≥ {}, magnitude ratio 0.67–1.5", limits::COSINE);
            if !own.is_empty() {
                rule += &format!(" ({})", own.join(", "));
            }
            if others > 0 {
                rule += &format!("; {others} pair(s) whose reference is another action not gated");
            }
            rule
        }
        Gate::FaceUnits => {
            // Checks failed per criterion: similarity, inner inversions, crease.
            let mut missed = [0usize; 3];
            for p in r.pairs.iter().filter(|p| p.face_unit) {
                let (Some(ours), Some(unit)) =
                    (r.shapes.iter().find(|s| s.name == p.shape), r.references.iter().find(|u| u.name == p.unit))
                else {
                    continue;
                };
                checked += 1;
                let (s, f, u) = (&p.similarity, &ours.figures.surface, &unit.figures.surface);
                let criteria = [
                    outside_similarity(s).then(|| format!("cosine {:.3}, ratio {:.2}", s.cosine, s.ratio)),
                    (f.inverted_inner > u.inverted_inner).then(|| {
                        format!("{} inverted inner triangles (sculpt {})", f.inverted_inner, u.inverted_inner)
                    }),
                    (f.crease_max_deg > u.crease_max_deg || f.crease_p999_deg > u.crease_p999_deg).then(|| {
                        format!(
                            "crease max {:.1}° p99.9 {:.1}° (sculpt {:.1}°, {:.1}°)",
                            f.crease_max_deg, f.crease_p999_deg, u.crease_max_deg, u.crease_p999_deg
                        )
                    }),
                ];
                for (n, c) in missed.iter_mut().zip(&criteria) {
                    *n += usize::from(c.is_some());
                }
                let why: Vec<String> = criteria.into_iter().flatten().collect();
                if !why.is_empty() {
                    // Worst first by the larger shortfall: cosine, or crease past the
                    // sculpt's in units of 90°.
                    let worst = (limits::COSINE - s.cosine).max((f.crease_max_deg - u.crease_max_deg) / 90.0);
                    failures.push((worst, format!("{} ~ {}: {}", p.shape, p.unit, why.join("; "))));
                }
            }
            let rule = "every ARKit target ~ the Face Units pack's shape: cosine ≥ 0.7, ratio 0.67–1.5, inner inversions and crease max, p99.9 ≤ the sculpt's";
            match missed {
                [0, 0, 0] => rule.to_string(),
                [similarity, inner, crease] => format!(
                    "{rule} (missed: similarity by {similarity}, inner inversions by {inner}, crease by {crease})"
                ),
            }
        }
        Gate::Blink => {
            for s in r.shapes.iter().filter(|s| blink.contains(&s.name)) {
                let sides: Vec<&str> = if s.name.ends_with("_L") {
                    vec!["L"]
                } else if s.name.ends_with("_R") {
                    vec!["R"]
                } else {
                    vec!["L", "R"]
                };
                for side in sides {
                    let Some(e) = s.figures.eyes.get(side) else { continue };
                    let Some(front) = e.gap_max_mm else { continue };
                    let oblique = e.gap_three_quarter_mm.unwrap_or(0.0);
                    let gap = front.max(oblique);
                    checked += 1;
                    if gap > limits::BLINK_GAP_MM || e.inside > 0 {
                        failures.push((gap, format!("{} eye {side}: lid gap up to {front:.2} mm in front, {oblique:.2} mm in three-quarter (limit {}), {} lid vertices inside the eyeball ({:.2} mm)", s.name, limits::BLINK_GAP_MM, e.inside, e.inside_depth_mm)));
                    }
                }
            }
            if blink.is_empty() {
                "n/a: the tables have no blink (AU45) or eyes-closed (AU43) Action Unit".to_string()
            } else {
                "the blink closes the lids to ≤ 0.5 mm across the rest opening, in front and three-quarter views, without lid vertices entering the eyeball".to_string()
            }
        }
        Gate::Corners => {
            for s in shapes.iter().copied() {
                for (side, e) in &s.figures.eyes {
                    let Some(m) = e.corner_motion_mm else { continue };
                    checked += 1;
                    if m > limits::CORNER_MM {
                        failures.push((
                            m,
                            format!("{} eye {side}: corner moves {m:.2} mm (limit {})", s.name, limits::CORNER_MM),
                        ));
                    }
                }
            }
            "every shape: both eye corners move ≤ 1 mm".to_string()
        }
        Gate::Neck => {
            if r.neck.vertices > 0 {
                checked = 1;
                let n = &r.neck;
                if n.max_turn_deg > limits::NECK_TURN_DEG || n.max_step_mm > limits::NECK_STEP_MM {
                    failures.push((
                        n.max_turn_deg,
                        format!(
                            "neck boundary: turns up to {:.1}° (limit {}), steps out of its plane up to {:.2} mm (limit {})",
                            n.max_turn_deg,
                            limits::NECK_TURN_DEG,
                            n.max_step_mm,
                            limits::NECK_STEP_MM
                        ),
                    ));
                }
            }
            "rest mesh: the boundary loop turns ≤ 30° at every vertex, steps out of its plane ≤ 1.5 mm".to_string()
        }
        Gate::Mouth => {
            // Placed teeth and tongue are measured through the lips' opening: a mouth
            // whose lip line is not found fails rather than going unmeasured.
            if r.anatomy.interior_placed && r.anatomy.interior && !r.anatomy.mouth {
                checked += 1;
                failures.push((
                    1.0,
                    "the lip line was not found (no margin between visible skin and the mouth's lining runs round the teeth from corner to corner)".to_string(),
                ));
            }
            for s in r.shapes.iter().filter(|s| s.kind != "clip" && r.anatomy.interior_placed) {
                let Some(m) = &s.figures.mouth else { continue };
                let f = &m.interior;
                if f.opening_mm2 < limits::OPENING_MM2 {
                    continue;
                }
                let pct = |x: f64| 100.0 * x;
                if OPEN_SMILES.contains(&s.name.as_str()) {
                    checked += 1;
                    if f.upper_teeth < limits::SMILE_UPPER_TEETH || f.tongue > limits::SMILE_TONGUE {
                        failures.push((
                            1.0 - f.upper_teeth + f.tongue,
                            format!(
                                "{}: upper teeth {:.0} % (at least {:.0} %), tongue {:.0} % (at most {:.0} %) of {:.0} mm²",
                                s.name,
                                pct(f.upper_teeth),
                                pct(limits::SMILE_UPPER_TEETH),
                                pct(f.tongue),
                                pct(limits::SMILE_TONGUE),
                                f.opening_mm2
                            ),
                        ));
                    }
                }
                if shows_tongue(&s.name) {
                    continue;
                }
                if let Some(above) = f.tongue_above_teeth_mm.filter(|&a| a > limits::TONGUE_ABOVE_TEETH_MM) {
                    failures.push((
                        above,
                        format!(
                            "{}: the tongue's top {above:.1} mm above the lower incisors' edge (at most {})",
                            s.name,
                            limits::TONGUE_ABOVE_TEETH_MM
                        ),
                    ));
                }
                if !OPEN_SMILES.contains(&s.name.as_str()) {
                    checked += 1;
                    if f.tongue > limits::TONGUE {
                        failures.push((
                            f.tongue,
                            format!(
                                "{}: tongue {:.0} % of {:.0} mm² (at most {:.0} %)",
                                s.name,
                                pct(f.tongue),
                                f.opening_mm2,
                                pct(limits::TONGUE)
                            ),
                        ));
                    }
                }
            }
            format!(
                "front view: {} show upper teeth over ≥ {:.0} % of the mouth's opening and tongue over ≤ {:.0} %; every other shape but the tongue's (AU19, tongueOut) shows tongue over ≤ {:.0} %, and none of them the tongue's top above the lower incisors' edge (openings ≥ {} mm²)",
                OPEN_SMILES.join(", "),
                100.0 * limits::SMILE_UPPER_TEETH,
                100.0 * limits::SMILE_TONGUE,
                100.0 * limits::TONGUE,
                limits::OPENING_MM2
            )
        }
    };
    let why = match gate {
        Gate::Inner | Gate::Crease | Gate::Sculpt | Gate::FaceUnits if !r.anatomy.sculpt => {
            "the sculpted units apply only to the built-in head's vertices"
        }
        Gate::FaceUnits => "no ARKit target (`--sets arkit`)",
        Gate::Corners if r.anatomy.eyes.is_empty() => "the mesh has no eye_L/eye_R part",
        Gate::Neck => "the skin has no open boundary",
        Gate::Mouth if !r.anatomy.interior_placed => {
            "the teeth and tongue are the mesh's own, which the rig does not place (no [mouth_interior], as in a fitted rig, or --keep-interior)"
        }
        Gate::Mouth => "the mesh has no teeth or tongue part",
        _ => "nothing to check",
    };
    let note = if checked == 0 && gate != Gate::Blink { format!("n/a: {why} ({note})") } else { note };
    gate_report(gate, checked, failures, note)
}
