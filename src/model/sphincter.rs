//! The elliptical sphincter, seed eq. (4) (orbicularis oculi, orbicularis oris).
//!
//! An ellipse with centre O and semi-axes lx, ly lies in the plane spanned by the
//! unit axes x̂, ŷ. A point P inside it, with plane coordinates (Px, Py), moves
//! towards O:
//!
//! ```text
//! OP' = OP − 2k · s · [1 − √((Px/lx)² + (Py/ly)²)] · OP/|OP|          (4)
//! ```
//!
//! Reconstructions (docs/MODEL.md §2): the motion is taken within the ellipse's
//! plane (OP is projected onto it), points farther from the plane than the depth
//! limits do not move, a half ellipse keeps only Py ≥ 0 (upper) or Py ≤ 0 (lower),
//! and s is a per-muscle length scale (s = 1 mesh unit is the literal formula).
//!
//! Extensions beside the seed (docs/MODEL.md §2b), each chosen per muscle in the rig
//! and each still linear in k: [`Direction::Lid`] closes an eyelid towards the lid
//! line over the eyeball instead of pulling it towards O (linear on each sign of k:
//! at k < 0 it moves as its opening twin, [`Sphincter::is_odd`]), and [`Falloff::Feathered`]
//! replaces the falloff t = 1 − ρ by smoothstep(t) so the zone's edge leaves no
//! crease.

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Which part of the ellipse acts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Part {
    /// The whole ellipse.
    Whole,
    /// The half with Py ≥ 0 (upper eyelid).
    Upper,
    /// The half with Py ≤ 0 (lower eyelid).
    Lower,
}

/// A resolved sphincter. All lengths in mesh units.
#[derive(Debug, Clone, Serialize)]
pub struct Sphincter {
    /// Centre O.
    pub centre: DVec3,
    /// Unit in-plane axis of the semi-axis lx.
    pub x_axis: DVec3,
    /// Unit in-plane axis of the semi-axis ly, orthogonal to `x_axis`.
    pub y_axis: DVec3,
    /// Semi-axis along `x_axis`, > 0.
    pub lx: f64,
    /// Semi-axis along `y_axis`, > 0.
    pub ly: f64,
    /// Which part acts.
    pub part: Part,
    /// Signed distance range from the plane along x̂ × ŷ that the sphincter moves.
    pub depth: [f64; 2],
    /// Length scale s: a point at O's side of the ellipse moves 2·k·s at ρ = 0.
    pub scale: f64,
    /// Core radius r0 (an option beside the seed): within r0 of the centre, in the
    /// plane, the motion is scaled by |OP|/r0 so points cannot pass through O while
    /// the model stays linear in k; for [`Direction::Lid`], within r0 of the lid
    /// line, scaled by the distance from it over r0. 0 = off, the literal eq. (4).
    pub core: f64,
    /// Direction of the motion: within the plane (the reconstruction, default),
    /// straight towards O (OP/|OP| read in 3-D), or over the eyeball towards the lid
    /// line (an extension for eyelids).
    pub direction: Direction,
    /// Profile of the falloff: eq. (4)'s 1 − ρ, or feathered (smooth at the edge).
    pub falloff: Falloff,
    /// For [`Direction::Lid`]: Py of the line where the lids meet at the eye's
    /// corners, mesh units (the halves split along the lid line; O stays the
    /// eyeball's centre, the axis of the slide).
    /// 0 for the other directions.
    pub lid_line: f64,
    /// For [`Direction::Lid`]: how far the lid line sags below `lid_line` in the
    /// middle of the eye (Px = 0), mesh units; see [`Sphincter::lid_line_at`].
    pub lid_sag: f64,
    /// For [`Direction::Lid`]: how far past the lid line each half aims, mesh units
    /// (the upper lid below it, the lower above it), so that closed lids press
    /// together; the halves still split at the lid line.
    pub press: f64,
    /// For [`Direction::Lid`]: the press fades towards the eye's corners, scaled by
    /// min(1, a / `press_fade`) where a = √(1 − (Px/lx)²) is the lid's arc (1 in the
    /// middle, 0 at Px = ±lx); 0 keeps the press whole along the lid.
    pub press_fade: f64,
    /// For [`Direction::Lid`]: the faded share is raised to this power, so the press
    /// can follow the other lid's margin: 1 is the fade as written, 2 with a fade of
    /// 1 makes the aim a parabola through the corners, press·(1 − (Px/lx)²)
    /// (docs/MODEL.md §2d).
    pub press_power: f64,
    /// Forward component (an extension for the lips, docs/MODEL.md §11a): the motion
    /// gains `protrude` times its own length along the plane normal x̂ × ŷ (out of
    /// the face), so the lips push out as they gather (pucker, funnel) or roll in
    /// with a negative value (suck). 0 = off.
    pub protrude: f64,
    /// The motion reversed (an extension, docs/MODEL.md §11a): contraction k moves
    /// a point away from O or the lid line — the levator palpebrae superioris
    /// lifting the upper lid back over the eyeball, on the lid part's own surface.
    /// For the plane, centre and vertical directions it moves as −k would; for
    /// [`Direction::Lid`] the point turns about x̂ through O by the angle the
    /// closing would turn it, the other way, so it slides up its own circle over
    /// the eyeball (docs/MODEL.md §2d), with `protrude` out of the face; at k < 0
    /// it moves as the closing lid at |k| (and a closing lid at k < 0 as the
    /// opening one).
    pub opens: bool,
    /// For [`Direction::Lid`] (an extension, docs/MODEL.md §2c): the lid's stations
    /// wrap round the eyeball. Per side of O (`[Px < 0, Px ≥ 0]`), the radius ρ of
    /// that side's eye corner about ŷ through O (in the x̂, n̂ plane) and the wrap
    /// w ∈ [0, 1]: a point at radius r is read at Px·(ρ/r)^w — with w = 1 at its
    /// angle about ŷ, on the corner's circle — so skin in front of a corner moves
    /// with the lid and the corner's deep pocket behind it does not. `None`: Px in
    /// the plane.
    pub wrap: Option<[(f64, f64); 2]>,
}

