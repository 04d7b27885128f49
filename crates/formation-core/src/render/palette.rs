//! The fixed palette every figure is drawn with (RGB, 0–255): the Okabe–Ito colours, which
//! readers with any common colour-vision deficiency tell apart.
//!
//! Obstacles black and free space white as in the thesis' bitmaps; the leader vermillion and
//! the followers bluish green (the thesis' red and green, kept apart for red–green deficient
//! readers); tracks in their robot's colour, lighter; vehicle links blue and leader links
//! reddish purple, so that a leader link is never mistaken for the leader's track; a
//! follower's link to its logged point orange, and a dropped link dashed blue, the vehicle
//! link it was. [`ALL`] lists every colour once: its index is the GIF palette index.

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
/// A follower's disc (Okabe–Ito bluish green).
pub const FOLLOWER: [u8; 3] = [0, 158, 115];
/// A follower's outline.
pub const FOLLOWER_EDGE: [u8; 3] = [0, 75, 55];
/// Vehicle–vehicle links (Okabe–Ito blue).
pub const LINK: [u8; 3] = [0, 114, 178];
/// Vehicle–leader links (Okabe–Ito reddish purple).
pub const LEADER_LINK: [u8; 3] = [204, 121, 167];
/// A follower's link to the logged point it tracks (Okabe–Ito orange; the thesis' yellow).
pub const TRACKING_LINK: [u8; 3] = [230, 159, 0];
/// Vehicle links dropped by link breaking (the thesis' red in Figure 5.19): drawn dashed.
pub const BROKEN_LINK: [u8; 3] = [0, 90, 140];
/// The leader's track: its vermillion, lighter.
pub const LEADER_TRACK: [u8; 3] = [235, 150, 100];
/// Followers' tracks: their bluish green, lighter.
pub const FOLLOWER_TRACK: [u8; 3] = [90, 195, 165];
/// Sonar rays, from the robot's boundary to the echo (Okabe–Ito sky blue).
pub const SONAR: [u8; 3] = [86, 180, 233];
/// The leader's remaining waypoint path.
pub const PATH: [u8; 3] = [150, 150, 150];
/// The goal disc's outline (Okabe–Ito yellow is too faint on white: a dark yellow).
pub const GOAL: [u8; 3] = [180, 160, 20];
/// Text and the scale bar.
pub const TEXT: [u8; 3] = [30, 30, 30];
/// The legend strip's background.
pub const PANEL: [u8; 3] = [242, 242, 242];
/// Frames and rules.
pub const RULE: [u8; 3] = [120, 120, 120];

/// Every colour of the palette, in GIF index order.
pub const ALL: [[u8; 3]; 20] = [
    FREE,
    OBSTACLE,
    UNKNOWN,
    LEADER,
    LEADER_EDGE,
    FOLLOWER,
    FOLLOWER_EDGE,
    LINK,
    LEADER_LINK,
    TRACKING_LINK,
    BROKEN_LINK,
    LEADER_TRACK,
    FOLLOWER_TRACK,
    SONAR,
    PATH,
    GOAL,
    TEXT,
    PANEL,
    RULE,
    // Padding up to a table of 18; GIF rounds the table up to 32 entries.
    [255, 0, 255],
];

/// The palette index of `c`, or of the nearest palette colour when `c` is not in it.
pub fn index_of(c: [u8; 3]) -> u8 {
    let mut best = (u32::MAX, 0u8);
    for (i, p) in ALL.iter().enumerate() {
        if *p == c {
            return i as u8;
        }
        let d: u32 = (0..3).map(|k| (i32::from(p[k]) - i32::from(c[k])).unsigned_abs().pow(2)).sum();
        if d < best.0 {
            best = (d, i as u8);
        }
    }
    best.1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colours_are_distinct_and_indexed() {
        for (i, c) in ALL.iter().enumerate() {
            assert_eq!(index_of(*c) as usize, i, "{c:?}");
        }
        assert_eq!(index_of([250, 250, 250]), 0);
        assert_eq!(index_of([10, 0, 5]), 1);
    }
}
