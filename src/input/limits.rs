//! Every bound on a number that comes from a file or the command line, in one
//! place: what is finite and in range, how large an input file may be, and the
//! total work and memory of a run (clip lengths × sample rates × vertices), which
//! is added up and checked before any work starts. The timeline, FACS, rig, mesh
//! and glTF readers and the command line all check through here, so no allocation
//! or loop is ever sized by an unchecked number. README.md "Errors and limits"
//! lists the values.

use std::io::Read;
use std::ops::RangeInclusive;
use std::path::Path;

use crate::error::{Error, Result};

/// Longest time anywhere (a clip, an event time, a transition, a hold, a Table 4
/// appearance time), seconds: one hour.
pub const MAX_SECONDS: f64 = 3600.0;
/// Largest intensity factor (command line and timeline events).
pub const MAX_INTENSITY: f64 = 10.0;
/// Largest vertex animation texture rate, frames per second.
pub const MAX_FPS: f64 = 1000.0;
/// Largest jaw angle in a clip, degrees. The model allows ±90° in a pose, but
/// LINEAR keys of a jaw transition beyond about 70° exceed the clip tolerance
/// (the key error grows with the angle), so a bake that could not pass its own
/// validation is refused up front.
pub const MAX_CLIP_JAW_DEG: f64 = 60.0;
/// Most events in one timeline.
pub const MAX_EVENTS: usize = 10_000;
/// Metres per mesh unit: from a micrometre to a kilometre.
pub const UNIT_M: RangeInclusive<f64> = 1e-6..=1e3;
/// Largest mesh coordinate or rig length, mesh units (after which `f32` glTF
/// bounds and squared distances stop being meaningful).
pub const MAX_COORDINATE: f64 = 1e6;
/// Largest multiple of a muscle's length in a rig (`rs`, `rf`, `scale`).
pub const MAX_RELATIVE: f64 = 1e3;
/// Most vertices of a mesh or a glTF primitive.
pub const MAX_VERTICES: usize = 1 << 22;
/// Most morph targets in one file (README: "at most 200 in all").
pub const MAX_TARGETS: usize = 200;
/// Largest rig, FACS or timeline file, bytes.
pub const MAX_TEXT_BYTES: u64 = 16 << 20;
/// Largest OBJ file, bytes.
pub const MAX_OBJ_BYTES: u64 = 1 << 30;
/// Largest glTF, GLB or external buffer, bytes.
pub const MAX_GLTF_BYTES: u64 = 1 << 31;
/// Largest amount of work of one run, in vertex evaluations (a vertex posed at
/// one time): about half a minute on two cores.
pub const WORK_BUDGET: f64 = 2e9;
/// Samples per second at which validation compares a clip, at least (a run's work
/// budget counts them).
pub const VALIDATION_SAMPLE_RATE: f64 = 120.0;
/// Most mesh vertices at which clip samples are compared; larger meshes (a
/// `--subdivide 3` or 4 head) are compared at every s-th mesh vertex, s =
/// ⌈vertices / CLIP_VERTICES⌉, and at the largest vertex of every unit field. The
/// targets, which the clips blend, are compared at every vertex (docs/ERRORS.md
/// states what this bounds).
pub const CLIP_VERTICES: usize = 1 << 15;

/// The stride of the mesh vertices at which clips are compared (1: every vertex).
pub fn clip_stride(mesh_vertices: usize) -> usize {
    mesh_vertices.div_ceil(CLIP_VERTICES).max(1)
}

/// At most how many vertices clips are compared at on a mesh of `vertices`, for
/// the work budget (the stride's share plus one per unit field, which is at most
/// one per muscle: counted as the stride's share again).
pub fn clip_vertices(vertices: usize) -> usize {
    if clip_stride(vertices) == 1 {
        vertices
    } else {
        2 * vertices.div_ceil(clip_stride(vertices))
    }
}

/// Largest memory one output may take while it is built, bytes.
pub const MEMORY_BUDGET: f64 = 2.0 * (1u64 << 30) as f64;

/// A number as a person would write it: `1e300`, not three hundred digits.
pub fn show(v: f64) -> String {
    if v.is_finite() && v != 0.0 && !(1e-4..1e7).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        v.to_string()
    }
}

/// `value` of `field` from `origin`, finite and within `range`.
pub fn number(origin: &str, field: &str, value: f64, range: RangeInclusive<f64>) -> Result<f64> {
    if value.is_finite() && range.contains(&value) {
        Ok(value)
    } else {
        Err(Error::input(
            origin,
            format!(
                "{field} = {}: expected a number from {} to {}",
                show(value),
                show(*range.start()),
                show(*range.end())
            ),
        ))
    }
}

/// `value` of `field` from `origin`, finite, above 0 and at most `max`.
pub fn positive(origin: &str, field: &str, value: f64, max: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 && value <= max {
        Ok(value)
    } else {
        Err(Error::input(
            origin,
            format!("{field} = {}: expected a number above 0 and at most {}", show(value), show(max)),
        ))
    }
}

