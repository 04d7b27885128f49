//! The `serve` command: arguments, listeners, and the threads around the simulation loop.

use std::net::{IpAddr, Ipv4Addr, SocketAddr, TcpListener};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use clap::Args;

use super::http::{self, Site};
use super::hub::Hub;
use super::live::{self, Pace};
use super::{session, topics};
use crate::output::print;
use crate::{Failure, ScenarioArgs, pool};

/// WebSocket clients served at once; further connections are closed at once.
const MAX_CLIENTS: usize = 64;
/// Page requests served at once.
const MAX_HTTP: usize = 16;
/// How often an idle listener looks at the stop flag.
const ACCEPT_POLL: Duration = Duration::from_millis(20);

/// Arguments of `serve`.
#[derive(Debug, Args)]
pub struct ServeArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Port of the Foxglove WebSocket server (0: any free port).
    #[arg(long, default_value_t = 8765)]
    port: u16,
    /// Port of the bundled page (0: any free port).
    #[arg(long, default_value_t = 8080)]
    http_port: u16,
    /// Simulated seconds per wall-clock second.
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// Address to listen on; anything but loopback lets other machines drive the leader.
    #[arg(long, default_value_t = IpAddr::V4(Ipv4Addr::LOCALHOST))]
    bind: IpAddr,
    /// Scene messages a wall-clock second.
    #[arg(long, value_name = "HZ", default_value_t = 30.0)]
    rate: f64,
    /// Seed (overrides `sim.seed`).
    #[arg(long)]
    seed: Option<u64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

fn listen(addr: SocketAddr, what: &str) -> Result<TcpListener, Failure> {
    let l = TcpListener::bind(addr)
        .map_err(|e| Failure::Other(anyhow::anyhow!("cannot listen on {addr} ({what}): {e}")))?;
    l.set_nonblocking(true).map_err(|e| Failure::Other(anyhow::anyhow!("cannot poll {addr} ({what}): {e}")))?;
    Ok(l)
}

/// Accepts connections until the hub stops, each served on its own thread by `handle`, at
/// most `max` at once.
fn accept_loop(
    listener: TcpListener,
    hub: Arc<Hub>,
    max: usize,
    name: &'static str,
    handle: impl Fn(std::net::TcpStream, SocketAddr) + Send + Sync + 'static,
) -> std::io::Result<JoinHandle<()>> {
    let handle = Arc::new(handle);
    let active = Arc::new(AtomicUsize::new(0));
    std::thread::Builder::new().name(format!("{name}-accept")).spawn(move || {
        let mut warned = None::<Instant>;
        while !hub.stopping() {
            match listener.accept() {
                Ok((stream, peer)) => {
                    // Accepted sockets inherit nothing on Linux, but be explicit.
                    let _ = stream.set_nonblocking(false);
                    if active.load(Ordering::Relaxed) >= max {
                        if warned.is_none_or(|t| t.elapsed() > Duration::from_secs(5)) {
                            eprintln!("serve: {peer}: {name} connection refused: {max} already served");
                            warned = Some(Instant::now());
                        }
                        continue;
                    }
                    active.fetch_add(1, Ordering::Relaxed);
                    let (handle, active) = (handle.clone(), active.clone());
                    let spawned = std::thread::Builder::new().name(format!("{name}-{peer}")).spawn(move || {
                        handle(stream, peer);
                        active.fetch_sub(1, Ordering::Relaxed);
                    });
                    if let Err(e) = spawned {
                        eprintln!("serve: {peer}: cannot start a thread: {e}");
                    }
                }
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => std::thread::sleep(ACCEPT_POLL),
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => {
                    // Out of descriptors and the like: back off, keep serving.
                    eprintln!("serve: {name}: accept failed: {e}");
                    std::thread::sleep(Duration::from_millis(200));
                }
            }
        }
    })
}

