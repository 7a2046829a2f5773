//! Arbitrary bytes as a scenario file: parsed, validated and its errors located, never a
//! panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = flexlink::scenario::Scenario::from_toml(text, "fuzz.toml");
    }
});
