//! ROS `map_server` maps: a flat YAML file that names an image (PGM, PNG, BMP).
//!
//! The semantics follow Nav2's `map_io` (the reference implementation):
//!
//! * `image` is a path relative to the YAML file's folder (absolute paths are used as they are).
//! * `resolution` is metres per pixel; it must be positive.
//! * `origin: [x, y, yaw]` is the world pose of the lower-left pixel. Rotated maps are not
//!   supported: a yaw whose magnitude exceeds 1e-9 rad is rejected with an error naming the line
//!   (Nav2 would carry it into the map's pose; ignoring it would silently misplace every
//!   obstacle).
//! * `negate` (required, `0`/`1` or `true`/`false`, as in Nav2) swaps black and white.
//! * `occupied_thresh` and `free_thresh` (required, in `[0, 1]`, `free_thresh ≤ occupied_thresh`).
//! * `mode` (optional): `trinary` (the default), `scale` or `raw`.
//!
//! A pixel of value `v` in an image of maximum value `maxval` has shade `s = v / maxval`; its
//! occupancy is `p = 1 − s`, or `p = s` with `negate`. The cell is [`Cell::Occupied`] if
//! `p > occupied_thresh`, [`Cell::Free`] if `p < free_thresh` and [`Cell::Unknown`] otherwise.
//! `scale` mode classifies the same way (the intermediate values Nav2 keeps as 1–99 become
//! unknown here, since a [`Cell`] has three states; Nav2's transparency rule for `scale` is
//! not applied). In `raw` mode the pixel value itself (rescaled to 0..=255 when
//! `maxval < 255`, as Nav2 does) is the occupancy in percent and `negate` is ignored: values
//! above 100 are unknown, and a value `v ≤ 100` is thresholded as `p = v / 100` with the same
//! two thresholds (so with the usual 0.65 / 0.196, 0–19 is free and 66–100 occupied).
//!
//! Image row 0 is the top of the map; [`RawGrid`] row 0 is the bottom, so rows are flipped.
//!
//! Images may be PGM, binary (`P5`) or plain (`P2`), with `maxval ≤ 255` (16-bit PGM is
//! rejected with an error that says so; bytes after the raster are ignored), or any format the
//! `image` crate decodes (PNG, BMP, PPM), whose shade is the mean of the colour channels (and
//! of the alpha channel too in trinary mode), as Nav2 computes it.
//!
//! The YAML reader handles the flat subset `map_server` files use: one `key: value` per line,
//! `#` comments, blank lines, `---`/`...` document markers, single- or double-quoted strings and
//! one-line flow sequences (`[a, b, c]`). Nested mappings, block sequences, multi-line flow
//! sequences, anchors and tags are rejected with an error naming the line; unknown keys are
//! ignored, as in Nav2; a repeated key is an error. It is written by hand because map_server
//! files are this flat subset and its errors name the line; a YAML crate (yaml-rust2, saphyr)
//! would add a general parser and its dependencies to read seven keys.

use std::path::{Path, PathBuf};

use crate::error::WorldError;
use crate::world::grid::{Cell, RawGrid};

/// Largest `|yaw|` (radians) treated as zero.
const YAW_TOLERANCE: f64 = 1e-9;

/// Loads a ROS `map_server` map (YAML + PGM) as a [`RawGrid`], row 0 at the bottom.
///
/// See the [module documentation](self) for the accepted YAML and the pixel semantics.
///
/// # Errors
/// * [`WorldError::Io`] when the YAML file cannot be read.
/// * [`WorldError::Format`] naming the YAML file and line for a malformed line, a bad value or
///   a missing image file (the line of the `image` key); naming the YAML file with no line for a
///   missing key; naming the image file (and the header line, where there is one) for a bad or
///   unsupported PGM header, a pixel value above `maxval` or a truncated raster.
pub fn load_ros_map(yaml_path: &Path) -> Result<RawGrid, WorldError> {
    let bytes =
        crate::input::read(yaml_path).map_err(|source| WorldError::Io { path: yaml_path.to_path_buf(), source })?;
    let text = decode_utf8(yaml_path, &bytes)?;
    let doc = parse_flat_yaml(yaml_path, text)?;
    let meta = MapMeta::from_doc(yaml_path, &doc)?;

    let image_path = resolve_image(yaml_path, &meta.image);
    let image_bytes = crate::input::read(&image_path).map_err(|e| {
        format_err(yaml_path, Some(meta.image_line), format!("image `{}` ({}): {e}", meta.image, image_path.display()))
    })?;
    let pgm = match image_bytes.get(..2) {
        Some(b"P5" | b"P2") => parse_pgm(&image_path, &image_bytes)?,
        _ => decode_image(&image_path, &image_bytes, meta.mode == MapMode::Trinary)?,
    };

    let lut = classification_table(&meta, pgm.maxval);
    let mut cells = Vec::with_capacity(pgm.pixels.len());
    for row in pgm.pixels.chunks_exact(pgm.width).rev() {
        cells.extend(row.iter().map(|&v| lut[usize::from(v)]));
    }
    Ok(RawGrid { width: pgm.width, height: pgm.height, resolution: meta.resolution, origin: meta.origin, cells })
}

/// A `WorldError::Format`.
fn format_err(path: &Path, line: Option<usize>, message: impl Into<String>) -> WorldError {
    WorldError::Format { path: path.to_path_buf(), line, message: message.into() }
}

/// The file's text, or an error naming the line of the first byte that is not UTF-8.
fn decode_utf8<'a>(path: &Path, bytes: &'a [u8]) -> Result<&'a str, WorldError> {
    std::str::from_utf8(bytes).map_err(|e| {
        let valid = &bytes[..e.valid_up_to()];
        let line = 1 + valid.iter().filter(|&&b| b == b'\n').count();
        format_err(path, Some(line), "the file is not valid UTF-8 text")
    })
}

/// `image` resolved against the YAML file's folder.
fn resolve_image(yaml_path: &Path, image: &str) -> PathBuf {
    let image = Path::new(image);
    if image.is_absolute() {
        return image.to_path_buf();
    }
    match yaml_path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.join(image),
        _ => image.to_path_buf(),
    }
}