/// The profile of a muscle's falloff towards its zone's edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Falloff {
    /// The seed's equations as written: cosines in eqs. (1)–(2), 1 − ρ in eq. (4).
    /// They reach 0 at the zone's edge with a non-zero slope, so the displaced
    /// skin has a kink (a crease) along the edge.
    #[default]
    Seed,
    /// Feathered (an extension): each factor f of the seed's falloff becomes a
    /// profile with zero slope at the edge — f² for the cosines of eqs. (1)–(2),
    /// smoothstep(f) = f²(3 − 2f) for eq. (4) — so the displacement field is C¹
    /// across the zone's edge. The peak value (1 at d = rs on the axis, at O) is
    /// unchanged.
    Feathered,
}

/// Which way eq. (4) moves a point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    /// Towards O within the ellipse's plane (OP projected onto it).
    #[default]
    Plane,
    /// Towards O itself, OP/|OP| in three dimensions.
    Centre,
    /// An eyelid closing (an extension for the orbicularis oculi lid parts, centred
    /// on the eyeball): a point turns towards the lid line about the ellipse's x̂
    /// axis through O, along the chord of its own circle whose length is its travel
    /// at k = 1 (or, if shorter, the chord to where the circle meets the lid line):
    /// at full contraction it lands on its circle — it closes over the eyeball,
    /// keeping its distance from the eyeball's centre — rather than sliding
    /// sideways into the corner. The falloff is measured
    /// along that vertical line, t = √(1 − (Px/lx)²) − |Py|/ly, so the lid line moves
    /// with the elliptical profile √(1 − (Px/lx)²) of the eye opening and the
    /// corners (Px = ±lx) stay put; Py is taken from the lid line
    /// ([`Sphincter::lid_line`]). Eq. (4)'s magnitude 2·k·s·t is kept.
    Lid,
    /// Towards the line through O along x̂ (an extension for the lips: they close
    /// vertically, pressing together, without narrowing the mouth); the core is
    /// measured from that line.
    Vertical,
}

impl Sphincter {
    /// Whether its displacement at −k is minus that at k (one linear field for
    /// every rate): every direction but [`Direction::Lid`], whose lid at k < 0
    /// slides the other way round its circle at |k| instead.
    pub fn is_odd(&self) -> bool {
        self.direction != Direction::Lid
    }

    /// Py of the lid line at `px`: `lid_line − lid_sag·√(1 − (px/lx)²)`, an arc
    /// through the eye's corners (Px = ±lx) that sags by `lid_sag` in the middle.
    pub fn lid_line_at(&self, px: f64) -> f64 {
        self.line_at_arc(self.lid_arc(px))
    }

    /// The lid line where the lid's arc is `arc`.
    fn line_at_arc(&self, arc: f64) -> f64 {
        self.lid_line - self.lid_sag * arc
    }

    /// The lid's arc at `px`: √(1 − (px/lx)²), 1 in the middle, 0 at and past the
    /// corners; the sag and the press's fade follow it.
    fn lid_arc(&self, px: f64) -> f64 {
        (1.0 - (px / self.lx).powi(2)).max(0.0).sqrt()
    }

    /// The share of `press` a lid point where the lid's arc is `arc` aims past the
    /// line: min(1, arc / `press_fade`) raised to `press_power`, or 1 without a
    /// fade.
    fn press_share(&self, arc: f64) -> f64 {
        if self.press_fade > 0.0 {
            (arc / self.press_fade).min(1.0).powf(self.press_power)
        } else {
            1.0
        }
    }

