//! `specgraph view`'s server over real sockets, no browser (issue 23): no request value names a
//! file (the illuminants are the shipped ones and the files given at start-up, by name), the
//! Host header must be the loopback address served (DNS rebinding), request heads are bounded,
//! one client that never reads stalls nobody, and a few hundred random requests over sockets
//! never get a file's content, a 500 or no answer. The 10 000-case property test over `route`
//! itself is a unit test of the CLI (`cli/src/view/tests.rs`), for speed.

mod common;
mod view_common;

use std::io::{Read, Write};
use std::net::{Shutdown, TcpStream};
use std::path::Path;
use std::process::{Child, Command};
use std::time::{Duration, Instant};

use specgraph_nodes::display::relight::{relight_plan, RelightOptions};
use view_common::{project, start_viewer, start_viewer_with_env};

/// The viewer, killed when the test ends however it ends.
struct Viewer {
    child: Child,
    /// `127.0.0.1:P`.
    addr: String,
    port: u16,
}

impl Drop for Viewer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn viewer(dir: &Path, args: &[&str], env: &[(&str, &str)]) -> Viewer {
    let mut a = vec!["out/render.exr", "--no-open"];
    a.extend_from_slice(args);
    let (child, url) = if env.is_empty() {
        start_viewer(dir, &a)
    } else {
        start_viewer_with_env(dir, &a, env)
    };
    let addr = url
        .trim_start_matches("http://")
        .trim_end_matches('/')
        .to_string();
    let port = addr.rsplit_once(':').unwrap().1.parse().unwrap();
    Viewer { child, addr, port }
}

/// One answer: status (0 = the connection closed without one), body, and how long it took.
struct Answer {
    status: u16,
    head: String,
    body: Vec<u8>,
    took: Duration,
}

impl Answer {
    fn text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }
}

/// Send `request` as is, end the sending side, and read the answer until the server closes (it
/// always does), within `timeout`; a reset connection counts as closed.
fn exchange(addr: &str, request: &[u8], timeout: Duration) -> Answer {
    let t0 = Instant::now();
    let mut s = TcpStream::connect(addr).expect("connect");
    s.set_read_timeout(Some(timeout)).unwrap();
    s.set_write_timeout(Some(timeout)).unwrap();
    let _ = s.write_all(request);
    // Half-closed: a request that ends before its head does is the server's to answer.
    let _ = s.shutdown(Shutdown::Write);
    let mut raw = Vec::new();
    let mut buf = [0u8; 64 * 1024];
    loop {
        match s.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => raw.extend_from_slice(&buf[..n]),
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                panic!(
                    "no answer within {timeout:?} to {:.200}",
                    String::from_utf8_lossy(request)
                )
            }
            Err(_) => break,
        }
        assert!(
            t0.elapsed() < timeout,
            "no end of answer within {timeout:?} to {:.200}",
            String::from_utf8_lossy(request)
        );
    }
    let took = t0.elapsed();
    let split = raw.windows(4).position(|w| w == b"\r\n\r\n");
    let (head, body) = match split {
        Some(i) => (
            String::from_utf8_lossy(&raw[..i]).into_owned(),
            raw[i + 4..].to_vec(),
        ),
        None => (String::from_utf8_lossy(&raw).into_owned(), Vec::new()),
    };
    let status = head
        .split(' ')
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    Answer {
        status,
        head,
        body,
        took,
    }
}

fn get_as(addr: &str, host: &str, target: &str) -> Answer {
    exchange(
        addr,
        format!("GET {target} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n").as_bytes(),
        Duration::from_secs(20),
    )
}

fn get(v: &Viewer, target: &str) -> Answer {
    get_as(&v.addr, &v.addr, target)
}

fn rss_kib(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .expect("VmRSS in /proc/PID/status")
}

/// The tests here measure seconds: they run one at a time, so that one test's renders and
/// viewer start-ups do not count in another's timings.
fn serial() -> std::sync::MutexGuard<'static, ()> {
    static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

const FILE_CANARY: &str = "file-canary-7c41d2";
const ENV_CANARY: &str = "env-canary-90ab3e";

