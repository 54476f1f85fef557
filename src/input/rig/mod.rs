//! Stage 1b: the rig file, a human-readable TOML that places every muscle on a mesh.
//!
//! [`RigFile`] is the file as written (points given relative to mesh vertices, radii
//! as fractions of the muscle's length, left-side muscles mirrored to the right);
//! [`resolve`] checks it against a [`Mesh`](crate::input::mesh::Mesh) once and turns it into
//! a [`FaceModel`](crate::model::FaceModel) with explicit coordinates, which
//! evaluation never re-checks. The format is documented in `docs/RIG.md`.

mod resolve;

use std::collections::BTreeMap;

use serde::{Deserialize, Deserializer};

use crate::error::{Error, Result};
use crate::input::limits;
use crate::model::{Part, Pose};
pub(crate) use resolve::sized_point;
pub use resolve::{resolve, Points};

/// The built-in rig for the hm08 head, `assets/hm08.rig.toml`: the default, with the
/// documented extensions of docs/MODEL.md §2b, passing `facebake inspect`'s gates.
pub const BUILTIN_TOML: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/hm08.rig.toml"));

/// The seed rig, `assets/seed.rig.toml`: the paper's literal reading on the same head
/// (eq. 4 towards the centre, the seed's falloffs, three half-ellipses per eye).
pub const SEED_TOML: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/seed.rig.toml"));

/// The built-in rigs by the name `--rig` takes: `(name, origin, text)`.
pub const BUILTINS: [(&str, &str, &str); 2] =
    [("default", "assets/hm08.rig.toml", BUILTIN_TOML), ("seed", "assets/seed.rig.toml", SEED_TOML)];

/// The built-in rig called `name` (`default` or `seed`), as `(origin, text)`.
pub fn builtin_named(name: &str) -> Option<(&'static str, &'static str)> {
    BUILTINS.iter().find(|(n, _, _)| *n == name).map(|&(_, origin, text)| (origin, text))
}

/// How a rig names vertices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum VertexIds {
    /// Indices of MakeHuman's hm08 base mesh, mapped through the mesh's hm08 table
    /// (the built-in head has one; any other mesh is taken to be in hm08 order).
    Hm08,
    /// Indices of the loaded mesh.
    Mesh,
}

/// Where a muscle is defined: on the left (and mirrored to the right), on the
/// right (mirrored to the left), or once on the mid-plane.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub enum Side {
    /// Character's left (+X); mirrored to `_R`.
    L,
    /// Character's right (−X); mirrored to `_L`.
    R,
    /// A single, unpaired muscle.
    #[serde(rename = "mid")]
    Mid,
}

/// A point on the mesh: exactly one of `vertex`, `vertices`, `joint`, `sphere`, `xyz`, then
/// optionally moved along the (blended) vertex normal and by a fixed offset.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointSpec {
    /// One vertex.
    pub vertex: Option<u32>,
    /// A weighted blend of vertices `[[index, weight], …]`; weights are normalised.
    #[serde(default, deserialize_with = "weighted")]
    pub vertices: Option<Vec<(u32, f64)>>,
    /// A named joint of the mesh (the built-in head: `jaw_pivot`, `eye_L`, …).
    pub joint: Option<String>,
    /// The centre of the sphere fitted (least squares) to the vertices of this mesh
    /// group, e.g. `eye_L`: each character's own eyeball centre.
    pub sphere: Option<String>,
    /// Bare coordinates, mesh units.
    #[serde(default, deserialize_with = "exactly_opt")]
    pub xyz: Option<[f64; 3]>,
    /// Distance along the outward vertex normal, mesh units; negative = into the
    /// head (bone attachments). Default value: 0.
    #[serde(default)]
    pub normal_offset: f64,
    /// A fixed offset, mesh units. Default value: [0, 0, 0].
    #[serde(default, deserialize_with = "exactly")]
    pub offset: [f64; 3],
}

/// A Waters linear muscle (eqs. 1–3) as written in the rig.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinearSpec {
    /// Muscle kind id (facs.toml).
    pub muscle: String,
    /// Side the entry describes.
    pub side: Side,
    /// Bone attachment V1.
    pub v1: PointSpec,
    /// Skin attachment V2.
    pub v2: PointSpec,
    /// Zone half angle B, degrees, in (0, 180).
    pub half_angle_deg: f64,
    /// rs as a multiple of |V1V2|, > 0.
    pub rs: f64,
    /// rf as a multiple of |V1V2|, > rs.
    pub rf: f64,
    /// Length scale s as a multiple of |V1V2|, > 0. Default value: 1.
    #[serde(default = "one")]
    pub scale: f64,
    /// `seed` (eqs. 1–2 as written) or `feathered` (each cosine squared, so the zone's
    /// edges leave no crease; docs/MODEL.md §2b). Default value: `seed`.
    #[serde(default)]
    pub falloff: crate::model::Falloff,
    /// Vertex groups or masks the muscle may move. Default value: `["skin"]`.
    #[serde(default = "skin")]
    pub groups: Vec<String>,
}

