//! `facebake view`: serves the viewer page (tools/viewer, built into
//! tools/viewer/dist) and one baked `.glb` on 127.0.0.1, and prints the URL.
//!
//! The server answers only from a fixed table made at start: the page's files
//! (regular files under the viewer folder, symbolic links skipped) by their
//! relative paths, and the model at `/model.glb`. A request path is looked up in
//! that table as it is; it is never joined to a folder, so `..`, encoded dots,
//! absolute paths and links cannot reach anything else.

use std::collections::HashMap;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use clap::Args;

use crate::error::{Error, Result};

/// Where the page asks for the model.
pub const MODEL_PATH: &str = "/model.glb";
/// Most files taken from the viewer folder (the built page has about ten).
const MAX_FILES: usize = 1000;
/// Deepest folder nesting taken from the viewer folder.
const MAX_DEPTH: usize = 8;
/// Longest request head read, bytes.
const MAX_HEAD: usize = 8192;

#[derive(Args, Debug)]
#[command(
    after_help = "Examples:\n  facebake view                              the default bake, out/facebake_head.glb\n  facebake view out/other.glb --port 8080\n\nBuild the page once (needs Node.js): cd tools && npm ci && npm run build:viewer"
)]
pub struct ViewArgs {
    /// The baked .glb to show (default: out/facebake_head.glb, made by `facebake bake`).
    pub file: Option<PathBuf>,
    /// Port on 127.0.0.1, 1-65535; 0 picks a free one.
    #[arg(long, value_name = "PORT", default_value_t = 0)]
    pub port: u16,
    /// The built viewer page (default: tools/viewer/dist of this repository, or
    /// `viewer/` beside the binary).
    #[arg(long, value_name = "DIR")]
    pub viewer_dir: Option<PathBuf>,
}

/// The files the server may send: URL path → file and content type.
pub struct Site {
    files: HashMap<String, (PathBuf, &'static str)>,
}

fn content_type(path: &Path) -> &'static str {
    match path.extension().and_then(|e| e.to_str()).unwrap_or("") {
        "html" => "text/html; charset=utf-8",
        "js" | "mjs" => "text/javascript; charset=utf-8",
        "css" => "text/css; charset=utf-8",
        "json" => "application/json",
        "png" => "image/png",
        "svg" => "image/svg+xml",
        "glb" => "model/gltf-binary",
        _ => "application/octet-stream",
    }
}

impl Site {
    /// The page's files under `viewer_dir` (which must hold `index.html`) and the model `glb`.
    pub fn new(viewer_dir: &Path, glb: &Path) -> Result<Site> {
        if !viewer_dir.join("index.html").is_file() {
            return Err(Error::input(
                viewer_dir.display(),
                "no index.html: not a built viewer page (build it with `cd tools && npm ci && npm run build:viewer`)",
            ));
        }
        if !glb.is_file() {
            return Err(Error::input(glb.display(), "no such file (bake one with `facebake bake`)"));
        }
        let mut files = HashMap::new();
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
                    if files.len() >= MAX_FILES {
                        return Err(Error::input(
                            viewer_dir.display(),
                            format!("more than {MAX_FILES} files: not a built viewer page"),
                        ));
                    }
                    files.insert(url, (entry.path(), content_type(&entry.path())));
                }
            }
        }
        let index = viewer_dir.join("index.html");
        files.insert("/".into(), (index, "text/html; charset=utf-8"));
        files.insert(MODEL_PATH.into(), (glb.to_path_buf(), "model/gltf-binary"));
        Ok(Site { files })
    }

    /// The file for a request target (its query string ignored), if it is in the table.
    pub fn route(&self, target: &str) -> Option<&(PathBuf, &'static str)> {
        let path = target.split(['?', '#']).next().unwrap_or("");
        self.files.get(path)
    }
}

fn respond(stream: &mut TcpStream, status: &str, kind: &str, body: &[u8], head_only: bool) -> std::io::Result<()> {
    write!(
        stream,
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\nConnection: close\r\n\r\n",
        body.len()
    )?;
    if !head_only {
        stream.write_all(body)?;
    }
    stream.flush()
}

/// Answers one request on `stream`.
pub fn handle(mut stream: TcpStream, site: &Site) -> std::io::Result<()> {
    let mut reader = BufReader::new(stream.try_clone()?).take(MAX_HEAD as u64);
    let mut line = String::new();
    reader.read_line(&mut line)?;
    // Drain the header lines (the request has no body we use).
    let mut header = String::new();
    while reader.read_line(&mut header)? > 2 {
        header.clear();
    }
    let mut parts = line.split_whitespace();
    let (method, target) = (parts.next().unwrap_or(""), parts.next().unwrap_or(""));
    if !matches!(method, "GET" | "HEAD") {
        return respond(&mut stream, "405 Method Not Allowed", "text/plain", b"only GET and HEAD\n", false);
    }
    let head_only = method == "HEAD";
    match site.route(target) {
        Some((path, kind)) => match std::fs::read(path) {
            Ok(body) => respond(&mut stream, "200 OK", kind, &body, head_only),
            Err(_) => respond(&mut stream, "404 Not Found", "text/plain", b"gone\n", head_only),
        },
        None => respond(&mut stream, "404 Not Found", "text/plain", b"not found\n", head_only),
    }
}

