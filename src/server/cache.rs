//! The stage cache: lattice volumes, surfaces and loaded inputs by content key, in an
//! LRU bounded by bytes. `get_or_compute` computes each key once even when several jobs
//! ask at the same time (the others wait for it), so four cameras on one volume resample
//! it once.

use std::any::Any;
use std::collections::HashMap;
use std::sync::{Arc, Mutex, MutexGuard};

type Value = Arc<dyn Any + Send + Sync>;

struct Entry {
    value: Value,
    bytes: usize,
    last_used: u64,
}

#[derive(Default)]
struct Lru {
    entries: HashMap<String, Entry>,
    bytes: usize,
    tick: u64,
}

pub struct StageCache {
    capacity: usize,
    lru: Mutex<Lru>,
    /// One lock per key being computed.
    computing: Mutex<HashMap<String, Arc<Mutex<()>>>>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl StageCache {
    pub fn new(capacity: usize) -> StageCache {
        StageCache {
            capacity,
            lru: Mutex::new(Lru::default()),
            computing: Mutex::new(HashMap::new()),
        }
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        lock(&self.lru).bytes
    }

    pub fn len(&self) -> usize {
        lock(&self.lru).entries.len()
    }

    fn get<T: Any + Send + Sync>(&self, key: &str) -> Option<Arc<T>> {
        let mut lru = lock(&self.lru);
        lru.tick += 1;
        let tick = lru.tick;
        let entry = lru.entries.get_mut(key)?;
        entry.last_used = tick;
        entry.value.clone().downcast::<T>().ok()
    }

    fn insert(&self, key: &str, value: Value, bytes: usize) {
        if bytes > self.capacity {
            return;
        }
        let mut lru = lock(&self.lru);
        lru.tick += 1;
        let tick = lru.tick;
        if let Some(old) = lru.entries.remove(key) {
            lru.bytes -= old.bytes;
        }
        while lru.bytes + bytes > self.capacity {
            // Few, large entries: a scan for the oldest is cheaper than keeping an order.
            let Some(oldest) = lru
                .entries
                .iter()
                .min_by_key(|(_, e)| e.last_used)
                .map(|(k, _)| k.clone())
            else {
                break;
            };
            if let Some(e) = lru.entries.remove(&oldest) {
                lru.bytes -= e.bytes;
            }
        }
        lru.bytes += bytes;
        lru.entries.insert(
            key.to_string(),
            Entry {
                value,
                bytes,
                last_used: tick,
            },
        );
    }

    /// The value under `key` and true when it came from the cache; otherwise computes it
    /// (once, however many ask), keeps it if it fits, and returns it with false.
    pub fn get_or_compute<T, E>(
        &self,
        key: &str,
        size: impl FnOnce(&T) -> usize,
        compute: impl FnOnce() -> Result<T, E>,
    ) -> Result<(Arc<T>, bool), E>
    where
        T: Any + Send + Sync,
    {
        if let Some(v) = self.get::<T>(key) {
            return Ok((v, true));
        }
        let key_lock = lock(&self.computing)
            .entry(key.to_string())
            .or_default()
            .clone();
        let _computing = lock(&key_lock);
        if let Some(v) = self.get::<T>(key) {
            return Ok((v, true));
        }
        let result = compute().map(Arc::new);
        if let Ok(v) = &result {
            let value: Value = v.clone();
            self.insert(key, value, size(v));
        }
        lock(&self.computing).remove(key);
        result.map(|v| (v, false))
    }
}
