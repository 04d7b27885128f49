//! The fixed palette every figure is drawn with (RGB, 0–255).
//!
//! Obstacles black and free space white as in the thesis' bitmaps; the leader red and the
//! followers green, as in the world palette (docs/ARCHITECTURE.md); vehicle–vehicle links blue and
//! leader links red. [`ALL`] lists every colour once: its index is the GIF palette index.

/// Free space.
pub const FREE: [u8; 3] = [255, 255, 255];
/// Obstacles.
pub const OBSTACLE: [u8; 3] = [0, 0, 0];
/// Unknown cells (maps that have them).
pub const UNKNOWN: [u8; 3] = [170, 170, 170];
/// The leader's disc.
pub const LEADER: [u8; 3] = [220, 20, 20];
/// The leader's outline.
pub const LEADER_EDGE: [u8; 3] = [110, 0, 0];
/// A follower's disc.
pub const FOLLOWER: [u8; 3] = [0, 170, 0];
/// A follower's outline.
pub const FOLLOWER_EDGE: [u8; 3] = [0, 80, 0];
/// Vehicle–vehicle links.
pub const LINK: [u8; 3] = [40, 90, 230];
/// Vehicle–leader links.
pub const LEADER_LINK: [u8; 3] = [240, 90, 90];
/// A follower's link to the logged point it tracks (the thesis' yellow).
pub const TRACKING_LINK: [u8; 3] = [225, 185, 0];
/// Vehicle links dropped by link breaking (the thesis' red in Figure 5.19).
pub const BROKEN_LINK: [u8; 3] = [150, 0, 60];
/// The leader's track.
pub const LEADER_TRACK: [u8; 3] = [200, 60, 60];
/// Followers' tracks.
pub const FOLLOWER_TRACK: [u8; 3] = [70, 150, 70];
/// Sonar rays, from the robot's boundary to the echo.
pub const SONAR: [u8; 3] = [255, 150, 0];
/// The leader's remaining waypoint path.
pub const PATH: [u8; 3] = [150, 150, 150];
/// The goal disc's outline.
pub const GOAL: [u8; 3] = [150, 110, 210];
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