/// An elliptical sphincter (eq. 4) as written in the rig.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SphincterSpec {
    /// Muscle kind id (facs.toml).
    pub muscle: String,
    /// Side the entry describes.
    pub side: Side,
    /// Centre O.
    pub centre: PointSpec,
    /// In-plane axis of lx (normalised; made orthogonal to nothing: give it exactly).
    #[serde(deserialize_with = "exactly")]
    pub x_axis: [f64; 3],
    /// In-plane axis of ly, orthogonal to `x_axis`.
    #[serde(deserialize_with = "exactly")]
    pub y_axis: [f64; 3],
    /// Semi-axis lx, mesh units, > 0; with `corners`, a multiple of half the
    /// corners' distance along `x_axis`.
    pub lx: f64,
    /// Semi-axis ly, mesh units, > 0.
    pub ly: f64,
    /// With `direction = "lid"`: two vertices (or points), the eye's inner and
    /// outer corners, that fit the ellipse to each character's own eye opening: the
    /// centre slides along `x_axis` to their midpoint, `lx` is taken in half their
    /// distance and `lid_line` from their mean height (docs/RIG.md). Default value:
    /// none.
    #[serde(default, deserialize_with = "exactly_opt")]
    pub corners: Option<[LidPoint; 2]>,
    /// With `direction = "lid"`: two vertices (or points), the middle of the upper
    /// and the lower lid margin; `ly` and `scale` are then multiples of the
    /// opening's height between them (along `y_axis`), so every character's lids
    /// reach and travel as far as its own eye is open (docs/RIG.md). Default value:
    /// none.
    #[serde(default, deserialize_with = "exactly_opt")]
    pub opening: Option<[LidPoint; 2]>,
    /// `whole`, `upper` or `lower` half. Default value: `whole`.
    #[serde(default = "whole")]
    pub part: Part,
    /// Signed distance range from the ellipse's plane along x̂ × ŷ that moves, mesh
    /// units, min < max.
    #[serde(deserialize_with = "exactly")]
    pub depth: [f64; 2],
    /// Length scale s as a multiple of ly, > 0. Default value: 1.
    #[serde(default = "one")]
    pub scale: f64,
    /// Core radius r0, mesh units, ≥ 0: within r0 of the centre (with `direction =
    /// "lid"`: of the lid line) the motion shrinks linearly to 0, so lips or lids
    /// cannot cross. Default value: 0 (literal eq. 4).
    #[serde(default)]
    pub core: f64,
    /// `plane` (towards O within the ellipse's plane), `centre` (straight towards
    /// O, OP/|OP| in 3-D) or `lid` (an eyelid: over the eyeball towards the lid
    /// line; docs/MODEL.md §2b). Default value: `plane`.
    #[serde(default)]
    pub direction: crate::model::Direction,
    /// `seed` (eq. 4's 1 − ρ) or `feathered` (smoothstep, no crease at the edge).
    /// Default value: `seed`.
    #[serde(default)]
    pub falloff: crate::model::Falloff,
    /// With `direction = "lid"`: the height (along `y_axis`, mesh units, from the
    /// centre, or with `corners` from the corners' mean height) of the line where
    /// the lids meet, at the eye's corners; the halves split there. Default value: 0.
    #[serde(default)]
    pub lid_line: f64,
    /// With `direction = "lid"`: how far the lid line sags below `lid_line` in the
    /// middle of the eye (an arc through the corners), mesh units. Default value: 0.
    #[serde(default)]
    pub lid_sag: f64,
    /// With `direction = "lid"`: how far past the lid line each half aims, mesh
    /// units (upper below, lower above), so closed lids press together; they still
    /// split at the lid line. Default value: 0.
    #[serde(default)]
    pub press: f64,
    /// With `direction = "lid"`: the press fades towards the corners, scaled by
    /// min(1, √(1 − (Px/lx)²) / press_fade), within 0–1; 0 keeps it whole.
    /// Default value: 0.
    #[serde(default)]
    pub press_fade: f64,
    /// With `direction = "lid"` and a `press_fade`: the faded share is raised to
    /// this power, within 1–4 (2 with a fade of 1: the aim is a parabola through the
    /// corners, like the other lid's margin). Default value: 1.
    #[serde(default = "one")]
    pub press_power: f64,
    /// Forward component: the motion gains `protrude` times its length out of the
    /// face (x̂ × ŷ), within ±4; negative rolls inwards (docs/MODEL.md §11a).
    /// Default value: 0.
    #[serde(default)]
    pub protrude: f64,
    /// The motion reversed: contraction moves points away from the centre (or the
    /// lid line), e.g. the levator palpebrae superioris on the upper lid's surface
    /// (docs/MODEL.md §11a). Default value: false.
    #[serde(default)]
    pub opens: bool,
    /// With `direction = "lid"` and `corners`: per corner (in `corners`' order),
    /// how far the lid's stations on its side wrap round the eyeball, 0–1 — a
    /// point's Px is scaled by (ρ/r)^wrap, ρ the corner's radius about `y_axis`
    /// through the centre and r the point's, so the skin in front of that corner
    /// closes with the lid (docs/MODEL.md §2c). Default value: `[0, 0]` (Px in the
    /// plane).
    #[serde(default, deserialize_with = "exactly")]
    pub wrap: [f64; 2],
    /// With `direction = "lid"` and `corners`: x̂ and ŷ turn about x̂ × ŷ until the
    /// corners lie on one line along x̂, so the lid line runs through both corners
    /// of each character's eye whatever its canthal tilt (docs/MODEL.md §2d).
    /// Default value: false (the axes as written).
    #[serde(default)]
    pub corner_tilt: bool,
    /// With `corner_tilt`: the share of the corners' tilt the axes turn by, 0–1
    /// (docs/MODEL.md §2d "The lower lid takes half the tilt"). Default value: 1.
    #[serde(default = "one")]
    pub tilt_share: f64,
    /// With `direction = "lid"` and `corners`: the falloff beside the outer corner
    /// measured on the mesh, in edge rings from the zone's edge, 0 to 20 (docs/MODEL.md
    /// §2d "The hood beside the outer corner"): on the outer corner's side, the
    /// vertices within that many edges of the zone's edge, inside it and past it,
    /// relax to the harmonic blend of the weights round them (never below their
    /// own), so the lid's motion fades out over that many rings past the edge.
    /// Default value: 0 (the ellipse's falloff alone).
    #[serde(default)]
    pub edge_rings: u32,
    /// With `direction = "lid"` and `corners`: the lid's margin on the mesh (its
    /// row nearest the lid line, from corner to corner) reaches the aim beside the
    /// inner corner (the side of the centre away from the outer corner): each
    /// margin vertex there whose falloff would move it, at k = 1, less than
    /// `margin_reach` times its way to the aim gets the falloff that does while the
    /// lid closes, and the lid within 2 edge rings of it follows; within 0–4
    /// (docs/MODEL.md §2d "A margin that does not taper into the corner").
    /// Default value: 0 (the ellipse's falloff alone).
    #[serde(default)]
    pub margin_reach: f64,
    /// Vertex groups or masks the sphincter may move. Default value: `["skin"]`.
    #[serde(default = "skin")]
    pub groups: Vec<String>,
}

