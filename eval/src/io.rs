//! Whole-file writes that leave nothing half written.

use crate::error::{EvalError, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Most symbolic links followed when resolving an output (as the kernel's `ELOOP` limit).
const MAX_LINKS: usize = 40;

/// `path` with its symbolic links followed to the final target (which need not exist).
fn resolve_links(path: &Path) -> Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..MAX_LINKS {
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let target = std::fs::read_link(&p)
                    .map_err(|e| EvalError::io(path, format!("cannot read link: {e}")))?;
                p = if target.is_absolute() {
                    target
                } else {
                    p.parent().unwrap_or(Path::new(".")).join(target)
                };
            }
            _ => return Ok(p),
        }
    }
    Err(EvalError::io(path, "too many levels of symbolic links"))
}

/// Writes `bytes` to `path` through a synced temporary file beside it and a rename, so a
/// reader sees the old file or the new one, never a part. A symbolic link is followed (the
/// file it points to is replaced), an existing file keeps its permissions.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let target = resolve_links(path)?;
    let existing = std::fs::metadata(&target).ok();
    if existing.as_ref().is_some_and(|m| m.is_dir()) {
        return Err(EvalError::io(path, "is a folder, not a file name"));
    }
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".into());
    let tmp = target.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    let cannot = |e: std::io::Error| {
        let why = if e.kind() == std::io::ErrorKind::NotFound {
            "its folder does not exist".to_string()
        } else {
            e.to_string()
        };
        EvalError::io(path, format!("cannot write: {why}"))
    };
    let written = std::fs::File::create(&tmp)
        .and_then(|mut f| f.write_all(bytes).and_then(|_| f.sync_all()))
        .map_err(cannot);
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    if let Some(m) = existing {
        let _ = std::fs::set_permissions(&tmp, m.permissions());
    }
    std::fs::rename(&tmp, &target).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        cannot(e)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_whole_files_and_follows_links() {
        let dir = std::env::temp_dir().join(format!("dispick-eval-io-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("a.txt");
        write_atomic(&f, b"one").unwrap();
        write_atomic(&f, b"two").unwrap();
        assert_eq!(std::fs::read(&f).unwrap(), b"two");
        let link = dir.join("link.txt");
        std::os::unix::fs::symlink(&f, &link).unwrap();
        write_atomic(&link, b"three").unwrap();
        assert!(
            std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(std::fs::read(&f).unwrap(), b"three");
        let e = write_atomic(&dir.join("no/such/folder.txt"), b"x").unwrap_err();
        assert!(e.to_string().contains("its folder does not exist"), "{e}");
        assert!(write_atomic(&dir, b"x").is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