// ---------------------------------------------------------------------------------------------
// Map metadata

/// How pixel values map to occupancy (`mode:`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum MapMode {
    Trinary,
    Scale,
    Raw,
}

/// The map YAML's content, checked.
#[derive(Debug)]
struct MapMeta {
    image: String,
    image_line: usize,
    resolution: f64,
    origin: [f64; 2],
    negate: bool,
    occupied_thresh: f64,
    free_thresh: f64,
    mode: MapMode,
}

impl MapMeta {
    fn from_doc(path: &Path, doc: &YamlDoc) -> Result<Self, WorldError> {
        let image_entry = doc.require(path, "image")?;
        let image = image_entry.string(path)?.to_string();
        if image.is_empty() {
            return Err(image_entry.err(path, "`image` is empty"));
        }

        let res_entry = doc.require(path, "resolution")?;
        let resolution = res_entry.number(path)?;
        if resolution <= 0.0 {
            return Err(res_entry.err(path, format!("`resolution` must be positive, got {resolution}")));
        }

        let origin_entry = doc.require(path, "origin")?;
        let origin = origin_entry.numbers(path)?;
        if origin.len() != 3 {
            return Err(origin_entry.err(path, format!("`origin` must be [x, y, yaw], got {} values", origin.len())));
        }
        if origin[2].abs() > YAW_TOLERANCE {
            return Err(origin_entry.err(
                path,
                format!(
                    "`origin` yaw {} is not supported: rotate the image by {:.1}° (counter-clockwise) \
                         so that its rows run along the world's x axis, and set the yaw to 0",
                    origin[2],
                    origin[2].to_degrees()
                ),
            ));
        }

        let negate = doc.require(path, "negate")?.flag(path)?;

        let occ_entry = doc.require(path, "occupied_thresh")?;
        let occupied_thresh = occ_entry.number(path)?;
        let free_entry = doc.require(path, "free_thresh")?;
        let free_thresh = free_entry.number(path)?;
        for (entry, value) in [(occ_entry, occupied_thresh), (free_entry, free_thresh)] {
            if !(0.0..=1.0).contains(&value) {
                return Err(entry.err(path, format!("`{}` must be in [0, 1], got {value}", entry.key)));
            }
        }
        if free_thresh > occupied_thresh {
            return Err(free_entry
                .err(path, format!("`free_thresh` ({free_thresh}) is above `occupied_thresh` ({occupied_thresh})")));
        }

        let mode = match doc.get("mode") {
            None => MapMode::Trinary,
            Some(entry) => match entry.string(path)?.to_ascii_lowercase().as_str() {
                "trinary" => MapMode::Trinary,
                "scale" => MapMode::Scale,
                "raw" => MapMode::Raw,
                other => {
                    return Err(entry.err(path, format!("`mode` must be trinary, scale or raw, got `{other}`")));
                }
            },
        };

        Ok(Self {
            image,
            image_line: image_entry.line,
            resolution,
            origin: [origin[0], origin[1]],
            negate,
            occupied_thresh,
            free_thresh,
            mode,
        })
    }
}

/// The cell for each pixel value `0..=255` of an image with the given `maxval` (≤ 255).
fn classification_table(meta: &MapMeta, maxval: u16) -> [Cell; 256] {
    let threshold = |p: f64| {
        if meta.occupied_thresh < p {
            Cell::Occupied
        } else if p < meta.free_thresh {
            Cell::Free
        } else {
            Cell::Unknown
        }
    };
    let mut lut = [Cell::Unknown; 256];
    for (v, cell) in lut.iter_mut().enumerate() {
        let shade = v as f64 / f64::from(maxval);
        *cell = match meta.mode {
            MapMode::Trinary | MapMode::Scale => threshold(if meta.negate { shade } else { 1.0 - shade }),
            MapMode::Raw => {
                let percent = (shade * 255.0).round();
                if percent <= 100.0 { threshold(percent / 100.0) } else { Cell::Unknown }
            }
        };
    }
    lut
}

// ---------------------------------------------------------------------------------------------
// Flat YAML

/// A value: a scalar (quoted or plain) or a one-line flow sequence of scalars.
#[derive(Debug, Clone, PartialEq)]
enum YamlValue {
    Scalar(String),
    Seq(Vec<String>),
}

/// One `key: value` line.
#[derive(Debug, Clone)]
struct YamlEntry {
    key: String,
    value: YamlValue,
    line: usize,
}

impl YamlEntry {
    fn err(&self, path: &Path, message: impl Into<String>) -> WorldError {
        format_err(path, Some(self.line), message)
    }

    fn string(&self, path: &Path) -> Result<&str, WorldError> {
        match &self.value {
            YamlValue::Scalar(s) => Ok(s),
            YamlValue::Seq(_) => Err(self.err(path, format!("`{}` must be a string, not a sequence", self.key))),
        }
    }

    fn number(&self, path: &Path) -> Result<f64, WorldError> {
        let s = self.string(path)?;
        parse_number(s).ok_or_else(|| self.err(path, format!("`{}` must be a finite number, got `{s}`", self.key)))
    }

    fn numbers(&self, path: &Path) -> Result<Vec<f64>, WorldError> {
        match &self.value {
            YamlValue::Seq(items) => items
                .iter()
                .map(|s| {
                    parse_number(s)
                        .ok_or_else(|| self.err(path, format!("`{}`: `{s}` is not a finite number", self.key)))
                })
                .collect(),
            YamlValue::Scalar(_) => {
                Err(self.err(path, format!("`{}` must be a sequence such as [x, y, yaw]", self.key)))
            }
        }
    }

    /// A flag written as an integer (non-zero is true, as in Nav2) or `true`/`false`.
    fn flag(&self, path: &Path) -> Result<bool, WorldError> {
        let s = self.string(path)?;
        if let Ok(i) = s.parse::<i64>() {
            return Ok(i != 0);
        }
        match s {
            "true" | "True" | "TRUE" => Ok(true),
            "false" | "False" | "FALSE" => Ok(false),
            _ => Err(self.err(path, format!("`{}` must be 0, 1, true or false, got `{s}`", self.key))),
        }
    }
}

