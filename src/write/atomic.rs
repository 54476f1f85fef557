//! Atomic file output, one rule for every command:
//!
//! - A final path that exists and is not a regular file (a folder, device, FIFO or
//!   socket) or is a symbolic link is refused; `-` and `/dev/stdout` are written
//!   through to standard output. Nothing is ever renamed over anything but a
//!   regular file.
//! - Every file is written into a staging folder `.NAME.tmp-RANDOM/` beside its
//!   final name (created with `mkdir`, mode 0700; files in it with
//!   `O_CREAT|O_EXCL|O_NOFOLLOW`) and renamed into place when whole; a set of files
//!   (a glTF with its .bin, EXRs and report) is renamed only after every file
//!   succeeded ([`OutputSet`]). An interrupted run never leaves a truncated file,
//!   or half a set, under the final names.
//! - A staging folder holds `.facebake-lock`, which starts with [`MARKER`], the
//!   host and the process id, and which its run holds an exclusive `flock` on for
//!   as long as it lives. The operating system drops that lock when the process
//!   ends, however it ends, and the lock is seen by every process sharing the
//!   folder (other PID namespaces, containers, and other nodes over NFS, which
//!   carries `flock` as a POSIX lock). [`clean_stale`] removes only such folders
//!   whose lock is free, or, on a file system without locks, whose marker is older
//!   than [`STALE_AGE`]; anything else named like a temporary is left alone.

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use crate::error::{Error, Result};

/// The first line of every staging folder's lock file.
pub const MARKER: &str = "facebake staging folder";
/// The lock file in a staging folder.
const LOCK_NAME: &str = ".facebake-lock";
/// On a file system without locks, how old a staging folder must be to be removed.
pub const STALE_AGE: std::time::Duration = std::time::Duration::from_secs(24 * 3600);

fn folder(path: &Path) -> &Path {
    path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."))
}

/// Whether `path` names standard output (`-` or `/dev/stdout`).
pub fn is_stdout(path: &Path) -> bool {
    path == Path::new("-") || path == Path::new("/dev/stdout")
}

static STDOUT_TAKEN: AtomicBool = AtomicBool::new(false);

/// Marks standard output as an output file of this run: messages go to standard
/// error from now on (see [`crate::say`]).
pub fn take_stdout() {
    STDOUT_TAKEN.store(true, Ordering::Relaxed);
}

/// Whether standard output carries an output file of this run.
pub fn stdout_taken() -> bool {
    STDOUT_TAKEN.load(Ordering::Relaxed)
}

/// 64 unpredictable bits as hex: std's randomly keyed SipHash over the time, the
/// process id and a counter.
pub(crate) fn random_suffix() -> String {
    use std::hash::{BuildHasher, Hasher};
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u128(std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos()));
    h.write_u32(std::process::id());
    h.write_u64(COUNTER.fetch_add(1, Ordering::Relaxed));
    format!("{:016x}", h.finish())
}

/// Whether `name` is shaped like a staging folder's name, `.NAME.tmp-` and 16 hex
/// digits.
fn is_temporary_name(name: &str) -> bool {
    let Some((stem, suffix)) = name.strip_prefix('.').and_then(|n| n.rsplit_once(".tmp-")) else { return false };
    !stem.is_empty() && suffix.len() == 16 && suffix.bytes().all(|b| b.is_ascii_hexdigit())
}

/// Options that create a new file and never follow a symbolic link.
fn create_new() -> OpenOptions {
    let mut o = OpenOptions::new();
    o.write(true).create_new(true);
    no_follow(&mut o);
    o
}

fn no_follow(o: &mut OpenOptions) {
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        o.custom_flags(libc::O_NOFOLLOW);
    }
    #[cfg(not(unix))]
    let _ = o;
}

fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::fs::read_to_string("/etc/hostname"))
        .map(|h| h.trim().to_string())
        .unwrap_or_default()
}

/// A staging folder of this run, locked while it lives and removed when dropped.
struct Staging {
    path: PathBuf,
    lock: Option<File>,
}

