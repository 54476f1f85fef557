//! `facebake view`: serves the viewer page and one baked `.glb` on 127.0.0.1, and
//! prints the URL.
//!
//! The page is built from tools/viewer into assets/viewer (`npm run build:viewer`,
//! committed, checked against its sources by tools/test.sh) and embedded in the
//! binary: [`PAGES`] lists every file the server sends, by route. `--viewer-dir`
//! serves another build of it instead, read into memory at start.
//!
//! What the server answers is fixed at start. A request path is looked up in that
//! table as it is; it is never joined to a folder, so `..`, encoded dots, absolute
//! paths and links reach nothing else. The model is opened once at start
//! (`O_NOFOLLOW`, checked to be a regular GLB file) and every response streams from
//! that handle in [`CHUNK`] pieces, so a file swapped or linked in later is never
//! served and no client costs a copy of the file. It holds whatever clients do: at
//! most `--clients` connections at once (the rest are told 503 and closed), a request
//! head must arrive within `--timeout`, each [`CHUNK`] of a response must be taken
//! within `--timeout`, and requests whose Host is not 127.0.0.1 or localhost (with
//! the served port) are refused, so a page on another site that rebinds its name to
//! 127.0.0.1 cannot read the model.
//!
//! `--pick HEAD` serves the landmark picking page instead, with the head and the
//! landmark set from src/cli/pick.rs; its one `POST` route, the save, is checked here
//! (this server's Origin, the page's token, JSON of a stated, bounded length arriving
//! in time) and there (names, indices, the skin) before the file is written.

use std::borrow::Cow;
use std::collections::HashMap;
use std::fs::File;
use std::io::{Read, Write};
use std::net::{Shutdown, TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use clap::Args;

use super::pick::{self, Picker};
use crate::error::{Error, Result};

/// Where the page asks for the model.
pub const MODEL_PATH: &str = "/model.glb";
/// Most files taken from a `--viewer-dir` folder (the built page has about ten).
const MAX_FILES: usize = 1000;
/// Most bytes taken from a `--viewer-dir` folder (the built page has 2.4 MB).
const MAX_DIR_BYTES: u64 = 64 << 20;
/// Deepest folder nesting taken from a `--viewer-dir` folder.
const MAX_DEPTH: usize = 8;
/// Longest request head read, bytes.
const MAX_HEAD: usize = 8192;
/// The piece a response is written in: read from the model's handle into one
/// buffer per connection, and each piece must be taken within `--timeout`.
pub const CHUNK: usize = 64 * 1024;
/// Stack of a connection's thread (it holds the request head; buffers are on the heap).
const THREAD_STACK: usize = 256 * 1024;
/// Most bytes read from a client after its response, before closing, and for how long.
const MAX_DRAIN: u64 = 1 << 20;
const DRAIN_TIME: Duration = Duration::from_secs(1);

const HTML: &str = "text/html; charset=utf-8";
const JS: &str = "text/javascript; charset=utf-8";
const CSS: &str = "text/css; charset=utf-8";
const TEXT: &str = "text/plain; charset=utf-8";
const GLB: &str = "model/gltf-binary";

/// One file of the built pages, embedded in the binary.
pub struct Asset {
    /// The URL path it is served at.
    pub route: &'static str,
    /// Its path under assets/.
    pub file: &'static str,
    /// Its bytes.
    pub bytes: &'static [u8],
    /// Its Content-Type.
    pub content_type: &'static str,
}

macro_rules! asset {
    ($route:literal, $file:literal, $kind:expr) => {
        Asset {
            route: $route,
            file: $file,
            bytes: include_bytes!(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/", $file)),
            content_type: $kind,
        }
    };
}

/// Every file the server sends besides the model, by route. A page added in its own
/// folder under assets/ (built by tools/viewer/build.mjs or its own script) is
/// served once its files have rows here; a test checks that every file in a folder
/// listed here has its row. Pages can import the viewer's three.js at /three/.
pub const PAGES: &[Asset] = &[
    asset!("/", "viewer/index.html", HTML),
    asset!("/viewer.js", "viewer/viewer.js", JS),
    asset!("/viewer.css", "viewer/viewer.css", CSS),
    asset!("/face.js", "viewer/face.js", JS),
    asset!("/experiment.html", "viewer/experiment.html", HTML),
    asset!("/experiment.js", "viewer/experiment.js", JS),
    asset!("/experiment.css", "viewer/experiment.css", CSS),
    asset!("/pick.html", "viewer/pick.html", HTML),
    asset!("/pick.js", "viewer/pick.js", JS),
    asset!("/pick.css", "viewer/pick.css", CSS),
    asset!("/three/LICENSE", "viewer/three/LICENSE", TEXT),
    asset!("/three/build/three.module.js", "viewer/three/build/three.module.js", JS),
    asset!("/three/build/three.core.js", "viewer/three/build/three.core.js", JS),
    asset!("/three/examples/jsm/loaders/GLTFLoader.js", "viewer/three/examples/jsm/loaders/GLTFLoader.js", JS),
    asset!("/three/examples/jsm/controls/OrbitControls.js", "viewer/three/examples/jsm/controls/OrbitControls.js", JS),
    asset!(
        "/three/examples/jsm/utils/BufferGeometryUtils.js",
        "viewer/three/examples/jsm/utils/BufferGeometryUtils.js",
        JS
    ),
    asset!("/three/examples/jsm/utils/SkeletonUtils.js", "viewer/three/examples/jsm/utils/SkeletonUtils.js", JS),
];

#[derive(Args, Debug)]
#[command(
    after_help = "Examples:\n  facebake view                              the default bake, out/facebake_head.glb\n  facebake view out/other.glb --port 8080\n  facebake view --pick head.obj --unit 0.01   click landmarks on a head; saves head.lm.toml for `fit`\n\nThe page is inside the binary. The file is opened once at start: after a new bake, restart view."
)]
pub struct ViewArgs {
    /// The baked .glb to show (default: out/facebake_head.glb, made by `facebake bake`).
    pub file: Option<PathBuf>,
    /// Port on 127.0.0.1, 1-65535; 0 picks a free one.
    #[arg(long, value_name = "PORT", default_value_t = 0)]
    pub port: u16,
    /// Most connections served at once, 1-1024; more are answered 503 and closed.
    #[arg(long, value_name = "N", default_value_t = 64, value_parser = clap::value_parser!(u16).range(1..=1024))]
    pub clients: u16,
    /// Seconds a client may take to send its request, and to take each 64 KiB of the
    /// response, 1-600; slower clients are dropped.
    #[arg(long, value_name = "SECONDS", default_value_t = 10, value_parser = clap::value_parser!(u16).range(1..=600))]
    pub timeout: u16,
    /// Serve the experiment page instead of the viewer: one subject's session of the
    /// paper's two subjective experiments on the file (baked with the muscles set),
    /// saved as a subject file for `facebake decide` (docs/DECIDE.md).
    #[arg(long)]
    pub experiment: bool,
    /// The experiment's protocol (JSON or TOML, `facebake-protocol-1`); default: the
    /// paper's (Table 3's expressions and muscles, every transition, patterns I-V).
    /// Implies --experiment.
    #[arg(long, value_name = "FILE")]
    pub protocol: Option<PathBuf>,
    /// FACS tables for the experiment's protocol (TOML); default: the built-in tables.
    #[arg(long, value_name = "TOML")]
    pub facs: Option<PathBuf>,
    /// Pick landmarks on this head (OBJ, .glb, .gltf or .vrm, loaded as `fit` loads
    /// it) instead of viewing a bake: the page saves the landmark file that `fit
    /// --landmarks` takes (docs/FIT.md).
    #[arg(long, value_name = "HEAD", conflicts_with_all = ["file", "experiment", "protocol", "facs"])]
    pub pick: Option<PathBuf>,
    /// With --pick: the landmark file the page saves (default: HEAD with
    /// `.lm.toml`). When it exists, picking starts from its points.
    #[arg(short, long, value_name = "LM.toml", requires = "pick")]
    pub output: Option<PathBuf>,
    /// With --pick: the landmark file to start from (default: the output, if it exists).
    #[arg(long, value_name = "LM.toml", requires = "pick")]
    pub landmarks: Option<PathBuf>,
    /// With --pick: metres per unit of HEAD, as `fit` takes it.
    #[arg(long, value_name = "M", requires = "pick")]
    pub unit: Option<f64>,
    /// With --pick and a glTF HEAD: read only the node (or mesh) of this name.
    #[arg(long, value_name = "NAME", requires = "pick")]
    pub mesh_node: Option<String>,
    /// Serve the page from this folder (a build of tools/viewer: `cd tools && npm ci &&
    /// npm run build:viewer -- DIR`) instead of the one in the binary.
    #[arg(long, value_name = "DIR")]
    pub viewer_dir: Option<PathBuf>,
}