/// The jaw (eq. 5) as written in the rig.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JawSpec {
    /// A point on the axis through the two jaw joints, on the mid-plane.
    pub pivot: PointSpec,
    /// Axis direction towards the character's left. Default value: [1, 0, 0].
    #[serde(default = "x_axis", deserialize_with = "exactly")]
    pub axis: [f64; 3],
    /// Half-width of the mouth l, mesh units, > 0.
    pub l: f64,
    /// Half-width of the jaw L, mesh units, > l.
    #[serde(rename = "L")]
    pub big_l: f64,
    /// Weight map giving each skin vertex's membership of the lower face (the
    /// built-in rig: `jaw_region`, derived from MakeHuman's `mouth-open` unit); absent = weight 1 for
    /// every vertex of `groups`.
    pub weight_map: Option<String>,
    /// Weights below this are left out (and those at or above it are kept as they
    /// are). Default value: 0.
    #[serde(default)]
    pub min_weight: f64,
    /// Groups or masks that follow the jaw. Default value: `["skin"]`.
    #[serde(default = "skin")]
    pub groups: Vec<String>,
    /// Groups that rotate rigidly by θ. Default value: `[]`.
    #[serde(default)]
    pub rigid_groups: Vec<String>,
    /// Rigid groups (the tongue) that keep level as the jaw opens: before the jaw
    /// turns them they turn back by `level` · θ about the axis through their
    /// frontmost point (docs/MODEL.md §3c). Default value: `[]`.
    #[serde(default)]
    pub level_groups: Vec<String>,
    /// The share of the jaw's turn `level_groups` turn back by, 0–1. Default value: 0.
    #[serde(default)]
    pub level: f64,
    /// For meshes without a weight map: `[full, none]` heights (mesh-unit y); skin at
    /// or below `full` follows the jaw fully, at or above `none` not at all, linearly
    /// between (e.g. `full` just under the lower lip, `none` at the mouth line).
    /// Multiplies the weight map when both are given. Default value: none.
    #[serde(default, deserialize_with = "exactly_opt")]
    pub height_band: Option<[f64; 2]>,
    /// Smooth the region weights this many times over the mesh's edges (each pass
    /// replaces a weight strictly between 0 and 1 by the mean of itself and its
    /// neighbours; 0 and 1 stay), so the jaw's falloff is monotone and folds no skin
    /// (docs/MODEL.md §3b). At most 200. Default value: 0.
    #[serde(default)]
    pub smooth: u32,
    /// Measure eq. (5)'s d from this point instead of laterally from the mid-plane.
    /// Default value: none (lateral distance).
    pub d_origin: Option<PointSpec>,
    /// The lips' seal (ARKit's `mouthClose`, docs/MODEL.md §11b): the box about the
    /// mouth in the frontal plane within which the lips can stay together while the
    /// jaw opens. Default value: none.
    pub seal: Option<SealSpec>,
    /// Skin above the lips that keeps still as the jaw opens, whatever the weight
    /// map says (docs/MODEL.md §3b "The upper lip and the nose keep still"): the
    /// region leaves out every vertex within `lx` across of `centre` and more than
    /// `dy` above it, before smoothing. Default value: none.
    pub still_above: Option<StillAboveSpec>,
    /// The region's edge below a point spreads over more of the mesh before
    /// smoothing (docs/MODEL.md §3b "Under the chin"): weights 0 below `below`
    /// within `rings` edges of the region take part in the smoothing, so the falloff
    /// into the neck is that many rings longer. Default value: none.
    pub spread: Option<SpreadSpec>,
}

