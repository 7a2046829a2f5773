//! Arbitrary bytes as a shard's `shard.json`: parsed and validated as `merge` does, never a
//! panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = flexlink::study::sweep::fuzzing::shard_json(data);
});