/// A finite number, or `None`.
fn parse_number(s: &str) -> Option<f64> {
    s.trim().parse::<f64>().ok().filter(|v| v.is_finite())
}

/// The entries of a flat YAML document, in file order.
#[derive(Debug, Default)]
struct YamlDoc {
    entries: Vec<YamlEntry>,
}

impl YamlDoc {
    fn get(&self, key: &str) -> Option<&YamlEntry> {
        self.entries.iter().find(|e| e.key == key)
    }

    fn require(&self, path: &Path, key: &str) -> Result<&YamlEntry, WorldError> {
        self.get(key).ok_or_else(|| format_err(path, None, format!("missing key `{key}`")))
    }
}

/// Parses the flat YAML subset described in the module docs.
fn parse_flat_yaml(path: &Path, text: &str) -> Result<YamlDoc, WorldError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut doc = YamlDoc::default();
    for (index, raw_line) in text.split('\n').enumerate() {
        let line_no = index + 1;
        let line = raw_line.strip_suffix('\r').unwrap_or(raw_line);
        let parsed = parse_line(line).map_err(|m| format_err(path, Some(line_no), m))?;
        let Some((key, value)) = parsed else { continue };
        if let Some(first) = doc.get(&key) {
            return Err(format_err(
                path,
                Some(line_no),
                format!("duplicate key `{key}` (first on line {})", first.line),
            ));
        }
        doc.entries.push(YamlEntry { key, value, line: line_no });
    }
    Ok(doc)
}

/// Whether `c` is YAML white space.
fn is_blank(c: char) -> bool {
    c == ' ' || c == '\t'
}

/// One line: `None` for blank lines, comments and document markers.
fn parse_line(line: &str) -> Result<Option<(String, YamlValue)>, String> {
    let body = line.trim_start_matches(is_blank);
    if body.is_empty() || body.starts_with('#') {
        return Ok(None);
    }
    for marker in ["---", "..."] {
        if let Some(rest) = body.strip_prefix(marker)
            && (rest.is_empty() || rest.starts_with(is_blank))
        {
            return check_trailing(rest).map(|()| None);
        }
    }
    if body.len() != line.len() {
        return Err("indented line: only flat `key: value` lines are supported \
                    (no nested mappings or block sequences)"
            .into());
    }
    if body == "-" || body.starts_with("- ") || body.starts_with("-\t") {
        return Err("block sequence item: write sequences on one line, e.g. `origin: [x, y, yaw]`".into());
    }

    let (key, rest) = if body.starts_with(['"', '\'']) {
        let (key, rest) = parse_quoted(body)?;
        let rest = rest.trim_start_matches(is_blank);
        let rest = rest.strip_prefix(':').ok_or_else(|| format!("expected `:` after the key \"{key}\""))?;
        (key, rest)
    } else {
        let colon = plain_key_end(body).ok_or("expected `key: value`")?;
        let key = body[..colon].trim_end_matches(is_blank);
        if key.contains(" #") || key.contains("\t#") {
            return Err("expected `key: value`".into());
        }
        (key.to_string(), &body[colon + 1..])
    };
    if key.is_empty() {
        return Err("empty key".into());
    }
    if !rest.is_empty() && !rest.starts_with(is_blank) {
        return Err(format!("expected a space after `{key}:`"));
    }
    let value = parse_value(rest.trim_start_matches(is_blank)).map_err(|m| format!("`{key}`: {m}"))?;
    Ok(Some((key, value)))
}

/// The byte index of the `:` that ends a plain key (followed by a blank or the line's end).
fn plain_key_end(body: &str) -> Option<usize> {
    let bytes = body.as_bytes();
    bytes
        .iter()
        .enumerate()
        .position(|(i, &b)| b == b':' && matches!(bytes.get(i + 1), None | Some(b' ') | Some(b'\t')))
}

/// A value after `key:` (leading blanks already removed).
fn parse_value(s: &str) -> Result<YamlValue, String> {
    let Some(first) = s.chars().next() else {
        return Err("missing value (nested mappings and block sequences are not supported)".into());
    };
    match first {
        '#' => Err("missing value".into()),
        '"' | '\'' => {
            let (text, rest) = parse_quoted(s)?;
            check_trailing(rest)?;
            Ok(YamlValue::Scalar(text))
        }
        '[' => parse_flow_seq(s),
        '{' => Err("flow mappings `{...}` are not supported".into()),
        '|' | '>' => Err("block scalars (`|`, `>`) are not supported".into()),
        '&' | '*' | '!' => Err("anchors, aliases and tags are not supported".into()),
        _ => {
            let text = strip_comment(s).trim_end_matches(is_blank);
            if text.contains(": ") || text.ends_with(':') {
                return Err("nested mappings are not supported".into());
            }
            Ok(YamlValue::Scalar(text.to_string()))
        }
    }
}

/// `s` up to a comment (`#` at the start or after a blank).
fn strip_comment(s: &str) -> &str {
    let mut prev_blank = true;
    for (i, c) in s.char_indices() {
        if c == '#' && prev_blank {
            return &s[..i];
        }
        prev_blank = is_blank(c);
    }
    s
}

/// Checks that only blanks and a comment follow a complete value.
fn check_trailing(rest: &str) -> Result<(), String> {
    let trimmed = rest.trim_start_matches(is_blank);
    if trimmed.is_empty() || (trimmed.starts_with('#') && trimmed.len() < rest.len()) {
        Ok(())
    } else {
        Err(format!("unexpected text after the value: `{trimmed}`"))
    }
}

