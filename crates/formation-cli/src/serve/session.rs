//! One WebSocket connection, on its own thread: the handshake (subprotocol
//! `foxglove.websocket.v1` or `foxglove.sdk.v1`), then a loop that reads the client's frames
//! without blocking, forwards the batches it subscribed to, and answers anything it does not
//! understand with an error status. Nothing a client sends ends the server; a protocol
//! violation at the WebSocket level (bad framing, a frame over 1 MiB) ends that connection.

use std::collections::HashMap;
use std::io::ErrorKind;
use std::net::{SocketAddr, TcpStream};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use tungstenite::error::ProtocolError;
use tungstenite::handshake::server::{ErrorResponse, Request, Response};
use tungstenite::http::{HeaderValue, StatusCode};
use tungstenite::protocol::WebSocketConfig;
use tungstenite::{Error as WsError, HandshakeError, Message, WebSocket};

use super::control::{Refusal, check_speed, parse_twist};
use super::hub::{Batch, Hub, Input};
use super::protocol::{self, ClientOp, Level, SUBPROTOCOLS};

/// Largest client message accepted (commands are tiny).
const MAX_MESSAGE: usize = 1 << 20;
/// Bytes a slow client may have waiting in its write buffer before frames are dropped.
const MAX_WRITE_BUFFER: usize = 32 << 20;
/// How long the loop waits for a batch before it looks at the socket again.
const POLL: Duration = Duration::from_millis(5);
/// Time allowed for the opening handshake.
const HANDSHAKE_TIMEOUT: Duration = Duration::from_secs(5);

/// Rate-limited stderr lines for one client: a burst of [`LOG_BURST`] lines, then
/// [`LOG_RATE`] a second, with a count of the lines held back in the next one printed.
#[derive(Debug)]
struct Log {
    peer: SocketAddr,
    tokens: f64,
    at: Instant,
    held: u64,
}

/// Lines a client may cause at once.
const LOG_BURST: f64 = 10.0;
/// Lines a second a client may cause after its burst.
const LOG_RATE: f64 = 2.0;

impl Log {
    fn new(peer: SocketAddr) -> Self {
        Self { peer, tokens: LOG_BURST, at: Instant::now(), held: 0 }
    }

    fn line(&mut self, what: &str) {
        let now = Instant::now();
        self.tokens = (self.tokens + now.duration_since(self.at).as_secs_f64() * LOG_RATE).min(LOG_BURST);
        self.at = now;
        if self.tokens < 1.0 {
            self.held += 1;
            return;
        }
        self.tokens -= 1.0;
        let more = if self.held > 0 { format!(" ({} similar lines held back)", self.held) } else { String::new() };
        eprintln!("serve: {}: {what}{more}", self.peer);
        self.held = 0;
    }
}

/// Picks the subprotocol: the first of ours the client offers. A client that offers none
/// is served without one; a client that offers only others is turned away.
fn choose(request: &Request) -> Result<Option<&'static str>, String> {
    let offered: Vec<&str> = request
        .headers()
        .get_all("sec-websocket-protocol")
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .collect();
    if offered.is_empty() {
        return Ok(None);
    }
    SUBPROTOCOLS
        .iter()
        .find(|p| offered.contains(p))
        .map(|p| Some(*p))
        .ok_or_else(|| format!("unsupported subprotocol; this server speaks {}", SUBPROTOCOLS.join(", ")))
}

