//! What the server keeps between requests: its private folder of uploads, the pictures it
//! rendered (for their downloads), the scenes it has drawn, the simulators with their PSFs,
//! and the slots that bound how many renders run at once.
//!
//! Every store is bounded: uploads, results and drawn scenes drop their oldest entry beyond
//! their capacity (an upload's file is deleted with it), and the simulator cache holds a fixed
//! number of simulators, each with its own PSF budget.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use render::LinearImage;
use serde_json::Value;

use crate::cmd::render::Inputs;
use crate::cmd::sim_cache::SimulatorCache;

/// Uploads kept; the oldest is deleted beyond this.
pub const MAX_UPLOADS: usize = 32;
/// Rendered pictures kept for download.
pub const MAX_RESULTS: usize = 8;
/// Drawn charts, scenes and decoded photos kept, full size.
pub const MAX_INPUTS: usize = 4;
/// Simulators kept with their PSFs (each holds at most 512 MB of PSFs).
pub const MAX_SIMULATORS: usize = 6;

/// What an upload is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum UploadKind {
    /// An eye file (JSON, TOML, CSV coefficients), or one fitted to uploaded slopes.
    Eye,
    /// A picture.
    Image,
    /// A depth map.
    Depth,
}

/// One uploaded file, under the server's own name.
#[derive(Debug, Clone)]
pub struct Upload {
    /// Its id (the name the API uses).
    pub id: String,
    /// What it is.
    pub kind: UploadKind,
    /// Where the server keeps it.
    pub path: PathBuf,
    /// The name it was uploaded as (shown to the user and put in the settings' commands,
    /// never opened).
    pub name: String,
    /// Flags that read it (a CSV eye's pupil and wavelength), in the CLI's spelling.
    pub flags: Vec<String>,
    /// The commands that made it from what the user has (a fit of slopes), for the settings.
    pub made_by: Vec<String>,
}

/// A rendered picture, kept for its downloads.
pub struct Rendered {
    /// The picture, linear (for EXR).
    pub image: LinearImage,
    /// The PNG as `vsi render` writes it.
    pub png: Vec<u8>,
    /// The settings download.
    pub settings: Value,
}

/// A bounded list, most recently used last.
struct Lru<T> {
    items: VecDeque<(String, T)>,
    capacity: usize,
}

impl<T: Clone> Lru<T> {
    fn new(capacity: usize) -> Lru<T> {
        Lru {
            items: VecDeque::new(),
            capacity,
        }
    }

    fn get(&mut self, key: &str) -> Option<T> {
        let i = self.items.iter().position(|(k, _)| k == key)?;
        let item = self.items.remove(i).expect("the index was just found");
        let value = item.1.clone();
        self.items.push_back(item);
        Some(value)
    }

    /// Keeps `value`, returning what fell out.
    fn put(&mut self, key: String, value: T) -> Vec<T> {
        self.items.retain(|(k, _)| *k != key);
        self.items.push_back((key, value));
        let mut dropped = Vec::new();
        while self.items.len() > self.capacity {
            dropped.extend(self.items.pop_front().map(|(_, v)| v));
        }
        dropped
    }
}

/// The server's state, shared by every request.
pub struct State {
    /// The private folder uploads live in (removed on exit).
    pub dir: PathBuf,
    /// Largest request body (bytes).
    pub max_body_bytes: usize,
    /// Renders allowed at once (a request beyond them is answered 503).
    pub max_renders: usize,
    /// Slots for renders in flight.
    pub slots: Arc<tokio::sync::Semaphore>,
    /// Simulators with their PSFs.
    pub simulators: SimulatorCache,
    uploads: Mutex<Lru<Arc<Upload>>>,
    results: Mutex<Lru<Arc<Rendered>>>,
    inputs: Mutex<Lru<Arc<Inputs>>>,
    counter: AtomicU64,
    /// Unguessable part of ids, so that a page cannot reach another's uploads by counting.
    salt: u64,
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    // A panic in one request leaves these lists whole: they change by single pushes and pops.
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl State {
    /// A state whose uploads live in `dir`.
    pub fn new(dir: PathBuf, max_body_bytes: usize, max_renders: usize) -> State {
        use std::hash::{BuildHasher, Hasher};
        let mut h = std::collections::hash_map::RandomState::new().build_hasher();
        h.write_u128(
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_nanos()),
        );
        State {
            dir,
            max_body_bytes,
            max_renders,
            slots: Arc::new(tokio::sync::Semaphore::new(max_renders)),
            simulators: SimulatorCache::new(MAX_SIMULATORS),
            uploads: Mutex::new(Lru::new(MAX_UPLOADS)),
            results: Mutex::new(Lru::new(MAX_RESULTS)),
            inputs: Mutex::new(Lru::new(MAX_INPUTS)),
            counter: AtomicU64::new(0),
            salt: h.finish(),
        }
    }

    /// A new id with this prefix: `u3-9f0c...`.
    pub fn new_id(&self, prefix: &str) -> String {
        let n = self.counter.fetch_add(1, Ordering::Relaxed);
        let mix = (self.salt ^ n.wrapping_mul(0x9e37_79b9_7f4a_7c15)).rotate_left(17);
        format!("{prefix}{n}-{mix:016x}")
    }

    /// The path an upload with this id and extension is kept at.
    pub fn upload_path(&self, id: &str, ext: &str) -> PathBuf {
        self.dir.join(format!("{id}.{ext}"))
    }

    /// Keeps an upload, deleting the oldest beyond [`MAX_UPLOADS`].
    pub fn add_upload(&self, upload: Upload) {
        let id = upload.id.clone();
        for old in lock(&self.uploads).put(id, Arc::new(upload)) {
            remove_quietly(&old.path);
        }
    }

    /// The upload `id`, if kept.
    pub fn upload(&self, id: &str) -> Option<Arc<Upload>> {
        lock(&self.uploads).get(id)
    }

    /// Each kept upload's path and the name it was uploaded as, for messages.
    pub fn upload_names(&self) -> Vec<(String, String)> {
        lock(&self.uploads)
            .items
            .iter()
            .map(|(_, u)| (u.path.display().to_string(), u.name.clone()))
            .collect()
    }

    /// Keeps a rendered picture and returns its id.
    pub fn add_result(&self, rendered: Rendered) -> String {
        let id = self.new_id("r");
        lock(&self.results).put(id.clone(), Arc::new(rendered));
        id
    }

    /// The rendered picture `id`, if kept.
    pub fn result(&self, id: &str) -> Option<Arc<Rendered>> {
        lock(&self.results).get(id)
    }

    /// The inputs kept under `key`, or made by `make` and kept.
    pub fn inputs(
        &self,
        key: &str,
        make: impl FnOnce() -> anyhow::Result<Inputs>,
    ) -> anyhow::Result<Arc<Inputs>> {
        if let Some(found) = lock(&self.inputs).get(key) {
            return Ok(found);
        }
        let made = Arc::new(make()?);
        lock(&self.inputs).put(key.to_string(), made.clone());
        Ok(made)
    }
}

fn remove_quietly(path: &Path) {
    let _ = std::fs::remove_file(path);
}