/// A quoted scalar at the start of `s` and the text after its closing quote.
fn parse_quoted(s: &str) -> Result<(String, &str), String> {
    let mut chars = s.char_indices();
    let Some((_, quote)) = chars.next() else {
        return Err("expected a quoted string".into());
    };
    let mut out = String::new();
    while let Some((i, c)) = chars.next() {
        if c == quote {
            if quote == '\'' && s[i + 1..].starts_with('\'') {
                out.push('\'');
                chars.next();
                continue;
            }
            return Ok((out, &s[i + 1..]));
        }
        if c == '\\' && quote == '"' {
            let Some((_, e)) = chars.next() else { break };
            match e {
                '\\' => out.push('\\'),
                '"' => out.push('"'),
                '/' => out.push('/'),
                'n' => out.push('\n'),
                't' => out.push('\t'),
                'r' => out.push('\r'),
                '0' => out.push('\0'),
                ' ' => out.push(' '),
                'x' | 'u' | 'U' => {
                    let digits = match e {
                        'x' => 2,
                        'u' => 4,
                        _ => 8,
                    };
                    let mut code = 0u32;
                    for _ in 0..digits {
                        let d = chars
                            .next()
                            .and_then(|(_, h)| h.to_digit(16))
                            .ok_or_else(|| format!("bad `\\{e}` escape in a quoted string"))?;
                        code = code * 16 + d;
                    }
                    out.push(char::from_u32(code).ok_or_else(|| format!("`\\{e}{code:x}` is not a character"))?);
                }
                other => return Err(format!("unsupported escape `\\{other}` in a quoted string")),
            }
            continue;
        }
        out.push(c);
    }
    Err(format!("unterminated {quote}quoted{quote} string (strings must close on the same line)"))
}

/// A one-line flow sequence `[a, "b", c]` at the start of `s`.
fn parse_flow_seq(s: &str) -> Result<YamlValue, String> {
    let unclosed = "unclosed `[`: flow sequences must close on the same line";
    let mut rest = &s[1..];
    let mut items = Vec::new();
    loop {
        rest = rest.trim_start_matches(is_blank);
        if let Some(after) = rest.strip_prefix(']') {
            check_trailing(after)?;
            return Ok(YamlValue::Seq(items));
        }
        let item;
        if rest.starts_with(['"', '\'']) {
            let (text, after) = parse_quoted(rest)?;
            item = text;
            rest = after.trim_start_matches(is_blank);
        } else {
            let end = rest.find([',', ']', '[', '{', '}', '#']).ok_or(unclosed)?;
            match rest.as_bytes()[end] {
                b'[' | b'{' | b'}' => return Err("nested collections are not supported".into()),
                b'#' => return Err(unclosed.into()),
                _ => {}
            }
            item = rest[..end].trim_matches(is_blank).to_string();
            if item.is_empty() {
                return Err("empty item in a flow sequence".into());
            }
            rest = &rest[end..];
        }
        items.push(item);
        if let Some(after) = rest.strip_prefix(',') {
            rest = after;
        } else if !rest.starts_with(']') {
            return Err(if rest.is_empty() {
                unclosed.to_string()
            } else {
                format!("expected `,` or `]` in a flow sequence, found `{rest}`")
            });
        }
    }
}

// ---------------------------------------------------------------------------------------------
// PGM

/// A decoded 8-bit PGM image, rows from the top.
#[derive(Debug)]
struct Pgm {
    width: usize,
    height: usize,
    maxval: u16,
    pixels: Vec<u8>,
}

/// Reads netpbm header tokens, counting lines for error messages.
#[derive(Debug)]
struct PgmReader<'a> {
    path: &'a Path,
    bytes: &'a [u8],
    pos: usize,
    line: usize,
}

impl PgmReader<'_> {
    fn err(&self, message: impl Into<String>) -> WorldError {
        format_err(self.path, Some(self.line), message)
    }

    /// Skips white space and `#` comments.
    fn skip_blanks(&mut self) {
        while let Some(&b) = self.bytes.get(self.pos) {
            match b {
                b'\n' => self.line += 1,
                b' ' | b'\t' | b'\r' | b'\x0b' | b'\x0c' => {}
                b'#' => {
                    while self.bytes.get(self.pos).is_some_and(|&c| c != b'\n') {
                        self.pos += 1;
                    }
                    continue;
                }
                _ => return,
            }
            self.pos += 1;
        }
    }

    /// The next token as a decimal number; `None` at the end of the file.
    fn number(&mut self, what: &str) -> Result<Option<u64>, WorldError> {
        self.skip_blanks();
        let start = self.pos;
        let mut value: u64 = 0;
        while let Some(&b) = self.bytes.get(self.pos) {
            if !b.is_ascii_digit() {
                break;
            }
            value = value
                .checked_mul(10)
                .and_then(|v| v.checked_add(u64::from(b - b'0')))
                .ok_or_else(|| self.err(format!("{what} is too large")))?;
            self.pos += 1;
        }
        if self.pos == start {
            return match self.bytes.get(self.pos) {
                None => Ok(None),
                Some(_) => {
                    let end = (start + 12).min(self.bytes.len());
                    let token = String::from_utf8_lossy(&self.bytes[start..end]);
                    let token = token.split_whitespace().next().unwrap_or_default();
                    Err(self.err(format!("expected {what}, found `{token}`")))
                }
            };
        }
        if self.bytes.get(self.pos).is_some_and(|b| !b.is_ascii_whitespace() && *b != b'#') {
            return Err(self.err(format!("expected white space after {what}")));
        }
        Ok(Some(value))
    }

    /// A header field; the end of the file is an error.
    fn header_field(&mut self, what: &str) -> Result<u64, WorldError> {
        self.number(what)?.ok_or_else(|| self.err(format!("bad PGM header: the file ends before the {what}")))
    }
}

