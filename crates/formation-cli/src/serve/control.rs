//! Operator input: reading a `geometry_msgs/Twist`-shaped JSON command, refusing unsafe ones,
//! deciding who holds control, and stopping the leader when commands stop coming.

use std::sync::Mutex;
use std::time::{Duration, Instant};

use serde_json::Value;

/// Commands stop the leader when none has arrived for this long (wall clock).
pub const COMMAND_TIMEOUT: Duration = Duration::from_millis(500);

/// Why a command was not applied.
#[derive(Debug, Clone, PartialEq)]
pub enum Refusal {
    /// Not a Twist.
    Malformed(String),
    /// A component is NaN, infinite, `null` or out of range.
    NotFinite,
    /// Faster than the scenario's `sim.v_max`.
    TooFast {
        /// Commanded speed (m/s).
        speed: f64,
        /// `sim.v_max` (m/s).
        limit: f64,
    },
    /// Another client holds control.
    Busy,
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Refusal::Malformed(m) => write!(f, "not a Twist: {m}"),
            Refusal::NotFinite => f.write_str("a velocity component is not a finite number"),
            Refusal::TooFast { speed, limit } => write!(f, "speed {speed:.3} m/s is above sim.v_max = {limit} m/s"),
            Refusal::Busy => f.write_str("another operator holds control (until it disconnects)"),
        }
    }
}

/// A component of `linear`: missing is 0, a number is itself, anything else is refused.
fn component(v: Option<&Value>, key: &str) -> Result<f64, Refusal> {
    match v {
        None => Ok(0.0),
        Some(Value::Number(n)) => n.as_f64().filter(|x| x.is_finite()).ok_or(Refusal::NotFinite),
        // JavaScript's JSON.stringify writes NaN and ±Infinity as null.
        Some(Value::Null) => Err(Refusal::NotFinite),
        Some(_) => Err(Refusal::Malformed(format!("linear.{key} is not a number"))),
    }
}

/// The leader velocity (m/s, world frame) a Twist asks for: `linear.x`, `linear.y`; the rest
/// of the message is ignored. A `TwistStamped`-like `{"twist": {...}}` is read too.
pub fn parse_twist(payload: &[u8]) -> Result<[f64; 2], Refusal> {
    let v: Value = match serde_json::from_slice(payload) {
        Ok(v) => v,
        Err(e) => {
            // Python's json writes NaN / Infinity as bare words, which JSON does not allow;
            // a huge exponent is out of f64's range. Both are non-finite commands.
            let text = String::from_utf8_lossy(payload);
            if text.contains("NaN") || text.contains("Infinity") || e.to_string().contains("out of range") {
                return Err(Refusal::NotFinite);
            }
            return Err(Refusal::Malformed(format!("not JSON: {e}")));
        }
    };
    let twist = match v.get("twist") {
        Some(t) if v.get("linear").is_none() => t,
        _ => &v,
    };
    let Some(obj) = twist.as_object() else { return Err(Refusal::Malformed("not a JSON object".into())) };
    let linear = match obj.get("linear") {
        Some(Value::Object(l)) => l,
        Some(_) => return Err(Refusal::Malformed("`linear` is not an object".into())),
        None => return Err(Refusal::Malformed("no `linear`".into())),
    };
    Ok([component(linear.get("x"), "x")?, component(linear.get("y"), "y")?])
}

/// Refuses a velocity faster than `v_max` (when `v_max > 0`).
pub fn check_speed(v: [f64; 2], v_max: f64) -> Result<[f64; 2], Refusal> {
    let speed = v[0].hypot(v[1]);
    if !speed.is_finite() {
        return Err(Refusal::NotFinite);
    }
    if v_max > 0.0 && speed > v_max {
        return Err(Refusal::TooFast { speed, limit: v_max });
    }
    Ok(v)
}

/// Who holds control: the first client whose command was accepted, until it disconnects.
#[derive(Debug, Default)]
pub struct Arbiter {
    holder: Mutex<Option<u64>>,
}

