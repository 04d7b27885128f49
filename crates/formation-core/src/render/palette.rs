//! The colours every figure is drawn with (RGB, 0–255): the Okabe–Ito colours, which readers
//! with any common colour-vision deficiency tell apart.
//!
//! Obstacles black and free space white as in the thesis' bitmaps; the leader vermillion and
//! the followers bluish green (the thesis' red and green, kept apart for red–green deficient
//! readers), each further group of a hierarchy its own colour ([`GROUPS`]); tracks in their
//! robot's colour, translucent; vehicle links blue and leader links reddish purple, so that a
//! leader link is never mistaken for the leader's track; a follower's link to its logged
//! point orange, and a dropped link dashed dark blue.
//!
//! GIF frames are indexed against [`gif_table`]: these colours and their blends with white,
//! the colours an anti-aliased edge over free space takes.

use std::sync::OnceLock;

/// Free space.
pub const FREE: [u8; 3] = [255, 255, 255];
/// Obstacles.
pub const OBSTACLE: [u8; 3] = [0, 0, 0];
/// Unknown cells (maps that have them).
pub const UNKNOWN: [u8; 3] = [170, 170, 170];
/// The leader's disc (Okabe–Ito vermillion).
pub const LEADER: [u8; 3] = [213, 94, 0];
/// The leader's outline.
pub const LEADER_EDGE: [u8; 3] = [110, 45, 0];
/// A follower's disc (Okabe–Ito bluish green): group 0's fill.
pub const FOLLOWER: [u8; 3] = GROUPS[0].0;
/// A follower's outline.
pub const FOLLOWER_EDGE: [u8; 3] = GROUPS[0].1;
/// Followers' (fill, outline) by colour group: group 0 is a team without groups, the others
/// the further groups of a hierarchy (Test 6), cycling after the last.
pub const GROUPS: [([u8; 3], [u8; 3]); 7] = [
    ([0, 158, 115], [0, 75, 55]),
    ([0, 114, 178], [0, 55, 90]),
    ([204, 121, 167], [110, 50, 85]),
    ([230, 159, 0], [120, 80, 0]),
    ([86, 180, 233], [20, 90, 130]),
    ([240, 228, 66], [120, 110, 10]),
    ([150, 150, 150], [60, 60, 60]),
];
/// Vehicle–vehicle links (Okabe–Ito blue).
pub const LINK: [u8; 3] = [0, 114, 178];
/// Vehicle–leader links (Okabe–Ito reddish purple).
pub const LEADER_LINK: [u8; 3] = [204, 121, 167];
/// A follower's link to the logged point it tracks (Okabe–Ito orange; the thesis' yellow).
pub const TRACKING_LINK: [u8; 3] = [230, 159, 0];
/// Vehicle links dropped by link breaking (the thesis' red in Figure 5.19): drawn dashed.
pub const BROKEN_LINK: [u8; 3] = [0, 90, 140];
/// Sonar rays, from the robot's boundary to the echo (Okabe–Ito sky blue).
pub const SONAR: [u8; 3] = [86, 180, 233];
/// The leader's remaining waypoint path.
pub const PATH: [u8; 3] = [150, 150, 150];
/// The goal disc's outline (Okabe–Ito yellow is too faint on white: a dark yellow).
pub const GOAL: [u8; 3] = [180, 160, 20];
/// Text and tick labels.
pub const TEXT: [u8; 3] = [30, 30, 30];
/// The figure's background around the axes.
pub const PANEL: [u8; 3] = [255, 255, 255];
/// The axes' frame.
pub const RULE: [u8; 3] = [60, 60, 60];

/// Opacity of a track over what lies beneath.
pub const TRACK_OPACITY: f32 = 0.55;

/// The fill and outline of colour group `g`.
pub fn group(g: u32) -> ([u8; 3], [u8; 3]) {
    GROUPS[g as usize % GROUPS.len()]
}

/// The named colours, for the Python package and the docs: `(name, colour)`.
pub const NAMED: [(&str, [u8; 3]); 15] = [
    ("free", FREE),
    ("obstacle", OBSTACLE),
    ("unknown", UNKNOWN),
    ("leader", LEADER),
    ("leader_edge", LEADER_EDGE),
    ("link", LINK),
    ("leader_link", LEADER_LINK),
    ("tracking_link", TRACKING_LINK),
    ("broken_link", BROKEN_LINK),
    ("sonar", SONAR),
    ("path", PATH),
    ("goal", GOAL),
    ("text", TEXT),
    ("panel", PANEL),
    ("rule", RULE),
];

/// `#rrggbb`.
pub fn hex(c: [u8; 3]) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// Blends of each ink with white kept in the GIF table, besides the ink itself.
const BLENDS: u32 = 6;

/// The GIF colour table (at most 255 colours; the GIF encoder adds a transparent index):
/// every colour above, then each ink blended with white at `k / (BLENDS + 1)`.
pub fn gif_table() -> &'static [[u8; 3]] {
    static TABLE: OnceLock<Vec<[u8; 3]>> = OnceLock::new();
    TABLE.get_or_init(|| {
        let mut inks: Vec<[u8; 3]> = NAMED.iter().map(|(_, c)| *c).collect();
        inks.extend(GROUPS.iter().flat_map(|(f, e)| [*f, *e]));
        let mut table: Vec<[u8; 3]> = Vec::new();
        for c in &inks {
            if !table.contains(c) {
                table.push(*c);
            }
        }
        let solid = table.clone();
        for c in solid.iter().filter(|&&c| c != FREE) {
            for k in 1..=BLENDS {
                let t = k as f32 / (BLENDS + 1) as f32;
                let b = c.map(|v| (f32::from(v) + (255.0 - f32::from(v)) * t).round() as u8);
                if !table.contains(&b) {
                    table.push(b);
                }
            }
        }
        table.truncate(255);
        table
    })
}

/// The index in [`gif_table`] of the colour nearest to `c`.
pub fn nearest(c: [u8; 3]) -> u8 {
    let d = |p: &[u8; 3]| -> u32 { (0..3).map(|k| (i32::from(p[k]) - i32::from(c[k])).unsigned_abs().pow(2)).sum() };
    let table = gif_table();
    (0..table.len()).min_by_key(|&i| d(&table[i])).map_or(0, |i| i as u8)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gif_table_holds_every_colour_exactly() {
        let table = gif_table();
        assert!(table.len() <= 255, "{}", table.len());
        for (name, c) in NAMED {
            assert_eq!(table[usize::from(nearest(c))], c, "{name}");
        }
        for (f, e) in GROUPS {
            assert_eq!(table[usize::from(nearest(f))], f);
            assert_eq!(table[usize::from(nearest(e))], e);
        }
        // Half of the leader over white is in the table to within a blend step.
        let half = LEADER.map(|v| ((u16::from(v) + 255) / 2) as u8);
        let got = table[usize::from(nearest(half))];
        assert!((0..3).all(|k| got[k].abs_diff(half[k]) <= 20), "{got:?} for {half:?}");
    }

    #[test]
    fn groups_cycle_and_hex_is_lowercase() {
        assert_eq!(group(0).0, FOLLOWER);
        assert_eq!(group(GROUPS.len() as u32), group(0));
        assert_eq!(hex(LEADER), "#d55e00");
    }
}