/// How much the server gives any client.
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    /// Connections served at once.
    pub clients: usize,
    /// For the request head, and for each [`CHUNK`] of the response.
    pub timeout: Duration,
}

/// The model, open for the whole run.
pub struct Model {
    file: File,
    len: u64,
    name: String,
}

/// Opens `path` without following a final symbolic link (and without blocking on a
/// FIFO), then checks on the handle that it is a regular file.
fn open_regular(path: &Path) -> Result<File> {
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    std::os::unix::fs::OpenOptionsExt::custom_flags(&mut options, libc::O_NOFOLLOW | libc::O_NONBLOCK);
    let file = options.open(path).map_err(|e| match e.raw_os_error() {
        #[cfg(unix)]
        Some(libc::ELOOP) => Error::input(path.display(), "is a symbolic link; refused (give the file it points to)"),
        _ if e.kind() == std::io::ErrorKind::NotFound => {
            Error::input(path.display(), "no such file (bake one with `facebake bake`)")
        }
        _ => Error::io(path, e),
    })?;
    let meta = file.metadata().map_err(|e| Error::io(path, e))?;
    if !meta.is_file() {
        return Err(Error::input(path.display(), "not a regular file (give a baked .glb)"));
    }
    Ok(file)
}

#[cfg(unix)]
fn read_at(file: &File, buf: &mut [u8], offset: u64) -> std::io::Result<()> {
    std::os::unix::fs::FileExt::read_exact_at(file, buf, offset)
}

#[cfg(windows)]
fn read_at(file: &File, mut buf: &mut [u8], mut offset: u64) -> std::io::Result<()> {
    while !buf.is_empty() {
        match std::os::windows::fs::FileExt::seek_read(file, buf, offset)? {
            0 => return Err(std::io::ErrorKind::UnexpectedEof.into()),
            n => {
                buf = &mut buf[n..];
                offset += n as u64;
            }
        }
    }
    Ok(())
}