/// Serves one connection until the client leaves or the server stops.
pub fn serve(stream: TcpStream, peer: SocketAddr, hub: Arc<Hub>) {
    let mut log = Log::new(peer);
    let _ = stream.set_read_timeout(Some(HANDSHAKE_TIMEOUT));
    let _ = stream.set_write_timeout(Some(HANDSHAKE_TIMEOUT));
    let _ = stream.set_nodelay(true);
    let config = WebSocketConfig::default()
        .max_message_size(Some(MAX_MESSAGE))
        .max_frame_size(Some(MAX_MESSAGE))
        .max_write_buffer_size(MAX_WRITE_BUFFER)
        .write_buffer_size(0);
    let callback = |req: &Request, mut resp: Response| -> Result<Response, ErrorResponse> {
        match choose(req) {
            Ok(Some(p)) => {
                resp.headers_mut().insert("sec-websocket-protocol", HeaderValue::from_static(p));
                Ok(resp)
            }
            Ok(None) => Ok(resp),
            Err(msg) => {
                let mut e = ErrorResponse::new(Some(msg));
                *e.status_mut() = StatusCode::BAD_REQUEST;
                Err(e)
            }
        }
    };
    let mut ws = match tungstenite::accept_hdr_with_config(stream, callback, Some(config)) {
        Ok(ws) => ws,
        // A port probe that hangs up before its request is not worth a line.
        Err(HandshakeError::Failure(WsError::Protocol(ProtocolError::HandshakeIncomplete))) => return,
        Err(e) => {
            log.line(&format!("handshake failed: {e}"));
            return;
        }
    };
    if let Err(e) = ws.get_ref().set_nonblocking(true) {
        log.line(&format!("cannot poll the socket: {e}"));
        return;
    }
    let (id, rx) = hub.join();
    let mut session = Session { id, hub: hub.clone(), log, subs: HashMap::new(), pubs: HashMap::new() };
    session.run(&mut ws, &rx);
    hub.leave(id, session.subs.values().copied().collect::<Vec<_>>());
    let _ = ws.close(None);
    let _ = ws.flush();
}

/// How a step of the loop ended.
enum Flow {
    Go,
    Stop,
}

struct Session {
    id: u64,
    hub: Arc<Hub>,
    log: Log,
    /// Subscription id → channel id.
    subs: HashMap<u32, u32>,
    /// Client channel id → topic.
    pubs: HashMap<u32, String>,
}

impl Session {
    fn run(&mut self, ws: &mut WebSocket<TcpStream>, rx: &Receiver<Arc<Batch>>) {
        let hello = [self.hub.server_info.clone(), self.hub.advertise.clone()];
        for text in hello {
            if let Flow::Stop = self.write(ws, Message::text(text)) {
                return;
            }
        }
        let mut pending: Option<Arc<Batch>> = None;
        loop {
            if self.hub.stopping() {
                let _ = ws.close(None);
                let _ = ws.flush();
                return;
            }
            if let Flow::Stop = self.read_all(ws) {
                return;
            }
            if let Some(batch) = pending.take()
                && let Flow::Stop = self.forward(ws, &batch)
            {
                return;
            }
            while let Ok(batch) = rx.try_recv() {
                if let Flow::Stop = self.forward(ws, &batch) {
                    return;
                }
            }
            match ws.flush() {
                Ok(()) => {}
                Err(e) if would_block(&e) => {}
                Err(_) => return,
            }
            match rx.recv_timeout(POLL) {
                Ok(batch) => pending = Some(batch),
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => return,
            }
        }
    }

    /// Reads every frame waiting on the socket.
    fn read_all(&mut self, ws: &mut WebSocket<TcpStream>) -> Flow {
        loop {
            match ws.read() {
                Ok(Message::Text(text)) => self.on_text(ws, text.as_str()),
                Ok(Message::Binary(data)) => self.on_binary(ws, &data),
                Ok(Message::Close(_)) => {} // tungstenite answers; the next read ends the loop
                Ok(_) => {}                 // ping, pong (answered by tungstenite), raw frames
                Err(e) if would_block(&e) => return Flow::Go,
                Err(WsError::ConnectionClosed | WsError::AlreadyClosed) => return Flow::Stop,
                Err(e) => {
                    self.log.line(&format!("connection dropped: {e}"));
                    return Flow::Stop;
                }
            }
        }
    }

    fn write(&mut self, ws: &mut WebSocket<TcpStream>, msg: Message) -> Flow {
        match ws.write(msg) {
            Ok(()) => Flow::Go,
            // Buffered: the next flush sends it.
            Err(e) if would_block(&e) => Flow::Go,
            Err(WsError::WriteBufferFull(_)) => {
                self.hub.dropped_frame();
                Flow::Go
            }
            Err(_) => Flow::Stop,
        }
    }

    fn status(&mut self, ws: &mut WebSocket<TcpStream>, level: Level, message: &str) {
        let _ = self.write(ws, Message::text(protocol::status(level, message)));
    }