/// Where the jaw's region spreads into the skin round it ([`JawSpec::spread`]).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpreadSpec {
    /// Only skin lower than this point (along the frame's up) spreads.
    pub below: PointSpec,
    /// How many edge rings past the region's edge, 1 to 20.
    pub rings: u32,
}

/// Where the skin above the lips stays out of the jaw's region
/// ([`JawSpec::still_above`]); mesh units, sized like the other lengths.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StillAboveSpec {
    /// The lips' meeting point on the mid-plane.
    pub centre: PointSpec,
    /// Half-width, > 0.
    pub lx: f64,
    /// Height above `centre` where the still skin begins, ≥ 0.
    pub dy: f64,
    /// Distance over which the region's weights fade to 0 towards the still skin
    /// (a smoothstep in the distance from the box, after smoothing), ≥ 0; 0 keeps
    /// the box's edge sharp. Default value: 0.
    #[serde(default)]
    pub feather: f64,
}

/// Where the lips hold together against the jaw ([`JawSpec::seal`]): weight 1
/// within `lx/2` across and `ly/2` up and down of `centre`, falling smoothly to 0
/// at `lx` and `ly` (mesh units, sized like the other lengths).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SealSpec {
    /// The lips' meeting point on the mid-plane.
    pub centre: PointSpec,
    /// Half-width, > 0.
    pub lx: f64,
    /// Half-height, > 0.
    pub ly: f64,
}

/// A geometric shape that is not a muscle (cheek puff, tongue out; docs/MODEL.md
/// §11c), as written in the rig.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BulgeSpec {
    /// Kind id (facs.toml, `model = "bulge"`).
    pub muscle: String,
    /// Side the entry describes.
    pub side: Side,
    /// Centre C, where the motion is largest.
    pub centre: PointSpec,
    /// Radius of the zone, mesh units, > 0.
    pub radius: f64,
    /// Motion at C for k = 1, mesh units, > 0.
    pub scale: f64,
    /// Direction of the motion (normalised): absent = away from C (a puff).
    #[serde(default, deserialize_with = "exactly_opt")]
    pub axis: Option<[f64; 3]>,
    /// Vertex groups or masks it may move. Default value: `["skin"]`.
    #[serde(default = "skin")]
    pub groups: Vec<String>,
}

/// An eyeball that turns with gaze, as written in the rig (mirrored like the
/// muscles: `side = "L"` also makes the right eye, with `_L` names in `centre`'s
/// joint and in `groups` read as `_R`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EyeSpec {
    /// `L` or `R`: the eye the entry describes.
    pub side: Side,
    /// Centre of rotation (the eye joint).
    pub centre: PointSpec,
    /// The groups that turn with it (eyeball, cornea).
    pub groups: Vec<String>,
}