impl Model {
    /// Opens the baked file and checks its GLB header (magic, version 2, a length
    /// equal to the file's size).
    pub fn open(path: &Path) -> Result<Model> {
        let file = open_regular(path)?;
        let len = file.metadata().map_err(|e| Error::io(path, e))?.len();
        let mut header = [0u8; 12];
        if len < 12 || read_at(&file, &mut header, 0).is_err() {
            return Err(Error::input(
                path.display(),
                format!("not a GLB: {len} bytes, shorter than its 12-byte header"),
            ));
        }
        let word = |i: usize| u32::from_le_bytes([header[i], header[i + 1], header[i + 2], header[i + 3]]);
        if &header[..4] != b"glTF" {
            return Err(Error::input(path.display(), "not a GLB: header magic is not `glTF` (give a baked .glb)"));
        }
        if word(4) != 2 {
            return Err(Error::input(path.display(), format!("GLB header version is {}, not 2", word(4))));
        }
        if u64::from(word(8)) != len {
            return Err(Error::input(
                path.display(),
                format!("GLB header length is {}, the file has {len} bytes", word(8)),
            ));
        }
        let name = path.file_name().map_or_else(|| "model.glb".into(), |n| n.to_string_lossy().into_owned());
        Ok(Model { file, len, name })
    }

    /// Content-Disposition naming the file: an ASCII `filename` and RFC 6266's
    /// percent-encoded UTF-8 `filename*` (what the page shows in its header).
    fn disposition(&self) -> String {
        let plain: String =
            self.name.chars().map(|c| if c.is_ascii_alphanumeric() || "._-".contains(c) { c } else { '_' }).collect();
        let encoded: String = self
            .name
            .bytes()
            .map(|b| {
                if b.is_ascii_alphanumeric() || b"._-".contains(&b) {
                    (b as char).to_string()
                } else {
                    format!("%{b:02X}")
                }
            })
            .collect();
        format!("inline; filename=\"{plain}\"; filename*=UTF-8''{encoded}")
    }
}

/// The page's files: route → bytes and content type.
type Files = HashMap<String, (Cow<'static, [u8]>, &'static str)>;

/// What the server may send: the page's files by route, and the model (or, when
/// picking, the head and its landmarks).
pub struct Site {
    files: Files,
    model: Option<Model>,
    pick: Option<Picker>,
}

fn content_type(path: &Path) -> &'static str {
    match path.extension().and_then(|e| e.to_str()).unwrap_or("") {
        "html" => HTML,
        "js" | "mjs" => JS,
        "css" => CSS,
        "json" => "application/json",
        "png" => "image/png",
        "svg" => "image/svg+xml",
        "glb" => GLB,
        "" | "txt" => TEXT,
        _ => "application/octet-stream",
    }
}

impl Site {
    /// The embedded pages ([`PAGES`]) and the model.
    pub fn embedded(model: Model) -> Site {
        Site { files: Site::embedded_files(), model: Some(model), pick: None }
    }

    /// The page's files under `viewer_dir` ([`Site::dir_files`]) and the model.
    pub fn from_dir(viewer_dir: &Path, model: Model) -> Result<Site> {
        Ok(Site { files: Site::dir_files(viewer_dir)?, model: Some(model), pick: None })
    }

    /// The picking page at `/` (from `files`, the embedded pages or a folder's), and
    /// the session's head and landmarks; no model.
    pub fn picking(mut files: Files, picker: Picker) -> Result<Site> {
        let page = files
            .get("/pick.html")
            .cloned()
            .ok_or_else(|| Error::input("--viewer-dir", "no pick.html: not a build of this version's pages"))?;
        files.insert("/".into(), page);
        Ok(Site { files, model: None, pick: Some(picker) })
    }

    /// The embedded pages ([`PAGES`]) by route.
    pub fn embedded_files() -> Files {
        PAGES.iter().map(|a| (a.route.to_string(), (Cow::Borrowed(a.bytes), a.content_type))).collect()
    }

    /// The page's files under `viewer_dir` (which must hold `index.html`; regular files
    /// only, symbolic links skipped), read now, by their relative paths, with `/` for
    /// `index.html`.
    pub fn dir_files(viewer_dir: &Path) -> Result<Files> {
        if !viewer_dir.join("index.html").is_file() {
            return Err(Error::input(
                viewer_dir.display(),
                "no index.html: not a built viewer page (build one with `cd tools && npm ci && npm run build:viewer -- DIR`)",
            ));
        }
        let mut files = HashMap::new();
        let mut total = 0u64;
        let mut stack = vec![(viewer_dir.to_path_buf(), String::new(), 0usize)];
        while let Some((dir, prefix, depth)) = stack.pop() {
            let entries = std::fs::read_dir(&dir).map_err(|e| Error::io(&dir, e))?;
            for entry in entries {
                let entry = entry.map_err(|e| Error::io(&dir, e))?;
                let kind = entry.file_type().map_err(|e| Error::io(&entry.path(), e))?;
                let Some(name) = entry.file_name().to_str().map(str::to_string) else { continue };
                let url = format!("{prefix}/{name}");
                if kind.is_dir() && depth < MAX_DEPTH {
                    stack.push((entry.path(), url, depth + 1));
                } else if kind.is_file() {
                    let path = entry.path();
                    let mut bytes = Vec::new();
                    let budget = MAX_DIR_BYTES - total;
                    open_regular(&path)?.take(budget + 1).read_to_end(&mut bytes).map_err(|e| Error::io(&path, e))?;
                    total += bytes.len() as u64;
                    if files.len() >= MAX_FILES || total > MAX_DIR_BYTES {
                        return Err(Error::input(
                            viewer_dir.display(),
                            format!(
                                "more than {MAX_FILES} files or {} MiB: not a built viewer page",
                                MAX_DIR_BYTES >> 20
                            ),
                        ));
                    }
                    files.insert(url, (Cow::Owned(bytes), content_type(&path)));
                }
            }
        }
        let index = files.get("/index.html").cloned().ok_or_else(|| {
            Error::input(
                viewer_dir.join("index.html").display(),
                "not a regular file (a built page's index.html is one)",
            )
        })?;
        files.insert("/".into(), index);
        Ok(files)
    }