/// Decodes any other image `image` reads (PNG, BMP, PPM, …) as map_server does: a pixel's
/// shade is the mean of its colour channels, with the alpha channel averaged in as a fourth
/// in trinary mode (Nav2's `map_io`), on a scale of 255.
fn decode_image(path: &Path, bytes: &[u8], trinary: bool) -> Result<Pgm, WorldError> {
    let img = image::load_from_memory(bytes)
        .map_err(|e| format_err(path, None, format!("not an image map_server reads (PGM, PNG, BMP, PPM): {e}")))?;
    let alpha = trinary && img.color().has_alpha();
    let rgba = img.to_rgba8();
    let (width, height) = (rgba.width() as usize, rgba.height() as usize);
    if width == 0 || height == 0 {
        return Err(format_err(path, None, format!("the image is empty ({width}×{height})")));
    }
    let n = if alpha { 4 } else { 3 };
    let pixels = rgba
        .pixels()
        .map(|p| {
            let sum: u32 = p.0[..n].iter().map(|&c| u32::from(c)).sum();
            // Rounded to the nearest level, as the mean of n channels.
            ((sum + n as u32 / 2) / n as u32) as u8
        })
        .collect();
    Ok(Pgm { width, height, maxval: 255, pixels })
}

/// Parses a P5 or P2 PGM image with `maxval ≤ 255` (by hand: its header's line numbers go
/// into the errors, and `maxval` is kept exact for the shade, where `image` rescales).
fn parse_pgm(path: &Path, bytes: &[u8]) -> Result<Pgm, WorldError> {
    let magic = bytes.get(..2).unwrap_or(bytes);
    let plain = match magic {
        b"P5" => false,
        b"P2" => true,
        _ => {
            return Err(format_err(path, Some(1), "not a PGM image (no P5 or P2 magic number)"));
        }
    };
    let mut reader = PgmReader { path, bytes, pos: 2, line: 1 };
    if reader.bytes.get(2).is_some_and(|b| !b.is_ascii_whitespace() && *b != b'#') {
        return Err(reader.err("bad PGM header: expected white space after the magic number"));
    }
    let width = reader.header_field("width")?;
    let height = reader.header_field("height")?;
    let maxval = reader.header_field("maxval")?;
    if width == 0 || height == 0 {
        return Err(reader.err(format!("the image is empty ({width}×{height})")));
    }
    if maxval == 0 || maxval > 65535 {
        return Err(reader.err(format!("maxval must be in 1..=65535, got {maxval}")));
    }
    if maxval > 255 {
        return Err(reader.err(format!("16-bit PGM (maxval {maxval}) is not supported: convert the image to 8 bits")));
    }
    let (width, height) = match (usize::try_from(width), usize::try_from(height)) {
        (Ok(w), Ok(h)) if w.checked_mul(h).is_some() => (w, h),
        _ => return Err(reader.err(format!("the image is too large ({width}×{height})"))),
    };
    let count = width * height;
    let maxval_u8 = u8::try_from(maxval).unwrap_or(u8::MAX);

    let pixels = if plain {
        let mut pixels = Vec::with_capacity(count.min(bytes.len()));
        while pixels.len() < count {
            let Some(v) = reader.number("a pixel value")? else {
                return Err(format_err(
                    path,
                    None,
                    format!("truncated PGM: expected {width}×{height} = {count} pixel values, found {}", pixels.len()),
                ));
            };
            if v > maxval {
                return Err(
                    reader.err(format!("pixel {} value {v} exceeds maxval {maxval}", pixel_name(pixels.len(), width)))
                );
            }
            pixels.push(u8::try_from(v).unwrap_or(u8::MAX));
        }
        pixels
    } else {
        // Exactly one white-space byte separates maxval from the raster.
        if reader.bytes.get(reader.pos).is_some_and(|b| !b.is_ascii_whitespace()) {
            return Err(reader.err("expected a single white-space byte between maxval and the raster"));
        }
        let raster = bytes.get(reader.pos + 1..).unwrap_or_default();
        if raster.len() < count {
            return Err(format_err(
                path,
                None,
                format!(
                    "truncated PGM: expected {width}×{height} = {count} pixel bytes after the \
                     header, found {}",
                    raster.len()
                ),
            ));
        }
        let pixels = raster[..count].to_vec();
        if let Some(i) = pixels.iter().position(|&v| v > maxval_u8) {
            return Err(format_err(
                path,
                None,
                format!("pixel {} value {} exceeds maxval {maxval}", pixel_name(i, width), pixels[i]),
            ));
        }
        pixels
    };
    Ok(Pgm { width, height, maxval: u16::from(maxval_u8), pixels })
}