/// A named vertex mask: the vertices of `groups` whose `weight_map` value lies in
/// [min, max).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaskSpec {
    /// Name usable in `groups` lists.
    pub name: String,
    /// Groups it selects from.
    pub groups: Vec<String>,
    /// Weight map it thresholds.
    pub weight_map: String,
    /// Lower bound, inclusive. Default value: −∞.
    #[serde(default = "neg_inf")]
    pub min: f64,
    /// Upper bound, exclusive. Default value: +∞.
    #[serde(default = "pos_inf")]
    pub max: f64,
}

/// Two joints whose distance sizes a rig ([`RigFile::size_by`]).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SizeBy {
    /// The two joints, e.g. `["eye_L", "eye_R"]`.
    #[serde(deserialize_with = "exactly")]
    pub joints: [String; 2],
    /// Their distance on the head the rig was written for, mesh units, > 0.
    pub reference: f64,
}

/// Muscles a rig adds to an Action Unit's recipe in the FACS tables (docs/RIG.md
/// "Action Units"): the tables stay the paper's, the rig reads the AU more fully.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActionUnitSpec {
    /// The AU, a number of the FACS tables.
    pub au: u32,
    /// Muscle kind → the contraction it adds at the AU's weight 1.
    pub add: BTreeMap<String, f64>,
}

/// A muscle that recruits others (docs/RIG.md "Recruited muscles"): each instance
/// of `muscle` contracted by k also contracts the same side's instance of every
/// kind in `add` (or its one mid-plane instance) by share · k.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecruitSpec {
    /// The recruiting muscle kind.
    pub muscle: String,
    /// Recruited muscle kind → its share of the recruiting muscle's contraction, 0–1.
    pub add: BTreeMap<String, f64>,
}

/// A per-vertex weight map given in the rig (a fitted rig carries MakeHuman's
/// `jaw_region` this way, docs/FIT.md): `[vertex, weight]` pairs, every vertex not
/// listed 0. A map of the rig wins over the mesh's map of the same name.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WeightMapSpec {
    /// Name usable in `weight_map` fields.
    pub name: String,
    /// `[vertex, weight]` pairs (vertex ids as `vertex_ids`).
    #[serde(deserialize_with = "weighted")]
    pub values: Option<Vec<(u32, f64)>>,
}

/// How a fitted rig was registered onto its mesh (`facebake fit`, docs/FIT.md):
/// shown by `inspect` beside its gates.
#[derive(Debug, Clone, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct RegistrationSpec {
    /// The mesh the rig was fitted to.
    pub mesh: String,
    /// Root mean square distance of the landmarks after the fit, mm.
    pub landmark_rms_mm: f64,
    /// Root mean square distance of the fitted template's face to the mesh, mm.
    pub surface_rms_mm: f64,
    /// Per face region, the root mean square distance to the mesh, mm.
    pub regions_mm: BTreeMap<String, f64>,
    /// Regions whose residual is over the report's bound.
    pub poor_regions: Vec<String>,
    /// Parts of the template the mesh has no counterpart for, and what was left out.
    pub missing: Vec<String>,
}

/// One of a lid's pair (`corners`, `opening`): a vertex id (as `vertex_ids`), or a
/// point `[x, y, z]` in mesh units (a fitted rig's, on the surface between vertices).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LidPoint {
    /// A vertex.
    Vertex(u32),
    /// A point.
    Xyz([f64; 3]),
}

impl<'de> Deserialize<'de> for LidPoint {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<LidPoint, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Vertex(u32),
            Xyz(Vec<f64>),
        }
        match Raw::deserialize(d)? {
            Raw::Vertex(v) => Ok(LidPoint::Vertex(v)),
            Raw::Xyz(p) => {
                let len = p.len();
                let p: [f64; 3] = p.try_into().map_err(|_| serde::de::Error::invalid_length(len, &"3 coordinates"))?;
                Ok(LidPoint::Xyz(p))
            }
        }
    }
}

