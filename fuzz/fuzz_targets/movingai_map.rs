//! Moving AI `.map` grids.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let path = common::write("m.map", data);
    match formation_core::world::movingai::load_movingai_map(&path, 0.25) {
        Ok(g) => assert_eq!(g.cells.len(), g.width * g.height),
        Err(e) => common::one_line(&e),
    }
});
