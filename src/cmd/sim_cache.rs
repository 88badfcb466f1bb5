//! Simulators kept between the renders of a long-lived front end (`vsi serve`), so that a
//! picture asked for again with the same eye and settings reuses the PSFs already computed.
//!
//! A simulator is found by its eye and options exactly (their `Debug` text, which spells every
//! `f64` so that it reads back to the same value): any change of pupil, focus or correction is
//! a new optical state and a new simulator. The cache holds a fixed number of
//! simulators, dropping the least recently used; each keeps at most its own PSF budget, so
//! the memory held is bounded by their product.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};

use optics::Eye;
use render::{SimulateError, SimulateOptions, Simulator};

/// Simulators by eye and options, least recently used first.
#[derive(Debug)]
pub struct SimulatorCache {
    entries: Mutex<VecDeque<(String, Arc<Simulator>)>>,
    capacity: usize,
    made: std::sync::atomic::AtomicUsize,
}

impl SimulatorCache {
    /// A cache of at most `capacity` simulators (at least one).
    pub fn new(capacity: usize) -> SimulatorCache {
        SimulatorCache {
            entries: Mutex::new(VecDeque::new()),
            capacity: capacity.max(1),
            made: Default::default(),
        }
    }

    /// Simulators made (not found) over the cache's life.
    pub fn made(&self) -> usize {
        self.made.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// The simulator of `eye` with `options`: the cached one, or a new one kept.
    pub fn get(
        &self,
        eye: &Eye,
        options: &SimulateOptions,
    ) -> Result<Arc<Simulator>, SimulateError> {
        let key = format!("{eye:?}\u{1f}{options:?}");
        if let Some(found) = self.take(&key) {
            return Ok(found);
        }
        // Made outside the lock: resolving a correction may take seconds, and other requests
        // must not wait for it. Two requests racing for one key both make it; one is kept.
        let sim = Arc::new(Simulator::new(eye, options)?);
        self.made.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let mut entries = self.lock();
        entries.retain(|(k, _)| *k != key);
        entries.push_back((key, sim.clone()));
        while entries.len() > self.capacity {
            entries.pop_front();
        }
        Ok(sim)
    }

    /// The entry of `key`, moved to the most recently used end.
    fn take(&self, key: &str) -> Option<Arc<Simulator>> {
        let mut entries = self.lock();
        let i = entries.iter().position(|(k, _)| k == key)?;
        let entry = entries.remove(i).expect("the index was just found");
        let sim = entry.1.clone();
        entries.push_back(entry);
        Some(sim)
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, VecDeque<(String, Arc<Simulator>)>> {
        // A panic elsewhere leaves the list whole: entries are pushed and popped atomically.
        self.entries.lock().unwrap_or_else(|e| e.into_inner())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_eye_and_options_find_the_same_simulator_and_the_oldest_goes_first() {
        let eye = optics::presets::preset("normal").unwrap().eye();
        let cache = SimulatorCache::new(2);
        let at = |mm: f64| SimulateOptions {
            pupil_mm: Some(mm),
            ..SimulateOptions::default()
        };
        let a = cache.get(&eye, &at(3.0)).unwrap();
        let again = cache.get(&eye, &at(3.0)).unwrap();
        assert!(Arc::ptr_eq(&a, &again));
        cache.get(&eye, &at(4.0)).unwrap();
        cache.get(&eye, &at(5.0)).unwrap();
        assert_eq!(cache.made(), 3);
        let a2 = cache.get(&eye, &at(3.0)).unwrap();
        assert!(!Arc::ptr_eq(&a, &a2), "3 mm was the oldest and was dropped");
        assert_eq!(cache.made(), 4);
    }
}