/// Serves `site` on `listener` until the process ends, one thread per connection.
/// Each connection is closed gracefully (write side first, then whatever the
/// client still sends is read) so no reset cuts a response short.
pub fn serve(listener: TcpListener, site: Arc<Site>) {
    for stream in listener.incoming().flatten() {
        let site = Arc::clone(&site);
        std::thread::spawn(move || {
            let Ok(closer) = stream.try_clone() else { return };
            let _ = closer.set_read_timeout(Some(std::time::Duration::from_secs(2)));
            if handle(stream, &site).is_ok() && closer.shutdown(std::net::Shutdown::Write).is_ok() {
                let _ = std::io::copy(&mut (&closer).take(1 << 20), &mut std::io::sink());
            }
        });
    }
}

/// The built page: `--viewer-dir`, else `viewer/` beside the binary, else
/// tools/viewer/dist of the repository the binary was built or sits in.
fn viewer_dir(given: Option<&Path>) -> Result<PathBuf> {
    if let Some(d) = given {
        return Ok(d.to_path_buf());
    }
    let mut candidates = Vec::new();
    if let Some(exe_dir) = std::env::current_exe().ok().as_deref().and_then(Path::parent) {
        candidates.push(exe_dir.join("viewer"));
        candidates.push(exe_dir.join("../../tools/viewer/dist"));
    }
    candidates.push(Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/viewer/dist"));
    candidates.push(PathBuf::from("tools/viewer/dist"));
    if let Some(found) = candidates.iter().find(|d| d.join("index.html").is_file()) {
        return Ok(found.canonicalize().unwrap_or_else(|_| found.clone()));
    }
    let looked: Vec<String> = candidates.iter().map(|d| d.display().to_string()).collect();
    Err(Error::input(
        "--viewer-dir",
        format!(
            "the viewer page is not built (looked in {}): run `cd tools && npm ci && npm run build:viewer` in the repository, or give --viewer-dir",
            looked.join(", ")
        ),
    ))
}

/// Serves the page and the file and prints the URL.
pub fn run(a: &ViewArgs) -> Result<()> {
    let glb = a.file.clone().unwrap_or_else(|| PathBuf::from("out/facebake_head.glb"));
    let dir = viewer_dir(a.viewer_dir.as_deref())?;
    let site = Arc::new(Site::new(&dir, &glb)?);
    let listener = TcpListener::bind(("127.0.0.1", a.port))
        .map_err(|e| Error::input("--port", format!("cannot listen on 127.0.0.1:{}: {e}", a.port)))?;
    let port = listener.local_addr().map_err(|e| Error::input("--port", e.to_string()))?.port();
    crate::say!("http://127.0.0.1:{port}/");
    eprintln!("serving {} and the viewer in {} (Ctrl-C stops)", glb.display(), dir.display());
    serve(listener, site);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixture(name: &str) -> (PathBuf, PathBuf, PathBuf) {
        let root = std::env::temp_dir().join(format!("facebake-view-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let page = root.join("page");
        std::fs::create_dir_all(page.join("three/build")).unwrap();
        std::fs::write(page.join("index.html"), "<html>page</html>").unwrap();
        std::fs::write(page.join("three/build/three.module.js"), "export {};").unwrap();
        std::fs::write(root.join("secret.txt"), "secret").unwrap();
        let glb = root.join("head.glb");
        std::fs::write(&glb, b"glTF model bytes").unwrap();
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
        (head.lines().next().unwrap_or("").to_string(), out[split + 4..].to_vec())
    }

    #[test]
    fn serves_only_the_page_and_the_model() {
        let (root, page, glb) = fixture("serve");
        let site = Arc::new(Site::new(&page, &glb).unwrap());
        let listener = TcpListener::bind(("127.0.0.1", 0)).unwrap();
        let port = listener.local_addr().unwrap().port();
        std::thread::spawn(move || serve(listener, site));
        let req = |path: &str| get(port, &format!("GET {path} HTTP/1.1\r\nHost: x\r\n\r\n"));

        for (path, file) in [
            ("/", page.join("index.html")),
            ("/index.html", page.join("index.html")),
            ("/?file=model.glb", page.join("index.html")),
            ("/three/build/three.module.js", page.join("three/build/three.module.js")),
            ("/model.glb", glb.clone()),
        ] {
            let (status, body) = req(path);
            assert_eq!(status, "HTTP/1.1 200 OK", "{path}");
            assert_eq!(body, std::fs::read(file).unwrap(), "{path}");
        }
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
            let (status, body) = req(path);
            assert_eq!(status, "HTTP/1.1 404 Not Found", "{path}");
            assert_ne!(body, secret, "{path}");
        }
        let (status, _) = get(port, "POST / HTTP/1.1\r\nContent-Length: 0\r\n\r\n");
        assert_eq!(status, "HTTP/1.1 405 Method Not Allowed");
        let (status, body) = get(port, "HEAD /model.glb HTTP/1.1\r\n\r\n");
        assert_eq!((status.as_str(), body.len()), ("HTTP/1.1 200 OK", 0));
        let _ = std::fs::remove_dir_all(root);
    }

    #[test]
    fn missing_page_or_model_is_an_input_error() {
        let (root, page, glb) = fixture("missing");
        let no_page = Site::new(&root.join("nowhere"), &glb).err().expect("no page");
        assert!(no_page.to_string().contains("npm run build:viewer"), "{no_page}");
        assert_eq!(no_page.exit_code(), 2);
        let no_model = Site::new(&page, &root.join("none.glb")).err().expect("no model");
        assert!(no_model.to_string().contains("facebake bake"), "{no_model}");
        let _ = std::fs::remove_dir_all(root);
    }
}
