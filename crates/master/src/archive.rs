//! Unpacking archives (FMUs, SSPs) safely, into a content-addressed cache
//! that runs share.
//!
//! - Entries that are absolute, contain `..` or are symbolic links are
//!   refused, and so is an archive of more than [`ENTRY_LIMIT`] entries.
//! - Sizes are counted as the bytes stream out of the decompressor, and
//!   against one [`Budget`] for a whole system, nested archives included:
//!   [`UNPACKED_LIMIT`] bytes (`MASTER_UNPACKED_LIMIT` overrides).
//! - An archive unpacks once into `$XDG_CACHE_HOME/fmimaster/unpacked/<hash>`
//!   (else `~/.cache/...`), named by the BLAKE3 hash of its bytes: written
//!   under a temporary name and renamed into place, so that a reader sees a
//!   whole entry or none, and the cache folder is private (0700). A run
//!   killed while unpacking leaves a temporary folder that the next unpack
//!   removes.

use std::cell::Cell;
use std::io::Read;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};

use crate::Error;

/// Largest total size a system's archives may unpack to, unless the
/// environment variable MASTER_UNPACKED_LIMIT (bytes) says otherwise.
pub const UNPACKED_LIMIT: u64 = 1 << 30;
/// Most entries an archive may hold.
pub const ENTRY_LIMIT: usize = 100_000;
/// The file in a cache entry that records its unpacked size.
const SIZE_FILE: &str = ".fmimaster-size";

/// What is left of a system's unpacking allowance.
pub struct Budget {
    left: Cell<u64>,
    limit: u64,
}

impl Budget {
    pub fn new() -> Budget {
        let limit = std::env::var("MASTER_UNPACKED_LIMIT").ok().and_then(|v| v.parse().ok()).unwrap_or(UNPACKED_LIMIT);
        Budget { left: Cell::new(limit), limit }
    }

    fn take(&self, bytes: u64, what: &str) -> Result<(), Error> {
        match self.left.get().checked_sub(bytes) {
            Some(left) => {
                self.left.set(left);
                Ok(())
            }
            None => Err(Error::new(format!(
                "{what} unpacks to more than the limit of {} bytes for the whole system (MASTER_UNPACKED_LIMIT)",
                self.limit
            ))),
        }
    }
}

impl Default for Budget {
    fn default() -> Self {
        Self::new()
    }
}

/// An archive's unpacked contents: a folder in the cache, never changed.
pub struct Unpacked {
    path: PathBuf,
}

impl Unpacked {
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// The cache's root, created private.
fn cache_root() -> Result<PathBuf, Error> {
    let base = std::env::var_os("XDG_CACHE_HOME")
        .filter(|v| !v.is_empty())
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))
        .ok_or_else(|| Error::new("cannot find a cache folder: set XDG_CACHE_HOME or HOME"))?;
    let ours = base.join("fmimaster");
    let root = ours.join("unpacked");
    if !root.is_dir() {
        std::fs::create_dir_all(&root).map_err(|e| Error::new(format!("cannot create the cache {}: {e}", root.display())))?;
    }
    // Changed only when it must be: a chmod is a metadata write, every run.
    let private = std::fs::metadata(&ours).is_ok_and(|m| m.permissions().mode() & 0o777 == 0o700);
    if !private {
        std::fs::set_permissions(&ours, std::fs::Permissions::from_mode(0o700))
            .map_err(|e| Error::new(format!("cannot make {} private: {e}", ours.display())))?;
    }
    Ok(root)
}

/// Removes temporary folders of unpacks whose process is gone.
fn sweep(root: &Path) {
    let Ok(entries) = std::fs::read_dir(root) else { return };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some(pid) = name.strip_prefix(".tmp-").and_then(|rest| rest.split('-').next()) else { continue };
        if !Path::new("/proc").join(pid).exists() {
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
}

/// Unpacks `archive` (or finds it in the cache), charging `budget`.
pub fn unpack(archive: &Path, budget: &Budget) -> Result<Unpacked, Error> {
    let what = archive.display().to_string();
    let root = cache_root()?;
    let cached = |target: PathBuf| -> Option<Result<Unpacked, Error>> {
        let size = std::fs::read_to_string(target.join(SIZE_FILE)).ok()?.trim().parse::<u64>().ok()?;
        Some(budget.take(size, &what).map(|()| Unpacked { path: target }))
    };
    // A file seen before, unchanged since, skips reading and hashing it.
    let seen = stat_key(archive).map(|key| root.with_file_name(SEEN_DIR).join(key));
    if let Some(hash) = seen.as_ref().and_then(|entry| std::fs::read_to_string(entry).ok()) {
        if let Some(found) = cached(root.join(hash.trim())) {
            return found;
        }
    }
    let bytes = std::fs::read(archive).map_err(|e| Error::new(format!("cannot open {what}: {e}")))?;
    let hash = blake3::hash(&bytes).to_hex();
    let target = root.join(hash.as_str());
    let remember = || {
        if let Some(entry) = seen.as_ref().filter(|_| settled(archive)) {
            remember_seen(entry, hash.as_str());
        }
    };
    if let Some(found) = cached(target.clone()) {
        remember();
        return found;
    }
    sweep(&root);
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.subsec_nanos());
    let temporary = root.join(format!(".tmp-{}-{nanos}", std::process::id()));
    let unpacked = extract(&bytes, &temporary, &what, budget).and_then(|size| {
        std::fs::write(temporary.join(SIZE_FILE), size.to_string())
            .map_err(|e| Error::new(format!("cannot write the cache: {e}")))
    });
    if let Err(e) = unpacked {
        let _ = std::fs::remove_dir_all(&temporary);
        return Err(e);
    }
    if std::fs::rename(&temporary, &target).is_err() {
        // Another run put the same archive in place first: use that one.
        let _ = std::fs::remove_dir_all(&temporary);
        if !target.join(SIZE_FILE).exists() {
            return Err(Error::new(format!("cannot move {what} into the cache at {}", target.display())));
        }
    }
    remember();
    Ok(Unpacked { path: target })
}

