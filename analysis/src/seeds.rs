//! Named seed streams for the Monte Carlo studies.
//!
//! A noisy record's noise is drawn from [`drifter::measurement::Sampled::seed`]. If every study
//! and every case used the seeds 0, 1, 2, …, one lucky draw would move every row of every report
//! together (and records at two noise levels would be one draw scaled twice). So each record's
//! seed is derived from where it is used: the study's name, the case's name, the noise level and
//! the record's index within them,
//!
//! ```text
//! seed = splitmix64(splitmix64(fnv1a(study, case, level bits)) ⊕ splitmix64(index)) >> 1
//! ```
//!
//! FNV-1a (64 bit) absorbs the names and SplitMix64's finaliser (Steele, Lea and Flood 2014)
//! spreads the index; both are fixed here rather than taken from `std`'s hasher, whose output
//! may change between Rust releases and would change every committed result with it.
//! Within one stream, records are paired on purpose where a report compares estimators on the
//! same records (each study's documentation says where).

/// A seed stream: a study, optionally narrowed to a case and a noise level.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stream {
    state: u64,
}

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
const FNV_PRIME: u64 = 0x0000_0100_0000_01b3;

fn absorb(mut state: u64, bytes: &[u8]) -> u64 {
    for &b in bytes {
        state ^= u64::from(b);
        state = state.wrapping_mul(FNV_PRIME);
    }
    // A separator, so that ("ab", "c") and ("a", "bc") differ.
    state ^= 0xff;
    state.wrapping_mul(FNV_PRIME)
}

/// SplitMix64's output function: a bijection of `u64` whose outputs for consecutive inputs are
/// uncorrelated.
fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl Stream {
    /// The stream of study `name` (e.g. `"identifiability"`).
    pub fn new(name: &str) -> Stream {
        Stream { state: absorb(FNV_OFFSET, name.as_bytes()) }
    }

    /// The sub-stream of case or member `name`.
    pub fn case(self, name: &str) -> Stream {
        Stream { state: absorb(self.state, name.as_bytes()) }
    }

    /// The sub-stream of noise level `factor` (× the default noise).
    pub fn level(self, factor: f64) -> Stream {
        Stream { state: absorb(self.state, &factor.to_bits().to_le_bytes()) }
    }

    /// The seed of record `index` of this stream, below 2⁶³ so that it fits a TOML integer.
    pub fn seed(self, index: u64) -> u64 {
        splitmix64(splitmix64(self.state) ^ splitmix64(index)) >> 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    /// Every committed Monte Carlo result depends on these values: a change to the derivation
    /// must be deliberate.
    #[test]
    fn derivation_is_fixed() {
        let s = Stream::new("identifiability").case("parabolic-constant").level(1.0);
        assert_eq!(s.seed(0), 0x0fc0_1e56_339a_3360);
        assert_eq!(s.seed(199), 0x5956_9c17_654d_7c53);
        assert_eq!(splitmix64(0), 0xe220_a839_7b1d_cdaf);
        assert_eq!(Stream::new("").state, absorb(FNV_OFFSET, b""));
    }

    /// Seeds differ across studies, cases, levels and indices, and names do not run together.
    #[test]
    fn streams_are_distinct() {
        let mut seen = HashSet::new();
        for study in ["identifiability", "estimators", "design"] {
            for case in ["parabolic-constant", "uniform-constant", "ab"] {
                for level in [0.001, 0.01, 0.1, 1.0] {
                    for k in 0..50 {
                        let seed = Stream::new(study).case(case).level(level).seed(k);
                        assert!(seen.insert(seed), "{study}/{case}/{level}/{k} repeats a seed");
                    }
                }
            }
        }
        assert_ne!(Stream::new("ab").case("c"), Stream::new("a").case("bc"));
    }
}
