//! Moving AI grid benchmarks: `.map` grids and `.scen` scenario lists.
//!
//! A `.map` file has four header lines, `type octile`, `height H`, `width W` and `map` (height
//! and width may come in either order; any `type` name is accepted, since it does not change
//! how the grid reads), then `H` rows of `W` characters. `.`, `G` and `S` are passable; `@`,
//! `O`, `T` and `W` are blocked; any other character is an error naming its line and column
//! (a map that uses it is not one of the format's). Row 0 of the file is the top of the
//! map, while [`RawGrid`] row 0 is the bottom, so rows are flipped. Lines may end in `\r\n`;
//! blank lines after the last row are ignored, anything else there is an error (it means the
//! height is wrong). The format is ASCII: a row's length is counted in bytes.
//!
//! A `.scen` file starts with `version 1` (or `version 1.0`), then one tab-separated line per
//! problem: `bucket map width height start_x start_y goal_x goal_y optimal_length`, with cell
//! coordinates counted from the top-left as in the map file. Lines whose fields are separated
//! by spaces instead of tabs are accepted when they split into exactly nine fields.

use std::path::Path;

use crate::error::WorldError;
use crate::world::grid::{Cell, RawGrid};

/// A `WorldError::Format`.
fn format_err(path: &Path, line: Option<usize>, message: impl Into<String>) -> WorldError {
    WorldError::Format { path: path.to_path_buf(), line, message: message.into() }
}

/// Lines of `bytes` without their `\n` or `\r\n`, numbered from 1.
fn numbered_lines(bytes: &[u8]) -> impl Iterator<Item = (usize, &[u8])> {
    let body = bytes.strip_suffix(b"\n").unwrap_or(bytes);
    body.split(|&b| b == b'\n')
        .map(|l| l.strip_suffix(b"\r").unwrap_or(l))
        .enumerate()
        .map(|(i, l)| (i + 1, l))
        .filter(move |_| !bytes.is_empty())
}

/// A header or data line for an error message, shortened.
fn shown(line: &[u8]) -> String {
    let text = String::from_utf8_lossy(line);
    let text = text.trim();
    if text.chars().count() > 40 {
        format!("{}…", text.chars().take(40).collect::<String>())
    } else {
        text.to_string()
    }
}

/// Loads a Moving AI `.map` grid with cells `resolution` metres wide and the origin at `[0, 0]`.
///
/// Unknown cells do not occur: every cell is [`Cell::Free`] or [`Cell::Occupied`].
///
/// # Errors
/// * [`WorldError::Geometry`] when `resolution` is not a positive finite number.
/// * [`WorldError::Io`] when the file cannot be read.
/// * [`WorldError::Format`] with the line for a bad header, a row of the wrong width, missing
///   rows (the line where the first missing row was expected), extra lines after the rows, or
///   a character that is not one of the format's terrain (with its column).
pub fn load_movingai_map(path: &Path, resolution: f64) -> Result<RawGrid, WorldError> {
    if !(resolution.is_finite() && resolution > 0.0) {
        return Err(WorldError::Geometry(format!(
            "{}: the resolution must be a positive number of metres, got {resolution}",
            path.display()
        )));
    }
    let bytes = crate::input::read(path).map_err(|source| WorldError::Io { path: path.to_path_buf(), source })?;
    parse_map(path, &bytes, resolution)
}

