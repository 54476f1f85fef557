//! `facebake view` as a user runs it: the binary, started in an empty folder (so
//! the page can only come from inside it) on a free port of 127.0.0.1, under the
//! clients a careless or hostile neighbour brings: 500 that never read, slowloris
//! heads, a file swapped for a link after start, and pages from another host.
//! Every loop is bounded and everything stays on 127.0.0.1.
#![cfg(target_os = "linux")]

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{Shutdown, SocketAddr, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// The server's peak memory may not pass this, whatever clients do.
const MAX_RSS_KB: u64 = 200 * 1024;
/// `--clients` of the load tests.
const CLIENTS: usize = 64;
/// `--timeout` of the load tests, seconds.
const TIMEOUT: u64 = 2;

struct Server {
    child: Child,
    port: u16,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn folder(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("facebake-view-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("empty")).unwrap();
    dir
}

/// A file with a valid GLB header, `len` bytes, filled with a pattern seeded by `seed`.
fn glb(path: &Path, len: usize, seed: u8) -> Vec<u8> {
    let mut bytes: Vec<u8> =
        (0..len).map(|i| (i as u64 * 31 + u64::from(seed)).wrapping_mul(2654435761) as u8).collect();
    bytes[..4].copy_from_slice(b"glTF");
    bytes[4..8].copy_from_slice(&2u32.to_le_bytes());
    bytes[8..12].copy_from_slice(&(len as u32).to_le_bytes());
    std::fs::write(path, &bytes).unwrap();
    bytes
}

fn view(dir: &Path, file: &Path, extra: &[&str]) -> std::process::Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_facebake"));
    cmd.arg("view").arg(file).args(["--port", "0"]).args(extra).current_dir(dir.join("empty"));
    cmd
}

fn start(dir: &Path, file: &Path) -> Server {
    let timeout = TIMEOUT.to_string();
    let clients = CLIENTS.to_string();
    serving(view(dir, file, &["--timeout", &timeout, "--clients", &clients]))
}

/// The server `cmd` starts, once it has printed its URL.
fn serving(mut cmd: Command) -> Server {
    let mut child = cmd.stdout(Stdio::piped()).stderr(Stdio::null()).spawn().unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
    let port =
        line.trim().strip_prefix("http://127.0.0.1:").and_then(|p| p.strip_suffix('/')).and_then(|p| p.parse().ok());
    let Some(port) = port else {
        let _ = child.kill();
        panic!("facebake view printed {line:?}, not its URL");
    };
    Server { child, port }
}

impl Server {
    fn addr(&self) -> SocketAddr {
        SocketAddr::from(([127, 0, 0, 1], self.port))
    }

    fn connect(&self) -> TcpStream {
        let s = TcpStream::connect_timeout(&self.addr(), Duration::from_secs(10)).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
        s.set_write_timeout(Some(Duration::from_secs(30))).unwrap();
        s
    }

    /// A whole response to `request`: its head and its body.
    fn exchange(&self, request: &str) -> (String, Vec<u8>) {
        let mut s = self.connect();
        s.write_all(request.as_bytes()).unwrap();
        let mut out = Vec::new();
        s.read_to_end(&mut out).unwrap();
        let split = out.windows(4).position(|w| w == b"\r\n\r\n").expect("a response head");
        (String::from_utf8_lossy(&out[..split]).into_owned(), out[split + 4..].to_vec())
    }

    fn get(&self, path: &str) -> (String, Vec<u8>) {
        self.exchange(&format!("GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{}\r\n\r\n", self.port))
    }

    /// GET, asked again (at most 40 times, 250 ms apart) while the server says it is busy.
    fn get_when_free(&self, path: &str) -> (String, Vec<u8>) {
        for _ in 0..40 {
            let (head, body) = self.get(path);
            if !head.starts_with("HTTP/1.1 503 ") {
                return (head, body);
            }
            std::thread::sleep(Duration::from_millis(250));
        }
        panic!("{path}: still busy after 10 s");
    }

    /// A field of /proc/PID/status, as its number (kB for memory).
    fn status(&self, field: &str) -> u64 {
        let text = std::fs::read_to_string(format!("/proc/{}/status", self.child.id())).unwrap();
        let line = text.lines().find(|l| l.starts_with(&format!("{field}:"))).unwrap_or_else(|| panic!("no {field}"));
        line.split_whitespace().nth(1).unwrap().parse().unwrap()
    }
}

fn is_200(head: &str) -> bool {
    head.starts_with("HTTP/1.1 200 OK\r\n")
}

#[test]
fn five_hundred_clients_that_never_read_leave_memory_bounded() {
    let dir = folder("idle");
    let model = glb(&dir.join("head.glb"), 32 << 20, 1);
    let server = start(&dir, &dir.join("head.glb"));
    let rss_before = server.status("VmRSS");
    let request = format!("GET /model.glb HTTP/1.1\r\nHost: 127.0.0.1:{}\r\n\r\n", server.port);
    let idle: Vec<TcpStream> = (0..500)
        .map(|_| {
            let mut s = server.connect();
            // One past --clients may be answered 503 and closed before this write.
            let _ = s.write_all(request.as_bytes());
            s
        })
        .collect();
    // The server fills the sockets it serves, then waits on them: watch it for 3 s.
    let (mut peak, mut threads) = (0, 0);
    for _ in 0..12 {
        std::thread::sleep(Duration::from_millis(250));
        peak = peak.max(server.status("VmHWM"));
        threads = threads.max(server.status("Threads"));
    }
    eprintln!(
        "500 idle clients of a 32 MiB file: VmRSS {rss_before} kB at start, VmHWM {peak} kB, at most {threads} threads"
    );
    assert!(peak <= MAX_RSS_KB, "peak RSS {peak} kB > {MAX_RSS_KB} kB");
    assert!(threads <= CLIENTS as u64 + 2, "{threads} threads for at most {CLIENTS} connections");
    // A reader is served in full once the idle clients go (or are timed out).
    drop(idle);
    let (head, body) = server.get_when_free("/model.glb");
    assert!(is_200(&head), "{head}");
    assert!(body == model, "the model came back changed ({} of {} bytes)", body.len(), model.len());
    assert!(server.status("VmHWM") <= MAX_RSS_KB);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn slowloris_heads_are_cut_off_and_the_server_recovers() {
    let dir = folder("slow");
    glb(&dir.join("head.glb"), 1 << 20, 2);
    let server = start(&dir, &dir.join("head.glb"));
    // 100 clients (more than --clients) each sending a header line that never ends,
    // a byte every 250 ms (also after an answer), for at most 5 times the timeout: a
    // connection counts as closed when the server no longer takes its bytes.
    let mut slow: Vec<Option<TcpStream>> = (0..100)
        .map(|_| {
            // A connection past --clients may be answered 503 and closed before this write.
            let mut s = server.connect();
            write!(s, "GET / HTTP/1.1\r\nHost: 127.0.0.1:{}\r\nX-Slow: ", server.port).ok()?;
            s.set_nonblocking(true).unwrap();
            Some(s)
        })
        .collect();
    let mut threads = 0;
    let mut answers = Vec::new();
    for _ in 0..(TIMEOUT * 20) {
        for entry in slow.iter_mut() {
            let Some(s) = entry else { continue };
            let mut buf = [0u8; 256];
            let closed = match s.read(&mut buf) {
                Ok(n) if n > 0 => {
                    answers.push(String::from_utf8_lossy(&buf[..n]).lines().next().unwrap_or("").to_string());
                    false
                }
                Ok(_) => s.write(b"a").is_err(),
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => s.write(b"a").is_err(),
                Err(_) => true,
            };
            if closed {
                *entry = None;
            }
        }
        threads = threads.max(server.status("Threads"));
        if slow.iter().all(Option::is_none) {
            break;
        }
        std::thread::sleep(Duration::from_millis(250));
    }
    let open = slow.iter().filter(|s| s.is_some()).count();
    assert_eq!(open, 0, "{open} slowloris connections still open after {} s", TIMEOUT * 5);
    assert!(threads <= CLIENTS as u64 + 2, "{threads} threads for at most {CLIENTS} connections");
    let timed_out = answers.iter().filter(|a| a.starts_with("HTTP/1.1 408 ")).count();
    let busy = answers.iter().filter(|a| a.starts_with("HTTP/1.1 503 ")).count();
    eprintln!("slowloris: {timed_out} told 408, {busy} told 503, all closed; at most {threads} threads");
    assert!(
        timed_out > 0 && answers.iter().all(|a| a.starts_with("HTTP/1.1 408 ") || a.starts_with("HTTP/1.1 503 ")),
        "{answers:?}"
    );
    let (head, body) = server.get_when_free("/");
    assert!(is_200(&head) && body.starts_with(b"<!doctype html>"), "{head}");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_file_swapped_for_a_link_after_start_is_not_served() {
    let dir = folder("swap");
    let model = glb(&dir.join("head.glb"), 300_000, 3);
    let secret = glb(&dir.join("secret.glb"), 300_000, 4);
    let server = start(&dir, &dir.join("head.glb"));
    assert!(server.get("/model.glb").1 == model);
    // A link to another file renamed over the served name, then a regular file.
    std::os::unix::fs::symlink(dir.join("secret.glb"), dir.join("link.glb")).unwrap();
    std::fs::rename(dir.join("link.glb"), dir.join("head.glb")).unwrap();
    let (head, body) = server.get("/model.glb");
    assert!(is_200(&head) && body == model && body != secret, "after the link swap: {head}");
    std::fs::copy(dir.join("secret.glb"), dir.join("copy.glb")).unwrap();
    std::fs::rename(dir.join("copy.glb"), dir.join("head.glb")).unwrap();
    assert!(server.get("/model.glb").1 == model, "after a file swap");
    drop(server);

    // Given a link, a folder or a FIFO at start: refused with exit 2 (a FIFO without waiting for a writer).
    std::os::unix::fs::symlink(dir.join("secret.glb"), dir.join("link.glb")).unwrap();
    let fifo = std::ffi::CString::new(dir.join("pipe.glb").to_str().unwrap()).unwrap();
    assert_eq!(unsafe { libc::mkfifo(fifo.as_ptr(), 0o600) }, 0);
    for (name, message) in
        [("link.glb", "symbolic link"), ("empty", "not a regular file"), ("pipe.glb", "not a regular file")]
    {
        let out = view(&dir, &dir.join(name), &[]).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        assert!(stderr.contains(name) && stderr.contains(message), "{name}: {stderr}");
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn only_this_servers_host_is_answered_and_the_page_is_in_the_binary() {
    let dir = folder("host");
    let model = glb(&dir.join("my head é.glb"), 50_000, 5);
    let server = start(&dir, &dir.join("my head é.glb"));
    let port = server.port;
    for host in [format!("127.0.0.1:{port}"), format!("localhost:{port}"), format!("LOCALHOST:{port}")] {
        let (head, body) = server.exchange(&format!("GET /model.glb HTTP/1.1\r\nHost: {host}\r\n\r\n"));
        assert!(is_200(&head) && body == model, "{host}: {head}");
        assert!(head.contains("\r\nContent-Disposition: inline; filename=\"my_head__.glb\"; filename*=UTF-8''my%20head%20%C3%A9.glb\r\n"), "{head}");
    }
    for request in [
        format!("GET /model.glb HTTP/1.1\r\nHost: evil.example:{port}\r\n\r\n"),
        format!("GET /model.glb HTTP/1.1\r\nHost: 127.0.0.1:{}\r\n\r\n", port.wrapping_add(1)),
        format!("GET /model.glb HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nHost: evil.example\r\n\r\n"),
        "GET /model.glb HTTP/1.0\r\n\r\n".to_string(),
        format!("GET / HTTP/1.1\r\nHost: evil.example:{port}\r\n\r\n"),
    ] {
        let (head, body) = server.exchange(&request);
        assert!(head.starts_with("HTTP/1.1 403 Forbidden\r\n"), "{request:?}: {head}");
        assert!(body.len() < 200 && !body.starts_with(b"glTF"), "{request:?}");
    }
    let page = std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/viewer/index.html")).unwrap();
    let (head, body) = server.get("/");
    assert!(is_200(&head) && body == page, "{head}");
    let _ = std::fs::remove_dir_all(dir);
}

/// `view --pick` on the built-in head as a plain OBJ, writing `dir/out/head.lm.toml`.
fn pick(dir: &Path, extra: &[&str]) -> Command {
    let head = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/head.obj");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_facebake"));
    cmd.arg("view").arg("--pick").arg(head).args(["--unit", "0.1", "--port", "0", "--timeout", "2", "-o"]);
    cmd.arg(dir.join("out/head.lm.toml")).args(extra).current_dir(dir.join("empty"));
    cmd
}

/// Each landmark of the set as its vertex of the built-in head (in head.obj's order).
fn own_landmarks() -> Vec<(&'static str, u32)> {
    let head = facebake::input::mesh::Mesh::builtin_head();
    let ids = head.hm08_index.unwrap();
    facebake::fit::landmarks::SET
        .iter()
        .map(|l| (l.name, ids.iter().position(|&i| i == l.hm08).unwrap() as u32))
        .collect()
}

impl Server {
    /// POST /pick/save: `headers` (each ending in CRLF) and `body` as given, with no
    /// Content-Length added. The status line of the answer and its body.
    fn save(&self, headers: &str, body: &[u8]) -> (String, String) {
        let mut s = self.connect();
        let head = format!("POST /pick/save HTTP/1.1\r\nHost: 127.0.0.1:{}\r\n{headers}\r\n", self.port);
        s.write_all(&[head.as_bytes(), body].concat()).unwrap();
        s.shutdown(Shutdown::Write).unwrap();
        let mut out = Vec::new();
        let _ = s.read_to_end(&mut out);
        let text = String::from_utf8_lossy(&out).into_owned();
        let status = text.lines().next().unwrap_or("").to_string();
        let body = text.split_once("\r\n\r\n").map_or("", |p| p.1).to_string();
        (status, body)
    }
}

/// The picking page's save takes only a request from its own page (Origin, token,
/// JSON, a stated length within the limit, arriving in time) whose every name is of
/// the set, given once, and whose every vertex is on the head's skin; anything else
/// is refused with its reason and nothing is written. A good save is written
/// atomically, read back by `fit`'s reader, and is where the next session starts.
#[test]
fn pick_saves_only_checked_landmarks_from_its_own_page() {
    let dir = folder("pick");
    let out = dir.join("out/head.lm.toml");
    let server = serving(pick(&dir, &[]));
    let port = server.port;
    let (head, page) = server.get("/");
    let pick_html = std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/viewer/pick.html")).unwrap();
    assert!(is_200(&head) && page == pick_html, "{head}");
    assert!(server.get("/model.glb").0.starts_with("HTTP/1.1 404 "), "no model while picking");
    let (head, body) = server.get("/pick/state.json");
    assert!(is_200(&head), "{head}");
    let state: serde_json::Value = serde_json::from_slice(&body).unwrap();
    let token = state["token"].as_str().unwrap().to_string();
    assert!(token.len() == 32 && state["points"].as_object().unwrap().is_empty(), "{state}");
    let (head, mesh) = server.get("/pick/mesh.bin");
    assert!(is_200(&head) && mesh.starts_with(b"FBPK"), "{head}");
    assert_eq!(u32::from_le_bytes(mesh[4..8].try_into().unwrap()), 4832, "the head's vertices");

    let origin = format!("Origin: http://127.0.0.1:{port}\r\n");
    let ok_head = |len: usize| {
        format!("{origin}X-Facebake-Token: {token}\r\nContent-Type: application/json\r\nContent-Length: {len}\r\n")
    };
    let json = |b: &str| (ok_head(b.len()), b.as_bytes().to_vec());
    let good = r#"{"points": [["nose_tip", 357], ["chin", 1699]]}"#;
    let eye = 4330; // eye_L's vertices are 4326..4398 (assets/head.json)
    let deep = format!(r#"{{"points": {}{}}}"#, "[".repeat(5000), "]".repeat(5000));
    let cases: Vec<(&str, String, Vec<u8>, &str)> = vec![
        (
            "no Origin",
            format!(
                "X-Facebake-Token: {token}\r\nContent-Type: application/json\r\nContent-Length: {}\r\n",
                good.len()
            ),
            good.into(),
            "403",
        ),
        ("foreign Origin", ok_head(good.len()).replace(&origin, "Origin: http://evil.example\r\n"), good.into(), "403"),
        (
            "another port",
            ok_head(good.len()).replace(&origin, &format!("Origin: http://127.0.0.1:{}\r\n", port.wrapping_add(1))),
            good.into(),
            "403",
        ),
        ("two Origins", format!("Origin: http://evil.example\r\n{}", ok_head(good.len())), good.into(), "403"),
        ("no token", ok_head(good.len()).replace(&format!("X-Facebake-Token: {token}\r\n"), ""), good.into(), "403"),
        ("wrong token", ok_head(good.len()).replace(&token, &"0".repeat(32)), good.into(), "403"),
        ("a form post", ok_head(good.len()).replace("application/json", "text/plain"), good.into(), "415"),
        (
            "no length",
            ok_head(good.len()).replace(&format!("Content-Length: {}\r\n", good.len()), ""),
            good.into(),
            "411",
        ),
        ("chunked", format!("{}Transfer-Encoding: chunked\r\n", ok_head(good.len())), good.into(), "411"),
        ("too long", ok_head(99_999_999), good.into(), "413"),
        (
            "length past usize",
            ok_head(good.len()).replace(&format!("Length: {}", good.len()), "Length: 99999999999999999999999"),
            good.into(),
            "400",
        ),
        (
            "negative length",
            ok_head(good.len()).replace(&format!("Length: {}", good.len()), "Length: -1"),
            good.into(),
            "400",
        ),
        ("two lengths", format!("{}Content-Length: 3\r\n", ok_head(good.len())), good.into(), "400"),
        ("cut short", ok_head(good.len() + 10), good.into(), "400"),
        ("not UTF-8", ok_head(4), vec![0xff, 0xfe, b'{', b'}'], "400"),
        ("not JSON", json("points = 3").0, b"points = 3".to_vec(), "400"),
        ("deep nesting", json(&deep).0, deep.clone().into_bytes(), "400"),
        (
            "unknown field",
            json(r#"{"points": [["chin", 1699]], "path": "/etc/passwd"}"#).0,
            br#"{"points": [["chin", 1699]], "path": "/etc/passwd"}"#.to_vec(),
            "400",
        ),
        ("none", json(r#"{"points": []}"#).0, br#"{"points": []}"#.to_vec(), "400"),
    ];
    let named = [
        (r#"[["chin", 1699], ["evil\"\n[x]", 1]]"#, "not a landmark"),
        (r#"[["nose_tip", 4832]]"#, "out of range"),
        (r#"[["nose_tip", 18446744073709551616]]"#, ""),
        (r#"[["nose_tip", -1]]"#, ""),
        (r#"[["nose_tip", 1.5]]"#, ""),
        (r#"[["nose_tip", "357"]]"#, ""),
        (&format!(r#"[["upper_lid_L", {eye}]]"#), "not on the skin"),
        (r#"[["nose_tip", 357], ["nose_tip", 358]]"#, "given twice"),
    ];
    let named: Vec<(String, &str)> = named.iter().map(|(p, m)| (format!(r#"{{"points": {p}}}"#), *m)).collect();
    for (what, headers, body, status) in &cases {
        let (line, why) = server.save(headers, body);
        assert!(line.starts_with(&format!("HTTP/1.1 {status} ")), "{what}: {line} {why}");
        assert!(!out.exists(), "{what}: a file was written");
    }
    for (body, message) in &named {
        let (headers, bytes) = json(body);
        let (line, why) = server.save(&headers, &bytes);
        assert!(line.starts_with("HTTP/1.1 400 ") && why.contains(message), "{body}: {line} {why}");
        assert_eq!(why.trim_end().lines().count(), 1, "{body}: one line: {why:?}");
        assert!(!out.exists(), "{body}: a file was written");
    }
    // A GET of the save, and a body that never comes (the timeout is 2 s).
    assert!(server.get("/pick/save").0.starts_with("HTTP/1.1 405 "));
    let mut slow = server.connect();
    write!(slow, "POST /pick/save HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n{}\r\n{{", ok_head(good.len())).unwrap();
    let mut answer = String::new();
    let _ = slow.read_to_string(&mut answer);
    assert!(answer.starts_with("HTTP/1.1 408 "), "{answer}");
    assert!(!out.exists());

    // Every landmark at its vertex: written, read back by fit's reader, held by the server.
    let all = own_landmarks();
    let points: Vec<String> = all.iter().map(|(n, v)| format!(r#"["{n}", {v}]"#)).collect();
    let body = format!(r#"{{"points": [{}]}}"#, points.join(", "));
    let (headers, bytes) = json(&body);
    let (line, why) = server.save(&headers, &bytes);
    assert!(line.starts_with("HTTP/1.1 200 ") && why.contains("\"points\":30"), "{line} {why}");
    let file = facebake::fit::landmarks::LandmarkFile::read(&out).unwrap();
    for (n, v) in &all {
        assert!(matches!(file.points[*n], facebake::fit::landmarks::Point::Vertex(x) if x == *v), "{n}");
    }
    let state: serde_json::Value = serde_json::from_slice(&server.get("/pick/state.json").1).unwrap();
    assert_eq!(state["points"].as_object().unwrap().len(), 30);
    drop(server);

    // The next session starts from the file, keeps the parts it names (quoted as
    // TOML strings, whatever they hold) and writes them back.
    let text = std::fs::read_to_string(&out).unwrap() + "\n[parts]\ntongue = \"x\\\"\\n[points]\\nevil = 1\"\n";
    std::fs::write(&out, text).unwrap();
    let server = serving(pick(&dir, &[]));
    let state: serde_json::Value = serde_json::from_slice(&server.get("/pick/state.json").1).unwrap();
    assert_eq!(state["points"].as_object().unwrap().len(), 30, "{state}");
    let (headers, bytes) = (
        format!("Origin: http://localhost:{}\r\nX-Facebake-Token: {}\r\nContent-Type: application/json; charset=utf-8\r\nContent-Length: {}\r\n", server.port, state["token"].as_str().unwrap(), good.len()),
        good.as_bytes().to_vec(),
    );
    let (line, why) = server.save(&headers, &bytes);
    assert!(line.starts_with("HTTP/1.1 200 "), "{line} {why}");
    let file = facebake::fit::landmarks::LandmarkFile::read(&out).expect_err("two points are fewer than fit takes");
    assert!(file.to_string().contains("at least 8"), "{file}");
    let saved = std::fs::read_to_string(&out).unwrap();
    let parsed: toml::Value = toml::from_str(&saved).unwrap();
    assert_eq!(parsed["parts"]["tongue"].as_str(), Some("x\"\n[points]\nevil = 1"), "{saved}");
    assert_eq!(parsed["points"].as_table().unwrap().len(), 2, "{saved}");
    drop(server);

    // Bad starts: exit 2 naming the file, nothing served.
    std::fs::write(dir.join("bad.lm.toml"), "format = \"facebake-landmarks-1\"\n[points]\nnose_tip = 99999\n").unwrap();
    for (extra, message) in [
        (
            vec!["--landmarks".to_string(), dir.join("bad.lm.toml").display().to_string()],
            "points.nose_tip: vertex 99999 out of range",
        ),
        (vec!["--mesh-node".to_string(), "Head".to_string()], "this mesh is an OBJ"),
    ] {
        let out = pick(&dir, &extra.iter().map(String::as_str).collect::<Vec<_>>()).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{extra:?}: {stderr}");
        assert!(stderr.contains(message), "{extra:?}: {stderr}");
    }
    let _ = std::fs::remove_dir_all(dir);
}