#[test]
fn no_request_value_reads_a_file() {
    let _serial = serial();
    let p = project();
    let dir = p.path();
    // A file whose first line an error that quotes its input would echo, in a folder whose
    // path is longer than any excerpt, and the environment as the process has it.
    let deep = dir.join("a-folder-with-a-name-longer-than-an-excerpt");
    std::fs::create_dir(&deep).unwrap();
    let secret = deep.join("secret.csv");
    std::fs::write(&secret, format!("{FILE_CANARY},x\n380,1\n")).unwrap();
    std::fs::copy(&secret, dir.join("secret.csv")).unwrap();
    let v = viewer(dir, &[], &[("SPECGRAPH_TEST_SECRET", ENV_CANARY)]);
    let abs = secret.display().to_string();
    let mut targets = Vec::new();
    for route in ["/api/plan", "/api/png"] {
        for ill in [
            format!("csv:{abs}"),
            "csv:secret.csv".to_string(),
            "csv:a-folder-with-a-name-longer-than-an-excerpt/secret.csv".to_string(),
            "csv:/proc/self/environ".to_string(),
            "csv:/etc/passwd".to_string(),
            "csv:/etc/shadow".to_string(),
            "csv%3A%2Fproc%2Fself%2Fenviron".to_string(),
        ] {
            targets.push(format!("{route}?illuminant={ill}"));
        }
        for disp in [
            format!("primaries:{abs}"),
            "primaries:secret.csv".to_string(),
            "primaries:/proc/self/environ".to_string(),
        ] {
            targets.push(format!("{route}?display={disp}"));
        }
    }
    for t in &targets {
        let a = get(&v, t);
        let text = a.text();
        assert_eq!(a.status, 400, "{t}: {}", a.head);
        for leak in [FILE_CANARY, ENV_CANARY, "root:", "PATH=", abs.as_str()] {
            assert!(
                !text.contains(leak),
                "{t} answered `{text}`, which holds `{leak}`"
            );
        }
        assert!(text.len() < 600, "{t}: {} bytes of error", text.len());
        assert!(text.contains("not one this viewer offers"), "{t}: {text}");
    }
    // The shipped and computed illuminants still are.
    for t in [
        "/api/plan?illuminant=A",
        "/api/plan?illuminant=blackbody%3A3210&display=display_p3",
        "/api/png?illuminant=daylight:5000&exposure=1",
    ] {
        let a = get(&v, t);
        assert_eq!(a.status, 200, "{t}: {}", a.text());
    }
}