/// `(x, y)` of the `i`-th pixel, counted from the top-left, for messages.
fn pixel_name(i: usize, width: usize) -> String {
    format!("(x {}, y {} from the top)", i % width, i / width)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::grid::OccupancyGrid;

    use crate::world::{Scratch, test_maps_dir as maps_dir};

    fn ros(name: &str) -> PathBuf {
        maps_dir().join("ros").join(name)
    }

    /// Independent reading of a P5 file: header tokens split on white space after dropping
    /// comment lines (the sample files only have whole-line comments).
    fn read_p5(path: &Path) -> (usize, usize, Vec<u8>) {
        let bytes = std::fs::read(path).unwrap();
        let mut tokens = Vec::new();
        let mut pos = 0;
        while tokens.len() < 4 {
            let end = pos + bytes[pos..].iter().position(|&b| b == b'\n').unwrap();
            let line = std::str::from_utf8(&bytes[pos..end]).unwrap();
            if !line.starts_with('#') {
                tokens.extend(line.split_whitespace().map(str::to_string));
            }
            pos = end + 1;
        }
        assert_eq!(tokens[0], "P5");
        assert_eq!(tokens[3], "255");
        let w: usize = tokens[1].parse().unwrap();
        let h: usize = tokens[2].parse().unwrap();
        (w, h, bytes[pos..pos + w * h].to_vec())
    }

    /// Expected counts (occupied, free, unknown) by thresholding occupancy = (255 − v) / 255.
    fn expected_counts(pixels: &[u8], occ: f64, free: f64) -> (usize, usize, usize) {
        let mut c = (0, 0, 0);
        for &v in pixels {
            let p = f64::from(255 - v) / 255.0;
            if p > occ {
                c.0 += 1;
            } else if p < free {
                c.1 += 1;
            } else {
                c.2 += 1;
            }
        }
        c
    }

    fn counts(raw: &RawGrid) -> (usize, usize, usize) {
        let n = |k: Cell| raw.cells.iter().filter(|&&c| c == k).count();
        (n(Cell::Occupied), n(Cell::Free), n(Cell::Unknown))
    }

    fn expect_format(err: WorldError) -> (PathBuf, Option<usize>, String) {
        match err {
            WorldError::Format { path, line, message } => (path, line, message),
            other => panic!("expected a format error, got {other:?}"),
        }
    }

    #[test]
    fn real_maps_match_independent_thresholding() {
        let cases = [
            ("lse_arena", 80, 60, 0.05, [0.0, 0.0], 0.196),
            ("turtlebot3_world", 384, 384, 0.05, [-10.0, -10.0], 0.196),
            ("nav2_tb3_sandbox", 384, 384, 0.05, [-10.0, -10.0], 0.196),
            ("nav2_depot", 604, 307, 0.05, [0.0, 0.0], 0.25),
            ("willow-full", 584, 526, 0.1, [0.0, 0.0], 0.196),
            ("willow-full-0.05", 1165, 945, 0.05, [0.0, 0.0], 0.196),
        ];
        for (name, w, h, res, origin, free) in cases {
            let raw = load_ros_map(&ros(&format!("{name}.yaml"))).unwrap();
            assert_eq!((raw.width, raw.height), (w, h), "{name}");
            assert_eq!(raw.resolution, res, "{name}");
            assert_eq!(raw.origin, origin, "{name}");
            let (pw, ph, pixels) = read_p5(&ros(&format!("{name}.pgm")));
            assert_eq!((pw, ph), (w, h), "{name}");
            let want = expected_counts(&pixels, 0.65, free);
            assert_eq!(counts(&raw), want, "{name}");
            assert!(want.0 > 0 && want.1 > 0, "{name}: the map should have walls and floor");
            // Image row 0 is the top: it must be the grid's last row, and vice versa.
            for (img_row, grid_row) in [(0, h - 1), (h - 1, 0), (h / 3, h - 1 - h / 3)] {
                let got: (usize, usize, usize) =
                    counts(&RawGrid { cells: raw.cells[grid_row * w..(grid_row + 1) * w].to_vec(), ..raw.clone() });
                let want = expected_counts(&pixels[img_row * w..(img_row + 1) * w], 0.65, free);
                assert_eq!(got, want, "{name} image row {img_row}");
            }
        }
    }

    #[test]
    fn flip_puts_image_top_row_at_the_top_of_the_grid() {
        // lse_arena: check every cell, not only counts.
        let raw = load_ros_map(&ros("lse_arena.yaml")).unwrap();
        let (w, h, pixels) = read_p5(&ros("lse_arena.pgm"));
        for y in 0..h {
            for x in 0..w {
                let p = f64::from(255 - pixels[y * w + x]) / 255.0;
                let want = if p > 0.65 {
                    Cell::Occupied
                } else if p < 0.196 {
                    Cell::Free
                } else {
                    Cell::Unknown
                };
                assert_eq!(raw.cells[(h - 1 - y) * w + x], want, "pixel ({x}, {y})");
            }
        }
        let grid = OccupancyGrid::from_raw(raw, true);
        assert_eq!(grid.upper(), [80.0 * 0.05, 60.0 * 0.05]);
    }

    #[test]
    fn negate_swaps_black_and_white() {
        let s = Scratch::new("negate");
        let image = ros("lse_arena.pgm");
        let yaml = s.write(
            "neg.yaml",
            format!(
                "image: {}\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 1\n\
                 occupied_thresh: 0.65\nfree_thresh: 0.196\n",
                image.display()
            ),
        );
        let raw = load_ros_map(&yaml).unwrap();
        let (_, _, pixels) = read_p5(&image);
        let mut want = (0, 0, 0);
        for &v in &pixels {
            let p = f64::from(v) / 255.0;
            if p > 0.65 {
                want.0 += 1;
            } else if p < 0.196 {
                want.1 += 1;
            } else {
                want.2 += 1;
            }
        }
        assert_eq!(counts(&raw), want);
    }

    #[test]
    fn plain_p2_with_comments_quotes_and_small_maxval() {
        let s = Scratch::new("p2");
        // maxval 15: 0 black (occupied), 15 white (free), 8 grey (p = 7/15 ≈ 0.47: unknown).
        s.write("tiny map.pgm", "P2\n# comment\n3 2\n15\n0 15 8\n15 15 # trailing\n 0\n");
        let yaml = s.write(
            "m.yaml",
            "# a comment\n---\nimage: \"tiny map.pgm\"   # quoted, with a space\n\
             resolution: 0.5\norigin: [ -1.5 , 2.0, 0.0 ]\nnegate: false\n\
             occupied_thresh: 0.65\nfree_thresh: '0.196'\nmode: trinary\nunknown_key: 3\n",
        );
        let raw = load_ros_map(&yaml).unwrap();
        assert_eq!((raw.width, raw.height, raw.resolution, raw.origin), (3, 2, 0.5, [-1.5, 2.0]));
        use Cell::*;
        // Bottom row first: image row 1 is `15 15 0`.
        assert_eq!(raw.cells, vec![Free, Free, Occupied, Occupied, Free, Unknown]);
    }

    #[test]
    fn p2_and_p5_give_the_same_cells() {
        let s = Scratch::new("p2p5");
        let (w, h, pixels) = read_p5(&ros("lse_arena.pgm"));
        let mut text = format!("P2\n{w} {h}\n255\n");
        for row in pixels.chunks(w) {
            let line: Vec<String> = row.iter().map(u8::to_string).collect();
            text.push_str(&line.join(" "));
            text.push('\n');
        }
        s.write("a.pgm", text);
        let yaml = std::fs::read_to_string(ros("lse_arena.yaml")).unwrap().replace("lse_arena.pgm", "a.pgm");
        let yaml = s.write("a.yaml", yaml);
        let plain = load_ros_map(&yaml).unwrap();
        let binary = load_ros_map(&ros("lse_arena.yaml")).unwrap();
        assert_eq!(plain.cells, binary.cells);
    }

    #[test]
    fn raw_and_scale_modes() {
        let s = Scratch::new("modes");
        s.write("r.pgm", "P2 6 1 255 0 19 20 65 66 101\n");
        let base = "image: r.pgm\nresolution: 1\norigin: [0, 0, 0]\nnegate: 0\n\
                    occupied_thresh: 0.65\nfree_thresh: 0.196\n";
        use Cell::*;
        let raw = load_ros_map(&s.write("raw.yaml", format!("{base}mode: raw\n"))).unwrap();
        assert_eq!(raw.cells, vec![Free, Free, Unknown, Unknown, Occupied, Unknown]);
        // Negate is ignored in raw mode.
        let neg = base.replace("negate: 0", "negate: 1");
        let raw_neg = load_ros_map(&s.write("rawn.yaml", format!("{neg}mode: raw\n"))).unwrap();
        assert_eq!(raw_neg.cells, raw.cells);
        // Scale classifies as trinary: dark is occupied, these low values are all dark.
        let scale = load_ros_map(&s.write("scale.yaml", format!("{base}mode: scale\n"))).unwrap();
        assert_eq!(scale.cells, vec![Occupied, Occupied, Occupied, Occupied, Occupied, Unknown]);
        let err = load_ros_map(&s.write("bad.yaml", format!("{base}mode: fancy\n"))).unwrap_err();
        let (_, line, msg) = expect_format(err);
        assert_eq!(line, Some(7));
        assert!(msg.contains("fancy"), "{msg}");
    }

    #[test]
    fn yaml_errors_name_file_and_line() {
        let s = Scratch::new("yamlerr");
        s.write("m.pgm", "P2 1 1 255 255\n");
        let good = "image: m.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n\
                    occupied_thresh: 0.65\nfree_thresh: 0.196\n";
        assert!(load_ros_map(&s.write("good.yaml", good)).is_ok());

        let cases: &[(&str, &str, Option<usize>, &str)] = &[
            ("resolution: 0.05", "resolution 0.05", Some(2), "key: value"),
            ("resolution: 0.05", "resolution: abc", Some(2), "finite number"),
            ("resolution: 0.05", "resolution: -1", Some(2), "positive"),
            ("resolution: 0.05", "resolution: 0.05\nresolution: 0.1", Some(3), "duplicate"),
            ("resolution: 0.05\n", "", None, "missing key `resolution`"),
            ("negate: 0\n", "", None, "missing key `negate`"),
            ("origin: [0.0, 0.0, 0.0]", "origin: [0.0, 0.0, 1.57]", Some(3), "yaw"),
            ("origin: [0.0, 0.0, 0.0]", "origin: [0.0, 0.0]", Some(3), "[x, y, yaw]"),
            ("origin: [0.0, 0.0, 0.0]", "origin: [0.0, 0.0, 0.0", Some(3), "unclosed"),
            ("origin: [0.0, 0.0, 0.0]", "origin:\n  - 0.0", Some(3), "missing value"),
            ("origin: [0.0, 0.0, 0.0]", "origin: [a, 0, 0]", Some(3), "not a finite number"),
            ("image: m.pgm", "image: \"m.pgm", Some(1), "unterminated"),
            ("image: m.pgm", "image: nothere.pgm", Some(1), "nothere.pgm"),
            ("image: m.pgm", "image: ''", Some(1), "empty"),
            ("negate: 0", "negate: maybe", Some(4), "negate"),
            ("free_thresh: 0.196", "free_thresh: 0.9", Some(6), "above"),
            ("occupied_thresh: 0.65", "occupied_thresh: 1.5", Some(5), "[0, 1]"),
            ("negate: 0", "negate: 0\n  nested: 1", Some(5), "indented"),
        ];
        for (i, &(from, to, line, needle)) in cases.iter().enumerate() {
            let text = good.replacen(from, to, 1);
            let yaml = s.write(&format!("bad{i}.yaml"), &text);
            let (path, got_line, msg) = expect_format(load_ros_map(&yaml).unwrap_err());
            assert_eq!(path, yaml, "case {i}: {text}");
            assert_eq!(got_line, line, "case {i}: {msg}");
            assert!(msg.contains(needle), "case {i}: {msg:?} lacks {needle:?}");
            // The message is one line, and Display names the file.
            let shown = WorldError::Format { path, line: got_line, message: msg }.to_string();
            assert!(!shown.contains('\n') && shown.contains(&format!("bad{i}.yaml")), "{shown}");
        }
    }

    #[test]
    fn missing_yaml_is_an_io_error() {
        let missing = Path::new("/nonexistent/formation/map.yaml");
        match load_ros_map(missing) {
            Err(WorldError::Io { path, .. }) => assert_eq!(path, missing),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn pgm_errors_name_the_image() {
        let s = Scratch::new("pgmerr");
        let yaml = "image: m.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n\
                    occupied_thresh: 0.65\nfree_thresh: 0.196\n";
        let yaml = s.write("m.yaml", yaml);
        let cases: &[(&[u8], Option<usize>, &str)] = &[
            (b"P5\n4 2\n255\n\x00\x01\x02", None, "truncated"),
            (b"P5\n4 2\n255\n", None, "truncated"),
            (b"P5\n4 2\n255", None, "truncated"),
            (b"P2\n2 2\n255\n0 1\n2\n", None, "truncated"),
            (b"P5\n# c\n4 x\n255\n", Some(3), "expected height"),
            (b"P5\n4 2\n", Some(3), "ends before the maxval"),
            (b"P5\n4 2\n65535\n", Some(3), "16-bit"),
            (b"P5\n4 2\n0\n", Some(3), "maxval"),
            (b"P5\n0 2\n255\n", Some(3), "empty"),
            (b"\x89PNG\r\n\x1a\n", None, "not an image map_server reads"),
            (b"hello", None, "not an image map_server reads"),
            (b"", None, "not an image map_server reads"),
            (b"P2\n2 1\n10\n3 11\n", Some(4), "exceeds maxval"),
            (b"P5\n2 1\n10\n\x03\x0b", None, "exceeds maxval"),
            (b"P2\n2 1\n10\n3 zz\n", Some(4), "pixel value"),
            (b"P5\n99999999999999999999999 2\n255\n", Some(2), "too large"),
        ];
        for (i, &(content, line, needle)) in cases.iter().enumerate() {
            let pgm = s.write("m.pgm", content);
            let (path, got_line, msg) = expect_format(load_ros_map(&yaml).unwrap_err());
            assert_eq!(path, pgm, "case {i}: {msg}");
            assert_eq!(got_line, line, "case {i}: {msg}");
            assert!(msg.contains(needle), "case {i}: {msg:?} lacks {needle:?}");
        }
    }

    /// map_server reads any image: a PNG (grey, or RGB whose channels average to the grey)
    /// gives the cells the PGM of the same shades gives; with alpha, trinary mode averages it in.
    #[test]
    fn png_and_bmp_maps_read_as_the_same_pgm() {
        let s = Scratch::new("ros-png");
        let shades: [u8; 6] = [0, 40, 120, 180, 230, 255];
        let yaml = |image: &str, mode: &str| {
            format!(
                "image: {image}\nresolution: 0.5\norigin: [0, 0, 0]\nnegate: 0\n\
                 occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: {mode}\n"
            )
        };
        let mut pgm = b"P5\n3 2\n255\n".to_vec();
        pgm.extend(shades);
        s.write("m.pgm", pgm);
        let reference = load_ros_map(&s.write("pgm.yaml", yaml("m.pgm", "trinary"))).unwrap();
        assert!(reference.cells.contains(&Cell::Unknown) && reference.cells.contains(&Cell::Free));
        let grey = image::GrayImage::from_fn(3, 2, |x, y| image::Luma([shades[(y * 3 + x) as usize]]));
        grey.save(s.0.join("g.png")).unwrap();
        // RGB with channels around the shade: (v − 3, v, v + 3) averages to v.
        let rgb = image::RgbImage::from_fn(3, 2, |x, y| {
            let v = shades[(y * 3 + x) as usize].clamp(3, 252);
            image::Rgb([v - 3, v, v + 3])
        });
        rgb.save(s.0.join("c.bmp")).unwrap();
        for image in ["g.png", "c.bmp"] {
            let raw = load_ros_map(&s.write("img.yaml", yaml(image, "trinary"))).unwrap();
            assert_eq!(raw.cells, reference.cells, "{image}");
            assert_eq!((raw.width, raw.height, raw.resolution), (3, 2, 0.5), "{image}");
        }
        // A transparent black pixel: alpha 0 averaged in lightens nothing (0, 0, 0, 0 → 0),
        // an opaque black one stays occupied, a half-transparent white one turns unknown.
        let rgba = image::RgbaImage::from_fn(3, 1, |x, _| {
            image::Rgba([[0, 0, 0, 255], [0, 0, 0, 0], [255, 255, 255, 40]][x as usize])
        });
        rgba.save(s.0.join("a.png")).unwrap();
        let raw = load_ros_map(&s.write("a.yaml", yaml("a.png", "trinary"))).unwrap();
        assert_eq!(raw.cells, [Cell::Occupied, Cell::Occupied, Cell::Unknown]);
        let raw = load_ros_map(&s.write("a2.yaml", yaml("a.png", "scale"))).unwrap();
        assert_eq!(raw.cells, [Cell::Occupied, Cell::Occupied, Cell::Free], "scale ignores alpha here");
    }

    #[test]
    fn yaml_line_parser_details() {
        let v = |s: &str| parse_line(s).unwrap().unwrap();
        assert_eq!(v("a: b # c").1, YamlValue::Scalar("b".into()));
        assert_eq!(v("a: b#c").1, YamlValue::Scalar("b#c".into()));
        assert_eq!(v("a: 'it''s'").1, YamlValue::Scalar("it's".into()));
        assert_eq!(v(r#"a: "x\"y\u00e9""#).1, YamlValue::Scalar("x\"yé".into()));
        assert_eq!(v("'k k': 1").0, "k k");
        assert_eq!(v("a: [1, '2', ]").1, YamlValue::Seq(vec!["1".into(), "2".into()]));
        assert_eq!(v("a: []").1, YamlValue::Seq(vec![]));
        assert!(parse_line("   ").unwrap().is_none());
        assert!(parse_line("--- # doc").unwrap().is_none());
        for bad in [
            "a: [1, [2]]",
            "a: {x: 1}",
            "a: |",
            "a: &x 1",
            "a: b: c",
            "a: 'x' y",
            "a:b",
            "- 1",
            "a: [1,, 2]",
            "a: [1 2",
            "a: \"\\q\"",
        ] {
            assert!(parse_line(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn non_utf8_yaml_names_the_line() {
        let s = Scratch::new("utf8");
        let yaml = s.write("m.yaml", b"image: m.pgm\nresolution: \xff\n");
        let (_, line, msg) = expect_format(load_ros_map(&yaml).unwrap_err());
        assert_eq!(line, Some(2));
        assert!(msg.contains("UTF-8"));
    }

    #[test]
    fn garbage_never_panics() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move |n: usize| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state % n as u64) as usize
        };
        let yaml_chars: Vec<char> = "ab: #'\"[],{}-\\\tx0.5\r|>&!é".chars().collect();
        for _ in 0..20_000 {
            let len = next(24);
            let line: String = (0..len).map(|_| yaml_chars[next(yaml_chars.len())]).collect();
            let _ = parse_line(&line);
        }
        let pgm_bytes = b"P52 \n#0123456789\xff\x00";
        let path = Path::new("x.pgm");
        for _ in 0..20_000 {
            let len = next(40);
            let mut bytes: Vec<u8> = (0..len).map(|_| pgm_bytes[next(pgm_bytes.len())]).collect();
            if next(2) == 0 && bytes.len() >= 2 {
                bytes[..2].copy_from_slice(if next(2) == 0 { b"P5" } else { b"P2" });
            }
            let _ = parse_pgm(path, &bytes);
        }
    }
}