/// A count of `what` from `origin`, at most `max`.
pub fn count(origin: &str, what: &str, n: usize, max: usize) -> Result<usize> {
    if n <= max {
        Ok(n)
    } else {
        Err(Error::input(origin, format!("{n} {what}: at most {max} are accepted")))
    }
}

/// The bytes of a regular file of at most `max` bytes. FIFOs, devices and
/// folders are refused before they are opened (a FIFO would block, `/dev/zero`
/// never ends), and reading stops at `max` whatever the file claims.
pub fn read_bytes(path: &Path, max: u64) -> Result<Vec<u8>> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    if !meta.is_file() {
        return Err(Error::input(path.display(), "not a regular file (a folder, FIFO or device); refused"));
    }
    let too_large = || Error::input(path.display(), format!("larger than the {max}-byte limit for this kind of file"));
    if meta.len() > max {
        return Err(too_large());
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    std::fs::File::open(path).and_then(|f| f.take(max + 1).read_to_end(&mut bytes)).map_err(|e| Error::io(path, e))?;
    if bytes.len() as u64 > max {
        return Err(too_large());
    }
    Ok(bytes)
}

/// A UTF-8 text file of at most `max` bytes (see [`read_bytes`]).
pub fn read_text(path: &Path, max: u64) -> Result<String> {
    String::from_utf8(read_bytes(path, max)?)
        .map_err(|e| Error::input(path.display(), format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to())))
}

/// The work and memory a run will take, added up before it starts.
#[derive(Debug, Default)]
pub struct Budget {
    work: f64,
    largest: (f64, String),
}

impl Budget {
    /// A run that will evaluate `vertices` vertices `seconds × rate + extra` times
    /// for `what` (a clip: its validation grid or its vertex animation texture).
    pub fn add(&mut self, what: impl Into<String>, seconds: f64, rate: f64, extra: usize, vertices: usize) {
        let work = (seconds.max(0.0) * rate + extra as f64 + 1.0) * vertices as f64;
        self.work += work;
        if work > self.largest.0 {
            self.largest = (work, what.into());
        }
    }

    /// An output of `bytes` bytes held in memory while it is built.
    pub fn memory(origin: &str, what: &str, bytes: f64, hint: &str) -> Result<()> {
        if bytes.is_finite() && bytes <= MEMORY_BUDGET {
            Ok(())
        } else {
            Err(Error::input(
                origin,
                format!(
                    "{what} would take {:.1} GB, over the {:.0} GB limit; {hint}",
                    bytes / 1e9,
                    MEMORY_BUDGET / 1e9
                ),
            ))
        }
    }

    /// Fails, naming the largest item and `hint`, when the total is over
    /// [`WORK_BUDGET`].
    pub fn check(&self, origin: &str, hint: &str) -> Result<()> {
        if self.work.is_finite() && self.work <= WORK_BUDGET {
            return Ok(());
        }
        Err(Error::input(
            origin,
            format!(
                "this run would evaluate {:.2e} vertex poses (largest: {}), over the limit of {WORK_BUDGET:.0e}; {hint}",
                self.work, self.largest.1
            ),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_outside_their_range_name_the_field_and_the_range() {
        assert_eq!(number("f.toml", "end", 3.0, 0.0..=MAX_SECONDS).unwrap(), 3.0);
        for bad in [f64::NAN, f64::INFINITY, -1.0, 1e300] {
            let m = number("f.toml", "event[2].at", bad, 0.0..=MAX_SECONDS).unwrap_err().to_string();
            assert!(m.starts_with("f.toml: event[2].at = ") && m.contains("from 0 to 3600"), "{m}");
        }
        assert!(positive("x", "transition", 0.0, 1.0).is_err());
        assert!(positive("x", "transition", 1.0, 1.0).is_ok());
    }

    #[test]
    fn the_budget_adds_up_clips_and_names_the_largest() {
        let mut b = Budget::default();
        b.add("clip `a`", 10.0, 120.0, 0, 1000);
        assert!(b.check("cmd", "hint").is_ok());
        b.add("clip `b`", MAX_SECONDS, 1000.0, 0, 10_000);
        let m = b.check("cmd", "lower --vat-fps").unwrap_err().to_string();
        assert!(m.contains("clip `b`") && m.contains("lower --vat-fps"), "{m}");
        assert!(Budget::memory("cmd", "VAT", 1e12, "h").is_err());
    }

    #[test]
    fn devices_and_fifos_are_refused_before_reading() {
        let m = read_bytes(Path::new("/dev/zero"), 10).unwrap_err().to_string();
        assert!(m.contains("/dev/zero") && m.contains("not a regular file"), "{m}");
        let dir = std::env::temp_dir().join(format!("facebake-limits-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("big.toml");
        std::fs::write(&f, "x".repeat(20)).unwrap();
        assert!(read_text(&f, 19).unwrap_err().to_string().contains("limit"));
        assert_eq!(read_text(&f, 20).unwrap().len(), 20);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