/// Beside the unpacked folders: what file was seen with which content hash.
const SEEN_DIR: &str = "seen";

/// What the file system says of a file: device, inode, size, and its
/// modification and change times to the nanosecond. The same key means the
/// same bytes, unless they were rewritten, at the same size, within one
/// tick of the clock that stamps them; [`settled`] rules that out.
fn stat_key(path: &Path) -> Option<String> {
    use std::os::unix::fs::MetadataExt;
    let m = std::fs::metadata(path).ok()?;
    let text = format!("{}:{}:{}:{}.{}:{}.{}", m.dev(), m.ino(), m.size(), m.mtime(), m.mtime_nsec(), m.ctime(), m.ctime_nsec());
    Some(blake3::hash(text.as_bytes()).to_hex().to_string())
}

/// Whether a file's contents last changed more than two seconds ago: a
/// later write then stamps a later mtime, whatever the file system's clock
/// tick, and setting the mtime back changes the ctime.
fn settled(path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    let Ok(m) = std::fs::metadata(path) else { return false };
    let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs() as i64);
    now - m.mtime() > 2
}

/// Records the content hash of a seen file, written under a temporary name and renamed into place.
fn remember_seen(entry: &Path, hash: &str) {
    let Some(dir) = entry.parent() else { return };
    if std::fs::create_dir_all(dir).is_err() {
        return;
    }
    let temporary = dir.join(format!(".tmp-{}", std::process::id()));
    if std::fs::write(&temporary, hash).is_ok() && std::fs::rename(&temporary, entry).is_err() {
        let _ = std::fs::remove_file(&temporary);
    }
}

/// Writes the archive's entries under `dir`; returns the bytes written.
fn extract(bytes: &[u8], dir: &Path, what: &str, budget: &Budget) -> Result<u64, Error> {
    let mut zip =
        zip::ZipArchive::new(std::io::Cursor::new(bytes)).map_err(|e| Error::new(format!("{what} is not a zip archive: {e}")))?;
    if zip.len() > ENTRY_LIMIT {
        return Err(Error::new(format!("{what} has {} entries, more than the limit of {ENTRY_LIMIT}", zip.len())));
    }
    std::fs::create_dir_all(dir).map_err(|e| Error::new(format!("cannot create {}: {e}", dir.display())))?;
    let mut total: u64 = 0;
    for k in 0..zip.len() {
        let mut entry = zip.by_index(k).map_err(|e| Error::new(format!("{what}: entry {k} is unreadable: {e}")))?;
        let name = entry.name().map(|n| n.to_string()).unwrap_or_else(|_| format!("entry {k}"));
        if entry.is_symlink() {
            return Err(Error::new(format!("{what}: refusing symbolic link entry \"{name}\"")));
        }
        let absolute = name.starts_with('/') || name.starts_with('\\') || name.get(1..2) == Some(":");
        let parent = name.split(['/', '\\']).any(|part| part == "..");
        let relative = entry.enclosed_name();
        let Some(relative) = relative.filter(|_| !absolute && !parent) else {
            return Err(Error::new(format!("{what}: refusing entry \"{name}\", which escapes the archive (absolute or ..)")));
        };
        let target = dir.join(&relative);
        if entry.is_dir() {
            std::fs::create_dir_all(&target).map_err(|e| Error::new(format!("cannot unpack {name}: {e}")))?;
            continue;
        }
        if let Some(parent) = target.parent() {
            std::fs::create_dir_all(parent).map_err(|e| Error::new(format!("cannot unpack {name}: {e}")))?;
        }
        // Streamed to the file, counted as it comes, whatever the entry claims.
        let mut file = std::fs::File::create(&target).map_err(|e| Error::new(format!("cannot unpack {name}: {e}")))?;
        let room = budget.left.get();
        let written = std::io::copy(&mut (&mut entry).take(room.saturating_add(1)), &mut file)
            .map_err(|e| Error::new(format!("{what}: cannot read \"{name}\": {e}")))?;
        budget.take(written, what)?;
        total += written;
    }
    Ok(total)
}