/// Parses the content of a `.map` file read from `path`.
fn parse_map(path: &Path, bytes: &[u8], resolution: f64) -> Result<RawGrid, WorldError> {
    let mut lines = numbered_lines(bytes);

    let mut next_header = |expected: &str| {
        lines
            .next()
            .ok_or_else(|| format_err(path, None, format!("the file ends inside the header, before `{expected}`")))
    };
    let (line_no, line) = next_header("type octile")?;
    match split_key(line) {
        Some(("type", Some(_))) => {}
        _ => {
            return Err(format_err(path, Some(line_no), format!("expected `type octile`, found `{}`", shown(line))));
        }
    }
    let mut height = None;
    let mut width = None;
    for _ in 0..2 {
        let (line_no, line) = next_header("height H")?;
        let (key, value) = match split_key(line) {
            Some((key @ ("height" | "width"), Some(value))) => (key, value),
            _ => {
                return Err(format_err(
                    path,
                    Some(line_no),
                    format!("expected `height H` or `width W`, found `{}`", shown(line)),
                ));
            }
        };
        let n = value.parse::<usize>().ok().filter(|&n| n > 0).ok_or_else(|| {
            format_err(path, Some(line_no), format!("`{key}` must be a positive integer, got `{value}`"))
        })?;
        let slot = if key == "height" { &mut height } else { &mut width };
        if slot.replace(n).is_some() {
            return Err(format_err(path, Some(line_no), format!("`{key}` given twice")));
        }
    }
    let (Some(height), Some(width)) = (height, width) else {
        return Err(format_err(path, Some(3), "the header needs both `height` and `width`"));
    };
    let (line_no, line) = next_header("map")?;
    if split_key(line) != Some(("map", None)) {
        return Err(format_err(path, Some(line_no), format!("expected `map`, found `{}`", shown(line))));
    }
    let total = width.checked_mul(height).filter(|&n| n <= bytes.len()).ok_or_else(|| {
        format_err(path, None, format!("a {width}×{height} map cannot fit in a {}-byte file", bytes.len()))
    })?;

    let mut rows: Vec<&[u8]> = Vec::with_capacity(height);
    for (line_no, line) in lines.by_ref() {
        if rows.len() == height {
            if line.iter().all(u8::is_ascii_whitespace) {
                continue;
            }
            return Err(format_err(
                path,
                Some(line_no),
                format!("extra line after the {height} map rows the header announces"),
            ));
        }
        if !line.is_ascii() {
            return Err(format_err(
                path,
                Some(line_no),
                format!("map row {} contains a non-ASCII character", rows.len()),
            ));
        }
        if let Some(col) = line.iter().position(|&c| terrain(c).is_none()) {
            return Err(format_err(
                path,
                Some(line_no),
                format!(
                    "map row {} column {col} has `{}`, which is not a Moving AI terrain character (. G S @ O T W)",
                    rows.len(),
                    char::from(line[col])
                ),
            ));
        }
        if line.len() != width {
            return Err(format_err(
                path,
                Some(line_no),
                format!("map row {} has {} characters, expected {width}", rows.len(), line.len()),
            ));
        }
        rows.push(line);
    }
    if rows.len() < height {
        return Err(format_err(
            path,
            Some(5 + rows.len()),
            format!("expected {height} map rows, the file ends after {}", rows.len()),
        ));
    }

    let mut cells = Vec::with_capacity(total);
    for row in rows.iter().rev() {
        cells.extend(row.iter().filter_map(|&c| terrain(c)));
    }
    Ok(RawGrid { width, height, resolution, origin: [0.0, 0.0], cells })
}

/// The cell a map character stands for: `.` ground, `G` ground, `S` swamp are passable; `@`
/// and `O` out of bounds, `T` trees and `W` water are not; `None` for any other character.
fn terrain(c: u8) -> Option<Cell> {
    match c {
        b'.' | b'G' | b'S' => Some(Cell::Free),
        b'@' | b'O' | b'T' | b'W' => Some(Cell::Occupied),
        _ => None,
    }
}

/// `key value` (value absent for a lone word); `None` for an empty line or more than 2 words.
fn split_key(line: &[u8]) -> Option<(&str, Option<&str>)> {
    let text = std::str::from_utf8(line).ok()?;
    let mut words = text.split_ascii_whitespace();
    let key = words.next()?;
    let value = words.next();
    if words.next().is_some() {
        return None;
    }
    Some((key, value))
}

/// One problem of a `.scen` file.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenEntry {
    /// The difficulty bucket (problems of similar optimal length share one).
    pub bucket: u32,
    /// The map file as the scenario names it (often a path relative to a benchmark tree).
    pub map: String,
    /// Width of the map, in cells.
    pub map_width: usize,
    /// Height of the map, in cells.
    pub map_height: usize,
    /// Start cell `[x, y]`, counted from the top-left as in the `.map` file.
    pub start: [usize; 2],
    /// Goal cell `[x, y]`, counted from the top-left as in the `.map` file.
    pub goal: [usize; 2],
    /// Length of an optimal octile path (diagonal steps cost √2), in cells.
    pub optimal_length: f64,
}

impl ScenEntry {
    /// World position of the start cell's centre on the map as [`load_movingai_map`] loads it
    /// with this `resolution` (rows flipped, origin at `[0, 0]`).
    pub fn start_world(&self, resolution: f64) -> [f64; 2] {
        self.world(self.start, resolution)
    }

    /// World position of the goal cell's centre, as for [`ScenEntry::start_world`].
    pub fn goal_world(&self, resolution: f64) -> [f64; 2] {
        self.world(self.goal, resolution)
    }

