//! Robot bodies: holonomic double integrators (2.10) and differential-drive robots steered
//! through the off-axle holonomic point (HP) by feedback linearisation (2.21–2.28).
//!
//! For a differential robot with centre r, heading θ, forward speed v and turn rate ω,
//! the HP is `q = r + L (cos θ, sin θ)` (2.23) and `q̇ = M(θ) (v, ω)` with
//! `M = [[cos θ, −L sin θ], [sin θ, L cos θ]]` (2.24). Choosing `(F, τ) = A⁻¹ (c − b)`
//! (2.28) makes `q̈ = c` exactly, so the formation's control law drives the HP like a
//! holonomic robot; the heading is left to its internal dynamics (it aligns with the HP's
//! velocity while translating, thesis 2.4).

/// Robot kind (`robots.kind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum RobotKind {
    /// Unit-mass double integrator (2.10).
    #[default]
    Holonomic,
    /// Differential drive steered through the holonomic point (2.21).
    Differential,
}

/// Optional wheeled-robot limits (0 = off), applied after the linearising control.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DriveLimits {
    /// |v| ≤ this (m/s).
    pub speed: f64,
    /// |ω| ≤ this (rad/s).
    pub turn_rate: f64,
    /// Distance between the wheels (m); with `wheel_speed`, limits `|v ± ω b/2|`.
    pub wheel_base: f64,
    /// Largest wheel rim speed (m/s).
    pub wheel_speed: f64,
}

/// The numbers of one robot body (`Copy`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body {
    /// Holonomic or differential.
    pub kind: RobotKind,
    /// Radius R (m).
    pub radius: f64,
    /// HP offset L = αR (m); 0 for holonomic robots.
    pub l: f64,
    /// Mass m (kg).
    pub mass: f64,
    /// Inertia J (kg m²).
    pub inertia: f64,
    /// Damping of the HP's lateral velocity (1/s), the oscillation fix; 0 = the thesis.
    pub lateral_damping: f64,
    /// Optional drive limits.
    pub limits: DriveLimits,
}

impl Body {
    /// The mass the dynamics move (kg): `mass` for a differential robot, 1 for a holonomic
    /// one, a unit-mass double integrator (2.10) whatever its `mass` says.
    #[inline]
    pub fn inertial_mass(&self) -> f64 {
        match self.kind {
            RobotKind::Holonomic => 1.0,
            RobotKind::Differential => self.mass,
        }
    }
}

/// The state of a differential robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiffState {
    /// Centre r (m).
    pub r: [f64; 2],
    /// Heading θ (rad).
    pub theta: f64,
    /// Forward speed v (m/s).
    pub v: f64,
    /// Turn rate ω (rad/s).
    pub omega: f64,
}

/// HP position, eq. 2.23.
#[inline]
pub fn hp_position(r: [f64; 2], theta: f64, l: f64) -> [f64; 2] {
    [r[0] + l * theta.cos(), r[1] + l * theta.sin()]
}

/// HP velocity, eq. 2.24.
#[inline]
pub fn hp_velocity(theta: f64, v: f64, omega: f64, l: f64) -> [f64; 2] {
    let (s, c) = theta.sin_cos();
    [c * v - l * s * omega, s * v + l * c * omega]
}

/// Ψ⁻¹ (2.25–2.27): the robot state from the HP's position and velocity and the heading.
pub fn from_hp(q: [f64; 2], qdot: [f64; 2], theta: f64, l: f64) -> DiffState {
    let (s, c) = theta.sin_cos();
    DiffState {
        r: [q[0] - l * c, q[1] - l * s],
        theta,
        v: qdot[0] * c + qdot[1] * s,
        omega: (-qdot[0] * s + qdot[1] * c) / l,
    }
}

/// The feedback-linearising control (2.28): `(F, τ) = A⁻¹ (c − b)` with
/// `b = (−vω sin θ − Lω² cos θ, vω cos θ − Lω² sin θ)` and
/// `A⁻¹ = [[m cos θ, m sin θ], [−(J/L) sin θ, (J/L) cos θ]]` (A is invertible: det A = L/(mJ)).
#[inline]
pub fn linearising_control(body: &Body, s: &DiffState, c: [f64; 2]) -> (f64, f64) {
    let (sn, cs) = s.theta.sin_cos();
    let vw = s.v * s.omega;
    let lw2 = body.l * s.omega * s.omega;
    let d = [c[0] - (-vw * sn - lw2 * cs), c[1] - (vw * cs - lw2 * sn)];
    let force = body.mass * (cs * d[0] + sn * d[1]);
    let torque = body.inertia / body.l * (-sn * d[0] + cs * d[1]);
    (force, torque)
}

