//! ROS map images: any bytes as the PGM; the first byte picks the YAML's mode and negate.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let Some((&pick, pgm)) = data.split_first() else { return };
    let mode = ["trinary", "scale", "raw"][usize::from(pick % 3)];
    let negate = (pick >> 2) & 1;
    let yaml = format!(
        "image: p.pgm\nresolution: 0.05\norigin: [-1.0, 2.0, 0.0]\nnegate: {negate}\n\
         occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: {mode}\n"
    );
    common::write("p.pgm", pgm);
    let yaml = common::write("p.yaml", yaml.as_bytes());
    match formation_core::world::ros::load_ros_map(&yaml) {
        Ok(g) => assert_eq!(g.cells.len(), g.width * g.height),
        Err(e) => common::one_line(&e),
    }
});