/// A rig file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigFile {
    /// Always `facebake-rig-1`.
    pub format: String,
    /// Rig name.
    pub name: String,
    /// How vertex indices are meant.
    pub vertex_ids: VertexIds,
    /// Sizes the rig's absolute lengths to the face: every sphincter length (lx, ly,
    /// depth, core, lid_line, lid_sag), every point offset (normal_offset, offset)
    /// and the jaw's l and L are multiplied by the distance between two joints over
    /// `reference` (the built-in rig: the eye joints, 0.6155 dm apart on the built-in
    /// head), so the eyelids of a child or a broad face fit its eyes. Default value:
    /// none (lengths as written).
    #[serde(default)]
    pub size_by: Option<SizeBy>,
    /// Vertex masks.
    #[serde(default, rename = "mask")]
    pub masks: Vec<MaskSpec>,
    /// Linear muscles.
    #[serde(default, rename = "linear")]
    pub linear: Vec<LinearSpec>,
    /// Sphincters.
    #[serde(default, rename = "sphincter")]
    pub sphincters: Vec<SphincterSpec>,
    /// Geometric shapes.
    #[serde(default, rename = "bulge")]
    pub bulges: Vec<BulgeSpec>,
    /// The jaw.
    pub jaw: Option<JawSpec>,
    /// Eyeballs that turn with gaze. Default value: none.
    #[serde(default, rename = "eye")]
    pub eyes: Vec<EyeSpec>,
    /// Muscles added to Action Units' recipes. Default value: none.
    #[serde(default, rename = "action_unit")]
    pub action_units: Vec<ActionUnitSpec>,
    /// Muscles that recruit others as they contract. Default value: none.
    #[serde(default, rename = "recruit")]
    pub recruits: Vec<RecruitSpec>,
    /// `false`: every `L` or `R` entry places that side's instance only, nothing is
    /// mirrored (a fitted rig on a mesh that is not symmetric). Default value: true.
    #[serde(default = "yes")]
    pub mirror: bool,
    /// The mesh's groups under the names the rig uses, `{ skin = "Head", eye_L =
    /// "EyeL" }`: each named mesh group is renamed before the rig resolves (and for
    /// every command that reads parts by name). Default value: none.
    #[serde(default)]
    pub group_names: BTreeMap<String, String>,
    /// Weight maps given in the rig. Default value: none.
    #[serde(default, rename = "weight_map")]
    pub weight_maps: Vec<WeightMapSpec>,
    /// How a fitted rig was registered onto its mesh. Default value: none.
    #[serde(default)]
    pub registration: Option<RegistrationSpec>,
    /// Where the teeth and tongue are placed against the lips before the rig is
    /// resolved (docs/MODEL.md "The mouth's interior"). Default value: none (as in
    /// the mesh).
    pub mouth_interior: Option<MouthInteriorSpec>,
    /// The head's up and front in mesh space, for the motions the model takes along
    /// them (the jaw's sideways turn and thrust, gaze, the lips' seal). Default
    /// value: +Y up, +Z front.
    pub frame: Option<FrameSpec>,
}

/// The head's directions in mesh space ([`RigFile::frame`]); the character's left
/// is up × front.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameSpec {
    /// Up, towards the top of the head.
    #[serde(deserialize_with = "exactly")]
    pub up: [f64; 3],
    /// Front, the way the face looks.
    #[serde(deserialize_with = "exactly")]
    pub front: [f64; 3],
}

/// The placement of the teeth (`teeth_upper`, `teeth_lower`) and the tongue
/// (`tongue`) against the lips ([`RigFile::mouth_interior`]); lengths in mesh
/// units, sized like the other lengths. A part the mesh lacks is left out.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MouthInteriorSpec {
    /// The lips' meeting point on the mid-plane.
    pub lips: PointSpec,
    /// The upper incisors' edge this far below `lips` (the incisors the lips show
    /// when they part), ≥ 0.
    pub incisal_display: f64,
    /// The lower incisors' edge this far above the upper incisors' edge, ≥ 0.
    pub overbite: f64,
    /// The lower incisors' edge this far behind the upper incisors' edge, ≥ 0.
    pub overjet: f64,
    /// The tongue's tip this far behind the lower incisors' edge, ≥ 0.
    pub tongue_behind: f64,
    /// The tongue's top this far below the lower incisors' edge: its height is
    /// scaled about its lowest point to fit (never stretched), ≥ 0.
    pub tongue_below: f64,
}

/// `[T; N]` from a list of exactly N items: serde's own arrays stop reading after N,
/// so a TOML list with more (`corners = [7796, 7755, 1]`) would load silently.
fn exactly<'de, D: Deserializer<'de>, T: Deserialize<'de>, const N: usize>(
    d: D,
) -> std::result::Result<[T; N], D::Error> {
    let items = Vec::<T>::deserialize(d)?;
    let len = items.len();
    items.try_into().map_err(|_| serde::de::Error::invalid_length(len, &format!("{N} items").as_str()))
}

