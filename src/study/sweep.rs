//! Robustness sweeps (Monte Carlo and grid) over a scenario. (Being written.)

use crate::error::Result;
use crate::scenario::Scenario;

/// A parsed `[sweep]` section.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSpec {}

impl SweepSpec {
    /// Parses and validates the scenario's `[sweep]` section.
    pub fn from_scenario(_s: &Scenario) -> Result<Self> {
        Ok(Self {})
    }
}

/// A shard K of N.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard { pub index: usize, pub count: usize }
impl Shard {
    /// Parses `K/N`.
    pub fn parse(_t: &str) -> Result<Self> { Ok(Self { index: 1, count: 1 }) }
}
/// Runs a sweep.
pub fn run_cli(_s: &Scenario, _n: Option<usize>, _seed: Option<u64>, _shard: Option<Shard>, _out: &std::path::Path) -> Result<String> { Ok(String::new()) }
/// Merges shards.
pub fn merge_cli(_d: &[std::path::PathBuf], _out: &std::path::Path) -> Result<String> { Ok(String::new()) }