    /// Sends a client what it subscribed to from one batch: the server time, then the data.
    fn forward(&mut self, ws: &mut WebSocket<TcpStream>, batch: &Batch) -> Flow {
        if self.subs.is_empty() {
            return Flow::Go;
        }
        if let Flow::Stop = self.write(ws, Message::binary(protocol::time(batch.time_ns))) {
            return Flow::Stop;
        }
        let mut subs: Vec<(u32, u32)> = self.subs.iter().map(|(&s, &c)| (s, c)).collect();
        subs.sort_unstable();
        for (channel, payload) in &batch.items {
            for &(sub, _) in subs.iter().filter(|(_, c)| c == channel) {
                let frame = protocol::message_data(sub, batch.time_ns, payload);
                if let Flow::Stop = self.write(ws, Message::binary(frame)) {
                    return Flow::Stop;
                }
            }
        }
        Flow::Go
    }

    fn malformed(&mut self, ws: &mut WebSocket<TcpStream>, what: &str) {
        self.log.line(&format!("malformed frame ignored: {what}"));
        self.status(ws, Level::Error, what);
    }

    fn on_text(&mut self, ws: &mut WebSocket<TcpStream>, text: &str) {
        let op = match protocol::parse_text(text) {
            Ok(op) => op,
            Err(e) => return self.malformed(ws, &e.0),
        };
        match op {
            ClientOp::Subscribe(list) => {
                for s in list {
                    if self.subs.contains_key(&s.id) {
                        self.status(ws, Level::Error, &format!("subscription id {} is in use", s.id));
                    } else if !self.hub.has_channel(s.channel_id) {
                        self.status(ws, Level::Error, &format!("no channel {}", s.channel_id));
                    } else if self.subs.values().any(|&c| c == s.channel_id) {
                        self.status(ws, Level::Error, &format!("channel {} is already subscribed", s.channel_id));
                    } else {
                        self.subs.insert(s.id, s.channel_id);
                        if let Some((t, payload)) = self.hub.subscribed(s.channel_id) {
                            let _ = self.write(ws, Message::binary(protocol::message_data(s.id, t, &payload)));
                        }
                    }
                }
            }
            ClientOp::Unsubscribe(ids) => {
                for id in ids {
                    if let Some(ch) = self.subs.remove(&id) {
                        self.hub.unsubscribed(ch);
                    }
                }
            }
            ClientOp::Advertise(channels) => {
                for c in channels {
                    if c.encoding != "json" {
                        let msg = format!("client channel {}: encoding `{}` unsupported (json only)", c.id, c.encoding);
                        self.status(ws, Level::Error, &protocol::truncate(&msg, 200));
                    } else {
                        self.pubs.insert(c.id, c.topic);
                    }
                }
            }
            ClientOp::Unadvertise(ids) => {
                for id in ids {
                    self.pubs.remove(&id);
                }
            }
        }
    }

    fn on_binary(&mut self, ws: &mut WebSocket<TcpStream>, data: &[u8]) {
        let (channel, payload) = match protocol::parse_binary(data) {
            Ok(x) => x,
            Err(e) => return self.malformed(ws, &e.0),
        };
        if !self.pubs.contains_key(&channel) {
            return self.malformed(ws, &format!("client channel {channel} was not advertised"));
        }
        let checked = parse_twist(payload).and_then(|v| check_speed(v, self.hub.v_max)).and_then(|v| {
            match self.hub.arbiter.claim(self.id) {
                (true, newly) => Ok((v, newly)),
                (false, _) => Err(Refusal::Busy),
            }
        });
        match checked {
            Ok((v, newly)) => {
                if newly {
                    eprintln!("serve: {}: took control of the leader", self.log.peer);
                    self.status(ws, Level::Info, "you hold control of the leader");
                }
                self.hub.send(Input::Velocity(v));
            }
            Err(refusal) => {
                self.hub.refused();
                self.log.line(&format!("command refused: {refusal}"));
                let level = if refusal == Refusal::Busy { Level::Warning } else { Level::Error };
                self.status(ws, level, &format!("command refused: {refusal}"));
            }
        }
    }
}

fn would_block(e: &WsError) -> bool {
    matches!(e, WsError::Io(io) if matches!(io.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::Interrupted))
}
