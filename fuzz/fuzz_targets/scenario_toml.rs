//! The scenario TOML: parsing, unknown keys, validation. Never a panic; errors are one line.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    match formation_core::Scenario::from_toml(text, "fuzz.toml", Path::new("/"), &[]) {
        // A valid scenario prints as TOML that reads back as the same scenario.
        Ok(s) => {
            let again = formation_core::Scenario::from_toml(&s.to_toml(), "fuzz.toml", Path::new("/"), &[])
                .unwrap_or_else(|e| panic!("the printed scenario does not read back: {e}\n{}", s.to_toml()));
            assert_eq!(again.to_toml(), s.to_toml());
        }
        Err(e) => common::one_line(&e),
    }
    // The same text as a `--set` override value.
    if let Some((key, value)) = text.split_once('=') {
        if key.len() < 64 && !key.contains('\n') {
            let o = [(key.to_string(), value.to_string())];
            if let Err(e) =
                formation_core::Scenario::from_toml("[world]\nmap = \"m.png\"\n", "fuzz.toml", Path::new("/"), &o)
            {
                let _ = e.to_string();
            }
        }
    }
});
