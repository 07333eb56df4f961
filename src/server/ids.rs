//! Resource ids: `vol_` + 32 hex digits of a SHA-256 (volumes are content-addressed) and
//! `job_` + 32 random hex digits. Ids never name paths: anything from a client is checked
//! against [a-z0-9_] before it is used as a key.

use std::collections::hash_map::RandomState;
use std::hash::{BuildHasher, Hasher};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{SystemTime, UNIX_EPOCH};

use sha2::{Digest, Sha256};

pub use crate::job::scene::{shown, VOLUME_ID_PREFIX};
pub const JOB_ID_PREFIX: &str = "job_";

/// Hex digits kept from the hash: 128 bits.
const ID_HEX: usize = 32;
const MAX_ID_LEN: usize = 64;

/// Whether `id` is `prefix` followed by [a-z0-9_], short enough to be one.
pub fn is_valid(id: &str, prefix: &str) -> bool {
    id.len() > prefix.len()
        && id.len() <= MAX_ID_LEN
        && id.starts_with(prefix)
        && id
            .bytes()
            .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_')
}

/// `prefix` + the first 128 bits of a finished SHA-256, in hex.
pub fn from_digest(prefix: &str, digest: Sha256) -> String {
    let hex = format!("{:x}", digest.finalize());
    format!("{prefix}{}", &hex[..ID_HEX])
}

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// A fresh job id: the hash of std's per-process random keys, the time and a counter,
/// so it is unguessable from outside and unique.
pub fn new_job_id() -> String {
    unique(JOB_ID_PREFIX)
}

/// `prefix` + 128 bits that no other call, process or host gives.
pub fn unique(prefix: &str) -> String {
    let random = RandomState::new();
    let mut mix = random.build_hasher();
    mix.write_u64(COUNTER.fetch_add(1, Ordering::Relaxed));
    let nanos = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or_default();
    let mut h = Sha256::new();
    h.update(mix.finish().to_le_bytes());
    h.update(random.hash_one(nanos).to_le_bytes());
    h.update(nanos.to_le_bytes());
    h.update(std::process::id().to_le_bytes());
    from_digest(prefix, h)
}

/// Milliseconds since the Unix epoch.
pub fn now_ms() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_millis() as i64)
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_ids_are_cut_in_messages() {
        assert_eq!(shown("job_abc"), "job_abc");
        let long = "x".repeat(10_000);
        let s = shown(&long);
        assert!(s.starts_with(&"x".repeat(64)), "{s}");
        assert!(s.ends_with("… (10000 characters)"), "{s}");
        assert!(s.chars().count() < 100, "{s}");
    }
}
