//! Simulation: the sampled-data closed loop, plant/design-model split, uncertainty and metrics.

pub mod metrics;
