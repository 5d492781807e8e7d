//! The viewer's HTTP/1.1 server: std's `TcpListener` on loopback, GET and HEAD only, one
//! response per connection (`Connection: close`).
//!
//! Why not tiny_http (issue 23): it reads a request head of any size (a 200 MB header line was
//! accepted), has no write timeout, and its responses are written by whoever calls `respond`,
//! so one client that pipelines requests and never reads blocked the loop that answers
//! everybody. What a one-page local viewer needs from HTTP is small enough to own: each
//! connection is served on a thread of its own, at most [`Limits::connections`] at once (past
//! that the answer is 503 at once, never a wait behind idle connections), the request head is read under a size limit and a deadline, no
//! request body is accepted, every write has a deadline, and the Host header must name the
//! loopback address being served (DNS rebinding: a web page whose name resolves to 127.0.0.1
//! sends its own name as Host).

use std::borrow::Cow;
use std::io::{ErrorKind, Read, Write};
use std::net::{Shutdown, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// One response.
pub struct Reply<'a> {
    pub status: u16,
    pub content_type: &'static str,
    pub body: Cow<'a, [u8]>,
}

impl<'a> Reply<'a> {
    pub fn new(status: u16, content_type: &'static str, body: impl Into<Cow<'a, [u8]>>) -> Self {
        Reply {
            status,
            content_type,
            body: body.into(),
        }
    }

    pub fn text(status: u16, text: impl Into<String>) -> Self {
        Reply::new(
            status,
            "text/plain; charset=utf-8",
            text.into().into_bytes(),
        )
    }
}

/// The server's bounds.
#[derive(Clone, Debug)]
pub struct Limits {
    /// Request line and headers together.
    pub head_bytes: usize,
    /// Connections served at once, each on its own thread; past that a connection gets 503.
    pub connections: usize,
    /// From a worker taking a connection to its whole request head read.
    pub head_time: Duration,
    /// For writing a response: this, plus a second per [`Limits::write_rate`] bytes.
    pub write_time: Duration,
    pub write_rate: usize,
}

pub const LIMITS: Limits = Limits {
    head_bytes: 16 << 10,
    connections: 32,
    head_time: Duration::from_secs(5),
    write_time: Duration::from_secs(10),
    write_rate: 8 << 20,
};

/// A request the server takes: method (`GET` or `HEAD`) and target (`/path?query`).
#[derive(Debug, PartialEq)]
pub struct Request<'h> {
    pub method: &'h str,
    pub target: &'h str,
}

/// A request head refused before any route sees it.
#[derive(Debug, PartialEq)]
pub struct Refusal {
    pub status: u16,
    pub message: String,
}

fn refuse(status: u16, message: impl Into<String>) -> Refusal {
    Refusal {
        status,
        message: message.into(),
    }
}

/// Whether `host` (a Host header's value) is the loopback address `port` is served on.
pub fn host_is_ours(host: &str, port: u16) -> bool {
    let Some((name, p)) = host.rsplit_once(':') else {
        return false;
    };
    p == port.to_string()
        && (name == "127.0.0.1" || name.eq_ignore_ascii_case("localhost") || name == "[::1]")
}

/// Parse and check a request head (request line and headers, without the final empty line).
pub fn parse_head(head: &[u8], port: u16) -> Result<Request<'_>, Refusal> {
    let head = std::str::from_utf8(head).map_err(|_| refuse(400, "the request is not UTF-8"))?;
    let mut lines = head.split('\n').map(|l| l.strip_suffix('\r').unwrap_or(l));
    let line = lines.next().unwrap_or_default();
    let mut parts = line.split(' ');
    let (Some(method), Some(target), Some(version), None) =
        (parts.next(), parts.next(), parts.next(), parts.next())
    else {
        return Err(refuse(400, "malformed request line"));
    };
    if version != "HTTP/1.1" && version != "HTTP/1.0" {
        return Err(refuse(505, "HTTP/1.0 or HTTP/1.1 only"));
    }
    let mut host = None;
    let mut body = false;
    for l in lines {
        let Some((name, value)) = l.split_once(':') else {
            return Err(refuse(400, "malformed header line"));
        };
        // A space before the colon or a folded line is how requests are smuggled past proxies.
        if name.is_empty() || name.contains([' ', '\t']) {
            return Err(refuse(400, "malformed header name"));
        }
        let value = value.trim_matches([' ', '\t']);
        if name.eq_ignore_ascii_case("host") {
            if host.replace(value).is_some() {
                return Err(refuse(400, "more than one Host header"));
            }
        } else if name.eq_ignore_ascii_case("transfer-encoding")
            || (name.eq_ignore_ascii_case("content-length") && value != "0")
        {
            body = true;
        }
    }
    let Some(host) = host else {
        return Err(refuse(400, "no Host header"));
    };
    if !host_is_ours(host, port) {
        return Err(refuse(
            403,
            format!(
                "misdirected request: Host `{}` is not this server (127.0.0.1:{port}, \
                 localhost:{port}); a page reaching it by another name is refused",
                super::choices::excerpt(host)
            ),
        ));
    }
    if method != "GET" && method != "HEAD" {
        return Err(refuse(405, "only GET and HEAD"));
    }
    if body {
        return Err(refuse(413, "no request bodies"));
    }
    if !target.starts_with('/') {
        return Err(refuse(400, "the target must be a path"));
    }
    Ok(Request { method, target })
}