pub fn serve(args: &ServeArgs) -> Result<(), Failure> {
    let mut overrides = args.scenario.overrides()?;
    if let Some(s) = args.seed {
        overrides.push(("sim.seed".into(), s.to_string()));
    }
    if !(args.speed.is_finite() && args.speed > 0.0 && args.speed <= 1e4) {
        return Err(Failure::Input(format!("--speed {}: expected a number in (0, 10000]", args.speed)));
    }
    if !(args.rate.is_finite() && args.rate >= 0.1 && args.rate <= 1000.0) {
        return Err(Failure::Input(format!("--rate {}: expected a number in [0.1, 1000]", args.rate)));
    }
    let mut sim = formation_core::load(&args.scenario.scenario, &overrides)?;
    for w in sim.warnings() {
        eprintln!("warning: {w}");
    }
    let pool = pool(args.threads)?;
    let v_max = sim.scenario().sim.v_max;
    let (hub, inputs) = Hub::new(topics::channels(), "formation-cli serve", v_max);
    let hub = Arc::new(hub);
    let world = Arc::new(topics::world(&sim));
    hub.keep(topics::id::WORLD, topics::nanos(sim.time()), world.clone());

    let ws = listen(SocketAddr::new(args.bind, args.port), "WebSocket")?;
    let page = listen(SocketAddr::new(args.bind, args.http_port), "page")?;
    let ws_addr = ws.local_addr().map_err(|e| Failure::Other(e.into()))?;
    let page_addr = page.local_addr().map_err(|e| Failure::Other(e.into()))?;
    let site =
        Arc::new(Site { config: serde_json::json!({ "ws_port": ws_addr.port(), "v_max": v_max }).to_string(), world });

    let spawn_error = |e: std::io::Error| Failure::Other(anyhow::anyhow!("cannot start a thread: {e}"));
    let h = hub.clone();
    let ws_thread = accept_loop(ws, hub.clone(), MAX_CLIENTS, "ws", move |s, peer| session::serve(s, peer, h.clone()))
        .map_err(spawn_error)?;
    let page_thread =
        accept_loop(page, hub.clone(), MAX_HTTP, "http", move |s, _| http::serve(s, &site)).map_err(spawn_error)?;

    let name = args.scenario.scenario.display().to_string();
    let host = |a: SocketAddr| match a.ip() {
        IpAddr::V4(ip) if ip.is_unspecified() => format!("127.0.0.1:{}", a.port()),
        IpAddr::V6(ip) if ip.is_unspecified() => format!("[::1]:{}", a.port()),
        _ => a.to_string(),
    };
    let limit = if v_max > 0.0 { format!(", at most {v_max} m/s") } else { String::new() };
    print(&format!(
        "{name}: {} robots ({} followers), live at {}× real time\n  \
         Foxglove WebSocket  ws://{}  (foxglove.websocket.v1)\n  \
         page                http://{}/\n  \
         operator            geometry_msgs/Twist JSON on /cmd_vel: linear.x, linear.y (m/s, world frame){limit}\n",
        sim.n_robots(),
        sim.n_followers(),
        args.speed,
        host(ws_addr),
        host(page_addr),
    ));
    if !args.bind.is_loopback() {
        eprintln!("warning: listening on {}: anyone who can reach it can drive the leader", args.bind);
    }

    let pace = Pace { speed: args.speed, rate: args.rate };
    let looping = hub.clone();
    let started = Instant::now();
    let sim = pool.install(move || {
        live::run(&mut sim, &looping, &inputs, pace);
        sim
    });
    let elapsed = started.elapsed().as_secs_f64();

    // Ctrl-C: sessions close their sockets, listeners stop.
    hub.shutdown.store(true, Ordering::Relaxed);
    let deadline = Instant::now() + Duration::from_secs(1);
    while hub.clients() > 0 && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(10));
    }
    let _ = ws_thread.join();
    let _ = page_thread.join();
    print(&crate::run::summary_live(&name, &sim.metrics(), elapsed));
    Err(Failure::Interrupted)
}
