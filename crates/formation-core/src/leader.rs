//! Leader drivers (thesis 2.3, 4.1): a waypoint path or an operator's velocity command.

/// Distance (m) within which the leader advances to its next waypoint (docs/ARCHITECTURE.md).
pub const WAYPOINT_REACHED: f64 = 0.5;

/// Produces the leader's commanded velocity `v_cmd` each step.
#[derive(Debug, Clone, PartialEq)]
pub struct LeaderDriver {
    path: Vec<[f64; 2]>,
    next: usize,
    speed: f64,
    operator: Option<[f64; 2]>,
}

impl LeaderDriver {
    /// Follows `path` at `speed` m/s.
    pub fn new(path: Vec<[f64; 2]>, speed: f64) -> Self {
        Self { path, next: 0, speed, operator: None }
    }

    /// Replaces the path (and ends any operator override).
    pub fn set_path(&mut self, path: Vec<[f64; 2]>) {
        self.path = path;
        self.next = 0;
        self.operator = None;
    }

    /// Overrides the path with a velocity command (m/s) until a new path is set.
    pub fn set_velocity(&mut self, v: [f64; 2]) {
        self.operator = Some(v);
    }

    /// The path's waypoints.
    pub fn path(&self) -> &[[f64; 2]] {
        &self.path
    }

    /// Index of the waypoint being approached (`path().len()` once done).
    pub fn next_waypoint(&self) -> usize {
        self.next
    }

    /// The commanded velocity at leader position `p`: toward the next waypoint at `speed`,
    /// advancing within [`WAYPOINT_REACHED`], zero after the last; or the operator's command.
    pub fn command(&mut self, p: [f64; 2]) -> [f64; 2] {
        if let Some(v) = self.operator {
            return v;
        }
        while let Some(w) = self.path.get(self.next) {
            let (dx, dy) = (w[0] - p[0], w[1] - p[1]);
            let d = dx.hypot(dy);
            if d > WAYPOINT_REACHED {
                return [self.speed * dx / d, self.speed * dy / d];
            }
            self.next += 1;
        }
        [0.0, 0.0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn follows_waypoints_then_stops() {
        let mut d = LeaderDriver::new(vec![[3.0, 0.0], [3.0, 4.0]], 2.0);
        assert_eq!(d.command([0.0, 0.0]), [2.0, 0.0]);
        assert_eq!(d.command([3.0, 0.1]), [0.0, 2.0]);
        assert_eq!(d.next_waypoint(), 1);
        assert_eq!(d.command([3.0, 3.6]), [0.0, 0.0]);
        d.set_velocity([0.5, -0.5]);
        assert_eq!(d.command([3.0, 3.6]), [0.5, -0.5]);
        d.set_path(vec![[0.0, 3.6]]);
        assert_eq!(d.command([3.0, 3.6]), [-2.0, 0.0]);
    }
}