/// Where the head ends in `buf` (the index after the empty line), if it has.
fn head_end(buf: &[u8]) -> Option<(usize, usize)> {
    let crlf = buf
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .map(|i| (i, i + 4));
    let lf = buf
        .windows(2)
        .position(|w| w == b"\n\n")
        .map(|i| (i, i + 2));
    match (crlf, lf) {
        (Some(a), Some(b)) => Some(if a.0 <= b.0 { a } else { b }),
        (a, b) => a.or(b),
    }
}

/// Read a request head within the limits: `Ok(bytes)` without the empty line, `Err(Some(…))` a
/// refusal to send, `Err(None)` a client that went away or sent nothing in time.
fn read_head(stream: &mut TcpStream, limits: &Limits) -> Result<Vec<u8>, Option<Refusal>> {
    let deadline = Instant::now() + limits.head_time;
    let mut buf = Vec::with_capacity(1024);
    let mut chunk = [0u8; 4096];
    loop {
        if let Some((end, _)) = head_end(&buf) {
            buf.truncate(end);
            return Ok(buf);
        }
        if buf.len() > limits.head_bytes {
            return Err(Some(if buf.contains(&b'\n') {
                refuse(431, "request header fields too large")
            } else {
                refuse(414, "URI too long")
            }));
        }
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err((!buf.is_empty()).then(|| refuse(408, "request timeout")));
        }
        stream.set_read_timeout(Some(left)).map_err(|_| None)?;
        match stream.read(&mut chunk) {
            Ok(0) => return Err((!buf.is_empty()).then(|| refuse(400, "incomplete request head"))),
            Ok(n) => buf.extend_from_slice(&chunk[..n]),
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                return Err((!buf.is_empty()).then(|| refuse(408, "request timeout")));
            }
            Err(_) => return Err(None),
        }
    }
}

fn reason(status: u16) -> &'static str {
    match status {
        200 => "OK",
        400 => "Bad Request",
        403 => "Forbidden",
        404 => "Not Found",
        405 => "Method Not Allowed",
        408 => "Request Timeout",
        413 => "Content Too Large",
        414 => "URI Too Long",
        431 => "Request Header Fields Too Large",
        500 => "Internal Server Error",
        503 => "Service Unavailable",
        505 => "HTTP Version Not Supported",
        _ => "",
    }
}

/// The status line and headers of `reply`.
fn response_head(reply: &Reply) -> Vec<u8> {
    let allow = if reply.status == 405 {
        "Allow: GET, HEAD\r\n"
    } else {
        ""
    };
    format!(
        "HTTP/1.1 {} {}\r\nContent-Type: {}\r\nContent-Length: {}\r\n{allow}\
         Cache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\nConnection: close\r\n\r\n",
        reply.status,
        reason(reply.status),
        reply.content_type,
        reply.body.len(),
    )
    .into_bytes()
}

/// Write `parts` before the deadline; a client that reads too slowly is dropped.
fn write_all(stream: &mut TcpStream, parts: &[&[u8]], deadline: Instant) -> bool {
    for part in parts {
        for piece in part.chunks(256 << 10) {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() || stream.set_write_timeout(Some(left)).is_err() {
                return false;
            }
            if stream.write_all(piece).is_err() {
                return false;
            }
        }
    }
    true
}