/// One semi-implicit Euler step of (2.21) under HP control `c`: speeds first (then the HP
/// speed limit `v_max` and the drive limits), then heading, then position.
pub fn step_differential(body: &Body, s: &mut DiffState, c: [f64; 2], v_max: f64, dt: f64) {
    let (force, torque) = linearising_control(body, s, c);
    s.v += force / body.mass * dt;
    s.omega += torque / body.inertia * dt;
    if v_max > 0.0 {
        let q = hp_velocity(s.theta, s.v, s.omega, body.l);
        let n = q[0].hypot(q[1]);
        if n > v_max {
            s.v *= v_max / n;
            s.omega *= v_max / n;
        }
    }
    // Finite whatever the time step: see `sim::step::SAFETY_LIMIT`.
    s.v = s.v.clamp(-1e9, 1e9);
    s.omega = s.omega.clamp(-1e9, 1e9);
    let lim = &body.limits;
    if lim.speed > 0.0 {
        s.v = s.v.clamp(-lim.speed, lim.speed);
    }
    if lim.turn_rate > 0.0 {
        s.omega = s.omega.clamp(-lim.turn_rate, lim.turn_rate);
    }
    if lim.wheel_base > 0.0 && lim.wheel_speed > 0.0 {
        let half = 0.5 * lim.wheel_base * s.omega;
        let fastest = (s.v.abs() + half.abs()).max(1e-300);
        if fastest > lim.wheel_speed {
            let k = lim.wheel_speed / fastest;
            s.v *= k;
            s.omega *= k;
        }
    }
    s.theta += s.omega * dt;
    s.r[0] += s.v * s.theta.cos() * dt;
    s.r[1] += s.v * s.theta.sin() * dt;
}

/// The lateral-damping term: `−λ (q̇ · n̂) n̂` with n̂ = (−sin θ, cos θ), the HP's velocity
/// across the robot. The HP's lateral speed is Lω, so this damps the turn rate that the
/// uncontrolled heading dynamics would otherwise let oscillate.
#[inline]
pub fn lateral_damping(body: &Body, theta: f64, qdot: [f64; 2]) -> [f64; 2] {
    if body.lateral_damping == 0.0 {
        return [0.0, 0.0];
    }
    let n = [-theta.sin(), theta.cos()];
    let lat = qdot[0] * n[0] + qdot[1] * n[1];
    [-body.lateral_damping * lat * n[0], -body.lateral_damping * lat * n[1]]
}

#[cfg(test)]
mod tests {
    use rand::{RngExt, SeedableRng};

    use super::*;

    fn body() -> Body {
        Body {
            kind: RobotKind::Differential,
            radius: 0.25,
            l: 0.25,
            mass: 1.0,
            inertia: 0.03125,
            lateral_damping: 0.0,
            limits: DriveLimits::default(),
        }
    }

