//! Atomic file output. One file is written to a temporary `.NAME.tmp-PID` in its
//! folder, then renamed; a set of files (a glTF with its .bin, EXRs and report) is
//! written into a staging folder `.STEM.tmp-PID/` and renamed into place only after
//! every file succeeded ([`OutputSet`]). An interrupted run therefore never leaves a
//! truncated file, or half a set, under the final names, and the temporaries that a
//! killed run left (ours only: `.NAME.tmp-PID` whose process is gone) are removed by
//! the next run that writes into that folder. Final names that are symbolic links
//! are refused rather than silently replaced by a file.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

fn folder(path: &Path) -> &Path {
    path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."))
}

fn temporary_name(name: &str) -> String {
    format!(".{name}.tmp-{}", std::process::id())
}

/// The process id of one of our temporaries, `.NAME.tmp-PID`.
fn temporary_pid(name: &str) -> Option<u32> {
    let (stem, pid) = name.strip_prefix('.')?.rsplit_once(".tmp-")?;
    (!stem.is_empty() && !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit())).then(|| pid.parse().ok())?
}

/// Removes our temporaries in `dir` whose process is no longer running. Where
/// `/proc` is missing (not Linux) nothing is removed.
pub fn clean_stale(dir: &Path) {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(pid) = name.to_str().and_then(temporary_pid) else { continue };
        if pid == std::process::id() || Path::new("/proc").join(pid.to_string()).exists() {
            continue;
        }
        let path = entry.path();
        let _ = match entry.file_type() {
            Ok(t) if t.is_dir() => std::fs::remove_dir_all(&path),
            Ok(_) => std::fs::remove_file(&path),
            Err(_) => continue,
        };
    }
}

/// A final name must not be a symbolic link (it would be replaced by a file):
/// give the link's target instead.
fn refuse_link(path: &Path) -> Result<()> {
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => Err(Error::input(
            path.display(),
            "is a symbolic link; refused (write to the file it points to, or remove the link first)",
        )),
        _ => Ok(()),
    }
}

/// Writes `path` through `write`, atomically. Creates the parent folder.
pub fn write_file(path: &Path, write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>) -> Result<()> {
    let dir = folder(path);
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    clean_stale(dir);
    refuse_link(path)?;
    let name = path.file_name().ok_or_else(|| Error::input(path.display(), "not a file name"))?;
    let tmp = dir.join(temporary_name(&name.to_string_lossy()));
    let result = (|| {
        let mut w = BufWriter::new(File::create(&tmp)?);
        write(&mut w)?;
        w.into_inner().map_err(|e| e.into_error())?.sync_all()
    })();
    match result.and_then(|_| std::fs::rename(&tmp, path)) {
        Ok(()) => Ok(()),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(Error::io(path, e))
        }
    }
}

/// Writes `bytes` to `path`, atomically.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    write_file(path, |w| w.write_all(bytes))
}

/// Files of one run, staged in `DIR/.STEM.tmp-PID/` and renamed into `DIR` by
/// [`OutputSet::commit`] in the order they were staged (so the report, staged
/// last, appears last). Dropped without a commit, the staging folder is removed.
pub struct OutputSet {
    dir: PathBuf,
    staging: PathBuf,
    names: Vec<String>,
}

