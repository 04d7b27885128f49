//! Reading scenarios: from a file or a string, with `KEY=VALUE` overrides on dotted keys.

use std::path::Path;

use serde::Deserialize;

use super::Scenario;
use crate::error::{ScenarioError, WITH_OVERRIDES};

impl Scenario {
    /// Reads, overrides and validates a scenario file; relative paths resolve against its folder.
    pub fn from_file(path: &Path, overrides: &[(String, String)]) -> Result<Self, ScenarioError> {
        let text =
            crate::input::read_to_string(path).map_err(|source| ScenarioError::Io { path: path.into(), source })?;
        let base = path.parent().unwrap_or(Path::new(".")).to_path_buf();
        Self::from_toml(&text, &path.display().to_string(), &base, overrides)
    }

    /// Parses, overrides and validates scenario text; `name` is used in error messages.
    pub fn from_toml(
        text: &str,
        name: &str,
        base_dir: &Path,
        overrides: &[(String, String)],
    ) -> Result<Self, ScenarioError> {
        let parse_error = |e: toml::de::Error| {
            let at = e.span().map(|s| s.start.min(text.len()));
            let line = at.map(|a| text[..a].matches('\n').count() + 1);
            parse_or_unknown(name, line, one_line(e.message()), at.and_then(|a| key_at(text, a)))
        };
        if !overrides.is_empty() {
            let table: toml::Table = toml::from_str(text).map_err(parse_error)?;
            return Self::from_table(table, &format!("{name}{WITH_OVERRIDES}"), base_dir, overrides);
        }
        // Straight from the text, so that errors carry line numbers.
        let mut scenario: Scenario = toml::from_str(text).map_err(parse_error)?;
        scenario.base_dir = base_dir.to_path_buf();
        scenario.source = name.to_string();
        scenario.validate()?;
        Ok(scenario)
    }

    /// Builds a scenario from an already parsed TOML table (Python dicts), with overrides.
    pub fn from_table(
        mut table: toml::Table,
        name: &str,
        base_dir: &Path,
        overrides: &[(String, String)],
    ) -> Result<Self, ScenarioError> {
        for (key, value) in overrides {
            apply_override(&mut table, key, value)?;
        }
        // Through text again where it can be written, so that an error can name its key.
        let mut scenario = match toml::to_string(&table) {
            Ok(text) => toml::from_str::<Scenario>(&text).map_err(|e| {
                let message = one_line(e.message());
                match e.span().and_then(|s| key_at(&text, s.start)) {
                    Some(key) => parse_or_unknown(name, None, format!("`{key}`: {message}"), Some(key)),
                    None => parse_or_unknown(name, None, message, None),
                }
            })?,
            Err(_) => Scenario::deserialize(toml::Value::Table(table))
                .map_err(|e| parse_or_unknown(name, None, one_line(e.message()), None))?,
        };
        scenario.base_dir = base_dir.to_path_buf();
        scenario.source = name.to_string();
        scenario.validate()?;
        Ok(scenario)
    }

    /// The effective scenario as TOML, every default filled in.
    pub fn to_toml(&self) -> String {
        // Every field is plain data, so serialisation cannot fail.
        toml::to_string(self).unwrap_or_default()
    }

    /// Whether the effective scenario (every default filled in) shows the dotted `key`, every
    /// segment but the last a table. Keys of optional tables that are absent (`goal.radius`
    /// without a `[goal]`, a bump) are keys of the format all the same: loading the scenario
    /// with such a key set tells (an [`ScenarioError::UnknownKey`] or not).
    pub fn has_key(&self, key: &str) -> bool {
        let Ok(table) = toml::Table::try_from(self) else { return false };
        let mut cur = &table;
        let mut parts = key.split('.').peekable();
        while let Some(part) = parts.next() {
            match (cur.get(part), parts.peek()) {
                (Some(_), None) => return true,
                (Some(toml::Value::Table(t)), Some(_)) => cur = t,
                _ => return false,
            }
        }
        false
    }
}

