//! Where the FMU archives are extracted: one folder per process in the temporary directory,
//! `crane-dobc-fmu-<pid>-<nanos>`, holding a `lock` file the process keeps `flock`ed for its
//! lifetime. The importer (rust-fmi's `fmi::import`, through `tempfile`) extracts each FMU into
//! an `fmi-rs*` folder inside it. A process removes its folder when it is done
//! ([`remove`]: the CLI at exit, Python at interpreter exit); a process that was killed cannot,
//! but its lock died with it, so the next process to load an FMU removes every folder whose
//! lock it can take ([`remove_stale`]). A live process's lock cannot be taken, so its folder
//! stays.

use std::fs::{self, File, TryLockError};
use std::io;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, OnceLock};
use std::time::{SystemTime, UNIX_EPOCH};

use anyhow::{Context, Result, bail};

/// Prefix of the per-process folders.
pub const PREFIX: &str = "crane-dobc-fmu-";
/// The lock file in each folder.
pub const LOCK: &str = "lock";

/// This process's folder (its path is fixed at the first use, so that the importer's
/// temporary directory, which can be set once, stays right) and the id of the process that
/// named it (a forked child inherits both, but the folder stays its parent's).
static PATH: OnceLock<(PathBuf, u32)> = OnceLock::new();
/// The open, locked lock file while the folder exists.
static HELD: Mutex<Option<File>> = Mutex::new(None);

/// What became of a folder [`remove_stale`] looked at.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Found {
    /// Its lock is held: a live process's folder, kept.
    Live,
    /// Its lock could be taken (or it has none): removed.
    Removed,
    /// It could not be looked at or removed (e.g. another user's): left alone.
    Skipped,
}

/// Whether a folder's lock is held by a live process; takes and releases it otherwise.
fn is_live(dir: &Path) -> io::Result<bool> {
    let f = match File::open(dir.join(LOCK)) {
        Ok(f) => f,
        // A folder is renamed to its final name only after its lock is taken, so a folder
        // without one is the rest of an interrupted removal.
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(false),
        Err(e) => return Err(e),
    };
    match f.try_lock() {
        Ok(()) => Ok(false),
        Err(TryLockError::WouldBlock) => Ok(true),
        Err(TryLockError::Error(e)) => Err(e),
    }
}

/// Removes the per-process folders in `base` whose lock no live process holds (folders of
/// processes that were killed), except `keep`; returns what it found, by folder.
pub fn remove_stale(base: &Path, keep: Option<&Path>) -> Vec<(PathBuf, Found)> {
    let Ok(entries) = fs::read_dir(base) else {
        return Vec::new();
    };
    let mut found = Vec::new();
    for entry in entries.flatten() {
        let name = entry.file_name();
        let is_ours = name.to_str().is_some_and(|n| n.starts_with(PREFIX));
        // Only real folders: never follow a link planted in a shared temporary directory.
        let is_dir = entry.file_type().is_ok_and(|t| t.is_dir());
        let path = entry.path();
        if !is_ours || !is_dir || keep == Some(path.as_path()) {
            continue;
        }
        let what = match is_live(&path) {
            Ok(true) => Found::Live,
            Ok(false) => match fs::remove_dir_all(&path) {
                Ok(()) => Found::Removed,
                Err(e) if e.kind() == io::ErrorKind::NotFound => Found::Removed,
                Err(_) => Found::Skipped,
            },
            Err(_) => Found::Skipped,
        };
        found.push((path, what));
    }
    found
}

/// FMUs loaded from this process's folder and not yet dropped ([`Use`]).
static USERS: AtomicUsize = AtomicUsize::new(0);

/// Held by each loaded FMU: while one is alive, [`remove`] keeps the folder, since every
/// instantiation loads the binary from it again.
#[derive(Debug)]
pub struct Use(());

impl Drop for Use {
    fn drop(&mut self) {
        USERS.fetch_sub(1, Ordering::SeqCst);
    }
}

