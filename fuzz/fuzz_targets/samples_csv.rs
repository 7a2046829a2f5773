//! Arbitrary bytes as a shard's `samples.csv`: read as `merge` reads it, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = flexlink::study::sweep::fuzzing::samples_csv(data);
});
