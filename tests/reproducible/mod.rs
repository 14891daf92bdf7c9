//! The property tests' configuration, shared so that every suite runs the
//! same way.

use proptest::test_runner::{Config, RngSeed};

/// `cases` property-test cases (and up to ten rejects a case) from the fixed
/// `seed`, so a run is reproducible; no regression files are written into
/// the source tree.
pub fn reproducible(cases: u32, seed: u64) -> Config {
    Config {
        cases,
        max_global_rejects: 10 * cases,
        rng_seed: RngSeed::Fixed(seed),
        failure_persistence: None,
        ..Config::default()
    }
}