fn send(stream: &mut TcpStream, reply: &Reply, head_only: bool, limits: &Limits) {
    let deadline = Instant::now()
        + limits.write_time
        + Duration::from_secs((reply.body.len() / limits.write_rate.max(1)) as u64);
    let head = response_head(reply);
    let body: &[u8] = if head_only { &[] } else { &reply.body };
    if !write_all(stream, &[&head, body], deadline) {
        return;
    }
    // Close gracefully: what the client sent beyond the head (pipelined requests) is read and
    // dropped for a moment, so that closing with unread data does not reset the connection
    // before the client has read the response.
    let _ = stream.shutdown(Shutdown::Write);
    let _ = stream.set_read_timeout(Some(Duration::from_millis(200)));
    let mut sink = [0u8; 4096];
    let mut drained = 0;
    while drained < (256 << 10) {
        match stream.read(&mut sink) {
            Ok(n) if n > 0 => drained += n,
            _ => break,
        }
    }
}

/// One connection: its request head, the answer, the close.
fn connection<'s, H>(mut stream: TcpStream, port: u16, limits: &Limits, handler: &H)
where
    H: Fn(&str, &str) -> Reply<'s>,
{
    let _ = stream.set_nodelay(true);
    let head = match read_head(&mut stream, limits) {
        Ok(head) => head,
        Err(Some(r)) => {
            return send(
                &mut stream,
                &Reply::text(r.status, r.message),
                false,
                limits,
            )
        }
        Err(None) => return,
    };
    match parse_head(&head, port) {
        Ok(req) => {
            // A panic in a route must cost one answer, not a worker of the pool.
            let reply = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                handler(req.method, req.target)
            }))
            .unwrap_or_else(|_| Reply::text(500, "internal error"));
            send(&mut stream, &reply, req.method == "HEAD", limits);
        }
        Err(r) => send(
            &mut stream,
            &Reply::text(r.status, r.message),
            false,
            limits,
        ),
    }
}

/// Gives a connection's place back when its thread ends, however it ends.
struct Place<'a>(&'a AtomicUsize);

impl Drop for Place<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

/// Serve `listener` until `stop` is set: the accept loop here, each connection on a thread of
/// its own, at most [`Limits::connections`] at once.
pub fn serve<'s, H>(
    listener: &TcpListener,
    stop: &AtomicBool,
    limits: &Limits,
    handler: H,
) -> std::io::Result<()>
where
    H: Fn(&str, &str) -> Reply<'s> + Sync,
{
    let port = listener.local_addr()?.port();
    listener.set_nonblocking(true)?;
    let active = AtomicUsize::new(0);
    let handler = &handler;
    std::thread::scope(|scope| {
        let mut failures = 0u32;
        loop {
            if stop.load(Ordering::SeqCst) {
                return Ok(());
            }
            match listener.accept() {
                Ok((mut stream, _)) => {
                    failures = 0;
                    // No queue: a connection that finds every place taken is told so at once
                    // rather than waiting behind connections that may never send a request.
                    if active.fetch_add(1, Ordering::SeqCst) >= limits.connections
                        || stream.set_nonblocking(false).is_err()
                    {
                        active.fetch_sub(1, Ordering::SeqCst);
                        busy(&mut stream);
                        continue;
                    }
                    let place = &active;
                    let spawned = std::thread::Builder::new()
                        .name("view-connection".into())
                        .spawn_scoped(scope, move || {
                            let _place = Place(place);
                            connection(stream, port, limits, handler);
                        });
                    if spawned.is_err() {
                        // The closure, and with it the connection, was dropped unrun.
                        active.fetch_sub(1, Ordering::SeqCst);
                    }
                }
                Err(e) if e.kind() == ErrorKind::WouldBlock => {
                    std::thread::sleep(Duration::from_millis(10));
                }
                // Out of file descriptors, a connection reset before it was accepted: wait
                // and go on; only a listener that keeps failing ends the server.
                Err(e) => {
                    failures += 1;
                    if failures > 100 {
                        return Err(e);
                    }
                    std::thread::sleep(Duration::from_millis(20));
                }
            }
        }
    })
}

/// Every place is taken: say so at once (the response fits any socket buffer, so this write
/// on the accept loop cannot block it).
fn busy(stream: &mut TcpStream) {
    let reply = Reply::text(503, "busy: too many connections; try again");
    let _ = stream.set_write_timeout(Some(Duration::from_millis(100)));
    let mut bytes = response_head(&reply);
    bytes.extend_from_slice(&reply.body);
    let _ = stream.write_all(&bytes);
    let _ = stream.shutdown(Shutdown::Both);
}