    /// For [`Direction::Lid`], at station `px` and plane coordinates `py`, `pz`
    /// (from O): the angle about x̂ from the point to where its circle meets the
    /// part's aim (the lid line, past it by the press; positive above it), the
    /// circle's radius, and the core factor. None on the axis (radius 0).
    fn way_to_aim(&self, px: f64, py: f64, pz: f64) -> Option<(f64, f64, f64)> {
        let arc = self.lid_arc(px);
        let split = self.line_at_arc(arc);
        let from_line = (py - split).abs();
        let press = self.press * self.press_share(arc);
        let h = match self.part {
            Part::Upper => split - press,
            Part::Lower => split + press,
            Part::Whole => split,
        };
        let core = if from_line < self.core { from_line / self.core } else { 1.0 };
        let r = (py * py + pz * pz).sqrt();
        (r > 0.0).then(|| (py.atan2(pz) - (h / r).clamp(-1.0, 1.0).asin(), r, core))
    }

    /// For [`Direction::Lid`]: the falloff at which the point `p`, at k = 1,
    /// travels `reach` times the chord of its circle to the part's aim (the lid
    /// line, past it by the press), at most 1; 0 where it is at or past the aim,
    /// on the axis or in the core's line. With the soft landing a point at that
    /// falloff closes all but 1 − tanh(`reach`) of its way (nearly: the chord is
    /// a little shorter than its arc).
    pub fn weight_to_reach(&self, p: DVec3, reach: f64) -> f64 {
        let op = p - self.centre;
        let (py, pz) = (op.dot(self.y_axis), op.dot(self.normal()));
        let Some((to_line, r, core)) = self.way_to_aim(self.px_of(op), py, pz) else { return 0.0 };
        let way = match self.part {
            Part::Upper => to_line,
            Part::Lower => -to_line,
            Part::Whole => to_line.abs(),
        };
        if way <= 0.0 || core == 0.0 {
            return 0.0;
        }
        (reach * 2.0 * r * (way / 2.0).sin() / (2.0 * self.scale * core)).min(1.0)
    }

    /// The plane normal x̂ × ŷ.
    pub fn normal(&self) -> DVec3 {
        self.x_axis.cross(self.y_axis)
    }

    /// Px of the point at `op` (from O): its plane coordinate, or with
    /// [`Sphincter::wrap`] Px·(ρ/r)^w — at w = 1, ρ·sin φ with φ its angle from n̂
    /// about ŷ: its plane Px on the corner's circle, smaller in front of it.
    fn station(&self, op: DVec3) -> f64 {
        let px = op.dot(self.x_axis);
        let Some(sides) = self.wrap else { return px };
        let (rho, w) = sides[usize::from(px >= 0.0)];
        let r = px.hypot(op.dot(self.normal()));
        if w > 0.0 && r > 0.0 {
            px * (rho / r).powf(w)
        } else {
            px
        }
    }

    /// The plane coordinate Px of the point at `op` (from O); for a lid, its
    /// [station](Sphincter::station).
    fn px_of(&self, op: DVec3) -> f64 {
        if self.direction == Direction::Lid {
            self.station(op)
        } else {
            op.dot(self.x_axis)
        }
    }

    /// The falloff `1 − ρ` of eq. (4) at `p`, 0 on or outside the ellipse, outside
    /// the depth range or the active half.
    pub fn weight(&self, p: DVec3) -> f64 {
        let op = p - self.centre;
        self.weight_at(op, self.px_of(op))
    }

    /// Whether `p` lies within the depth range and in the active half, where the
    /// sphincter may move it (its falloff may still be 0 there: outside the ellipse).
    pub fn spans(&self, p: DVec3) -> bool {
        let op = p - self.centre;
        self.py_within(op, self.px_of(op)).is_some()
    }

    /// Py of the point at `op` from O, whose Px is `px` (for a lid, from the lid
    /// line), when it lies within the depth range and in the active half.
    fn py_within(&self, op: DVec3, px: f64) -> Option<f64> {
        let depth = op.dot(self.normal());
        if depth < self.depth[0] || depth > self.depth[1] {
            return None;
        }
        let py = op.dot(self.y_axis) - self.lid_line_at(px);
        let inside_half = match self.part {
            Part::Whole => true,
            Part::Upper => py >= 0.0,
            Part::Lower => py <= 0.0,
        };
        inside_half.then_some(py)
    }

    /// [`Sphincter::weight`] of the point at `op` from O, whose Px is `px`.
    fn weight_at(&self, op: DVec3, px: f64) -> f64 {
        let Some(py) = self.py_within(op, px) else { return 0.0 };
        let t = match self.direction {
            Direction::Lid => (1.0 - (px / self.lx).powi(2)).max(0.0).sqrt() - py.abs() / self.ly,
            Direction::Plane | Direction::Centre | Direction::Vertical => {
                1.0 - ((px / self.lx).powi(2) + (py / self.ly).powi(2)).sqrt()
            }
        };
        if t <= 0.0 {
            return 0.0;
        }
        match self.falloff {
            Falloff::Seed => t,
            Falloff::Feathered => super::smoothstep(t),
        }
    }