impl Staging {
    /// A new staging folder for `name` in `dir`.
    fn new(dir: &Path, name: &str) -> Result<Staging> {
        let mut builder = std::fs::DirBuilder::new();
        #[cfg(unix)]
        std::os::unix::fs::DirBuilderExt::mode(&mut builder, 0o700);
        let (path, made) = loop {
            let path = dir.join(format!(".{name}.tmp-{}", random_suffix()));
            match builder.create(&path) {
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                made => break (path, made),
            }
        };
        made.map_err(|e| Error::io(dir, e))?;
        let mut staging = Staging { path, lock: None };
        // Locked before the marker is written: a folder with a marker and a free
        // lock is always a dead run's.
        let lock = (|| {
            let mut f = create_new().open(staging.path.join(LOCK_NAME))?;
            match f.lock() {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::Unsupported => {}
                Err(e) => return Err(e),
            }
            writeln!(f, "{MARKER}\nhost {}\npid {}", host_name(), std::process::id())?;
            Ok(f)
        })()
        .map_err(|e| Error::io(&staging.path, e))?;
        staging.lock = Some(lock);
        Ok(staging)
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.path);
    }
}

/// Whether `path` is a staging folder of a run that has ended: a real folder
/// holding our lock file with [`MARKER`], whose lock is free (or, where the file
/// system has no locks, older than [`STALE_AGE`]).
fn is_dead_staging(path: &Path) -> bool {
    if !std::fs::symlink_metadata(path).is_ok_and(|m| m.is_dir()) {
        return false;
    }
    // Open for writing too: NFS carries an exclusive `flock` only on such handles.
    let mut o = OpenOptions::new();
    o.read(true).write(true);
    no_follow(&mut o);
    let Ok(mut f) = o.open(path.join(LOCK_NAME)) else { return false };
    let mut head = vec![0; MARKER.len()];
    if !f.metadata().is_ok_and(|m| m.is_file()) || f.read_exact(&mut head).is_err() || head != MARKER.as_bytes() {
        return false;
    }
    match f.try_lock() {
        Ok(()) => true,
        Err(std::fs::TryLockError::WouldBlock) => false,
        Err(std::fs::TryLockError::Error(_)) => {
            f.metadata().and_then(|m| m.modified()).is_ok_and(|t| t.elapsed().is_ok_and(|age| age > STALE_AGE))
        }
    }
}

/// Removes the staging folders in `dir` that runs which have ended left behind
/// (see the module's notes); nothing else.
pub fn clean_stale(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        if entry.file_name().to_str().is_some_and(is_temporary_name) && is_dead_staging(&entry.path()) {
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
}

/// A final name must be a regular file or not exist: a symbolic link would be
/// replaced by a file, and a device, FIFO, socket or folder must never be renamed
/// over.
fn check_final(path: &Path) -> Result<()> {
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => Err(Error::input(
            path.display(),
            "is a symbolic link; refused (write to the file it points to, or remove the link first)",
        )),
        Ok(m) if !m.is_file() => Err(Error::input(
            path.display(),
            "exists and is not a regular file (a folder, device, FIFO or socket); refused: outputs replace \
             regular files only (give `-` or /dev/stdout for standard output)",
        )),
        _ => Ok(()),
    }
}

/// Refuses `output` (the value of `flag`) when it is one of `inputs`, naming both.
pub fn refuse_input<'p>(flag: &str, output: &Path, inputs: impl IntoIterator<Item = &'p Path>) -> Result<()> {
    for input in inputs {
        if same_file(output, input) {
            return Err(Error::input(
                "command line",
                format!("{flag} {} is an input of this run ({}); give another path", output.display(), input.display()),
            ));
        }
    }
    Ok(())
}

/// Whether `a` and `b` name the same existing file.
pub fn same_file(a: &Path, b: &Path) -> bool {
    matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y)
}

/// Writes `path` through `write`, atomically (standard output for `-` and
/// `/dev/stdout`). Creates the parent folder.
pub fn write_file(path: &Path, write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>) -> Result<()> {
    if is_stdout(path) {
        take_stdout();
        // A reader that stops early (`| head`) is not an error, as for messages.
        let mut out = std::io::stdout().lock();
        return match write(&mut out).and_then(|_| out.flush()) {
            Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(Error::io(path, e)),
            _ => Ok(()),
        };
    }
    check_final(path)?;
    let dir = folder(path);
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    clean_stale(dir);
    let name = path.file_name().ok_or_else(|| Error::input(path.display(), "not a file name"))?;
    let staging = Staging::new(dir, &name.to_string_lossy())?;
    let tmp = staging.path.join(name);
    let result = (|| {
        let mut w = BufWriter::new(create_new().open(&tmp)?);
        write(&mut w)?;
        w.into_inner().map_err(|e| e.into_error())?.sync_all()
    })();
    result.map_err(|e| Error::io(path, e))?;
    check_final(path)?;
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
}

/// Writes `bytes` to `path`, atomically.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    write_file(path, |w| w.write_all(bytes))
}