    /// The experiment page at `/`, and `protocol` at `/protocol.json`.
    pub fn with_experiment(mut self, protocol: Vec<u8>) -> Result<Site> {
        let page =
            self.files.get("/experiment.html").cloned().ok_or_else(|| {
                Error::input("--viewer-dir", "no experiment.html: not a build of this version's pages")
            })?;
        self.files.insert("/".into(), page);
        self.files.insert("/protocol.json".into(), (Cow::Owned(protocol), "application/json"));
        Ok(self)
    }

    /// The page file for a request target (its query string ignored), if it is in the table.
    fn page(&self, target: &str) -> Option<&(Cow<'static, [u8]>, &'static str)> {
        self.files.get(target.split(['?', '#']).next().unwrap_or(""))
    }

    fn is_model(target: &str) -> bool {
        target.split(['?', '#']).next() == Some(MODEL_PATH)
    }
}

/// Writes `bytes`, each [`CHUNK`] of it within `timeout`: a client that takes less
/// than that is dropped (however long it keeps reading a byte at a time).
fn send(stream: &mut TcpStream, bytes: &[u8], timeout: Duration) -> std::io::Result<()> {
    for chunk in bytes.chunks(CHUNK) {
        let deadline = Instant::now() + timeout;
        let mut rest = chunk;
        while !rest.is_empty() {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(std::io::ErrorKind::TimedOut.into());
            }
            stream.set_write_timeout(Some(left))?;
            match stream.write(rest) {
                Ok(0) => return Err(std::io::ErrorKind::WriteZero.into()),
                Ok(n) => rest = &rest[n..],
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
    }
    Ok(())
}

fn response_head(status: &str, kind: &str, len: u64, extra: &str) -> String {
    format!(
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {len}\r\nCache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\n{extra}Connection: close\r\n\r\n"
    )
}

fn respond(
    stream: &mut TcpStream,
    status: &str,
    body: &[u8],
    head_only: bool,
    timeout: Duration,
) -> std::io::Result<()> {
    send(stream, response_head(status, TEXT, body.len() as u64, "").as_bytes(), timeout)?;
    if !head_only {
        send(stream, body, timeout)?;
    }
    Ok(())
}

/// The request head's length and the bytes read (the head and what followed it);
/// or why a request head could not be read: the status to answer, or none (the
/// connection failed).
fn read_head(
    stream: &mut TcpStream,
    buf: &mut [u8],
    timeout: Duration,
) -> Result<(usize, usize), Option<&'static str>> {
    let deadline = Instant::now() + timeout;
    let mut filled = 0;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(Some("408 Request Timeout"));
        }
        stream.set_read_timeout(Some(left)).map_err(|_| None)?;
        let n = match stream.read(&mut buf[filled..]) {
            Ok(0) => return Err(None),
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {
                return Err(Some("408 Request Timeout"))
            }
            Err(_) => return Err(None),
        };
        let from = filled.saturating_sub(3);
        filled += n;
        if let Some(end) = buf[from..filled].windows(4).position(|w| w == b"\r\n\r\n") {
            return Ok((from + end + 4, filled));
        }
        if filled == buf.len() {
            return Err(Some("431 Request Header Fields Too Large"));
        }
    }
}

/// Whether a Host header names this server: 127.0.0.1 or localhost, with the
/// served port or none.
pub fn host_allowed(host: &str, port: u16) -> bool {
    let host = host.trim().to_ascii_lowercase();
    let (name, given) = match host.rsplit_once(':') {
        Some((name, p)) => (name, Some(p)),
        None => (host.as_str(), None),
    };
    matches!(name, "127.0.0.1" | "localhost") && given.is_none_or(|p| p == port.to_string())
}

/// The values of the header fields named `name` (any case).
fn field<'a>(fields: &[(&'a str, &'a str)], name: &str) -> Vec<&'a str> {
    fields.iter().filter(|(n, _)| n.trim().eq_ignore_ascii_case(name)).map(|(_, v)| v.trim()).collect()
}

