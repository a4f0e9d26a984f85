//! Benchmark support, the top layer of the library: generated scenes ([`scenes`]), the
//! ray and hit files shared with the Embree comparator ([`ray_file`]), the renderer
//! against the reference ([`paths`]) and small timing helpers. The `whitted bench` subcommands only parse flags and print over these.

pub mod paths;
pub mod ray_file;
pub mod scenes;

use std::time::Duration;

/// The median of `v` (sorted in place). Precondition: `v` is not empty.
pub fn median(v: &mut [Duration]) -> Duration {
    debug_assert!(!v.is_empty());
    v.sort();
    v[v.len() / 2]
}

/// Millions of rays a second for `n` rays in `d`.
pub fn mrays(n: usize, d: Duration) -> f64 {
    n as f64 / d.as_secs_f64().max(1e-9) / 1e6
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_and_rate() {
        let mut v = [3, 1, 2].map(Duration::from_millis);
        assert_eq!(median(&mut v), Duration::from_millis(2));
        assert!((mrays(2_000_000, Duration::from_secs(4)) - 0.5).abs() < 1e-12);
    }
}