/// This process's folder (see [`dir`]) and a [`Use`] of it for an FMU about to be extracted.
pub fn enter() -> Result<(PathBuf, Use)> {
    let held = HELD.lock().unwrap_or_else(|e| e.into_inner());
    USERS.fetch_add(1, Ordering::SeqCst);
    let u = Use(());
    drop(held);
    Ok((dir()?, u))
}

/// This process's folder, created (with its lock taken) on first use or after [`remove`];
/// the first call also removes stale folders and points the importer's extraction into it.
pub fn dir() -> Result<PathBuf> {
    let mut held = HELD.lock().unwrap_or_else(|e| e.into_inner());
    let first = PATH.get().is_none();
    let (path, _) = PATH
        .get_or_init(|| {
            let nanos = SystemTime::now()
                .duration_since(UNIX_EPOCH)
                .map_or(0, |d| d.as_nanos());
            let pid = std::process::id();
            (
                std::env::temp_dir().join(format!("{PREFIX}{pid}-{nanos}")),
                pid,
            )
        })
        .clone();
    if held.is_some() && path.is_dir() {
        return Ok(path);
    }
    let base = path.parent().expect("a folder in the temporary directory");
    if first {
        remove_stale(base, None);
    }
    *held = Some(create(&path)?);
    if first
        && let Err(other) = tempfile::env::override_temp_dir(&path)
        && other != path
    {
        bail!(
            "cannot extract the FMUs into {}: this process's temporary directory for them is \
             already {}",
            path.display(),
            other.display()
        );
    }
    Ok(path)
}

/// Creates `path` with its lock file locked: under a name [`remove_stale`] ignores first,
/// renamed into place once locked, so no other process ever sees it unlocked.
fn create(path: &Path) -> Result<File> {
    let name = path.file_name().expect("a folder name").to_string_lossy();
    let staging = path.with_file_name(format!(".{name}.new"));
    let what = || format!("cannot create the FMU extraction folder {}", path.display());
    fs::create_dir(&staging).with_context(what)?;
    let lock = File::create(staging.join(LOCK)).with_context(what)?;
    lock.try_lock()
        .map_err(|e| anyhow::anyhow!("cannot lock {}: {e}", staging.join(LOCK).display()))?;
    fs::rename(&staging, path).with_context(what)?;
    Ok(lock)
}

/// Removes this process's folder (everything extracted into it) and releases its lock, unless
/// an FMU loaded from it is still alive (then the folder stays, and the next process removes
/// it once this one has ended). A later [`dir`] creates it again.
pub fn remove() {
    let mut held = HELD.lock().unwrap_or_else(|e| e.into_inner());
    if USERS.load(Ordering::SeqCst) > 0 {
        return;
    }
    let Some((path, owner)) = PATH.get() else {
        return;
    };
    if *owner != std::process::id() {
        return;
    }
    if let Some(_lock) = held.take() {
        // The lock is released after the folder is gone (`_lock` drops last).
        let _ = fs::remove_dir_all(path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_locked_folder_is_kept_and_an_unlocked_one_removed() {
        let base = std::env::temp_dir().join(format!("scratch-test-{}", std::process::id()));
        let _ = fs::remove_dir_all(&base);
        fs::create_dir(&base).unwrap();
        let live = base.join(format!("{PREFIX}1-1"));
        let _held = create(&live).unwrap();
        fs::write(live.join("payload"), b"x").unwrap();
        let dead = base.join(format!("{PREFIX}2-2"));
        drop(create(&dead).unwrap());
        let bare = base.join(format!("{PREFIX}3-3"));
        fs::create_dir(&bare).unwrap();
        let other = base.join("fmi-rsABC");
        fs::create_dir(&other).unwrap();
        let mut found = remove_stale(&base, None);
        found.sort();
        assert_eq!(
            found,
            [
                (live.clone(), Found::Live),
                (dead.clone(), Found::Removed),
                (bare.clone(), Found::Removed)
            ]
        );
        assert!(live.join("payload").is_file() && !dead.exists() && !bare.exists());
        // folders that are not ours are never touched
        assert!(other.is_dir());
        fs::remove_dir_all(&base).unwrap();
    }
}