    fn world(&self, [x, y]: [usize; 2], resolution: f64) -> [f64; 2] {
        [(x as f64 + 0.5) * resolution, (self.map_height as f64 - y as f64 - 0.5) * resolution]
    }
}

/// The names of a scenario line's nine fields, for messages.
const SCEN_FIELDS: [&str; 9] =
    ["bucket", "map", "width", "height", "start_x", "start_y", "goal_x", "goal_y", "optimal_length"];

/// Loads a Moving AI `.scen` file (version 1): one [`ScenEntry`] per problem, in file order.
///
/// Blank lines are skipped. Start and goal must lie inside the map size the line gives.
///
/// # Errors
/// * [`WorldError::Io`] when the file cannot be read.
/// * [`WorldError::Format`] with the line for a missing or unsupported `version` line, a line
///   that does not have nine fields, a field that is not a number of the right kind, or a start
///   or goal outside the map.
pub fn load_movingai_scen(path: &Path) -> Result<Vec<ScenEntry>, WorldError> {
    let bytes = crate::input::read(path).map_err(|source| WorldError::Io { path: path.to_path_buf(), source })?;
    parse_scen(path, &bytes)
}

/// Parses the content of a `.scen` file read from `path`.
fn parse_scen(path: &Path, bytes: &[u8]) -> Result<Vec<ScenEntry>, WorldError> {
    let mut lines = numbered_lines(bytes).filter(|(_, l)| !l.iter().all(u8::is_ascii_whitespace));

    let Some((line_no, first)) = lines.next() else {
        return Err(format_err(path, None, "empty scenario file: expected `version 1`"));
    };
    match split_key(first) {
        Some(("version", Some(v))) if v.parse::<f64>().is_ok_and(|v| v == 1.0) => {}
        Some(("version", Some(v))) => {
            return Err(format_err(path, Some(line_no), format!("unsupported scenario version `{v}`: only version 1")));
        }
        _ => {
            return Err(format_err(path, Some(line_no), format!("expected `version 1`, found `{}`", shown(first))));
        }
    }

    let mut entries = Vec::new();
    for (line_no, line) in lines {
        let err = |message: String| format_err(path, Some(line_no), message);
        let text = std::str::from_utf8(line).map_err(|_| err("the line is not valid UTF-8 text".to_string()))?;
        let mut fields: Vec<&str> = text.split('\t').collect();
        if fields.len() != SCEN_FIELDS.len() {
            fields = text.split_whitespace().collect();
        }
        if fields.len() != SCEN_FIELDS.len() {
            return Err(err(format!(
                "expected 9 tab-separated fields ({}), found {}",
                SCEN_FIELDS.join(" "),
                text.split('\t').count()
            )));
        }
        let int = |i: usize| -> Result<usize, WorldError> {
            fields[i].trim().parse::<usize>().map_err(|_| {
                err(format!("`{}` must be a non-negative integer, got `{}`", SCEN_FIELDS[i], fields[i].trim()))
            })
        };
        let bucket = u32::try_from(int(0)?).map_err(|_| err(format!("`bucket` is too large: {}", fields[0].trim())))?;
        let map = fields[1].trim().to_string();
        let (map_width, map_height) = (int(2)?, int(3)?);
        let start = [int(4)?, int(5)?];
        let goal = [int(6)?, int(7)?];
        let optimal_length =
            fields[8].trim().parse::<f64>().ok().filter(|v| v.is_finite() && *v >= 0.0).ok_or_else(|| {
                err(format!("`optimal_length` must be a non-negative number, got `{}`", fields[8].trim()))
            })?;
        for (what, [x, y]) in [("start", start), ("goal", goal)] {
            if x >= map_width || y >= map_height {
                return Err(err(format!("{what} ({x}, {y}) is outside the {map_width}×{map_height} map")));
            }
        }
        entries.push(ScenEntry { bucket, map, map_width, map_height, start, goal, optimal_length });
    }
    Ok(entries)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::grid::OccupancyGrid;
    use std::path::PathBuf;

    use crate::world::{Scratch, test_maps_dir as maps_dir};

    fn movingai(name: &str) -> PathBuf {
        maps_dir().join("movingai").join(name)
    }

    fn expect_format(err: WorldError) -> (PathBuf, Option<usize>, String) {
        match err {
            WorldError::Format { path, line, message } => (path, line, message),
            other => panic!("expected a format error, got {other:?}"),
        }
    }

    #[test]
    fn real_maps_load_flipped_with_independent_counts() {
        for (name, size) in [("arena.map", 49), ("maze512-32-9.map", 512)] {
            let path = movingai(name);
            let raw = load_movingai_map(&path, 0.25).unwrap();
            assert_eq!((raw.width, raw.height, raw.resolution, raw.origin), (size, size, 0.25, [0.0, 0.0]));
            let text = std::fs::read_to_string(&path).unwrap();
            let rows: Vec<&str> = text.lines().skip(4).collect();
            assert_eq!(rows.len(), size);
            let free = |s: &str| s.chars().filter(|c| ".GS".contains(*c)).count();
            let want_free: usize = rows.iter().map(|r| free(r)).sum();
            let got_free = raw.cells.iter().filter(|&&c| c == Cell::Free).count();
            assert_eq!(got_free, want_free, "{name}");
            assert!(want_free > 0 && want_free < size * size);
            assert!(!raw.cells.contains(&Cell::Unknown));
            // Row by row: the file's first row is the grid's top row.
            for (r, row) in rows.iter().enumerate() {
                let g = size - 1 - r;
                let got = raw.cells[g * size..(g + 1) * size].iter().filter(|&&c| c == Cell::Free).count();
                assert_eq!(got, free(row), "{name} file row {r}");
            }
        }
    }

    #[test]
    fn characters_and_flip_on_a_small_map() {
        let s = Scratch::new("small");
        let p = s.write("m.map", "type octile\r\nwidth 4\r\nheight 2\r\nmap\r\n.GS@\r\nOTWT\r\n\r\n");
        let raw = load_movingai_map(&p, 1.0).unwrap();
        use Cell::*;
        assert_eq!((raw.width, raw.height), (4, 2));
        assert_eq!(raw.cells, vec![Occupied; 4].into_iter().chain([Free, Free, Free, Occupied]).collect::<Vec<_>>());
    }

    #[test]
    fn scenarios_load_and_their_cells_are_passable() {
        for (scen, map, size) in
            [("arena.map.scen", "arena.map", 49), ("maze512-32-9.map.scen", "maze512-32-9.map", 512)]
        {
            let entries = load_movingai_scen(&movingai(scen)).unwrap();
            let text = std::fs::read_to_string(movingai(scen)).unwrap();
            let want = text.lines().filter(|l| !l.trim().is_empty()).count() - 1;
            assert_eq!(entries.len(), want, "{scen}");
            let grid = OccupancyGrid::from_raw(load_movingai_map(&movingai(map), 0.5).unwrap(), true);
            for e in &entries {
                assert_eq!((e.map_width, e.map_height), (size, size));
                for p in [e.start_world(0.5), e.goal_world(0.5)] {
                    let (cx, cy) = grid.cell_of(p);
                    assert!(!grid.is_occupied(cx, cy), "{scen}: {e:?} at {p:?} is blocked");
                }
            }
        }
        let entries = load_movingai_scen(&movingai("arena.map.scen")).unwrap();
        assert_eq!(
            entries[2],
            ScenEntry {
                bucket: 0,
                map: "maps/dao/arena.map".into(),
                map_width: 49,
                map_height: 49,
                start: [1, 13],
                goal: [4, 12],
                optimal_length: 3.41421,
            }
        );
        assert_eq!(entries[2].start_world(1.0), [1.5, 35.5]);
    }

    #[test]
    fn map_errors_name_file_and_line() {
        let s = Scratch::new("maperr");
        let good = "type octile\nheight 2\nwidth 3\nmap\n...\n.@.\n";
        assert!(load_movingai_map(&s.write("good.map", good), 1.0).is_ok());
        let cases: &[(&str, Option<usize>, &str)] = &[
            ("type octile\nheight 2\nwidth 3\nmap\n...\n.@\n", Some(6), "row 1 has 2 characters"),
            ("type octile\nheight 2\nwidth 3\nmap\n....\n.@.\n", Some(5), "row 0 has 4"),
            ("type octile\nheight 3\nwidth 3\nmap\n...\n.@.\n", Some(7), "expected 3 map rows"),
            ("type octile\nheight 2\nwidth 3\nmap\n", Some(5), "ends after 0"),
            ("type octile\nheight 1\nwidth 3\nmap\n...\n.@.\n", Some(6), "extra line"),
            ("octile\nheight 2\nwidth 3\nmap\n...\n.@.\n", Some(1), "type octile"),
            ("type octile\nheight two\nwidth 3\nmap\n", Some(2), "positive integer"),
            ("type octile\nheight 0\nwidth 3\nmap\n", Some(2), "positive integer"),
            ("type octile\nheight 2\nheight 3\nmap\n", Some(3), "twice"),
            ("type octile\nheight 2\ndepth 3\nmap\n", Some(3), "width W"),
            ("type octile\nheight 2\nwidth 3\nmaps\n", Some(4), "expected `map`"),
            ("type octile\nheight 2\nwidth 3\n", None, "ends inside the header"),
            ("", None, "ends inside the header"),
            ("type octile\nheight 99999\nwidth 99999\nmap\n", None, "cannot fit"),
            ("type octile\nheight 2\nwidth 3\nmap\n.\u{e9}\n...\n", Some(5), "non-ASCII"),
            ("type octile\nheight 2\nwidth 3\nmap\n...\n.#.\n", Some(6), "row 1 column 1 has `#`"),
            ("type octile\nheight 1\nwidth 3\nmap\n..x\n", Some(5), "row 0 column 2 has `x`"),
        ];
        for (i, &(content, line, needle)) in cases.iter().enumerate() {
            let p = s.write(&format!("bad{i}.map"), content);
            let (path, got_line, msg) = expect_format(load_movingai_map(&p, 1.0).unwrap_err());
            assert_eq!(path, p);
            assert_eq!(got_line, line, "case {i}: {msg}");
            assert!(msg.contains(needle), "case {i}: {msg:?} lacks {needle:?}");
        }
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let err = load_movingai_map(&s.write("good.map", good), bad).unwrap_err();
            assert!(matches!(err, WorldError::Geometry(ref m) if m.contains("resolution")), "{err}");
        }
        assert!(matches!(load_movingai_map(Path::new("/nonexistent/x.map"), 1.0), Err(WorldError::Io { .. })));
    }

    #[test]
    fn scen_errors_name_file_and_line() {
        let s = Scratch::new("scenerr");
        let line = "0\tm.map\t10\t8\t1\t2\t3\t4\t5.5\n";
        let good = format!("version 1\n{line}\n{line}");
        let entries = load_movingai_scen(&s.write("good.scen", &good)).unwrap();
        assert_eq!(entries.len(), 2);
        let spaced = "version 1.0\n0 m.map 10 8 1 2 3 4 5.5\n";
        assert_eq!(load_movingai_scen(&s.write("sp.scen", spaced)).unwrap().len(), 1);
        let cases: Vec<(String, Option<usize>, &str)> = vec![
            (line.to_string(), Some(1), "version 1"),
            (format!("version 2\n{line}"), Some(1), "version `2`"),
            (String::new(), None, "empty"),
            (format!("version 1\n{line}0\tm.map\t10\t8\t1\t2\n"), Some(3), "9 tab-separated"),
            ("version 1\n0\tm.map\t10\t8\tx\t2\t3\t4\t5\n".to_string(), Some(2), "`start_x`"),
            ("version 1\n0\tm.map\t10\t8\t1\t2\t3\t4\tfar\n".to_string(), Some(2), "optimal_length"),
            ("version 1\n0\tm.map\t10\t8\t1\t2\t3\t8\t5\n".to_string(), Some(2), "goal (3, 8) is outside"),
            ("version 1\n0\tm.map\t10\t8\t10\t2\t3\t4\t5\n".to_string(), Some(2), "start (10, 2)"),
            ("version 1\n-1\tm.map\t10\t8\t1\t2\t3\t4\t5\n".to_string(), Some(2), "`bucket`"),
        ];
        for (i, (content, line, needle)) in cases.iter().enumerate() {
            let p = s.write(&format!("bad{i}.scen"), content);
            let (path, got_line, msg) = expect_format(load_movingai_scen(&p).unwrap_err());
            assert_eq!(path, p);
            assert_eq!(got_line, *line, "case {i}: {msg}");
            assert!(msg.contains(needle), "case {i}: {msg:?} lacks {needle:?}");
        }
    }

    #[test]
    fn garbage_never_panics() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = move |n: usize| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state % n as u64) as usize
        };
        let words = [
            "type",
            "octile",
            "height",
            "width",
            "map",
            "version",
            "1",
            "3",
            "0",
            ".",
            "@",
            "\t",
            " ",
            "\n",
            "\r\n",
            "-1",
            "x",
            "99999999999999999999",
        ];
        let p = Path::new("garbage.map");
        for _ in 0..20_000 {
            let text: String = (0..next(30)).map(|_| words[next(words.len())]).collect();
            let _ = parse_map(p, text.as_bytes(), 1.0);
            let _ = parse_scen(p, text.as_bytes());
        }
    }
}
