//! ROS map_server YAML, with a small valid PGM beside it (`m.pgm`).
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    // Paths out of the scratch folder could name /dev/zero or a huge file: not what this
    // target is about.
    if data.contains(&b'/') || data.contains(&b'\\') {
        return;
    }
    common::write("m.pgm", b"P5\n4 3\n255\n\x00\x10\x80\xff\xff\xfe\xcd\x00\x00\x33\x66\x99");
    let yaml = common::write("m.yaml", data);
    match formation_core::world::ros::load_ros_map(&yaml) {
        Ok(g) => assert_eq!(g.cells.len(), g.width * g.height),
        Err(e) => common::one_line(&e),
    }
});