/// `[[index, weight], …]`, each pair exactly two items (serde's tuples, like its
/// arrays, would leave a third unread).
fn weighted<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<Option<Vec<(u32, f64)>>, D::Error> {
    struct Pair(u32, f64);
    impl<'de> Deserialize<'de> for Pair {
        fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Pair, D::Error> {
            struct Visit;
            impl<'de> serde::de::Visitor<'de> for Visit {
                type Value = Pair;
                fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                    f.write_str("[vertex index, weight]")
                }
                fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> std::result::Result<Pair, A::Error> {
                    let invalid = |n| serde::de::Error::invalid_length(n, &self);
                    let vertex = seq.next_element()?.ok_or_else(|| invalid(0))?;
                    let weight = seq.next_element()?.ok_or_else(|| invalid(1))?;
                    match seq.next_element::<serde::de::IgnoredAny>()? {
                        None => Ok(Pair(vertex, weight)),
                        Some(_) => Err(invalid(3)),
                    }
                }
            }
            d.deserialize_seq(Visit)
        }
    }
    Ok(Some(Vec::<Pair>::deserialize(d)?.into_iter().map(|Pair(v, w)| (v, w)).collect()))
}

/// [`exactly`] for an optional field.
fn exactly_opt<'de, D: Deserializer<'de>, T: Deserialize<'de>, const N: usize>(
    d: D,
) -> std::result::Result<Option<[T; N]>, D::Error> {
    exactly(d).map(Some)
}

fn one() -> f64 {
    1.0
}
fn yes() -> bool {
    true
}
fn skin() -> Vec<String> {
    vec!["skin".into()]
}
fn whole() -> Part {
    Part::Whole
}
fn x_axis() -> [f64; 3] {
    [1.0, 0.0, 0.0]
}
fn neg_inf() -> f64 {
    f64::NEG_INFINITY
}
fn pos_inf() -> f64 {
    f64::INFINITY
}