impl OutputSet {
    /// A new set for files named `STEM.*` in `dir` (created if needed); removes
    /// stale temporaries of killed runs from `dir` first.
    pub fn new(dir: &Path, stem: &str) -> Result<OutputSet> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        clean_stale(dir);
        let staging = dir.join(temporary_name(stem));
        let _ = std::fs::remove_dir_all(&staging);
        std::fs::create_dir(&staging).map_err(|e| Error::io(dir, e))?;
        Ok(OutputSet { dir: dir.to_path_buf(), staging, names: Vec::new() })
    }

    /// Where to write the file `name` now (in the staging folder).
    pub fn stage(&mut self, name: &str) -> Result<PathBuf> {
        refuse_link(&self.dir.join(name))?;
        if !self.names.iter().any(|n| n == name) {
            self.names.push(name.to_string());
        }
        Ok(self.staging.join(name))
    }

    /// The names staged so far, in order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Where the file `name` will be after the commit.
    pub fn final_path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// Renames every staged file into place, holding a lock on the folder so that
    /// two runs writing the same names never mix their files; returns the final
    /// paths.
    pub fn commit(self) -> Result<Vec<PathBuf>> {
        let lock = File::open(&self.dir).and_then(|f| f.lock().map(|_| f)).map_err(|e| Error::io(&self.dir, e))?;
        let mut out = Vec::new();
        for name in &self.names {
            let to = self.final_path(name);
            std::fs::rename(self.staging.join(name), &to).map_err(|e| Error::io(&to, e))?;
            out.push(to);
        }
        drop(lock);
        Ok(out)
    }
}

impl Drop for OutputSet {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.staging);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("facebake-atomic-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn failed_write_leaves_nothing_behind() {
        let dir = scratch("write");
        let path = dir.join("x.bin");
        let err = write_file(&path, |w| {
            w.write_all(b"partial")?;
            Err(std::io::Error::other("interrupted"))
        });
        assert!(err.is_err());
        assert!(!path.exists());
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0, "no temporary file left");
        write_bytes(&path, b"whole").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"whole");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_set_appears_whole_or_not_at_all() {
        let dir = scratch("set");
        let mut set = OutputSet::new(&dir, "head").unwrap();
        write_bytes(&set.stage("head.glb").unwrap(), b"glb").unwrap();
        assert!(!dir.join("head.glb").exists(), "nothing under the final name before the commit");
        drop(set);
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0, "an abandoned set leaves nothing");
        let mut set = OutputSet::new(&dir, "head").unwrap();
        for name in ["head.glb", "head.report.json"] {
            write_bytes(&set.stage(name).unwrap(), name.as_bytes()).unwrap();
        }
        let written = set.commit().unwrap();
        assert_eq!(written, [dir.join("head.glb"), dir.join("head.report.json")]);
        let mut names: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
        names.sort();
        assert_eq!(names, ["head.glb", "head.report.json"], "the staging folder is gone");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn stale_temporaries_of_dead_processes_are_removed_and_others_kept() {
        let dir = scratch("stale");
        std::fs::create_dir_all(dir.join(".head.tmp-4000000000")).unwrap();
        let dead = [".x.glb.tmp-4000000001", ".head.tmp-4000000000"];
        let kept = [".x.glb.tmp-1".to_string(), format!(".y.tmp-{}", std::process::id()), "x.tmp-7".into()];
        std::fs::write(dir.join(dead[0]), b"").unwrap();
        for k in &kept {
            std::fs::write(dir.join(k), b"").unwrap();
        }
        write_bytes(&dir.join("out.txt"), b"x").unwrap();
        for d in dead {
            assert!(!dir.join(d).exists(), "{d} removed");
        }
        for k in &kept {
            assert!(dir.join(k).exists(), "{k} kept (running process, or not ours)");
        }
        assert_eq!(temporary_pid(".a.tmp-12"), Some(12));
        assert_eq!(temporary_pid(".a.tmp-"), None);
        assert_eq!(temporary_pid("a.tmp-12"), None);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn links_are_not_replaced() {
        let dir = scratch("link");
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("target.obj"), b"keep").unwrap();
        std::os::unix::fs::symlink("target.obj", dir.join("link.obj")).unwrap();
        let m = write_bytes(&dir.join("link.obj"), b"new").unwrap_err().to_string();
        assert!(m.contains("link.obj") && m.contains("symbolic link"), "{m}");
        assert_eq!(std::fs::read(dir.join("target.obj")).unwrap(), b"keep");
        assert!(std::fs::symlink_metadata(dir.join("link.obj")).unwrap().file_type().is_symlink());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