/// Files of one run, staged in a staging folder `DIR/.STEM.tmp-RANDOM/` and renamed
/// into `DIR` by [`OutputSet::commit`] in the order they were staged (so the
/// report, staged last, appears last). Dropped without a commit, the staging
/// folder is removed.
pub struct OutputSet {
    dir: PathBuf,
    staging: Staging,
    names: Vec<String>,
}

impl OutputSet {
    /// A new set for files named `STEM.*` in `dir` (created if needed); removes
    /// stale temporaries of ended runs from `dir` first.
    pub fn new(dir: &Path, stem: &str) -> Result<OutputSet> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        clean_stale(dir);
        let staging = Staging::new(dir, stem)?;
        Ok(OutputSet { dir: dir.to_path_buf(), staging, names: Vec::new() })
    }

    /// Where to write the file `name` now (in the staging folder).
    pub fn stage(&mut self, name: &str) -> Result<PathBuf> {
        check_final(&self.dir.join(name))?;
        if !self.names.iter().any(|n| n == name) {
            self.names.push(name.to_string());
        }
        Ok(self.staging.path.join(name))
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
            check_final(&to)?;
            std::fs::rename(self.staging.path.join(name), &to).map_err(|e| Error::io(&to, e))?;
            out.push(to);
        }
        drop(lock);
        Ok(out)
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
    fn only_staging_folders_of_ended_runs_are_removed() {
        let dir = scratch("stale");
        std::fs::create_dir_all(&dir).unwrap();
        // An ended run: its lock is released (as the OS does when a process dies)
        // and its folder is left behind.
        let mut ended = Staging::new(&dir, "head").unwrap();
        std::fs::write(ended.path.join("head.glb"), b"partial").unwrap();
        drop(ended.lock.take());
        let ended_path = ended.path.clone();
        std::mem::forget(ended);
        let running = Staging::new(&dir, "other").unwrap();
        // Named like temporaries but not ours: a user's file and folder, a folder
        // whose lock file is a link to a marker.
        let theirs = [".x.glb.tmp-0123456789abcdef", ".y.tmp-00000000000000ff", ".z.tmp-fedcba9876543210"];
        std::fs::write(dir.join(theirs[0]), b"mine").unwrap();
        std::fs::create_dir(dir.join(theirs[1])).unwrap();
        std::fs::create_dir(dir.join(theirs[2])).unwrap();
        std::fs::write(dir.join("marker.txt"), MARKER).unwrap();
        #[cfg(unix)]
        std::os::unix::fs::symlink(dir.join("marker.txt"), dir.join(theirs[2]).join(LOCK_NAME)).unwrap();
        write_bytes(&dir.join("out.txt"), b"x").unwrap();
        assert!(!ended_path.exists(), "an ended run's folder is removed");
        assert!(running.path.join(LOCK_NAME).exists(), "a running one is kept");
        for t in theirs {
            assert!(dir.join(t).exists(), "{t} kept (not ours)");
        }
        assert!(is_temporary_name(".a.tmp-0123456789abcdef"));
        assert!(!is_temporary_name(".a.tmp-12") && !is_temporary_name("a.tmp-0123456789abcdef"));
        drop(running);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn temporary_names_are_unpredictable_and_each_holds_a_marker() {
        let dir = scratch("names");
        std::fs::create_dir_all(&dir).unwrap();
        let (a, b) = (Staging::new(&dir, "x").unwrap(), Staging::new(&dir, "x").unwrap());
        assert_ne!(a.path, b.path);
        let text = std::fs::read_to_string(a.path.join(LOCK_NAME)).unwrap();
        assert!(text.starts_with(MARKER) && text.contains(&format!("pid {}", std::process::id())), "{text}");
        assert!(!is_dead_staging(&a.path), "held by this process");
        drop((a, b));
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn devices_fifos_and_folders_are_never_renamed_over() {
        let dir = scratch("devices");
        std::fs::create_dir_all(dir.join("folder")).unwrap();
        let fifo = dir.join("fifo");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        for path in [Path::new("/dev/null").to_path_buf(), fifo.clone(), dir.join("folder")] {
            let m = write_bytes(&path, b"x").unwrap_err().to_string();
            assert!(m.contains(&*path.to_string_lossy()) && m.contains("not a regular file"), "{m}");
        }
        use std::os::unix::fs::FileTypeExt;
        assert!(std::fs::symlink_metadata("/dev/null").unwrap().file_type().is_char_device());
        assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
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