/// Sets dotted `key` (e.g. `links.vehicle.xi`) in `table` to `value`, parsed as a TOML value
/// (a bare word that is not one is taken as a string). Missing tables are created.
pub fn apply_override(table: &mut toml::Table, key: &str, value: &str) -> Result<(), ScenarioError> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(ScenarioError::Override(format!("{key}={value}: empty key segment")));
    }
    let parsed = toml::from_str::<toml::Table>(&format!("v = {value}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(value.to_string()));
    let (last, tables) = parts.split_last().unwrap_or((&"", &[]));
    let mut cur = table;
    for part in tables {
        let entry = cur.entry(part.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = match entry {
            toml::Value::Table(t) => t,
            _ => return Err(ScenarioError::Override(format!("{key}={value}: `{part}` is not a table"))),
        };
    }
    cur.insert(last.to_string(), parsed);
    Ok(())
}

/// The dotted key of the entry at byte `at` of TOML `text` as the `toml` crate writes it
/// (`[a.b]` headers, `key = value` lines), in its plain spelling ([`plain_key`]).
fn key_at(text: &str, at: usize) -> Option<String> {
    let before = text.get(..at)?;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let line = text[line_start..].lines().next()?;
    // A table header names itself.
    if let Some(header) = line.trim().strip_prefix('[') {
        return header.trim_start_matches('[').split(']').next().map(plain_key);
    }
    let key = line.split_once('=').map(|(k, _)| k.trim()).filter(|k| !k.is_empty() && !k.starts_with('['));
    let table = before[..line_start].lines().rev().find_map(|l| {
        let l = l.trim();
        l.strip_prefix('[').and_then(|h| h.trim_start_matches('[').split(']').next()).map(plain_key)
    });
    match (table, key.map(plain_key)) {
        (Some(t), Some(k)) => Some(format!("{t}.{k}")),
        (None, Some(k)) => Some(k),
        (Some(t), None) => Some(t),
        (None, None) => None,
    }
}

/// A dotted TOML key as one writes it plainly: `links."vehicle" . xi` is `links.vehicle.xi`;
/// a part that needs quotes keeps them (`sim."a b"`). Escapes other than `\"` and `\\` are
/// left as written.
fn plain_key(raw: &str) -> String {
    let (mut parts, mut part) = (Vec::new(), String::new());
    let mut quote: Option<char> = None;
    let mut chars = raw.trim().chars();
    while let Some(c) = chars.next() {
        match (quote, c) {
            (Some('"'), '\\') => part.extend(chars.next()),
            (Some(q), c) if c == q => quote = None,
            (Some(_), c) => part.push(c),
            (None, '"' | '\'') => quote = Some(c),
            (None, '.') => parts.push(std::mem::take(&mut part)),
            (None, c) if c.is_whitespace() => {}
            (None, c) => part.push(c),
        }
    }
    parts.push(part);
    parts.iter().map(|p| quoted_if_needed(p)).collect::<Vec<_>>().join(".")
}

/// A key part bare when TOML allows it (`A-Za-z0-9_-`), else in double quotes.
fn quoted_if_needed(part: &str) -> String {
    if !part.is_empty() && part.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
        part.to_string()
    } else {
        format!("{part:?}")
    }
}

/// The error of a scenario the format refuses: [`ScenarioError::UnknownKey`] when serde says
/// a field is unknown (its one way of saying so is the message, "unknown field `x`, expected
/// …", read here and nowhere else), with the dotted key from the table `near` names (the key
/// or table at the error's place), else [`ScenarioError::Parse`].
fn parse_or_unknown(file: &str, line: Option<usize>, message: String, near: Option<String>) -> ScenarioError {
    let field = message.split("unknown field `").nth(1).and_then(|s| s.split('`').next()).map(quoted_if_needed);
    let file = file.to_string();
    match field {
        Some(field) => {
            let key = match near {
                Some(near) if near == field || near.ends_with(&format!(".{field}")) => near,
                Some(table) => format!("{table}.{field}"),
                None => field,
            };
            ScenarioError::UnknownKey { file, line, key, message }
        }
        None => ScenarioError::Parse { file, line, message },
    }
}

fn one_line(s: &str) -> String {
    // serde names the Rust type a table is read into ("expected struct SimConfig").
    let mut words: Vec<String> = Vec::new();
    let mut it = s.split_whitespace().peekable();
    while let Some(w) = it.next() {
        if w == "struct" && words.last().is_some_and(|l| l == "expected") && it.peek().is_some() {
            it.next();
            words.extend(["a".into(), "table".into()]);
        } else {
            words.push(shortened(w));
        }
    }
    words.join(" ")
}

/// Most characters of one word of a message that is quoted whole (the value of a key).
const WORD_MAX: usize = 48;

/// `word`, or its start and its length when it is longer than [`WORD_MAX`] (a 300-digit
/// number, a long string value quoted back).
fn shortened(word: &str) -> String {
    let n = word.chars().count();
    if n <= WORD_MAX {
        return word.to_string();
    }
    let head: String = word.chars().take(WORD_MAX / 2).collect();
    format!("{head}… ({n} characters)")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str, overrides: &[(&str, &str)]) -> Result<Scenario, ScenarioError> {
        let o: Vec<_> = overrides.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
        Scenario::from_toml(text, "s.toml", Path::new("."), &o)
    }

    #[test]
    fn the_effective_scenario_shows_its_keys() {
        let s = parse("[world]\nmap = \"a.png\"\n[sim]\ndt = 0.02\n", &[]).unwrap();
        for key in ["sim.dt", "links.vehicle.xi", "links.vehicle", "robots.radius"] {
            assert!(s.has_key(key), "{key}");
        }
        for key in ["sim.dtt", "sim.dt.x", "goal.radius", "", "sim."] {
            assert!(!s.has_key(key), "{key}");
        }
    }

    #[test]
    fn unknown_keys_are_their_own_error_with_the_dotted_key() {
        let unknown = |text: &str, overrides: &[(&str, &str)]| match parse(text, overrides) {
            Err(ScenarioError::UnknownKey { key, line, .. }) => (key, line),
            other => panic!("{text:?} {overrides:?}: {other:?}"),
        };
        let map = "[world]\nmap = \"a.png\"\n";
        assert_eq!(unknown(&format!("{map}[physics]\nfriction = 1.0"), &[]), ("physics.friction".into(), Some(4)));
        assert_eq!(unknown(&format!("{map}[physic]\ncontacts = \"none\""), &[]), ("physic".into(), Some(3)));
        assert_eq!(unknown(&format!("{map}[links.vehicle]\nxii = 1.0"), &[]), ("links.vehicle.xii".into(), Some(4)));
        let bump = format!("{map}[links.leader]\nbump = {{ a = 9.0, c = 11.0 }}");
        assert_eq!(unknown(&bump, &[]).0, "links.leader.bump.c");
        assert_eq!(unknown(map, &[("links.vehicle.xii", "1.0")]).0, "links.vehicle.xii");
        assert_eq!(unknown(map, &[("physic.contacts", "\"none\"")]).0, "physic");
        // Quoted parts are read as their plain key; a part that needs quotes keeps them.
        assert_eq!(unknown(&format!("{map}[links.\"vehicle\"]\n\"xii\" = 1.0"), &[]).0, "links.vehicle.xii");
        assert_eq!(
            unknown(&format!("{map}[ links . 'leader' ]\nbump = {{ a = 9.0, c = 11.0 }}"), &[]).0,
            "links.leader.bump.c"
        );
        assert_eq!(unknown(&format!("{map}[sim]\n\"d t\" = 1.0"), &[]).0, "sim.\"d t\"");
        assert_eq!(unknown(&format!("{map}[\"sim\".\"a\\\"b\"]\nx = 1"), &[]).0, "sim.\"a\\\"b\"");
        // A known key with a wrong value is not unknown.
        assert!(matches!(parse(&format!("{map}[sim]\ndt = \"x\""), &[]), Err(ScenarioError::Parse { .. })));
    }

    #[test]
    fn keys_that_change_the_world_or_feed_the_seed() {
        for key in ["world", "world.map", "world.resolution", "obstacles.disc", "obstacles.disc.0.radius"] {
            assert!(Scenario::key_changes_world(key), "{key}");
        }
        for key in ["worlds", "obstacles.eta", "obstacles.discs", "sim.dt", "robots.radius"] {
            assert!(!Scenario::key_changes_world(key), "{key}");
        }
        for key in ["random.min", "sonar.noise_std", "team", "team.layout"] {
            assert!(Scenario::key_feeds_seed(key), "{key}");
        }
        for key in ["randomness", "sonar.range", "teams", "sim.seed"] {
            assert!(!Scenario::key_feeds_seed(key), "{key}");
        }
    }

    #[test]
    fn defaults_are_the_thesis_values() {
        let s = parse("[world]\nmap = \"a.png\"\n", &[]).unwrap();
        assert_eq!(s.links.leader.xi, 0.05);
        assert_eq!(s.links.vehicle.d0, 6.0);
        assert_eq!(
            (s.obstacles.eta, s.obstacles.dl, s.obstacles.leader_eta, s.obstacles.leader_dl),
            (40.0, 2.0, 100.0, 4.0)
        );
        assert_eq!((s.sim.kappa, s.sim.f_max, s.sim.v_max, s.sim.dt), (2.0, 40.0, 6.0, 0.01));
        assert_eq!(s.sonar.bearings_deg.len(), 8);
        // The printed scenario reads back as the same scenario.
        let again = parse(&s.to_toml(), &[]).unwrap();
        assert_eq!(again, s);
    }

    #[test]
    fn unknown_keys_name_key_and_line() {
        let e = parse("[world]\nmap = \"a.png\"\n[robots]\nradiuss = 1\n", &[]).unwrap_err().to_string();
        assert!(e.starts_with("s.toml:4:") && e.contains("radiuss"), "{e}");
        let e = parse("[world]\nmap = \"a.png\"\n[wrld]\n", &[]).unwrap_err().to_string();
        assert!(e.contains("wrld"), "{e}");
        let e = parse("[robots]\nradius = 1\n", &[]).unwrap_err().to_string();
        assert!(e.contains("world"), "{e}");
    }

    #[test]
    fn points_and_pairs_have_exactly_two_elements() {
        let map = "[world]\nmap = \"a.png\"\n";
        let ok = format!("{map}[team]\nleader = [1.0, 2.0]\nfollowers = [[3.0, 2.0]]\n");
        assert_eq!(parse(&ok, &[]).unwrap().team.unwrap().leader, [1.0, 2.0]);
        for (extra, line) in [
            ("[team]\nleader = [1.0, 2.0, 77.0]\nfollowers = 0\n", 4),
            ("[team]\nleader = [1.0]\nfollowers = 0\n", 4),
            ("[team]\nleader = [1.0, 2.0]\nfollowers = [[3.0, 2.0], [3.0, 2.0, 5.0]]\n", 5),
            ("[leader]\npath = [[5.0, 2.0], [5.0, 2.0, 9.0]]\n", 4),
            ("[links]\npairs = [[0, 1, 1]]\n", 4),
            ("[goal]\ncenter = [5.0, 2.0, 1.0]\nradius = 1.0\n", 4),
        ] {
            let e = parse(&format!("{map}{extra}"), &[]).unwrap_err().to_string();
            assert!(e.starts_with(&format!("s.toml:{line}:")) && e.contains("expected an array of length 2"), "{e}");
        }
        let sphere = "[world]\nboundary = { center = [0.0, 0.0, 9.0], radius = 10.0 }\n";
        let e = parse(sphere, &[]).unwrap_err().to_string();
        assert!(e.contains("invalid length 3, expected an array of length 2"), "{e}");
        let disc = "[world]\nboundary = { center = [0.0, 0.0], radius = 10.0 }\n\
                    [[obstacles.disc]]\ncenter = [1.0]\nradius = 1.0\n";
        assert!(parse(disc, &[]).unwrap_err().to_string().contains("invalid length 1"));
        // Through an override as well.
        let e = parse(&ok, &[("team.leader", "[1.0, 2.0, 3.0]")]).unwrap_err().to_string();
        assert!(e.contains("team.leader") && e.contains("expected an array of length 2"), "{e}");
    }

    #[test]
    fn long_values_quoted_in_messages_are_cut() {
        let e = parse("[world]\nmap = \"a.png\"\n[sim]\nseed = 1e300\n", &[]).unwrap_err().to_string();
        assert!(e.contains("`10000000000000000000000… (306 characters) expected u64"), "{e}");
        assert!(e.len() < 200, "{e}");
    }

    #[test]
    fn a_table_replaced_by_a_value_is_named_without_rust_types() {
        let e = parse("[world]\nmap = \"a.png\"\n", &[("sim", "3")]).unwrap_err().to_string();
        assert!(e.contains("expected a table") && !e.contains("struct"), "{e}");
        let e = parse("sim = 3\n[world]\nmap = \"a.png\"\n", &[]).unwrap_err().to_string();
        assert!(e.contains("expected a table") && !e.contains("SimConfig"), "{e}");
    }

    #[test]
    fn a_bad_override_names_its_key() {
        let text = "[world]\nmap = \"a.png\"\n[sim]\nsteps = 10\n";
        for (key, value) in [("sim.kernel", "\"fast\""), ("sim.neighbours", "3"), ("links.vehicle.xi", "\"big\"")] {
            let err = parse(text, &[(key, value)]).unwrap_err().to_string();
            assert!(err.contains(&format!("`{key}`")) && err.contains("s.toml (with --set)"), "{err}");
        }
        let err = parse(text, &[("sim.nope", "1")]).unwrap_err().to_string();
        assert!(err.contains("nope"), "{err}");
    }

    #[test]
    fn overrides_set_dotted_keys() {
        let s = parse(
            "[world]\nmap = \"a.png\"\n",
            &[("links.vehicle.xi", "0.4"), ("leader.kind", "virtual"), ("sim.steps", "10")],
        )
        .unwrap();
        assert_eq!(s.links.vehicle.xi, 0.4);
        assert_eq!(s.leader.kind, super::super::LeaderKind::Virtual);
        assert_eq!(s.sim.steps, 10);
        let e = parse("[world]\nmap = \"a.png\"\n", &[("links.vehicle.xii", "0.4")]).unwrap_err().to_string();
        assert!(e.contains("xii"), "{e}");
    }
}
