//! Validation: every value a scenario can hold is checked here, once, so that the engine
//! built from a valid scenario cannot fail.

use super::{LinkConfig, PairKernel, RobotOverride, Scenario};
use crate::error::{ScenarioError, number};
use crate::potential::PotentialKind;
use crate::world::MAX_GRID_CELLS;

/// Colours a `[robots.groups.*]` table may name: the leader's, the followers', the groups'.
const GROUP_NAMES: [&str; 7] = ["red", "green", "blue", "yellow", "cyan", "magenta", "orange"];

/// Most entries the leader's track log may hold (it is allocated whole; the thesis' runs
/// keep a few thousand).
const MAX_LOG_LEN: usize = 10_000_000;

struct Checker<'a> {
    file: &'a str,
}

impl Checker<'_> {
    fn fail(&self, key: &str, message: impl Into<String>) -> ScenarioError {
        ScenarioError::Invalid { file: self.file.to_string(), key: key.to_string(), message: message.into() }
    }
    fn finite(&self, key: &str, v: f64) -> Result<(), ScenarioError> {
        if v.is_finite() { Ok(()) } else { Err(self.fail(key, format!("must be a finite number (got {})", number(v)))) }
    }
    fn positive(&self, key: &str, v: f64) -> Result<(), ScenarioError> {
        self.finite(key, v)?;
        if v > 0.0 { Ok(()) } else { Err(self.fail(key, format!("must be > 0 (got {})", number(v)))) }
    }
    fn non_negative(&self, key: &str, v: f64) -> Result<(), ScenarioError> {
        self.finite(key, v)?;
        if v >= 0.0 { Ok(()) } else { Err(self.fail(key, format!("must be >= 0 (got {})", number(v)))) }
    }
    fn point(&self, key: &str, p: [f64; 2]) -> Result<(), ScenarioError> {
        self.finite(&format!("{key}[0]"), p[0])?;
        self.finite(&format!("{key}[1]"), p[1])
    }
    fn body(&self, key: &str, o: &RobotOverride) -> Result<(), ScenarioError> {
        let k = |name: &str| format!("{key}.{name}");
        if let Some(v) = o.radius {
            self.positive(&k("radius"), v)?;
        }
        if let Some(v) = o.alpha {
            self.finite(&k("alpha"), v)?;
            if !(v > 0.0 && v <= 1.0) {
                let why = "L = alpha * radius must be > 0, or A of eq. 2.28 is singular";
                return Err(self.fail(&k("alpha"), format!("must be in (0, 1]: {why} (got {})", number(v))));
            }
        }
        for (name, v) in [("mass", o.mass), ("inertia", o.inertia)] {
            if let Some(v) = v {
                self.positive(&k(name), v)?;
            }
        }
        if let Some(v) = o.heading {
            self.finite(&k("heading"), v)?;
        }
        if let Some(v) = o.lateral_damping {
            self.non_negative(&k("lateral_damping"), v)?;
        }
        Ok(())
    }

    fn link(&self, key: &str, l: &LinkConfig) -> Result<(), ScenarioError> {
        self.positive(&format!("{key}.xi"), l.xi)?;
        self.positive(&format!("{key}.d0"), l.d0)?;
        self.positive(&format!("{key}.d1"), l.d1)?;
        if l.d1 <= l.d0 {
            return Err(
                self.fail(&format!("{key}.d1"), format!("must be > d0 = {} (got {})", number(l.d0), number(l.d1)))
            );
        }
        if let Some(b) = l.bump {
            self.finite(&format!("{key}.bump.a"), b.a)?;
            self.finite(&format!("{key}.bump.b"), b.b)?;
            if !(0.0 < b.a && b.a < b.b && b.b <= l.d1) {
                return Err(self.fail(
                    &format!("{key}.bump"),
                    format!("needs 0 < a < b <= d1 = {} (got a = {}, b = {})", number(l.d1), number(b.a), number(b.b)),
                ));
            }
        }
        Ok(())
    }
}