impl Arbiter {
    /// Whether client `id` holds control, taking it when nobody does. Returns `(holds,
    /// newly taken)`.
    pub fn claim(&self, id: u64) -> (bool, bool) {
        let mut h = self.holder.lock().unwrap_or_else(|p| p.into_inner());
        match *h {
            Some(x) => (x == id, false),
            None => {
                *h = Some(id);
                (true, true)
            }
        }
    }

    /// Client `id` is gone; returns whether it held control.
    pub fn release(&self, id: u64) -> bool {
        let mut h = self.holder.lock().unwrap_or_else(|p| p.into_inner());
        if *h == Some(id) {
            *h = None;
            true
        } else {
            false
        }
    }
}

/// The dead man's switch: after a command, the leader must stop once [`COMMAND_TIMEOUT`]
/// passes without another.
#[derive(Debug, Clone, Default)]
pub struct Watchdog {
    last: Option<Instant>,
}

impl Watchdog {
    /// A command was applied at `now`.
    pub fn fed(&mut self, now: Instant) {
        self.last = Some(now);
    }

    /// Whether the leader must be stopped now (true once per lapse; false before any command).
    pub fn expired(&mut self, now: Instant) -> bool {
        match self.last {
            Some(t) if now.saturating_duration_since(t) > COMMAND_TIMEOUT => {
                self.last = None;
                true
            }
            _ => false,
        }
    }

    /// Forget the last command (the operator left and the leader was stopped).
    pub fn disarm(&mut self) {
        self.last = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_twists() {
        let t = br#"{"linear":{"x":0.5,"y":-1.0,"z":0.0},"angular":{"x":0,"y":0,"z":0.3}}"#;
        assert_eq!(parse_twist(t), Ok([0.5, -1.0]));
        assert_eq!(parse_twist(br#"{"linear":{"x":2}}"#), Ok([2.0, 0.0]));
        assert_eq!(parse_twist(br#"{"header":{},"twist":{"linear":{"y":1}}}"#), Ok([0.0, 1.0]));
    }

    #[test]
    fn refuses_non_finite_and_garbage() {
        for bad in [
            &br#"{"linear":{"x":NaN,"y":0}}"#[..],
            br#"{"linear":{"x":Infinity}}"#,
            br#"{"linear":{"x":null}}"#,
            br#"{"linear":{"x":1e999}}"#,
        ] {
            assert_eq!(parse_twist(bad), Err(Refusal::NotFinite), "{}", String::from_utf8_lossy(bad));
        }
        for bad in
            [&b""[..], b"[1,2]", b"\xff\xfe", br#"{"angular":{}}"#, br#"{"linear":3}"#, br#"{"linear":{"x":"1"}}"#]
        {
            assert!(matches!(parse_twist(bad), Err(Refusal::Malformed(_))), "{}", String::from_utf8_lossy(bad));
        }
    }

    #[test]
    fn speed_limit() {
        assert_eq!(check_speed([3.0, 4.0], 5.0), Ok([3.0, 4.0]));
        assert_eq!(check_speed([3.0, 4.1], 5.0).map_err(|e| matches!(e, Refusal::TooFast { .. })), Err(true));
        assert_eq!(check_speed([300.0, 0.0], 0.0), Ok([300.0, 0.0]));
    }

    #[test]
    fn first_publisher_holds_control_until_it_leaves() {
        let a = Arbiter::default();
        assert_eq!(a.claim(1), (true, true));
        assert_eq!(a.claim(1), (true, false));
        assert_eq!(a.claim(2), (false, false));
        assert!(!a.release(2));
        assert!(a.release(1));
        assert_eq!(a.claim(2), (true, true));
        assert_eq!(a.claim(1), (false, false));
    }

    #[test]
    fn watchdog_fires_once_after_the_timeout() {
        let t0 = Instant::now();
        let mut w = Watchdog::default();
        assert!(!w.expired(t0 + Duration::from_secs(10)), "no command yet: the path drives");
        w.fed(t0);
        assert!(!w.expired(t0 + Duration::from_millis(400)));
        assert!(w.expired(t0 + Duration::from_millis(600)));
        assert!(!w.expired(t0 + Duration::from_millis(700)));
    }
}
