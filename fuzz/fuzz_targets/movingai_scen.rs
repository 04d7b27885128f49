//! Moving AI `.scen` problem lists.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let path = common::write("m.scen", data);
    match formation_core::world::movingai::load_movingai_scen(&path) {
        Ok(entries) => {
            for e in entries {
                assert!(e.start[0] < e.map_width && e.start[1] < e.map_height);
                assert!(e.goal_world(0.5).iter().all(|v| v.is_finite()));
            }
        }
        Err(e) => common::one_line(&e),
    }
});