    /// Displacement P' − P of eq. (4) at contraction `k`; zero where the direction is
    /// undefined (on the centre's own axis; on the lid line for [`Direction::Lid`]).
    pub fn displacement(&self, p: DVec3, k: f64) -> DVec3 {
        self.displacement_weighted(p, k, None)
    }

    /// [`Sphincter::displacement`] with the falloff `weight` in place of its own
    /// where given (a lid's falloff measured on the mesh, [`crate::model::Muscle::weights`]).
    pub fn displacement_weighted(&self, p: DVec3, k: f64, weight: Option<f64>) -> DVec3 {
        let k = if self.opens { -k } else { k };
        let op = p - self.centre;
        let px = self.px_of(op);
        let w = weight.unwrap_or_else(|| self.weight_at(op, px));
        if w == 0.0 {
            return DVec3::ZERO;
        }
        // The unit direction a contraction (k > 0) moves the point, and the core factor.
        let (towards, core) = match self.direction {
            Direction::Plane | Direction::Centre => {
                let to_o = match self.direction {
                    Direction::Plane => op.dot(self.normal()) * self.normal() - op,
                    _ => -op,
                };
                let r = to_o.length();
                (to_o, if r < self.core { r / self.core } else { 1.0 })
            }
            Direction::Vertical => {
                let py = op.dot(self.y_axis);
                (-py * self.y_axis, if py.abs() < self.core { py.abs() / self.core } else { 1.0 })
            }
            Direction::Lid => {
                // P turns about x̂ through O (the eyeball's centre) towards the lid line,
                // along the chord of its own circle (radius r in the (ŷ, n̂) plane) whose
                // length is P's travel at k = 1 — so at full contraction it lands on its
                // circle, over the eyeball, never inside it — stopping at the lid line.
                // Within `core` of the lid line the motion shrinks linearly to 0, so the
                // two halves meet there without a step.
                let (py, pz) = (op.dot(self.y_axis), op.dot(self.normal()));
                let Some((to_line, r, core)) = self.way_to_aim(px, py, pz) else { return DVec3::ZERO };
                let angle = py.atan2(pz);
                let travel = 2.0 * self.scale * w * core;
                let chord_angle = 2.0 * (travel / (2.0 * r)).min(1.0).asin();
                // Soft landing: the turn approaches the way to the line, α·tanh(β/α),
                // so rows of the lid keep their order and none passes the line.
                let turn = if to_line == 0.0 { 0.0 } else { to_line.abs() * (chord_angle / to_line.abs()).tanh() };
                // An opening lid turns the same angle the other way, away from the
                // line: it slides up its own circle, over the eyeball, where the
                // closing chord reversed would leave the circle (docs/MODEL.md §2d).
                // It opens when `opens` is set at k > 0 (the levator) or is not at
                // k < 0 (a lid part relaxed): here k < 0 (k is negated above for
                // `opens`), and both move |k| along their chord, linear on each sign.
                let end = if k < 0.0 { angle + to_line.signum() * turn } else { angle - to_line.signum() * turn };
                // The chord itself, its length the travel or the shorter way to the
                // line, and at |k| = 1 P lands where the chord ends.
                let chord = (r * end.sin() - py) * self.y_axis + (r * end.cos() - pz) * self.normal();
                return k.abs() * (chord + chord.length() * self.protrude * self.normal());
            }
        };
        towards
            .try_normalize()
            .map_or(DVec3::ZERO, |dir| (2.0 * k * self.scale * w * core) * (dir + self.protrude * self.normal()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eye(part: Part) -> Sphincter {
        Sphincter {
            centre: DVec3::ZERO,
            x_axis: DVec3::X,
            y_axis: DVec3::Y,
            lx: 2.0,
            ly: 1.0,
            part,
            depth: [-0.5, 1.0],
            scale: 0.1,
            core: 0.0,
            direction: Direction::Plane,
            falloff: Falloff::Seed,
            lid_line: 0.0,
            lid_sag: 0.0,
            press: 0.0,
            press_fade: 0.0,
            press_power: 1.0,
            protrude: 0.0,
            opens: false,
            wrap: None,
        }
    }

    #[test]
    fn inner_point_by_hand() {
        // P = (1, 0.5, 0.2): ρ = √(0.25 + 0.25) = 1/√2; motion 2·k·s·(1 − ρ) towards O
        // within the plane, i.e. along −(1, 0.5, 0)/|(1, 0.5, 0)|.
        let s = eye(Part::Whole);
        let p = DVec3::new(1.0, 0.5, 0.2);
        let k = 0.3;
        let mag = 2.0 * k * 0.1 * (1.0 - std::f64::consts::FRAC_1_SQRT_2);
        let dir = DVec3::new(1.0, 0.5, 0.0) / 1.25f64.sqrt();
        assert!((s.displacement(p, k) + mag * dir).length() < 1e-15);
    }

    #[test]
    fn no_motion_on_or_outside_the_ellipse_or_beyond_depth() {
        let s = eye(Part::Whole);
        assert!(s.displacement(DVec3::new(2.0, 0.0, 0.0), 1.0).length() < 1e-15);
        assert!(s.displacement(DVec3::new(0.0, 1.0, 0.0), 1.0).length() < 1e-15);
        assert_eq!(s.displacement(DVec3::new(1.9, 0.9, 0.0), 1.0), DVec3::ZERO);
        assert_eq!(s.displacement(DVec3::new(0.5, 0.2, 1.1), 1.0), DVec3::ZERO);
        assert_eq!(s.displacement(DVec3::new(0.5, 0.2, -0.6), 1.0), DVec3::ZERO);
        assert_eq!(s.displacement(DVec3::new(0.0, 0.0, 0.3), 1.0), DVec3::ZERO);
    }

    #[test]
    fn half_ellipses_split_at_the_x_axis() {
        let up = eye(Part::Upper);
        let low = eye(Part::Lower);
        let above = DVec3::new(0.3, 0.4, 0.0);
        let below = DVec3::new(0.3, -0.4, 0.0);
        assert!(up.displacement(above, 1.0).y < 0.0);
        assert_eq!(up.displacement(below, 1.0), DVec3::ZERO);
        assert!(low.displacement(below, 1.0).y > 0.0);
        assert_eq!(low.displacement(above, 1.0), DVec3::ZERO);
    }

    #[test]
    fn core_radius_scales_motion_near_the_centre() {
        let literal = eye(Part::Whole);
        let cored = Sphincter { core: 0.4, ..eye(Part::Whole) };
        let inside = DVec3::new(0.1, 0.1, 0.0); // |OP| = 0.1414 < r0
        let ratio = cored.displacement(inside, 1.0).length() / literal.displacement(inside, 1.0).length();
        assert!((ratio - 0.02f64.sqrt() / 0.4).abs() < 1e-12);
        let outside = DVec3::new(0.8, 0.3, 0.0);
        assert_eq!(cored.displacement(outside, 1.0), literal.displacement(outside, 1.0));
        let one = cored.displacement(inside, 1.0);
        assert!((cored.displacement(inside, 0.46) - 0.46 * one).length() < 1e-15);
    }

    #[test]
    fn centre_direction_moves_straight_towards_o() {
        let s = Sphincter { direction: Direction::Centre, ..eye(Part::Whole) };
        let p = DVec3::new(1.0, 0.5, 0.2);
        let mag = 2.0 * 0.3 * 0.1 * (1.0 - std::f64::consts::FRAC_1_SQRT_2);
        assert!((s.displacement(p, 0.3) + mag * p.normalize()).length() < 1e-15);
    }

    #[test]
    fn displacement_is_linear_in_k() {
        let s = eye(Part::Whole);
        let p = DVec3::new(-0.7, 0.3, 0.1);
        let one = s.displacement(p, 1.0);
        for k in [-0.48, 0.26, 0.65] {
            assert!((s.displacement(p, k) - k * one).length() < 1e-15);
        }
    }

    #[test]
    fn a_wrapped_lid_reads_px_round_the_eyeball() {
        // Corners on circles of radius 2 about ŷ through O; the Px < 0 side wraps
        // fully, the other not at all.
        let s = Sphincter {
            direction: Direction::Lid,
            depth: [-0.5, 4.0],
            wrap: Some([(2.0, 1.0), (2.0, 0.0)]),
            ..eye(Part::Upper)
        };
        // On the corner's circle (r = √(1.2² + 1.6²) = 2) Px is the plane's.
        assert!((s.station(DVec3::new(-1.2, 0.3, 1.6)) + 1.2).abs() < 1e-15);
        // In front of it, r = √(1.5² + 3.6²) = 3.9: at its angle, Px·2/3.9.
        assert!((s.station(DVec3::new(-1.5, 0.3, 3.6)) + 1.5 * 2.0 / 3.9).abs() < 1e-15);
        assert_eq!(s.station(DVec3::new(1.5, 0.3, 3.6)), 1.5, "the other side is read in the plane");
        // Half a wrap: Px·(2/3.9)^0.5.
        let half = Sphincter { wrap: Some([(2.0, 0.5), (2.0, 0.0)]), ..s.clone() };
        assert!((half.station(DVec3::new(-1.5, 0.3, 3.6)) + 1.5 * (2.0f64 / 3.9).sqrt()).abs() < 1e-15);
        // Skin in front of the corner, past it in the plane (Px = −2.1 < −lx) but at
        // an angle inside it (station −2.1·2/√(2.1² + 3²) ≈ −1.15): it closes with the
        // lid only when the lid wraps.
        let front = DVec3::new(-2.1, 0.3, 3.0);
        assert_eq!(plain_of(&s).displacement(front, 1.0), DVec3::ZERO);
        assert!(s.displacement(front, 1.0).y < 0.0);
        // The lid's motion reads the station wherever it reads Px: the wrapped lid
        // moves `front` as the plain lid moves a point at `front`'s station.
        let at_station = DVec3::new(s.station(front), front.y, front.z);
        assert!((s.displacement(front, 1.0) - plain_of(&s).displacement(at_station, 1.0)).length() < 1e-15);
        // On the axis (r = 0) the station is Px = 0.
        assert_eq!(s.station(DVec3::new(0.0, 0.3, 0.0)), 0.0);
        // A point behind the corner's circle (r = 1.5) is read nearer the corner
        // (−1.2·2/1.5 = −1.6): the corner's pocket moves less.
        let pocket = DVec3::new(-1.2, 0.3, 0.9);
        assert!((s.station(pocket) + 1.6).abs() < 1e-15);
        assert!(s.displacement(pocket, 1.0).length() < 0.9 * plain_of(&s).displacement(pocket, 1.0).length());
    }

    /// `s` reading Px in the plane.
    fn plain_of(s: &Sphincter) -> Sphincter {
        Sphincter { wrap: None, ..s.clone() }
    }

    #[test]
    fn lid_direction_closes_over_the_eyeball_towards_the_lid_line() {
        // O at the eyeball's centre, P on the upper lid in front: OP = (0.5, 0.3, 0.4),
        // radius r = 0.5 about x̂, at angle α = atan2(0.3, 0.4) above the lid line Py = 0.
        // t = √(1 − (0.5/2)²) − 0.3/1; travel at k = 1: m = 2·s·t, the chord angle
        // β = 2·asin(m / 2r); the lid lands softly: it turns by α·tanh(β/α).
        let s = Sphincter { direction: Direction::Lid, ..eye(Part::Upper) };
        let p = DVec3::new(0.5, 0.3, 0.4);
        let t = 0.9375f64.sqrt() - 0.3;
        let (alpha, beta) = (0.3f64.atan2(0.4), 2.0 * (2.0 * 0.1 * t).asin());
        let end = alpha - alpha * (beta / alpha).tanh();
        let chord = DVec3::new(0.0, 0.5 * end.sin() - 0.3, 0.5 * end.cos() - 0.4);
        assert!((s.displacement(p, 0.2) - 0.2 * chord).length() < 1e-15);
        // The soft landing shortens eq. (4)'s travel m, by tanh(β/α)/(β/α) ≈ 0.95 at
        // β/α ≈ 0.42 (far from the line the ratio tends to 1).
        let m = 2.0 * 0.1 * t;
        assert!(chord.length() < m && chord.length() > 0.93 * m, "{} against {m}", chord.length());
        // At k = 1 P lands on its circle: same distance from the axis.
        let landed = p + s.displacement(p, 1.0);
        assert!(((landed.y.powi(2) + landed.z.powi(2)).sqrt() - 0.5).abs() < 1e-15);
        // The lower lid moves up; the corners (Px = ±lx) do not move.
        let low = Sphincter { direction: Direction::Lid, ..eye(Part::Lower) };
        assert!(low.displacement(DVec3::new(0.5, -0.3, 0.4), 1.0).y > 0.0);
        assert_eq!(s.displacement(DVec3::new(2.0, 0.0, 0.4), 1.0), DVec3::ZERO);
        assert_eq!(low.displacement(DVec3::new(-2.0, 0.0, 0.4), 1.0), DVec3::ZERO);
        let one = s.displacement(p, 1.0);
        assert!((s.displacement(p, 0.48) - 0.48 * one).length() < 1e-15);
        // `opens` turns the same angle the other way (below), as does k < 0.
        let levator = Sphincter { opens: true, ..s.clone() };
        assert!(levator.displacement(p, 0.48).y > 0.0);
        // Rows nearer the line than their travel (up to 5 ×): no point passes the line
        // and the rows keep their order — a column of points on P's circle stays above
        // the line, in order, at k = 1.
        let strong = Sphincter { scale: 0.1, ..s };
        let landed: Vec<f64> = (1..40)
            .map(|i| {
                let a = 0.05 + 0.025 * i as f64;
                let q = DVec3::new(0.5, 0.5 * a.sin(), 0.5 * a.cos());
                let l = q + strong.displacement(q, 1.0);
                l.y.atan2(l.z)
            })
            .collect();
        assert!(landed[0] > 0.0 && landed.windows(2).all(|w| w[1] > w[0]), "{landed:?}");
        let strong = Sphincter { scale: 10.0, ..s };
        // A lid line sagging to 0.1 − 0.2·√0.9375 at Px = 0.5, through 0.1 at the corners;
        // the lid heads for where P's circle meets it.
        let lined = Sphincter { lid_line: 0.1, lid_sag: 0.2, ..strong };
        let h = 0.1 - 0.2 * 0.9375f64.sqrt();
        assert!((lined.lid_line_at(0.5) - h).abs() < 1e-15 && (lined.lid_line_at(2.0) - 0.1).abs() < 1e-15);
        let on_line = DVec3::new(0.5, h, (0.25 - h * h).sqrt());
        let heading = lined.displacement(p, 1.0).normalize();
        assert!(heading.dot((on_line - p).normalize()) > 0.999, "{heading:?}");
        assert_eq!(lined.displacement(DVec3::new(0.5, h - 0.01, 0.4), 1.0).y.signum(), 1.0, "under the line: lower");
        // Pressing by 0.05: the upper half heads 0.05 under the line, and still
        // leaves what lies under the line to the lower half.
        let pressed = Sphincter { press: 0.05, ..lined.clone() };
        let under = DVec3::new(0.5, h - 0.05, (0.25 - (h - 0.05) * (h - 0.05)).sqrt());
        assert!(pressed.displacement(p, 1.0).normalize().dot((under - p).normalize()) > 0.999);
        assert_eq!(pressed.displacement(DVec3::new(0.5, h - 0.01, 0.4), 1.0), DVec3::ZERO);
        // The press fading towards the corners: near the corner, at Px = 1.9 (arc
        // a = √(1 − 0.95²) = √0.0975), a point 0.05 above the line with a travel far
        // beyond its way lands at line − 0.05 · min(1, a / fade)^power (a power of 2
        // with a fade of 1: the parabola 1 − (Px/lx)² = 0.0975); in the middle
        // (a = √0.9375 ≥ 0.5) a fade of 0.5 keeps the whole press.
        let arc = 0.0975f64.sqrt();
        let line = 0.1 - 0.2 * arc;
        assert!((pressed.lid_line_at(1.9) - line).abs() < 1e-15);
        let q = DVec3::new(1.9, line + 0.05, (0.25 - (line + 0.05).powi(2)).sqrt());
        for (fade, power, share) in [
            (0.0, 1.0, 1.0),
            (0.5, 1.0, arc / 0.5),
            (1.0, 1.0, arc),
            (1.0, 2.0, 0.0975),
            (0.5, 3.0, (arc / 0.5).powi(3)),
        ] {
            let faded = Sphincter { press_fade: fade, press_power: power, ..pressed.clone() };
            let landed = q + faded.displacement(q, 1.0);
            assert!((landed.y - (line - 0.05 * share)).abs() < 1e-12, "fade {fade}, power {power}: {}", landed.y);
        }
        let half_fade = Sphincter { press_fade: 0.5, ..pressed.clone() };
        assert_eq!(half_fade.displacement(p, 1.0), pressed.displacement(p, 1.0));
        // A core of 0.2 about the lid line: a point 0.05 above the line travels a quarter
        // of the uncored way before the soft landing, so it moves less than half as far.
        let gentle = Sphincter { scale: 0.01, ..lined };
        let cored = Sphincter { core: 0.2, ..gentle };
        let near = DVec3::new(0.5, h + 0.05, 0.4);
        assert!(cored.displacement(near, 1.0).length() < 0.5 * gentle.displacement(near, 1.0).length());
    }

    #[test]
    fn an_opening_lid_slides_up_its_circle_and_lands_on_it() {
        // The closing lid of the test above turns P = (0.5, 0.3, 0.4), at angle
        // α = atan2(0.3, 0.4) on its circle of radius 0.5 about x̂, down by
        // θ = α·tanh(β/α); the opening lid turns it up by the same θ.
        let closing = Sphincter { direction: Direction::Lid, ..eye(Part::Upper) };
        let opening = Sphincter { opens: true, ..closing.clone() };
        let p = DVec3::new(0.5, 0.3, 0.4);
        let t = 0.9375f64.sqrt() - 0.3;
        let (alpha, beta) = (0.3f64.atan2(0.4), 2.0 * (2.0 * 0.1 * t).asin());
        let end = alpha + alpha * (beta / alpha).tanh();
        let chord = DVec3::new(0.0, 0.5 * end.sin() - 0.3, 0.5 * end.cos() - 0.4);
        assert!((opening.displacement(p, 0.48) - 0.48 * chord).length() < 1e-15);
        // At k = 1 P lands on its own circle, higher up: the margin keeps its distance
        // from the eyeball's centre (and so its offset from the eyeball).
        let landed = p + opening.displacement(p, 1.0);
        assert!((landed.y.hypot(landed.z) - 0.5).abs() < 1e-15 && landed.y > p.y && landed.x == p.x);
        // The same length c as the closing chord (the same angle, the other way); the
        // closing chord reversed would leave the circle, for √(r² + 2c²) ≈ r + c²/r.
        let closed = closing.displacement(p, 1.0);
        assert!((chord.length() - closed.length()).abs() < 1e-15);
        let reversed = p - closed;
        assert!(reversed.y.hypot(reversed.z) > 0.5 + chord.length().powi(2));
        // Linear in k on each sign: at k < 0 each moves as the other at |k| (the
        // relaxed lid part slides up its circle too), with `protrude` out of the face.
        for k in [0.2, 0.7] {
            assert!((opening.displacement(p, k) - k * opening.displacement(p, 1.0)).length() < 1e-15);
            assert_eq!(opening.displacement(p, -k), closing.displacement(p, k));
            assert_eq!(closing.displacement(p, -k), opening.displacement(p, k));
        }
        assert!(!closing.is_odd() && !opening.is_odd() && eye(Part::Upper).is_odd());
        let relaxed = closing.displacement(p, -1.0);
        assert!(((p + relaxed).y.hypot((p + relaxed).z) - 0.5).abs() < 1e-15);
        let pushed = Sphincter { protrude: 0.15, ..opening.clone() };
        for k in [0.48, -0.48] {
            let out = pushed.displacement(p, k) - opening.displacement(p, k);
            let length = opening.displacement(p, k).length();
            assert!((out - 0.15 * length * DVec3::Z).length() < 1e-15);
        }
        assert!((opening.displacement(p, 0.48).length() - 0.48 * chord.length()).abs() < 1e-15);
        // The other directions still reverse the motion: the seed's levator.
        let plane = eye(Part::Upper);
        let plane_levator = Sphincter { opens: true, ..plane.clone() };
        assert_eq!(plane_levator.displacement(p, 0.48), plane.displacement(p, -0.48));
    }

    #[test]
    fn the_weight_to_reach_moves_a_lid_point_its_share_of_the_way() {
        // An upper lid with its line at Py = 0 and no press: P = (0.5, 0.3, 0.4) is
        // at α = atan2(0.3, 0.4) above the line on its circle of radius 0.5, its way
        // the chord 2·0.5·sin(α/2). At the weight to reach 1.2 times it, k = 1 moves
        // it 1.2 chords (2·s·w, s = 0.5), so the chord's angle is β = 2·asin(1.2·sin(α/2)) and
        // the soft landing turns it α·tanh(β/α): all but 1 − tanh(1.2) of its way,
        // or less.
        let s = Sphincter { direction: Direction::Lid, scale: 0.5, ..eye(Part::Upper) };
        let p = DVec3::new(0.5, 0.3, 0.4);
        let alpha = 0.3f64.atan2(0.4);
        let chord = 2.0 * 0.5 * (alpha / 2.0).sin();
        let w = s.weight_to_reach(p, 1.2);
        assert!((w - 1.2 * chord / (2.0 * 0.5)).abs() < 1e-15 && w < 1.0, "{w}");
        let landed = p + s.displacement_weighted(p, 1.0, Some(w));
        let left = landed.y.atan2(landed.z);
        let beta = 2.0 * (1.2 * (alpha / 2.0).sin()).asin();
        assert!((left - alpha * (1.0 - (beta / alpha).tanh())).abs() < 1e-12, "{left}");
        assert!(left <= alpha * (1.0 - 1.2f64.tanh()));
        // Capped at 1; nothing to reach at or below the line, nor for the lower
        // lid above it; the lower lid's way is measured up to the line.
        assert_eq!(Sphincter { scale: 0.01, ..s.clone() }.weight_to_reach(p, 1.2), 1.0);
        assert_eq!(s.weight_to_reach(DVec3::new(0.5, -0.1, 0.4), 1.2), 0.0);
        let low = Sphincter { part: Part::Lower, ..s.clone() };
        assert_eq!(low.weight_to_reach(p, 1.2), 0.0);
        let under = DVec3::new(0.5, -0.3, 0.4);
        assert!((low.weight_to_reach(under, 1.2) - w).abs() < 1e-15);
    }

    #[test]
    fn feathered_falloff_is_smoothstep_of_the_seed_falloff() {
        let seed = eye(Part::Whole);
        let feathered = Sphincter { falloff: Falloff::Feathered, ..eye(Part::Whole) };
        let p = DVec3::new(1.0, 0.5, 0.2); // 1 − ρ = 1 − 1/√2
        let t = 1.0 - std::f64::consts::FRAC_1_SQRT_2;
        assert!((feathered.weight(p) - t * t * (3.0 - 2.0 * t)).abs() < 1e-15);
        assert!((seed.weight(p) - t).abs() < 1e-15);
        // Zero slope at the edge: just inside, the feathered weight is second order.
        let edge = DVec3::new(2.0 * (1.0 - 1e-4), 0.0, 0.0);
        assert!(feathered.weight(edge) < 1e-7 && seed.weight(edge) > 0.9e-4);
    }
}