    #[test]
    fn hp_map_round_trips() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(9);
        for _ in 0..1000 {
            let l = rng.random_range(0.05..1.0);
            let s = DiffState {
                r: [rng.random_range(-10.0..10.0), rng.random_range(-10.0..10.0)],
                theta: rng.random_range(-7.0..7.0),
                v: rng.random_range(-3.0..3.0),
                omega: rng.random_range(-5.0..5.0),
            };
            let q = hp_position(s.r, s.theta, l);
            let back = from_hp(q, hp_velocity(s.theta, s.v, s.omega, l), s.theta, l);
            for (a, b) in [(back.r[0], s.r[0]), (back.r[1], s.r[1]), (back.v, s.v), (back.omega, s.omega)] {
                assert!((a - b).abs() < 1e-9, "{back:?} vs {s:?}");
            }
        }
    }

    #[test]
    fn linearised_hp_acceleration_is_c() {
        // Continuous time: q̈ = (∂M/∂θ ω)(v, ω) + M (v̇, ω̇) must equal c exactly.
        let b = body();
        let mut rng = rand_pcg::Pcg64::seed_from_u64(4);
        for _ in 0..1000 {
            let s = DiffState {
                r: [0.0, 0.0],
                theta: rng.random_range(-4.0..4.0),
                v: rng.random_range(-3.0..3.0),
                omega: rng.random_range(-5.0..5.0),
            };
            let c = [rng.random_range(-20.0..20.0), rng.random_range(-20.0..20.0)];
            let (f, tau) = linearising_control(&b, &s, c);
            let (vd, wd) = (f / b.mass, tau / b.inertia);
            let (sn, cs) = s.theta.sin_cos();
            let qdd = [
                vd * cs - s.v * s.omega * sn - wd * b.l * sn - b.l * s.omega * s.omega * cs,
                vd * sn + s.v * s.omega * cs + wd * b.l * cs - b.l * s.omega * s.omega * sn,
            ];
            assert!((qdd[0] - c[0]).abs() < 1e-9 && (qdd[1] - c[1]).abs() < 1e-9, "{qdd:?} vs {c:?}");
            // And one discrete step reproduces it to integrator error, O(dt).
            let dt = 1e-4;
            let mut t = s;
            step_differential(&b, &mut t, c, 0.0, dt);
            let q0 = hp_velocity(s.theta, s.v, s.omega, b.l);
            let q1 = hp_velocity(t.theta, t.v, t.omega, b.l);
            let acc = [(q1[0] - q0[0]) / dt, (q1[1] - q0[1]) / dt];
            let scale = 1.0 + c[0].abs() + c[1].abs() + s.omega.abs() * (s.v.abs() + s.omega.abs());
            assert!((acc[0] - c[0]).abs() < 100.0 * dt * scale * scale, "{acc:?} vs {c:?}");
            assert!((acc[1] - c[1]).abs() < 100.0 * dt * scale * scale, "{acc:?} vs {c:?}");
        }
    }

    /// Figure 2.16: the HP on the front of the robot draws a 4 m square; a PD tracker on
    /// the linearised HP keeps it within 5 cm of the square's edges.
    #[test]
    fn hp_tracks_the_square() {
        let b = body();
        let corners: [[f64; 2]; 5] = [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0], [0.0, 0.0]];
        let mut s = from_hp([0.0, 0.0], [0.0, 0.0], 0.0, b.l);
        let (dt, speed) = (0.001, 0.5);
        let (kp, kd) = (25.0, 10.0);
        let mut worst: f64 = 0.0;
        for leg in corners.windows(2) {
            let (a, e) = (leg[0], leg[1]);
            let len = (e[0] - a[0]).hypot(e[1] - a[1]);
            let dir = [(e[0] - a[0]) / len, (e[1] - a[1]) / len];
            let steps = (len / speed / dt) as usize;
            for k in 0..steps {
                let t = k as f64 * dt * speed;
                let p = [a[0] + dir[0] * t, a[1] + dir[1] * t];
                let q = hp_position(s.r, s.theta, b.l);
                let qd = hp_velocity(s.theta, s.v, s.omega, b.l);
                let c = [
                    kp * (p[0] - q[0]) + kd * (dir[0] * speed - qd[0]),
                    kp * (p[1] - q[1]) + kd * (dir[1] * speed - qd[1]),
                ];
                step_differential(&b, &mut s, c, 0.0, dt);
                // Distance from the square's boundary.
                let q = hp_position(s.r, s.theta, b.l);
                let inside = q[0].clamp(0.0, 4.0) == q[0] && q[1].clamp(0.0, 4.0) == q[1];
                let edge = if inside {
                    q[0].min(4.0 - q[0]).min(q[1]).min(4.0 - q[1])
                } else {
                    (q[0] - q[0].clamp(0.0, 4.0)).hypot(q[1] - q[1].clamp(0.0, 4.0))
                };
                worst = worst.max(edge);
            }
        }
        assert!(worst < 0.05, "the HP strayed {worst} m from the square");
    }

    #[test]
    fn heading_aligns_with_translation() {
        let b = body();
        let mut s = DiffState { r: [0.0, 0.0], theta: 2.0, v: 0.0, omega: 0.0 };
        for _ in 0..20000 {
            // Drive the HP at 1 m/s along +x: c = κ (v_ref − q̇).
            let qd = hp_velocity(s.theta, s.v, s.omega, b.l);
            let c = [2.0 * (1.0 - qd[0]), 2.0 * (0.0 - qd[1])];
            step_differential(&b, &mut s, c, 0.0, 0.001);
        }
        let err = (s.theta.sin()).atan2(s.theta.cos());
        assert!(err.abs() < 1e-3, "heading {err} rad off the direction of travel");
        assert!((s.v - 1.0).abs() < 1e-3);
    }

    #[test]
    fn drive_limits_hold() {
        let mut b = body();
        b.limits = DriveLimits { speed: 0.5, turn_rate: 1.0, wheel_base: 0.3, wheel_speed: 0.55 };
        let mut s = DiffState { r: [0.0, 0.0], theta: 0.0, v: 0.0, omega: 0.0 };
        for _ in 0..2000 {
            step_differential(&b, &mut s, [30.0, 30.0], 0.0, 0.01);
            assert!(s.v.abs() <= 0.5 + 1e-12 && s.omega.abs() <= 1.0 + 1e-12);
            assert!(s.v.abs() + (0.15 * s.omega).abs() <= 0.55 + 1e-12);
        }
    }
}