/// A save from the picking page: the request is checked (POST; this server's
/// Origin; the page's token; a JSON body of a stated length, at most
/// [`pick::MAX_BODY`], arriving within the timeout), then handed to the picker,
/// which checks the points and writes the file. Its JSON answer, or the status and
/// why.
fn save(
    stream: &mut TcpStream,
    picker: &Picker,
    method: &str,
    fields: &[(&str, &str)],
    read: &[u8],
    port: u16,
    timeout: Duration,
) -> Result<String, (&'static str, String)> {
    let refuse = |status: &'static str, why: &str| Err((status, why.to_string()));
    if method != "POST" {
        return refuse("405 Method Not Allowed", "a save is a POST");
    }
    let origin_ok = |o: &&str| {
        let o = o.to_ascii_lowercase();
        o == format!("http://127.0.0.1:{port}") || o == format!("http://localhost:{port}")
    };
    if !matches!(field(fields, "origin").as_slice(), [o] if origin_ok(o)) {
        return refuse("403 Forbidden", "a save must come from this server's page (Origin)");
    }
    if !matches!(field(fields, pick::TOKEN_HEADER).as_slice(), [t] if *t == picker.token()) {
        return refuse("403 Forbidden", "a save must carry the page's token");
    }
    let json = |t: &&str| t.split(';').next().is_some_and(|m| m.trim().eq_ignore_ascii_case("application/json"));
    if !matches!(field(fields, "content-type").as_slice(), [t] if json(t)) {
        return refuse("415 Unsupported Media Type", "a save is application/json");
    }
    if !field(fields, "transfer-encoding").is_empty() {
        return refuse("411 Length Required", "give the body's Content-Length, not a transfer encoding");
    }
    let length = match field(fields, "content-length").as_slice() {
        [n] if !n.is_empty() && n.len() <= 9 && n.bytes().all(|b| b.is_ascii_digit()) => {
            n.parse::<usize>().unwrap_or(usize::MAX)
        }
        [] => return refuse("411 Length Required", "give the body's Content-Length"),
        _ => return refuse("400 Bad Request", "one Content-Length, a number of bytes"),
    };
    if length > pick::MAX_BODY {
        return Err(("413 Content Too Large", format!("a save is at most {} bytes", pick::MAX_BODY)));
    }
    let body = read_body(stream, read, length, timeout).map_err(|status| (status, "the body did not arrive".into()))?;
    picker.save(&body)
}

/// `len` bytes of a request body: what was read with the head, then the rest,
/// all within `timeout` (`len` is checked by the caller).
fn read_body(stream: &mut TcpStream, read: &[u8], len: usize, timeout: Duration) -> Result<Vec<u8>, &'static str> {
    let deadline = Instant::now() + timeout;
    let mut body = read[..read.len().min(len)].to_vec();
    let mut piece = [0u8; 4096];
    while body.len() < len {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() || stream.set_read_timeout(Some(left)).is_err() {
            return Err("408 Request Timeout");
        }
        let want = (len - body.len()).min(piece.len());
        match stream.read(&mut piece[..want]) {
            Ok(0) => return Err("400 Bad Request"),
            Ok(n) => body.extend_from_slice(&piece[..n]),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {
                return Err("408 Request Timeout")
            }
            Err(_) => return Err("400 Bad Request"),
        }
    }
    Ok(body)
}

/// Answers one request on `stream`.
fn answer(stream: &mut TcpStream, site: &Site, port: u16, timeout: Duration) -> std::io::Result<()> {
    let mut buf = [0u8; MAX_HEAD];
    let (len, filled) = match read_head(stream, &mut buf, timeout) {
        Ok(read) => read,
        Err(Some(status)) => return respond(stream, status, b"incomplete request\n", false, timeout),
        Err(None) => return Ok(()),
    };
    let head = String::from_utf8_lossy(&buf[..len]);
    let mut lines = head.split("\r\n");
    let mut parts = lines.next().unwrap_or("").split(' ');
    let (method, target) = (parts.next().unwrap_or(""), parts.next().unwrap_or(""));
    let fields: Vec<(&str, &str)> = lines.filter_map(|l| l.split_once(':')).collect();
    if !matches!(field(&fields, "host").as_slice(), [host] if host_allowed(host, port)) {
        let body = format!("this server answers only to 127.0.0.1:{port} and localhost:{port}\n");
        return respond(stream, "403 Forbidden", body.as_bytes(), false, timeout);
    }
    let path = target.split(['?', '#']).next().unwrap_or("");
    if let Some(picker) = site.pick.as_ref().filter(|_| path == pick::SAVE_PATH) {
        let (status, kind, body) = match save(stream, picker, method, &fields, &buf[len..filled], port, timeout) {
            Ok(json) => ("200 OK", "application/json", json),
            Err((status, message)) => (status, TEXT, message + "\n"),
        };
        send(stream, response_head(status, kind, body.len() as u64, "").as_bytes(), timeout)?;
        return send(stream, body.as_bytes(), timeout);
    }
    if !matches!(method, "GET" | "HEAD") {
        return respond(stream, "405 Method Not Allowed", b"only GET and HEAD\n", false, timeout);
    }
    let head_only = method == "HEAD";
    let dynamic = site.pick.as_ref().and_then(|p| match path {
        pick::MESH_PATH => Some((Cow::Borrowed(p.mesh()), "application/octet-stream")),
        pick::REFERENCE_PATH => Some((Cow::Borrowed(p.reference()), "application/octet-stream")),
        pick::STATE_PATH => Some((Cow::Owned(p.state_json()), "application/json")),
        _ => None,
    });
    if let Some((body, kind)) = dynamic {
        send(stream, response_head("200 OK", kind, body.len() as u64, "").as_bytes(), timeout)?;
        return if head_only { Ok(()) } else { send(stream, &body, timeout) };
    }
    if let Some(model) = site.model.as_ref().filter(|_| Site::is_model(target)) {
        let extra = format!("Content-Disposition: {}\r\n", model.disposition());
        send(stream, response_head("200 OK", GLB, model.len, &extra).as_bytes(), timeout)?;
        if head_only {
            return Ok(());
        }
        let mut piece = vec![0u8; CHUNK];
        let mut offset = 0u64;
        while offset < model.len {
            let n = (model.len - offset).min(CHUNK as u64) as usize;
            // A file cut short after start ends the response early (the client sees
            // fewer bytes than announced), never a different file.
            read_at(&model.file, &mut piece[..n], offset)?;
            send(stream, &piece[..n], timeout)?;
            offset += n as u64;
        }
        return Ok(());
    }
    match site.page(target) {
        Some((body, kind)) => {
            send(stream, response_head("200 OK", kind, body.len() as u64, "").as_bytes(), timeout)?;
            if head_only {
                Ok(())
            } else {
                send(stream, body, timeout)
            }
        }
        None => respond(stream, "404 Not Found", b"not found\n", head_only, timeout),
    }
}

