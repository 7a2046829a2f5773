// Placeholder until the benchmark suite lands (helper-4 owns this file).
fn main() {}
