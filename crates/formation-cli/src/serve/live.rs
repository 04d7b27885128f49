//! The simulation loop of `serve`: steps paced to the wall clock × speed, operator inputs
//! applied between steps, the leader stopped when commands stop coming, and the scene
//! published at a fixed wall-clock rate.

use std::sync::Arc;
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use formation_core::Simulation;

use super::control::{COMMAND_TIMEOUT, Watchdog};
use super::hub::{Batch, Hub, Input};
use super::topics::{self, Drive, ServerFigures, id};
use crate::interrupted;

/// Wall time one pass of the loop may spend stepping before it publishes and reads inputs.
const STEP_BUDGET: Duration = Duration::from_millis(50);
/// Sim time (in wall seconds) the loop may fall behind before it gives up catching up.
const MAX_LAG: Duration = Duration::from_millis(250);
/// Longest wait between two passes (Ctrl-C is noticed within it).
const MAX_WAIT: Duration = Duration::from_millis(20);
/// Shortest wait: steps due sooner are taken together.
const MIN_WAIT: Duration = Duration::from_millis(1);

/// How the loop is paced.
#[derive(Debug, Clone, Copy)]
pub struct Pace {
    /// Simulated seconds per wall second.
    pub speed: f64,
    /// Scene messages per wall second.
    pub rate: f64,
}

/// The loop's state besides the simulation.
struct Live<'a> {
    hub: &'a Hub,
    pace: Pace,
    drive: Drive,
    watchdog: Watchdog,
    /// Wall and sim time the pacing counts from (reset after falling behind).
    anchor: (Instant, f64),
    path_key: Option<(Vec<[f64; 2]>, usize)>,
    /// Wall time, steps and sim time at the start of the figures' window.
    window: (Instant, u64, f64),
    figures: ServerFigures,
}

fn unix_ns() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_nanos() as u64).unwrap_or(0)
}

impl Live<'_> {
    fn apply(&mut self, sim: &mut Simulation, input: Input, now: Instant) {
        match input {
            Input::Velocity(v) => match sim.set_leader_velocity(v) {
                Ok(()) => {
                    self.watchdog.fed(now);
                    self.drive = Drive { command: Some(v), stopped: false, operator_connected: true };
                }
                Err(e) => eprintln!("serve: command refused by the simulation: {e}"),
            },
            Input::OperatorLeft => {
                self.stop(sim, "the operator disconnected: leader stopped");
                self.watchdog.disarm();
                self.drive.operator_connected = false;
            }
        }
    }

    fn stop(&mut self, sim: &mut Simulation, why: &str) {
        // Zero is finite: the simulation cannot refuse it.
        let _ = sim.set_leader_velocity([0.0, 0.0]);
        if self.drive.command.is_some() {
            eprintln!("serve: {why}");
        }
        self.drive.command = None;
        self.drive.stopped = true;
    }

    fn publish(&mut self, sim: &Simulation, now: Instant) {
        let t = topics::nanos(sim.time());
        let mut items: Vec<(u32, Arc<Vec<u8>>)> = Vec::new();
        let driver = sim.driver();
        let key = (driver.path().to_vec(), driver.next_waypoint());
        if self.path_key.as_ref() != Some(&key) {
            items.push((id::LEADER_PATH, Arc::new(topics::leader_path(sim))));
            self.path_key = Some(key);
        }
        if self.hub.clients() > 0 {
            let wanted = self.hub.wanted();
            items.extend(topics::state(sim, self.drive, &wanted).into_iter().map(|(c, p)| (c, Arc::new(p))));
            let elapsed = now.duration_since(self.window.0).as_secs_f64();
            if elapsed >= 1.0 {
                self.figures.step_rate_hz = (sim.steps_taken() - self.window.1) as f64 / elapsed;
                self.figures.realtime_factor = (sim.time() - self.window.2) / elapsed;
                self.window = (now, sim.steps_taken(), sim.time());
            }
            if wanted[id::SERVER as usize - 1] {
                let (dropped, refused) = self.hub.counters();
                self.figures.wall_time_unix_ns = unix_ns();
                self.figures.clients = self.hub.clients();
                self.figures.dropped_frames = dropped;
                self.figures.refused_commands = refused;
                items.push((id::SERVER, Arc::new(topics::server(sim, &self.figures))));
            }
        }
        if !items.is_empty() {
            self.hub.publish(Batch { time_ns: t, items });
        }
    }
}

/// Runs until Ctrl-C.
pub fn run(sim: &mut Simulation, hub: &Hub, inputs: &Receiver<Input>, pace: Pace) {
    let dt = sim.params().dt;
    let start = Instant::now();
    let period = Duration::from_secs_f64(1.0 / pace.rate);
    let mut live = Live {
        hub,
        pace,
        drive: Drive { command: None, stopped: false, operator_connected: false },
        watchdog: Watchdog::default(),
        anchor: (start, sim.time()),
        path_key: None,
        window: (start, sim.steps_taken(), sim.time()),
        figures: ServerFigures { speed: pace.speed, ..ServerFigures::default() },
    };
    let mut next_publish = start;
    let mut lag_warned = false;
    while !interrupted() {
        let now = Instant::now();
        while let Ok(input) = inputs.try_recv() {
            live.apply(sim, input, now);
        }
        if live.watchdog.expired(now) {
            let why = format!("no command for {} s: leader stopped", COMMAND_TIMEOUT.as_secs_f64());
            live.stop(sim, &why);
        }
        let (wall0, sim0) = live.anchor;
        let target = sim0 + now.duration_since(wall0).as_secs_f64() * live.pace.speed;
        let mut n = 0u32;
        while sim.time() + 0.5 * dt <= target {
            sim.step();
            n += 1;
            if n.is_multiple_of(16) && now.elapsed() > STEP_BUDGET {
                break;
            }
        }
        let behind = (target - sim.time()) / live.pace.speed;
        if behind > MAX_LAG.as_secs_f64() {
            // Slower than real time × speed: run as fast as it can, without a backlog.
            if !lag_warned {
                eprintln!(
                    "serve: the simulation runs slower than {}× real time; pacing to what it manages",
                    pace.speed
                );
                lag_warned = true;
            }
            live.anchor = (Instant::now(), sim.time());
        }
        let now = Instant::now();
        if now >= next_publish {
            live.publish(sim, now);
            next_publish += period;
            if next_publish < now {
                next_publish = now + period;
            }
        }
        let (wall0, sim0) = live.anchor;
        let next_step = wall0 + Duration::from_secs_f64(((sim.time() + dt - sim0) / live.pace.speed).max(0.0));
        let wake = next_step.min(next_publish).min(now + MAX_WAIT).max(now + MIN_WAIT);
        match inputs.recv_timeout(wake.saturating_duration_since(Instant::now())) {
            Ok(input) => live.apply(sim, input, Instant::now()),
            Err(RecvTimeoutError::Timeout) => {}
            // The hub holds a sender as long as the loop runs; never here, but do not spin.
            Err(RecvTimeoutError::Disconnected) => std::thread::sleep(MIN_WAIT),
        }
    }
}