/// One connection: the answer, then a graceful close (write side first, then what
/// the client still sends is read, at most [`MAX_DRAIN`] bytes within [`DRAIN_TIME`]
/// or the timeout, the shorter) so no reset cuts the answer short.
fn connection(mut stream: TcpStream, site: &Site, port: u16, timeout: Duration) {
    if answer(&mut stream, site, port, timeout).is_err() || stream.shutdown(Shutdown::Write).is_err() {
        return;
    }
    let deadline = Instant::now() + timeout.min(DRAIN_TIME);
    let mut buf = [0u8; 4096];
    let mut drained = 0u64;
    while drained < MAX_DRAIN {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() || stream.set_read_timeout(Some(left)).is_err() {
            return;
        }
        match stream.read(&mut buf) {
            Ok(0) => return,
            Ok(n) => drained += n as u64,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(_) => return,
        }
    }
}

/// A held connection slot, given back when its thread ends (or never starts).
struct Slot(Arc<AtomicUsize>);

impl Drop for Slot {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

/// Serves `site` on `listener` until the process ends, one thread per connection,
/// at most `limits.clients` at once: a connection past that is answered 503 without
/// waiting (whatever the socket takes at once) and closed.
pub fn serve(listener: TcpListener, site: Arc<Site>, limits: Limits) {
    let port = listener.local_addr().map_or(0, |a| a.port());
    let active = Arc::new(AtomicUsize::new(0));
    loop {
        let mut stream = match listener.accept() {
            Ok((stream, _)) => stream,
            // Out of descriptors or a connection reset before it was taken: wait a little.
            Err(_) => {
                std::thread::sleep(Duration::from_millis(10));
                continue;
            }
        };
        if active.fetch_add(1, Ordering::SeqCst) >= limits.clients {
            active.fetch_sub(1, Ordering::SeqCst);
            let body = b"busy: too many connections, try again\n";
            if stream.set_nonblocking(true).is_ok() {
                let head = response_head("503 Service Unavailable", TEXT, body.len() as u64, "Retry-After: 1\r\n");
                let _ = stream.write_all(&[head.as_bytes(), body].concat());
            }
            continue;
        }
        let slot = Slot(Arc::clone(&active));
        let site = Arc::clone(&site);
        // A thread that cannot start drops the connection and its slot.
        let _ = std::thread::Builder::new().stack_size(THREAD_STACK).spawn(move || {
            let _slot = slot;
            connection(stream, &site, port, limits.timeout);
        });
    }
}

/// The experiment's protocol as the page reads it.
fn protocol_json(a: &ViewArgs) -> Result<Vec<u8>> {
    use crate::decide::protocol::Protocol;
    let facs = match &a.facs {
        Some(p) => crate::input::facs::Facs::from_toml(&crate::input::read_text(p)?, &p.display().to_string())?,
        None => crate::input::facs::Facs::builtin(),
    };
    let rig = a.file.as_ref().map_or("out/facebake_head.glb".to_string(), |f| f.display().to_string());
    let protocol = match &a.protocol {
        Some(p) => Protocol::read(p, &facs, &rig)?,
        None => Protocol::paper(&facs, &rig),
    };
    Ok(serde_json::to_vec(&protocol).expect("a protocol serialises"))
}

/// Serves the page and the file and prints the URL.
pub fn run(a: &ViewArgs) -> Result<()> {
    let experiment = a.experiment || a.protocol.is_some();
    let (site, served, what) = match &a.pick {
        Some(head) => (picking(a, head)?, head.clone(), "the landmark picking page"),
        None => {
            let glb = a.file.clone().unwrap_or_else(|| PathBuf::from("out/facebake_head.glb"));
            let model = Model::open(&glb)?;
            let site = match &a.viewer_dir {
                Some(dir) => Site::from_dir(dir, model)?,
                None => Site::embedded(model),
            };
            let site = if experiment { site.with_experiment(protocol_json(a)?)? } else { site };
            (site, glb, if experiment { "the experiment page" } else { "the viewer" })
        }
    };
    let listener = TcpListener::bind(("127.0.0.1", a.port))
        .map_err(|e| Error::input("--port", format!("cannot listen on 127.0.0.1:{}: {e}", a.port)))?;
    let port = listener.local_addr().map_err(|e| Error::input("--port", e.to_string()))?.port();
    crate::say!("http://127.0.0.1:{port}/");
    let page = a.viewer_dir.as_ref().map_or_else(|| what.to_string(), |d| format!("{what} in {}", d.display()));
    eprintln!("serving {} and {page} (Ctrl-C stops)", served.display());
    let limits = Limits { clients: usize::from(a.clients), timeout: Duration::from_secs(u64::from(a.timeout)) };
    serve(listener, Arc::new(site), limits);
    Ok(())
}

/// The picking page's site: `head` loaded as `fit` loads it, the landmarks to
/// start from (`--landmarks`, else the output when it exists), the output.
fn picking(a: &ViewArgs, head: &Path) -> Result<Site> {
    if let Some(unit) = a.unit {
        crate::input::limits::number("command line", "--unit", unit, crate::input::limits::UNIT_M)?;
    }
    let mesh = crate::input::load_mesh_node(head, a.unit.unwrap_or(1.0), a.mesh_node.as_deref())?;
    let output = a.output.clone().unwrap_or_else(|| head.with_extension("lm.toml"));
    crate::write::atomic::refuse_input("-o", &output, [head])?;
    let start = a.landmarks.clone().or_else(|| output.is_file().then(|| output.clone()));
    let picker = Picker::new(head, mesh, output, start.as_deref())?;
    let files = match &a.viewer_dir {
        Some(dir) => Site::dir_files(dir)?,
        None => Site::embedded_files(),
    };
    Site::picking(files, picker)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A minimal GLB: the 12-byte header and `body`.
    fn glb_bytes(body: &[u8]) -> Vec<u8> {
        let len = (12 + body.len()) as u32;
        [b"glTF".as_slice(), &2u32.to_le_bytes(), &len.to_le_bytes(), body].concat()
    }

    fn fixture(name: &str) -> (PathBuf, PathBuf, PathBuf) {
        let root = std::env::temp_dir().join(format!("facebake-view-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let page = root.join("page");
        std::fs::create_dir_all(page.join("three/build")).unwrap();
        std::fs::write(page.join("index.html"), "<html>page</html>").unwrap();
        std::fs::write(page.join("three/build/three.module.js"), "export {};").unwrap();
        std::fs::write(root.join("secret.txt"), "secret").unwrap();
        let glb = root.join("head.glb");
        std::fs::write(&glb, glb_bytes(b"model bytes")).unwrap();
        #[cfg(unix)]
        std::os::unix::fs::symlink(root.join("secret.txt"), page.join("link.txt")).unwrap();
        (root, page, glb)
    }

    fn get(port: u16, request: &str) -> (String, Vec<u8>) {
        let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
        s.write_all(request.as_bytes()).unwrap();
        let mut out = Vec::new();
        s.read_to_end(&mut out).unwrap();
        let split = out.windows(4).position(|w| w == b"\r\n\r\n").expect("a response head");
        let head = String::from_utf8_lossy(&out[..split]).to_string();
        (head, out[split + 4..].to_vec())
    }

    fn start(site: Site) -> u16 {
        let listener = TcpListener::bind(("127.0.0.1", 0)).unwrap();
        let port = listener.local_addr().unwrap().port();
        let limits = Limits { clients: 8, timeout: Duration::from_secs(5) };
        std::thread::spawn(move || serve(listener, Arc::new(site), limits));
        port
    }

    #[test]
    fn serves_only_the_page_and_the_model() {
        let (root, page, glb) = fixture("serve");
        let port = start(Site::from_dir(&page, Model::open(&glb).unwrap()).unwrap());
        let req = |path: &str| get(port, &format!("GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n\r\n"));

        for (path, file) in [
            ("/", page.join("index.html")),
            ("/index.html", page.join("index.html")),
            ("/?file=model.glb", page.join("index.html")),
            ("/three/build/three.module.js", page.join("three/build/three.module.js")),
            ("/model.glb", glb.clone()),
            ("/model.glb?x=1", glb.clone()),
        ] {
            let (head, body) = req(path);
            assert!(head.starts_with("HTTP/1.1 200 OK\r\n"), "{path}: {head}");
            assert_eq!(body, std::fs::read(file).unwrap(), "{path}");
        }
        let (head, _) = req("/model.glb");
        assert!(
            head.contains("\r\nContent-Disposition: inline; filename=\"head.glb\"; filename*=UTF-8''head.glb"),
            "{head}"
        );
        let secret = std::fs::read(root.join("secret.txt")).unwrap();
        for path in [
            "/../secret.txt",
            "/%2e%2e/secret.txt",
            "/three/../../secret.txt",
            "/three/..%2f..%2fsecret.txt",
            "//secret.txt",
            &format!("{}", root.join("secret.txt").display()),
            "/link.txt",
            "/head.glb",
            "http://127.0.0.1/../secret.txt",
            "/three",
            "",
        ] {
            let (head, body) = req(path);
            assert!(head.starts_with("HTTP/1.1 404 Not Found\r\n"), "{path}: {head}");
            assert_ne!(body, secret, "{path}");
        }
        let (head, _) = get(port, &format!("POST / HTTP/1.1\r\nHost: localhost:{port}\r\nContent-Length: 0\r\n\r\n"));
        assert!(head.starts_with("HTTP/1.1 405 Method Not Allowed\r\n"), "{head}");
        let (head, body) = get(port, &format!("HEAD /model.glb HTTP/1.1\r\nHost: localhost:{port}\r\n\r\n"));
        assert!(head.starts_with("HTTP/1.1 200 OK\r\n") && body.is_empty(), "{head}");
        let _ = std::fs::remove_dir_all(root);
    }

    #[test]
    fn embedded_pages_are_served_by_route() {
        let (root, _, glb) = fixture("embedded");
        let port = start(Site::embedded(Model::open(&glb).unwrap()));
        for asset in PAGES {
            let (head, body) = get(port, &format!("GET {} HTTP/1.1\r\nHost: localhost:{port}\r\n\r\n", asset.route));
            assert!(head.starts_with("HTTP/1.1 200 OK\r\n"), "{}: {head}", asset.route);
            assert!(head.contains(&format!("\r\nContent-Type: {}\r\n", asset.content_type)), "{head}");
            assert_eq!(body, asset.bytes, "{}", asset.route);
        }
        let _ = std::fs::remove_dir_all(root);
    }

    /// Every file in the folders that PAGES serves from (assets/viewer, …) is a row,
    /// once, with the bytes it has now (a rebuilt page needs a rebuilt binary), and
    /// every route is distinct.
    #[test]
    fn pages_list_every_file_of_their_folders() {
        let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
        let mut folders: Vec<&str> = PAGES.iter().map(|a| a.file.split('/').next().unwrap()).collect();
        folders.dedup();
        let mut on_disk = Vec::new();
        let mut stack: Vec<PathBuf> = folders.iter().map(|f| assets.join(f)).collect();
        while let Some(dir) = stack.pop() {
            for entry in std::fs::read_dir(&dir).unwrap() {
                let path = entry.unwrap().path();
                if path.is_dir() {
                    stack.push(path);
                } else {
                    on_disk.push(path.strip_prefix(&assets).unwrap().to_string_lossy().replace('\\', "/"));
                }
            }
        }
        on_disk.sort();
        let mut listed: Vec<String> = PAGES.iter().map(|a| a.file.to_string()).collect();
        listed.sort();
        assert_eq!(listed, on_disk);
        for asset in PAGES {
            assert_eq!(asset.bytes, std::fs::read(assets.join(asset.file)).unwrap(), "{}", asset.file);
            assert_eq!(asset.content_type, content_type(Path::new(asset.file)), "{}", asset.file);
        }
        let mut routes: Vec<&str> = PAGES.iter().map(|a| a.route).collect();
        routes.sort();
        routes.dedup();
        assert_eq!(routes.len(), PAGES.len());
    }

    #[test]
    fn hosts_other_than_this_server_are_refused() {
        for host in ["127.0.0.1:8123", "localhost:8123", "LocalHost:8123", " localhost ", "127.0.0.1"] {
            assert!(host_allowed(host, 8123), "{host}");
        }
        for host in [
            "evil.example:8123",
            "127.0.0.1:8124",
            "localhost:80",
            "127.0.0.2:8123",
            "localhost.evil:8123",
            "",
            ":8123",
        ] {
            assert!(!host_allowed(host, 8123), "{host}");
        }
    }

    #[test]
    fn missing_page_or_bad_model_is_an_input_error() {
        let (root, page, glb) = fixture("missing");
        let model = || Model::open(&glb).unwrap();
        let no_page = Site::from_dir(&root.join("nowhere"), model()).err().expect("no page");
        assert!(no_page.to_string().contains("npm run build:viewer"), "{no_page}");
        assert_eq!(no_page.exit_code(), 2);
        assert!(Site::from_dir(&page, model()).is_ok());
        let no_model = Model::open(&root.join("none.glb")).err().expect("no model");
        assert!(no_model.to_string().contains("facebake bake"), "{no_model}");
        let cases: [(&str, Vec<u8>, &str); 4] = [
            ("short.glb", b"glTF".to_vec(), "shorter than its 12-byte header"),
            ("magic.glb", [b"gltf".as_slice(), &glb_bytes(b"x")[4..]].concat(), "magic"),
            (
                "version.glb",
                [&glb_bytes(b"x")[..4], &1u32.to_le_bytes(), &glb_bytes(b"x")[8..]].concat(),
                "version is 1",
            ),
            (
                "length.glb",
                [glb_bytes(b"x"), b"tail".to_vec()].concat(),
                "GLB header length is 13, the file has 17 bytes",
            ),
        ];
        for (name, bytes, message) in cases {
            std::fs::write(root.join(name), bytes).unwrap();
            let e = Model::open(&root.join(name)).err().expect(name);
            assert!(e.to_string().contains(message) && e.to_string().contains(name), "{e}");
            assert_eq!(e.exit_code(), 2);
        }
        let folder = Model::open(&page).err().expect("a folder");
        assert!(folder.to_string().contains("not a regular file"), "{folder}");
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink(&glb, root.join("link.glb")).unwrap();
            let link = Model::open(&root.join("link.glb")).err().expect("a link");
            assert!(link.to_string().contains("symbolic link"), "{link}");
        }
        let _ = std::fs::remove_dir_all(root);
    }
}