impl RigFile {
    /// Parses a rig; `origin` names the file in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<RigFile> {
        let rig: RigFile = crate::input::parse_toml(text, origin, "facebake-rig-1", |r: &RigFile| &r.format)?;
        rig.check_numbers(origin)?;
        Ok(rig)
    }

    /// Every number finite and within [`limits`]: lengths and coordinates within
    /// ±[`MAX_COORDINATE`](limits::MAX_COORDINATE) mesh units, multiples of a
    /// muscle's length up to [`MAX_RELATIVE`](limits::MAX_RELATIVE), angles in
    /// (0°, 180°). Relations between them (rs < rf, l < L) are checked on resolve.
    fn check_numbers(&self, origin: &str) -> Result<()> {
        use limits::{MAX_COORDINATE as C, MAX_RELATIVE as R};
        let n = |field: String, v: f64, range: std::ops::RangeInclusive<f64>| limits::number(origin, &field, v, range);
        let coords = |field: String, v: &[f64]| v.iter().try_for_each(|&x| n(field.clone(), x, -C..=C).map(|_| ()));
        let point = |at: String, p: &PointSpec| -> Result<()> {
            for (i, (_, w)) in p.vertices.iter().flatten().enumerate() {
                n(format!("{at}.vertices[{i}] weight"), *w, 0.0..=C)?;
            }
            coords(format!("{at}.xyz"), p.xyz.as_ref().map_or(&[][..], |x| &x[..]))?;
            n(format!("{at}.normal_offset"), p.normal_offset, -C..=C)?;
            coords(format!("{at}.offset"), &p.offset)
        };
        for (i, m) in self.linear.iter().enumerate() {
            let at = format!("linear[{i}] ({})", m.muscle);
            point(format!("{at}.v1"), &m.v1)?;
            point(format!("{at}.v2"), &m.v2)?;
            limits::positive(origin, &format!("{at}.half_angle_deg"), m.half_angle_deg, 180.0)?;
            for (f, v) in [("rs", m.rs), ("rf", m.rf), ("scale", m.scale)] {
                limits::positive(origin, &format!("{at}.{f}"), v, R)?;
            }
        }
        for (i, m) in self.sphincters.iter().enumerate() {
            let at = format!("sphincter[{i}] ({})", m.muscle);
            point(format!("{at}.centre"), &m.centre)?;
            coords(format!("{at}.x_axis"), &m.x_axis)?;
            coords(format!("{at}.y_axis"), &m.y_axis)?;
            coords(format!("{at}.depth"), &m.depth)?;
            for (f, v) in [("lx", m.lx), ("ly", m.ly)] {
                limits::positive(origin, &format!("{at}.{f}"), v, C)?;
            }
            limits::positive(origin, &format!("{at}.scale"), m.scale, R)?;
            n(format!("{at}.core"), m.core, 0.0..=C)?;
            n(format!("{at}.lid_line"), m.lid_line, -C..=C)?;
            n(format!("{at}.lid_sag"), m.lid_sag, -C..=C)?;
            n(format!("{at}.press"), m.press, 0.0..=C)?;
            n(format!("{at}.press_fade"), m.press_fade, 0.0..=1.0)?;
            n(format!("{at}.press_power"), m.press_power, 1.0..=4.0)?;
            n(format!("{at}.tilt_share"), m.tilt_share, 0.0..=1.0)?;
            for (corner, w) in ["inner", "outer"].iter().zip(m.wrap) {
                n(format!("{at}.wrap ({corner} corner)"), w, 0.0..=1.0)?;
            }
            n(format!("{at}.protrude"), m.protrude, -4.0..=4.0)?;
        }
        for (i, b) in self.bulges.iter().enumerate() {
            let at = format!("bulge[{i}] ({})", b.muscle);
            point(format!("{at}.centre"), &b.centre)?;
            limits::positive(origin, &format!("{at}.radius"), b.radius, C)?;
            limits::positive(origin, &format!("{at}.scale"), b.scale, C)?;
            coords(format!("{at}.axis"), b.axis.as_ref().map_or(&[][..], |a| &a[..]))?;
        }
        for (i, e) in self.eyes.iter().enumerate() {
            point(format!("eye[{i}].centre"), &e.centre)?;
        }
        for (i, a) in self.action_units.iter().enumerate() {
            for (kind, &k) in &a.add {
                n(
                    format!("action_unit[{i}] (AU{}).add.{kind}", a.au),
                    k,
                    -Pose::MAX_CONTRACTION..=Pose::MAX_CONTRACTION,
                )?;
            }
        }
        if let Some(j) = &self.jaw {
            point("jaw.pivot".into(), &j.pivot)?;
            if let Some(d) = &j.d_origin {
                point("jaw.d_origin".into(), d)?;
            }
            if let Some(seal) = &j.seal {
                point("jaw.seal.centre".into(), &seal.centre)?;
                limits::positive(origin, "jaw.seal.lx", seal.lx, C)?;
                limits::positive(origin, "jaw.seal.ly", seal.ly, C)?;
            }
            if let Some(still) = &j.still_above {
                point("jaw.still_above.centre".into(), &still.centre)?;
                limits::positive(origin, "jaw.still_above.lx", still.lx, C)?;
                n("jaw.still_above.dy".into(), still.dy, 0.0..=C)?;
                n("jaw.still_above.feather".into(), still.feather, 0.0..=C)?;
            }
            if let Some(spread) = &j.spread {
                point("jaw.spread.below".into(), &spread.below)?;
            }
            coords("jaw.axis".into(), &j.axis)?;
            limits::positive(origin, "jaw.l", j.l, C)?;
            limits::positive(origin, "jaw.L", j.big_l, C)?;
            n("jaw.min_weight".into(), j.min_weight, -C..=C)?;
            coords("jaw.height_band".into(), j.height_band.as_ref().map_or(&[][..], |b| &b[..]))?;
        }
        for (i, m) in self.weight_maps.iter().enumerate() {
            for (j, (_, w)) in m.values.iter().flatten().enumerate() {
                n(format!("weight_map[{i}] ({}).values[{j}] weight", m.name), *w, -C..=C)?;
            }
        }
        if let Some(m) = &self.mouth_interior {
            point("mouth_interior.lips".into(), &m.lips)?;
            for (f, v) in [
                ("incisal_display", m.incisal_display),
                ("overbite", m.overbite),
                ("overjet", m.overjet),
                ("tongue_behind", m.tongue_behind),
                ("tongue_below", m.tongue_below),
            ] {
                n(format!("mouth_interior.{f}"), v, 0.0..=C)?;
            }
        }
        if let Some(by) = &self.size_by {
            limits::positive(origin, "size_by.reference", by.reference, C)?;
        }
        for (i, m) in self.masks.iter().enumerate() {
            if m.min.is_nan() || m.max.is_nan() {
                return Err(Error::input(origin, format!("mask[{i}] `{}`: min and max must be numbers", m.name)));
            }
        }
        Ok(())
    }

    /// Renames `mesh`'s groups by [`RigFile::group_names`] (read from `origin`); a
    /// named group the mesh lacks is an error.
    pub fn name_groups(&self, mesh: &mut crate::input::mesh::Mesh, origin: &str) -> Result<()> {
        for (rig_name, mesh_name) in &self.group_names {
            let g = mesh.groups.iter_mut().find(|g| &g.name == mesh_name).ok_or_else(|| {
                Error::input(origin, format!("group_names.{rig_name}: the mesh has no group `{mesh_name}`"))
            })?;
            g.name = rig_name.clone();
        }
        Ok(())
    }

    /// The built-in default hm08 rig.
    pub fn builtin() -> RigFile {
        RigFile::from_toml(BUILTIN_TOML, "assets/hm08.rig.toml").expect("built-in rig parses")
    }

    /// The built-in seed rig (the paper's literal reading).
    pub fn seed() -> RigFile {
        RigFile::from_toml(SEED_TOML, "assets/seed.rig.toml").expect("seed rig parses")
    }
}
