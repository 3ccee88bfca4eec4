//! Unpacking an archive (an FMU or an SSP) safely into a private temporary
//! folder.

use std::io::Read;
use std::path::Path;

use crate::Error;

/// Largest total size an archive may unpack to, unless the environment
/// variable MASTER_UNPACKED_LIMIT (bytes) says otherwise.
pub const UNPACKED_LIMIT: u64 = 1 << 30;

fn unpacked_limit() -> u64 {
    std::env::var("MASTER_UNPACKED_LIMIT").ok().and_then(|v| v.parse().ok()).unwrap_or(UNPACKED_LIMIT)
}
/// Most entries an archive may hold.
pub const ENTRY_LIMIT: usize = 100_000;

/// A private temporary folder with an archive's contents, removed on drop.
pub struct Unpacked {
    pub dir: tempfile::TempDir,
}

impl Unpacked {
    pub fn path(&self) -> &Path {
        self.dir.path()
    }
}

/// Unzips `archive`, refusing entries that are absolute, contain `..`,
/// are symbolic links, or that would exceed the size or count limits.
pub fn unpack(archive: &Path) -> Result<Unpacked, Error> {
    let what = archive.display().to_string();
    let file = std::fs::File::open(archive).map_err(|e| Error::new(format!("cannot open {what}: {e}")))?;
    let mut zip = zip::ZipArchive::new(file).map_err(|e| Error::new(format!("{what} is not a zip archive: {e}")))?;
    if zip.len() > ENTRY_LIMIT {
        return Err(Error::new(format!("{what} has {} entries, more than the limit of {ENTRY_LIMIT}", zip.len())));
    }
    let dir = tempfile::Builder::new()
        .prefix("master-")
        .tempdir()
        .map_err(|e| Error::new(format!("cannot create a temporary folder: {e}")))?;
    let limit = unpacked_limit();
    let mut total: u64 = 0;
    for k in 0..zip.len() {
        let mut entry = zip.by_index(k).map_err(|e| Error::new(format!("{what}: entry {k} is unreadable: {e}")))?;
        let name = entry.name().map(|n| n.to_string()).unwrap_or_else(|_| format!("entry {k}"));
        if entry.is_symlink() {
            return Err(Error::new(format!("{what}: refusing symbolic link entry \"{name}\"")));
        }
        let absolute = name.starts_with('/') || name.starts_with('\\') || name.get(1..2) == Some(":");
        let parent = name.split(['/', '\\']).any(|part| part == "..");
        if absolute || parent {
            return Err(Error::new(format!("{what}: refusing entry \"{name}\", which escapes the archive (absolute or ..)")));
        }
        let relative = entry.enclosed_name().ok_or_else(|| {
            Error::new(format!("{what}: refusing entry \"{name}\", which escapes the archive (absolute or ..)"))
        })?;
        let target = dir.path().join(&relative);
        if !target.starts_with(dir.path()) {
            return Err(Error::new(format!("{what}: refusing entry \"{name}\", which escapes the archive")));
        }
        if entry.is_dir() {
            std::fs::create_dir_all(&target).map_err(|e| Error::new(format!("cannot unpack {name}: {e}")))?;
            continue;
        }
        if let Some(parent) = target.parent() {
            std::fs::create_dir_all(parent).map_err(|e| Error::new(format!("cannot unpack {name}: {e}")))?;
        }
        // Count what is really written, whatever the entry claims.
        let mut data = Vec::new();
        let room = limit - total;
        (&mut entry)
            .take(room + 1)
            .read_to_end(&mut data)
            .map_err(|e| Error::new(format!("{what}: cannot read \"{name}\": {e}")))?;
        total += data.len() as u64;
        if total > limit {
            return Err(Error::new(format!("{what} unpacks to more than the limit of {limit} bytes")));
        }
        std::fs::write(&target, data).map_err(|e| Error::new(format!("cannot unpack {name}: {e}")))?;
    }
    Ok(Unpacked { dir })
}