#[test]
fn files_given_at_start_up_are_offered_by_name_only() {
    let _serial = serial();
    let p = project();
    let dir = p.path();
    std::fs::write(
        dir.join("lamp.csv"),
        "wavelength_nm,lamp\n380,20\n480,60\n560,100\n680,140\n780,150\n",
    )
    .unwrap();
    let v = viewer(dir, &["--illuminant", "lamp.csv"], &[]);
    // The page offers it under its stem, as a file.
    let page = get(&v, "/").text();
    assert!(
        page.contains(r#""spec":"lamp","label":"lamp","kind":"file""#),
        "the page's table has no `lamp`"
    );
    // Relit as relight relights `csv:lamp.csv` (computed here, independently of the server).
    let a = get(&v, "/api/plan?illuminant=lamp&display=rec2020");
    assert_eq!(a.status, 200, "{}", a.text());
    let got: serde_json::Value = serde_json::from_slice(&a.body).unwrap();
    let image = specgraph_formats::exr::read(&dir.join("out/render.exr")).unwrap();
    let want = relight_plan(
        &image,
        &RelightOptions {
            illuminant: "csv:lamp.csv".into(),
            display: "rec2020".into(),
            ..Default::default()
        },
        dir,
    )
    .unwrap();
    let xyz: Vec<f64> = got["xyz"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(xyz.len(), want.xyz.len());
    for (g, w) in xyz.iter().zip(&want.xyz) {
        assert!((g - w).abs() <= 1e-12 * w.abs().max(1.0), "{g} vs {w}");
    }
    let rgb: Vec<f32> = got["rgb"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap() as f32)
        .collect();
    assert_eq!(rgb, want.rgb);
    assert_eq!(got["illuminant"], "lamp");
    // Changing the file after start-up changes nothing: what is served is what was checked.
    std::fs::write(dir.join("lamp.csv"), format!("{FILE_CANARY}\n")).unwrap();
    let again = get(&v, "/api/plan?illuminant=lamp&display=rec2020");
    assert_eq!((again.status, &again.body), (200, &a.body));
    // Even the file it was started with is not reachable by path.
    for t in [
        "/api/plan?illuminant=csv:lamp.csv",
        "/api/png?illuminant=csv%3Alamp.csv",
    ] {
        let a = get(&v, t);
        assert_eq!(a.status, 400, "{t}: {}", a.text());
        assert!(!a.text().contains(FILE_CANARY));
    }
}

/// `specgraph view ARGS`, which must end by itself within `secs`.
fn run_within(dir: &Path, args: &[&str], secs: u64) -> (i32, String) {
    let mut child = Command::new(common::bin())
        .current_dir(dir)
        .arg("view")
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    loop {
        if let Some(st) = child.try_wait().unwrap() {
            let mut err = String::new();
            child
                .stderr
                .take()
                .unwrap()
                .read_to_string(&mut err)
                .unwrap();
            return (st.code().unwrap_or(-1), err);
        }
        if t0.elapsed() > Duration::from_secs(secs) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("`specgraph view {args:?}` still running after {secs} s");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn fifos_and_devices_are_refused_at_once() {
    let _serial = serial();
    let p = project();
    let dir = p.path();
    let fifo = dir.join("fifo.csv");
    let made = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success());
    let v = viewer(dir, &[], &[]);
    let fifo_abs = fifo.display().to_string();
    // The FIFO first: on a server that opens it, the answer never comes and this fails on
    // the first request (before /dev/zero, which such a server would read until memory ends).
    for t in [
        "/api/plan?illuminant=csv:fifo.csv".to_string(),
        format!("/api/png?illuminant=csv:{fifo_abs}"),
        "/api/plan?display=primaries:fifo.csv".to_string(),
        "/api/plan?illuminant=csv:/dev/zero".to_string(),
        "/api/png?display=primaries:/dev/zero".to_string(),
        "/api/plan?illuminant=csv:/dev/urandom".to_string(),
    ] {
        let a = exchange(
            &v.addr,
            format!("GET {t} HTTP/1.1\r\nHost: {}\r\n\r\n", v.addr).as_bytes(),
            Duration::from_secs(5),
        );
        assert_eq!(a.status, 400, "{t}: {}", a.head);
        assert!(a.took < Duration::from_secs(2), "{t}: {:?}", a.took);
    }
    assert_eq!(get(&v, "/api/plan?illuminant=A").status, 200);
    drop(v);
    // At start-up, a file that is not a regular one, or too large, is refused before serving.
    let big = dir.join("big.csv");
    let mut text = String::from("wavelength_nm,big\n");
    while text.len() <= 5 << 20 {
        text.push_str("500,1\n");
    }
    std::fs::write(&big, text).unwrap();
    for (file, says) in [
        (fifo_abs.as_str(), "not a regular file"),
        ("/dev/zero", "not a regular file"),
        ("big.csv", "larger than"),
        ("missing.csv", "missing.csv"),
        ("out/render.exr", "not UTF-8"),
    ] {
        let (code, err) = run_within(
            dir,
            &["out/render.exr", "--no-open", "--illuminant", file],
            10,
        );
        assert_eq!(code, 2, "--illuminant {file}: {err}");
        assert!(
            err.contains(file) && err.contains(says),
            "--illuminant {file}: {err}"
        );
    }
    // A name the shipped illuminants have, or the grammar's `:`, cannot be offered.
    std::fs::write(dir.join("D65.csv"), "wavelength_nm,x\n380,1\n780,1\n").unwrap();
    let (code, err) = run_within(
        dir,
        &["out/render.exr", "--no-open", "--illuminant", "D65.csv"],
        10,
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("shipped illuminant"), "{err}");
}

#[test]
fn only_the_loopback_address_served_is_a_host() {
    let _serial = serial();
    let p = project();
    let v = viewer(p.path(), &[], &[]);
    let plan = "/api/plan?illuminant=A";
    for host in [
        "rebind.attacker.example".to_string(),
        format!("rebind.attacker.example:{}", v.port),
        format!("127.0.0.1:{}", v.port + 1),
        format!("localhost.attacker.example:{}", v.port),
        "127.0.0.1".to_string(),
    ] {
        let a = get_as(&v.addr, &host, plan);
        assert_eq!(a.status, 403, "Host: {host}: {}", a.head);
        assert!(!a.text().contains("\"xyz\""), "Host: {host} got the plan");
    }
    for request in [
        format!("GET {plan} HTTP/1.1\r\n\r\n"),
        format!("GET {plan} HTTP/1.0\r\n\r\n"),
    ] {
        let a = exchange(&v.addr, request.as_bytes(), Duration::from_secs(10));
        assert_eq!(a.status, 400, "no Host: {}", a.head);
        assert!(!a.text().contains("\"xyz\""));
    }
    for host in [
        v.addr.clone(),
        format!("localhost:{}", v.port),
        format!("[::1]:{}", v.port),
    ] {
        let a = get_as(&v.addr, &host, plan);
        assert_eq!(a.status, 200, "Host: {host}: {}", a.head);
    }
    // Only GET and HEAD, and no request bodies.
    let head = exchange(
        &v.addr,
        format!("HEAD / HTTP/1.1\r\nHost: {}\r\n\r\n", v.addr).as_bytes(),
        Duration::from_secs(10),
    );
    assert_eq!(head.status, 200);
    assert!(head.body.is_empty() && head.head.contains("Content-Length: "));
    let post = exchange(
        &v.addr,
        format!(
            "POST / HTTP/1.1\r\nHost: {}\r\nContent-Length: 0\r\n\r\n",
            v.addr
        )
        .as_bytes(),
        Duration::from_secs(10),
    );
    assert_eq!(post.status, 405);
    let body = exchange(
        &v.addr,
        format!(
            "GET / HTTP/1.1\r\nHost: {}\r\nContent-Length: 11\r\n\r\nhello world",
            v.addr
        )
        .as_bytes(),
        Duration::from_secs(10),
    );
    assert_eq!(body.status, 413);
}

#[test]
fn a_huge_request_head_is_cut_off_and_memory_stays_bounded() {
    let _serial = serial();
    let p = project();
    let v = viewer(p.path(), &[], &[]);
    let pid = v.child.id();
    // Warm up (the first answers allocate what the server keeps), then measure.
    assert_eq!(get(&v, "/api/bands").status, 200);
    let before = rss_kib(pid);
    const HUGE: usize = 64 << 20;
    for prefix in [
        format!("GET / HTTP/1.1\r\nHost: {}\r\nX-Big: ", v.addr),
        "GET /".to_string(),
    ] {
        let mut s = TcpStream::connect(&v.addr).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        let mut w = s.try_clone().unwrap();
        w.set_write_timeout(Some(Duration::from_secs(10))).unwrap();
        let t0 = Instant::now();
        let writer = std::thread::spawn(move || {
            let mut sent = 0usize;
            if w.write_all(prefix.as_bytes()).is_err() {
                return sent;
            }
            let chunk = vec![b'a'; 64 << 10];
            while sent < HUGE {
                if w.write_all(&chunk).is_err() {
                    break;
                }
                sent += chunk.len();
            }
            sent
        });
        let mut answer = Vec::new();
        let mut buf = [0u8; 4096];
        loop {
            match s.read(&mut buf) {
                Ok(0) | Err(_) => break,
                Ok(n) => answer.extend_from_slice(&buf[..n]),
            }
        }
        let took = t0.elapsed();
        let _ = s.shutdown(Shutdown::Both);
        let sent = writer.join().unwrap();
        let answer = String::from_utf8_lossy(&answer);
        assert!(
            answer.is_empty()
                || answer.starts_with("HTTP/1.1 431")
                || answer.starts_with("HTTP/1.1 414"),
            "{answer:.200}"
        );
        assert!(took < Duration::from_secs(5), "cut off after {took:?}");
        assert!(
            sent < HUGE,
            "the server took all {sent} bytes of one request head"
        );
    }
    let after = rss_kib(pid);
    assert!(
        after < before + 16 * 1024,
        "resident memory grew from {before} KiB to {after} KiB"
    );
    assert_eq!(get(&v, "/api/plan?illuminant=A").status, 200);
}

#[test]
fn a_client_that_never_reads_stalls_nobody() {
    let _serial = serial();
    let p = project();
    let v = viewer(p.path(), &[], &[]);
    // Pipelined requests for the largest answer, never read: far more than socket buffers.
    let mut stuck = TcpStream::connect(&v.addr).unwrap();
    let one = format!("GET /api/bands HTTP/1.1\r\nHost: {}\r\n\r\n", v.addr);
    stuck.write_all(one.repeat(400).as_bytes()).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    for _ in 0..5 {
        let a = exchange(
            &v.addr,
            format!(
                "GET /api/plan?illuminant=F11 HTTP/1.1\r\nHost: {}\r\n\r\n",
                v.addr
            )
            .as_bytes(),
            Duration::from_secs(2),
        );
        assert_eq!(a.status, 200, "{}", a.head);
        assert!(a.took < Duration::from_secs(2), "{:?}", a.took);
    }
    // More idle connections than the server takes at once: a newcomer is still answered at
    // once (busy or served), and served once they are gone.
    let idle: Vec<TcpStream> = (0..100)
        .map(|_| TcpStream::connect(&v.addr).unwrap())
        .collect();
    std::thread::sleep(Duration::from_millis(200));
    let a = exchange(
        &v.addr,
        format!("GET /api/plan HTTP/1.1\r\nHost: {}\r\n\r\n", v.addr).as_bytes(),
        Duration::from_secs(2),
    );
    assert!(matches!(a.status, 200 | 503), "{}", a.head);
    drop(idle);
    let t0 = Instant::now();
    loop {
        let a = get(&v, "/api/plan");
        if a.status == 200 {
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(3), "{}", a.head);
        std::thread::sleep(Duration::from_millis(50));
    }
    drop(stuck);
}

/// xorshift64*: a seeded stream for the random requests (the same ones on every run).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn pick<'a>(&mut self, xs: &[&'a str]) -> &'a str {
        xs[self.below(xs.len())]
    }
}

#[test]
fn random_requests_over_sockets_get_no_file_and_always_an_answer() {
    let _serial = serial();
    let p = project();
    let dir = p.path();
    std::fs::write(
        dir.join("secret.csv"),
        format!("wavelength_nm,{FILE_CANARY}\n380,1\n780,1\n"),
    )
    .unwrap();
    let v = viewer(dir, &[], &[("SPECGRAPH_TEST_SECRET", ENV_CANARY)]);
    let abs = dir.join("secret.csv").display().to_string();
    let paths = [
        "/",
        "/index.html",
        "/app.js",
        "/api/bands",
        "/api/plan",
        "/api/png",
        "/secret.csv",
        "/../secret.csv",
        "/%2e%2e/secret.csv",
        "//etc/passwd",
        "/out/render.exr",
        "/api/",
    ];
    let csv_abs = format!("csv:{abs}");
    let prim_abs = format!("primaries:{abs}");
    let values = [
        "A",
        "D65",
        "F11",
        "daylight:3000",
        "blackbody:2000",
        "srgb",
        "rec2020",
        "1",
        "-3",
        "csv:secret.csv",
        csv_abs.as_str(),
        prim_abs.as_str(),
        "primaries:secret.csv",
        "csv:/proc/self/environ",
        "csv:%2Fproc%2Fself%2Fenviron",
        "csv:..%2Fsecret.csv",
        "lut:secret.csv",
        "%00",
        "csv:%00",
        "..",
        "%FF%FE",
        "+",
        "",
    ];
    let keys = ["illuminant", "display", "exposure", "transfer", "x"];
    let hosts = [
        v.addr.clone(),
        format!("localhost:{}", v.port),
        "evil.example".into(),
    ];
    let methods = ["GET", "GET", "GET", "HEAD", "POST", "OPTIONS"];
    let mut rng = Rng(0x5eed_1234_abcd_0001);
    let t0 = Instant::now();
    for i in 0..300 {
        let mut target = rng.pick(&paths).to_string();
        let n = rng.below(4);
        for k in 0..n {
            target.push(if k == 0 { '?' } else { '&' });
            target.push_str(rng.pick(&keys));
            target.push('=');
            target.push_str(rng.pick(&values));
            if rng.below(10) == 0 {
                target.push_str(&"x".repeat(rng.below(20_000)));
            }
        }
        let host = &hosts[rng.below(hosts.len())];
        let method = rng.pick(&methods);
        let request = match rng.below(12) {
            // Garbage: random bytes, sometimes without the end of a head.
            0 => (0..rng.below(300))
                .map(|_| rng.next() as u8)
                .collect::<Vec<u8>>(),
            1 => format!("{method} {target} HTTP/1.1\r\nHost: {host}\r\n").into_bytes(),
            _ => format!("{method} {target} HTTP/1.1\r\nHost: {host}\r\n\r\n").into_bytes(),
        };
        let a = exchange(&v.addr, &request, Duration::from_secs(10));
        let said = || format!("#{i}: {:.200}", String::from_utf8_lossy(&request));
        assert!(
            matches!(a.status, 200 | 400 | 403 | 404 | 405 | 413 | 414 | 431),
            "{}: {}",
            said(),
            a.head
        );
        for leak in [FILE_CANARY.as_bytes(), ENV_CANARY.as_bytes()] {
            assert!(
                !a.body.windows(leak.len()).any(|w| w == leak),
                "{}: the answer holds a canary",
                said()
            );
        }
        if a.status != 200 {
            assert!(
                a.body.len() < 600,
                "{}: {} bytes of error",
                said(),
                a.body.len()
            );
        }
    }
    println!(
        "300 random requests over sockets: {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    assert_eq!(get(&v, "/api/plan?illuminant=A").status, 200);
}
