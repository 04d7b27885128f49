//! Bitmap worlds: any bytes through `image` (PNG, BMP, PNM) and the palette classification.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let path = common::write("map.png", data);
    match formation_core::world::bitmap::load_bitmap(&path, 0.1) {
        Ok(b) => {
            assert_eq!(b.grid.cells.len(), b.grid.width * b.grid.height);
            assert!(b.spawns.iter().all(|s| s.position.iter().all(|v| v.is_finite())));
        }
        Err(e) => common::one_line(&e),
    }
});
