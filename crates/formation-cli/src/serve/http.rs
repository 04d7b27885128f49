//! The bundled page, served over plain HTTP/1.1 (GET and HEAD only, one request a
//! connection): `/` (the page), `/app.js`, `/config.json` (the WebSocket port) and
//! `/world.json` (the `/world` grid message). The files are compiled in: no build step.
//!
//! By hand, not a server crate: four compiled-in files, GET and HEAD, one request a
//! connection; tiny_http or hyper would bring a whole server stack for that.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::sync::Arc;
use std::time::Duration;

/// The page.
const INDEX_HTML: &str = include_str!("../../web/index.html");
/// Its script.
const APP_JS: &str = include_str!("../../web/app.js");
/// Largest request head read.
const MAX_HEAD: usize = 16 * 1024;

/// What the page server answers with.
#[derive(Debug)]
pub struct Site {
    /// `/config.json`.
    pub config: String,
    /// `/world.json`.
    pub world: Arc<Vec<u8>>,
}

/// Reads the request head (up to the blank line), at most [`MAX_HEAD`] bytes.
fn read_head(stream: &mut TcpStream) -> Option<String> {
    let mut buf = Vec::with_capacity(1024);
    let mut chunk = [0u8; 1024];
    while !buf.windows(4).any(|w| w == b"\r\n\r\n") && !buf.windows(2).any(|w| w == b"\n\n") {
        if buf.len() >= MAX_HEAD {
            return None;
        }
        let n = stream.read(&mut chunk).ok()?;
        if n == 0 {
            break;
        }
        buf.extend_from_slice(&chunk[..n]);
    }
    String::from_utf8(buf).ok()
}

fn respond(stream: &mut TcpStream, status: &str, kind: &str, body: &[u8], head_only: bool) {
    let head = format!(
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nCache-Control: no-store\r\n\
         X-Content-Type-Options: nosniff\r\nConnection: close\r\n\r\n",
        body.len()
    );
    let _ = stream.write_all(head.as_bytes());
    if !head_only {
        let _ = stream.write_all(body);
    }
    let _ = stream.flush();
}

/// Answers one request on `stream`.
pub fn serve(mut stream: TcpStream, site: &Site) {
    let _ = stream.set_read_timeout(Some(Duration::from_secs(5)));
    let _ = stream.set_write_timeout(Some(Duration::from_secs(10)));
    let Some(head) = read_head(&mut stream) else {
        return respond(&mut stream, "400 Bad Request", "text/plain", b"bad request\n", false);
    };
    let mut parts = head.lines().next().unwrap_or_default().split_whitespace();
    let (method, target) = (parts.next().unwrap_or_default(), parts.next().unwrap_or_default());
    let head_only = method == "HEAD";
    if method != "GET" && !head_only {
        return respond(&mut stream, "405 Method Not Allowed", "text/plain", b"GET only\n", false);
    }
    let path = target.split(['?', '#']).next().unwrap_or_default();
    match path {
        "/" | "/index.html" => {
            respond(&mut stream, "200 OK", "text/html; charset=utf-8", INDEX_HTML.as_bytes(), head_only)
        }
        "/app.js" => respond(&mut stream, "200 OK", "text/javascript; charset=utf-8", APP_JS.as_bytes(), head_only),
        "/config.json" => respond(&mut stream, "200 OK", "application/json", site.config.as_bytes(), head_only),
        "/world.json" => respond(&mut stream, "200 OK", "application/json", &site.world, head_only),
        _ => respond(&mut stream, "404 Not Found", "text/plain", b"not found\n", head_only),
    }
}