impl Scenario {
    /// Checks every value; the error names the dotted key.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let c = Checker { file: &self.source };
        c.positive("world.resolution", self.world.resolution)?;
        match (&self.world.map, &self.world.boundary) {
            (Some(_), Some(_)) => {
                return Err(c.fail("world.boundary", "give either a map or a sphere world's boundary, not both"));
            }
            (None, None) => return Err(c.fail("world.map", "is required (or `boundary` for a sphere world)")),
            (None, Some(b)) => {
                c.point("world.boundary.center", b.center)?;
                c.positive("world.boundary.radius", b.radius)?;
                // The sphere world is rasterised (for the sonar and the figures) at the resolution.
                let side = 2.0 * b.radius / self.world.resolution;
                if side * side > MAX_GRID_CELLS as f64 {
                    return Err(c.fail(
                        "world.resolution",
                        format!(
                            "a boundary of radius {} at {} m a cell is a grid of {} cells, more than {MAX_GRID_CELLS}",
                            number(b.radius),
                            number(self.world.resolution),
                            number(side.ceil() * side.ceil())
                        ),
                    ));
                }
                if side < 2.0 {
                    return Err(c.fail(
                        "world.resolution",
                        format!(
                            "must be at most the boundary's radius {} (got {}): the grid would have no cell inside",
                            number(b.radius),
                            number(self.world.resolution)
                        ),
                    ));
                }
            }
            (Some(_), None) => {}
        }
        for (i, d) in self.obstacles.disc.iter().enumerate() {
            if self.world.boundary.is_none() {
                return Err(
                    c.fail(&format!("obstacles.disc[{i}]"), "disc obstacles need a sphere world ([world] boundary)")
                );
            }
            c.point(&format!("obstacles.disc[{i}].center"), d.center)?;
            c.positive(&format!("obstacles.disc[{i}].radius"), d.radius)?;
        }
        if self.links.vehicle.potential == PotentialKind::Navigation {
            return Err(c.fail("links.vehicle.potential", "\"navigation\" is a leader link only"));
        }
        if self.links.leader.potential == PotentialKind::Navigation && self.world.boundary.is_none() {
            return Err(c.fail("links.leader.potential", "\"navigation\" needs a sphere world ([world] boundary)"));
        }
        for (key, l) in [("links.leader.k", &self.links.leader), ("links.vehicle.k", &self.links.vehicle)] {
            if let Some(k) = l.k {
                c.finite(key, k)?;
                if k < 1.0 {
                    return Err(c.fail(key, format!("must be >= 1 (got {})", number(k))));
                }
            }
        }
        let r = &self.robots;
        let base = RobotOverride {
            robot: None,
            kind: Some(r.kind),
            radius: Some(r.radius),
            alpha: Some(r.alpha),
            mass: Some(r.mass),
            inertia: Some(r.inertia),
            heading: Some(r.heading),
            lateral_damping: Some(r.lateral_damping),
        };
        c.body("robots", &base)?;
        for (key, v) in [
            ("robots.speed_limit", r.speed_limit),
            ("robots.turn_rate_limit", r.turn_rate_limit),
            ("robots.wheel_base", r.wheel_base),
            ("robots.wheel_speed_limit", r.wheel_speed_limit),
        ] {
            c.non_negative(key, v)?;
        }
        for (colour, o) in &r.groups {
            if !GROUP_NAMES.contains(&colour.as_str()) {
                let known = GROUP_NAMES.join(", ");
                return Err(
                    c.fail(&format!("robots.groups.{colour}"), format!("unknown colour (expected one of {known})"))
                );
            }
            if o.robot.is_some() {
                return Err(c.fail(&format!("robots.groups.{colour}.robot"), "belongs in [[robots.overrides]]"));
            }
            c.body(&format!("robots.groups.{colour}"), o)?;
        }
        for (i, o) in r.overrides.iter().enumerate() {
            if o.robot.is_none() {
                return Err(c.fail(&format!("robots.overrides[{i}].robot"), "is required: the robot's row"));
            }
            c.body(&format!("robots.overrides[{i}]"), o)?;
        }
        for (i, p) in self.leader.path.iter().enumerate() {
            c.point(&format!("leader.path[{i}]"), *p)?;
        }
        c.positive("leader.speed", self.leader.speed)?;
        let limit = crate::sim::SAFETY_LIMIT;
        if self.leader.speed > limit {
            let (limit, got) = (number(limit), number(self.leader.speed));
            return Err(
                c.fail("leader.speed", format!("must be at most {limit} m/s, the bound on every speed (got {got})"))
            );
        }
        if self.leader.plan && self.goal.is_none() {
            return Err(c.fail("leader.plan", "planning needs a [goal] to plan to"));
        }
        if self.leader.plan && !self.leader.path.is_empty() {
            return Err(c.fail("leader.plan", "give either a planned path (plan = true) or leader.path, not both"));
        }
        c.link("links.leader", &self.links.leader)?;
        c.link("links.vehicle", &self.links.vehicle)?;
        for (k, level) in self.links.levels.iter().enumerate() {
            for (side, l) in [("leader", &level.leader), ("vehicle", &level.vehicle)] {
                let key = format!("links.levels[{k}].{side}");
                if l.potential == PotentialKind::Navigation {
                    return Err(c.fail(&format!("{key}.potential"), "\"navigation\" is the top leader's link only"));
                }
                c.link(&key, l)?;
            }
        }
        for (k, [a, b]) in self.links.pairs.iter().enumerate() {
            if a == b {
                return Err(c.fail(&format!("links.pairs[{k}]"), format!("links robot {a} to itself")));
            }
        }
        for (k, g) in self.groups.iter().enumerate() {
            let top = self.links.levels.len() + 1;
            if g.level == 0 || g.level > top {
                let message = format!("is {} but the levels run from 1 to {top} (add [[links.levels]])", g.level);
                return Err(c.fail(&format!("groups[{k}].level"), message));
            }
            if g.members.is_empty() {
                return Err(c.fail(&format!("groups[{k}].members"), "is empty"));
            }
        }
        for (i, b) in self.sonar.bearings_deg.iter().enumerate() {
            c.finite(&format!("sonar.bearings_deg[{i}]"), *b)?;
        }
        c.non_negative("sonar.range", self.sonar.range)?;
        c.non_negative("sonar.noise_std", self.sonar.noise_std)?;
        c.non_negative("sonar.beam_deg", self.sonar.beam_deg)?;
        if self.sonar.beam_deg >= 360.0 {
            return Err(c.fail("sonar.beam_deg", format!("must be < 360 (got {})", number(self.sonar.beam_deg))));
        }
        let o = &self.obstacles;
        c.non_negative("obstacles.eta", o.eta)?;
        c.positive("obstacles.dl", o.dl)?;
        c.non_negative("obstacles.leader_eta", o.leader_eta)?;
        c.positive("obstacles.leader_dl", o.leader_dl)?;
        c.finite("random.min", self.random.min)?;
        c.finite("random.max", self.random.max)?;
        if self.random.min > self.random.max {
            return Err(c.fail(
                "random.min",
                format!("must be <= random.max = {} (got {})", number(self.random.max), number(self.random.min)),
            ));
        }
        let t = &self.tracking;
        if !(1..=MAX_LOG_LEN).contains(&t.log_len) {
            return Err(c.fail("tracking.log_len", format!("must be 1 to {MAX_LOG_LEN} (got {})", t.log_len)));
        }
        c.non_negative("tracking.log_spacing", t.log_spacing)?;
        for (key, v) in
            [("tracking.xi_max", t.xi_max), ("tracking.xi_max1", t.xi_max1), ("tracking.xi_max2", t.xi_max2)]
        {
            c.finite(key, v)?;
            if !(-1.0..=1.0).contains(&v) {
                return Err(c.fail(key, format!("is a cosine and must lie in [-1, 1] (got {})", number(v))));
            }
        }
        c.positive("tracking.gain", t.gain)?;
        let s = &self.sim;
        if s.steps == 0 {
            return Err(c.fail("sim.steps", "must be >= 1"));
        }
        c.positive("sim.dt", s.dt)?;
        c.non_negative("sim.kappa", s.kappa)?;
        c.non_negative("sim.f_max", s.f_max)?;
        c.non_negative("sim.v_max", s.v_max)?;
        if !s.kernel.runs_here() {
            let have: Vec<_> = PairKernel::available().into_iter().map(PairKernel::name).collect();
            let lacks = if s.kernel == PairKernel::Avx512 { "AVX-512F" } else { "AVX2" };
            return Err(c.fail(
                "sim.kernel",
                format!(
                    "\"{}\" needs {lacks}, which this CPU lacks (it runs: auto, {})",
                    s.kernel.name(),
                    have.join(", ")
                ),
            ));
        }
        if let Some(team) = &self.team {
            c.point("team.leader", team.leader)?;
            c.positive("team.spacing", team.spacing)?;
            if let super::Followers::List(list) = &team.followers {
                for (i, p) in list.iter().enumerate() {
                    c.point(&format!("team.followers[{i}]"), *p)?;
                }
            }
        }
        if let Some(g) = &self.goal {
            c.point("goal.center", g.center)?;
            c.positive("goal.radius", g.radius)?;
        }
        if s.stop_when_arrived && self.goal.is_none() {
            return Err(c.fail("sim.stop_when_arrived", "needs a [goal]"));
        }
        c.positive("metrics.trap_distance", self.metrics.trap_distance)?;
        c.positive("metrics.oscillation_tau", self.metrics.oscillation_tau)?;
        let w = &self.reward;
        for (key, v) in [
            ("reward.formation", w.formation),
            ("reward.progress", w.progress),
            ("reward.collision", w.collision),
            ("reward.obstacle", w.obstacle),
            ("reward.action", w.action),
        ] {
            c.finite(key, v)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;

    fn error_of(extra: &str) -> String {
        let text = format!("[world]\nmap = \"a.png\"\n{extra}");
        Scenario::from_toml(&text, "s.toml", Path::new("."), &[]).unwrap_err().to_string()
    }

    #[test]
    fn a_kernel_is_accepted_where_the_cpu_runs_it() {
        for kernel in [PairKernel::Auto, PairKernel::Portable, PairKernel::Avx2, PairKernel::Avx512] {
            let text = format!("[world]\nmap = \"a.png\"\n[sim]\nkernel = \"{}\"", kernel.name());
            match Scenario::from_toml(&text, "s.toml", Path::new("."), &[]) {
                Ok(s) => assert!(kernel.runs_here() && s.sim.kernel == kernel),
                Err(e) => {
                    assert!(!kernel.runs_here(), "{kernel:?}: {e}");
                    assert!(e.to_string().starts_with("s.toml: sim.kernel: "), "{e}");
                    eprintln!("this CPU lacks {}: {e}", kernel.name());
                }
            }
        }
    }

    #[test]
    fn impossible_values_name_their_key() {
        for (extra, key) in [
            ("[robots]\nradius = -1.0", "robots.radius"),
            ("[robots]\nradius = 0.0", "robots.radius"),
            ("[robots]\nalpha = 0.0", "robots.alpha"),
            ("[links.vehicle]\nd0 = 5.0\nd1 = 4.0", "links.vehicle.d1"),
            ("[links.leader]\nd1 = 10.0\nbump = { a = 9.0, b = 11.0 }", "links.leader.bump"),
            ("[links.leader]\nbump = { a = 9.0, b = 8.0 }", "links.leader.bump"),
            ("[sim]\ndt = 0.0", "sim.dt"),
            ("[sim]\nkappa = nan", "sim.kappa"),
            (
                "[sim]\nkernel = \"fast\"",
                "unknown variant `fast`, expected one of `auto`, `portable`, `avx2`, `avx512`",
            ),
            ("[obstacles]\ndl = -2.0", "obstacles.dl"),
            ("[leader]\npath = [[1.0, nan]]", "leader.path[0][1]"),
            ("[random]\nmin = 3.0\nmax = -3.0", "random.min"),
            ("[goal]\ncenter = [1.0, 1.0]\nradius = -1.0", "goal.radius"),
            ("[sonar]\nbeam_deg = -5.0", "sonar.beam_deg"),
            ("[sonar]\nbeam_deg = 360.0", "sonar.beam_deg"),
            ("[sonar]\nbeam_deg = nan", "sonar.beam_deg"),
            ("[reward]\nprogress = inf", "reward.progress"),
            // Wrong types and unknown names: the file's line, and what was expected.
            ("[sonar]\nsees_robots = 1", "s.toml:4: invalid type: integer `1`, expected a boolean"),
            ("[physics]\ncontacts = \"bounce\"", "s.toml:4: unknown variant `bounce`, expected `resolve` or `none`"),
            ("[physics]\nfriction = 1.0", "s.toml:4: unknown field `friction`"),
            (
                "[control]\nmode = \"rl\"",
                "s.toml:4: unknown variant `rl`, expected one of `apf`, `apf+action`, `action`",
            ),
            ("[observation]\nneighbours = -1", "s.toml:4: invalid value: integer `-1`, expected usize"),
            // Sizes no machine holds, and a run of no step.
            ("[sim]\nsteps = 0", "sim.steps: must be >= 1"),
            ("[tracking]\nlog_len = 0", "tracking.log_len: must be 1 to 10000000 (got 0)"),
            ("[tracking]\nlog_len = 100000000000", "tracking.log_len: must be 1 to 10000000 (got 100000000000)"),
            ("[tracking]\nlog_len = 9223372036854775807", "tracking.log_len"),
            // Numbers as written, in exponent form where they would run on.
            ("[sim]\ndt = -1e300", "sim.dt: must be > 0 (got -1e300)"),
            ("[sim]\ndt = -0.25", "sim.dt: must be > 0 (got -0.25)"),
            ("[robots]\nradius = -1e-300", "robots.radius: must be > 0 (got -1e-300)"),
        ] {
            let e = error_of(extra);
            assert!(e.contains(key), "{extra:?}: {e}");
        }
    }

    #[test]
    fn a_sphere_world_is_a_grid_of_some_cells_and_not_too_many() {
        let sphere = |radius: f64, resolution: f64| {
            let text = format!(
                "[world]\nresolution = {resolution:e}\nboundary = {{ center = [0.0, 0.0], radius = {radius:e} }}\n"
            );
            Scenario::from_toml(&text, "s.toml", Path::new("."), &[])
        };
        assert!(sphere(10.0, 0.1).is_ok());
        for (radius, resolution) in [(1e4, 0.1), (10.0, 1e-6), (1e300, 0.1)] {
            let e = sphere(radius, resolution).unwrap_err().to_string();
            assert!(e.contains("world.resolution") && e.contains(&format!("more than {MAX_GRID_CELLS}")), "{e}");
        }
        for (radius, resolution) in [(10.0, 1e300), (10.0, 10.5)] {
            let e = sphere(radius, resolution).unwrap_err().to_string();
            assert!(e.contains("world.resolution: must be at most the boundary's radius"), "{e}");
        }
    }
}
