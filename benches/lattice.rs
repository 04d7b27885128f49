//! A team at constant density for the scaling runs (benches/scaling.rs) and the
//! `pairs_cutoff` bench (benches/step.rs): followers on a square lattice one d0 = 1 m apart
//! in a world sized for them (0.1 m cells) with a 2 m pillar every 20 m; the leader starts in
//! a corner and crosses the world.

use std::path::PathBuf;

/// Lattice pitch = d0 (m).
pub const PITCH: f64 = 1.0;
/// Pillar period and size (m).
const PERIOD: f64 = 20.0;
const PILLAR: f64 = 2.0;

fn pillar_at(x: f64, y: f64, margin: f64) -> bool {
    let (px, py) = (x.rem_euclid(PERIOD), y.rem_euclid(PERIOD));
    let (lo, hi) = ((PERIOD - PILLAR) / 2.0 - margin, (PERIOD + PILLAR) / 2.0 + margin);
    (lo..hi).contains(&px) && (lo..hi).contains(&py)
}

/// The world (a PNG in the temp dir) and the scenario text for `n` followers with the
/// vehicle link's range `d1`, sonar on or off.
pub fn scenario(n: usize, d1: f64, sonar: bool) -> (PathBuf, String) {
    // Sites per side, counting the lattice sites the pillars take.
    let free = 1.0 - ((PILLAR + 1.5) / PERIOD).powi(2);
    let side = ((n as f64 / free).sqrt().ceil() + 2.0) * PITCH;
    let size = side + 4.0;
    let pixels = (size / 0.1).round() as u32;
    let path = std::env::temp_dir().join(format!("formation-lattice-{n}.png"));
    let img = image::RgbImage::from_fn(pixels, pixels, |px, py| {
        let (x, y) = ((px as f64 + 0.5) * 0.1, ((pixels - 1 - py) as f64 + 0.5) * 0.1);
        image::Rgb(if pillar_at(x, y, 0.0) { [0; 3] } else { [255; 3] })
    });
    img.save(&path).expect("the temp dir is writable");
    let mut sites = Vec::with_capacity(n);
    let mut y = 2.0;
    'fill: while y < size - 2.0 {
        let mut x = 2.0;
        while x < size - 2.0 {
            if !pillar_at(x, y, 0.75) && (x > 4.0 || y > 4.0) {
                sites.push(format!("[{x:.2}, {y:.2}]"));
                if sites.len() == n {
                    break 'fill;
                }
            }
            x += PITCH;
        }
        y += PITCH;
    }
    assert_eq!(sites.len(), n, "the lattice does not fit {n} robots");
    let text = format!(
        "[world]\nmap = {:?}\nresolution = 0.1\n[team]\nleader = [1.0, 1.0]\nfollowers = [{}]\n\
         [leader]\npath = [[{e}, {e}]]\n[links.vehicle]\nxi = 0.5\nd0 = {PITCH}\nd1 = {d1}\n\
         [links.leader]\nxi = 0.05\nd0 = 6.0\nd1 = 100.0\n{sonar}",
        path.display().to_string(),
        sites.join(", "),
        e = size - 1.0,
        sonar = if sonar { "" } else { "[sonar]\nbearings_deg = []\n" },
    );
    (path, text)
}
