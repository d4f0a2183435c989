//! File output that never destroys what is not its own.
//!
//! - A **regular file** (or a path that does not exist yet) is written to a temporary file in its
//!   own folder and renamed into place only when every output of a command is ready, so a failed
//!   run leaves nothing half written. An existing file keeps its permissions.
//! - A **symbolic link** is followed: the file it points to is replaced (the link stays a link).
//! - A **non-regular file** (a FIFO, `/dev/stdout`, a device) is opened and written directly,
//!   after the renames: it is never replaced by a regular file.
//! - [`check_outputs`] refuses, before any work is done, an output that names the same file as
//!   another output or as one of the command's inputs.

use crate::errors::{CliError, CliResult, io_message};
use std::io::Write;
use std::path::{Component, Path, PathBuf};

/// Most symbolic links followed when resolving an output (as the kernel's `ELOOP` limit).
const MAX_LINKS: usize = 40;

/// How an output reaches its file.
#[derive(Debug)]
enum Kind {
    /// Temporary file renamed over `dest`.
    Rename {
        /// The temporary file.
        tmp: PathBuf,
    },
    /// Written straight into the existing non-regular file `dest` at commit time.
    Direct {
        /// The bytes to write.
        bytes: Vec<u8>,
    },
}

/// A file ready to be put in place. Dropping it before [`commit`] removes the temporary file.
#[derive(Debug)]
pub struct Staged {
    kind: Kind,
    /// The resolved destination (symbolic links followed).
    dest: PathBuf,
    /// The path as the user gave it, for messages.
    shown: PathBuf,
    done: bool,
}

impl Drop for Staged {
    fn drop(&mut self) {
        if let (Kind::Rename { tmp }, false) = (&self.kind, self.done) {
            let _ = std::fs::remove_file(tmp);
        }
    }
}

/// The temporary name of `dest`: a hidden file beside it, unique to this process.
pub fn temp_path(dest: &Path) -> PathBuf {
    let name = dest
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".into());
    let dir = match dest.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    dir.join(format!(".{name}.{}.tmp", std::process::id()))
}

/// `path` with its symbolic links followed to the final target (which need not exist: a
/// dangling link resolves to where it points). Errors on a link loop.
pub fn resolve_links(path: &Path) -> CliResult<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..MAX_LINKS {
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let target = std::fs::read_link(&p).map_err(|e| {
                    CliError::file(path, format!("cannot read link: {}", io_message(&e)))
                })?;
                p = if target.is_absolute() {
                    target
                } else {
                    p.parent().unwrap_or(Path::new(".")).join(target)
                };
            }
            _ => return Ok(p),
        }
    }
    Err(CliError::file(path, "too many levels of symbolic links"))
}

/// `path` made absolute and free of `.`/`..` (lexically; symbolic links resolved where the path
/// exists).
fn normalise(path: &Path) -> PathBuf {
    if let Ok(c) = std::fs::canonicalize(path) {
        return c;
    }
    // A file that does not exist yet: canonicalise its folder, keep its name.
    if let (Some(parent), Some(name)) = (path.parent(), path.file_name())
        && let Ok(c) = std::fs::canonicalize(if parent.as_os_str().is_empty() {
            Path::new(".")
        } else {
            parent
        })
    {
        return c.join(name);
    }
    let abs = std::env::current_dir()
        .map(|d| d.join(path))
        .unwrap_or_else(|_| path.to_path_buf());
    let mut out = PathBuf::new();
    for c in abs.components() {
        match c {
            Component::ParentDir => {
                out.pop();
            }
            Component::CurDir => {}
            other => out.push(other),
        }
    }
    out
}

/// What identifies a file: its device and inode when it exists (so hard links and different
/// spellings of one file compare equal), else its normalised path.
#[derive(Clone, Debug, PartialEq, Eq)]
enum FileId {
    Inode(u64, u64),
    Path(PathBuf),
}

fn file_id(path: &Path) -> FileId {
    use std::os::unix::fs::MetadataExt;
    match std::fs::metadata(path) {
        Ok(m) => FileId::Inode(m.dev(), m.ino()),
        Err(_) => FileId::Path(normalise(path)),
    }
}

/// Refuses outputs that would destroy an input or each other: `outputs` are (option, path)
/// pairs, `inputs` the files the command reads (missing ones are ignored). Two outputs naming one
/// file, or an output naming an input, is an error of the later option.
pub fn check_outputs(outputs: &[(&str, &Path)], inputs: &[&Path]) -> CliResult<()> {
    let ins: Vec<(FileId, &Path)> = inputs
        .iter()
        .filter(|p| p.exists())
        .map(|p| (file_id(p), *p))
        .collect();
    let mut seen: Vec<(FileId, &str)> = Vec::new();
    for &(opt, p) in outputs {
        let id = file_id(p);
        if let Some((_, first)) = seen.iter().find(|(i, _)| *i == id) {
            return Err(CliError::option(
                opt,
                format!(
                    "{} is also the {first} output: give each output its own file",
                    p.display()
                ),
            ));
        }
        if let Some((_, input)) = ins.iter().find(|(i, _)| *i == id) {
            return Err(CliError::option(
                opt,
                format!(
                    "{} is the input {}: refusing to overwrite an input",
                    p.display(),
                    input.display()
                ),
            ));
        }
        seen.push((id, opt));
    }
    Ok(())
}

fn write_error(path: &Path, e: &std::io::Error) -> CliError {
    let why = if e.kind() == std::io::ErrorKind::NotFound {
        "its folder does not exist".to_string()
    } else {
        io_message(e)
    };
    CliError::file(path, format!("cannot write: {why}"))
}

/// Prepares `bytes` for `dest`: a synced temporary file beside the (link-resolved) destination,
/// or, for an existing non-regular file, the bytes kept for a direct write at commit.
pub fn stage(dest: &Path, bytes: &[u8]) -> CliResult<Staged> {
    let target = resolve_links(dest)?;
    let existing = std::fs::metadata(&target).ok();
    if let Some(m) = &existing {
        if m.is_dir() {
            return Err(CliError::file(dest, "is a folder, not a file name"));
        }
        if !m.is_file() {
            return Ok(Staged {
                kind: Kind::Direct {
                    bytes: bytes.to_vec(),
                },
                dest: target,
                shown: dest.to_path_buf(),
                done: false,
            });
        }
    }
    let tmp = temp_path(&target);
    let staged = Staged {
        kind: Kind::Rename { tmp: tmp.clone() },
        dest: target,
        shown: dest.to_path_buf(),
        done: false,
    };
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&tmp)
        .or_else(|e| {
            // A temporary left by a killed run of the same pid: replace it.
            if e.kind() == std::io::ErrorKind::AlreadyExists {
                std::fs::remove_file(&tmp)?;
                std::fs::OpenOptions::new()
                    .write(true)
                    .create_new(true)
                    .open(&tmp)
            } else {
                Err(e)
            }
        })
        .map_err(|e| write_error(dest, &e))?;
    f.write_all(bytes)
        .and_then(|_| f.sync_all())
        .map_err(|e| write_error(dest, &e))?;
    if let Some(m) = existing {
        // Keep the permissions of the file being replaced.
        let _ = std::fs::set_permissions(&tmp, m.permissions());
    }
    Ok(staged)
}

/// Puts every staged file in place: the renames first, then the direct writes.
pub fn commit(mut files: Vec<Staged>) -> CliResult<()> {
    files.sort_by_key(|s| matches!(s.kind, Kind::Direct { .. }));
    for s in &mut files {
        match &s.kind {
            Kind::Rename { tmp } => {
                std::fs::rename(tmp, &s.dest).map_err(|e| write_error(&s.shown, &e))?;
            }
            Kind::Direct { bytes } => {
                let mut f = std::fs::OpenOptions::new()
                    .write(true)
                    .open(&s.dest)
                    .map_err(|e| write_error(&s.shown, &e))?;
                f.write_all(bytes)
                    .and_then(|_| f.flush())
                    .map_err(|e| write_error(&s.shown, &e))?;
            }
        }
        s.done = true;
    }
    Ok(())
}

/// Writes all `(path, bytes)` pairs, or none of the regular files when any cannot be staged.
pub fn write_all_or_nothing(files: &[(PathBuf, Vec<u8>)]) -> CliResult<()> {
    let mut staged = Vec::with_capacity(files.len());
    for (p, b) in files {
        staged.push(stage(p, b)?);
    }
    commit(staged)
}

/// PNG bytes of an RGB image.
pub fn png_bytes(img: &image::RgbImage, path: &Path) -> CliResult<Vec<u8>> {
    let mut buf = std::io::Cursor::new(Vec::new());
    img.write_to(&mut buf, image::ImageFormat::Png)
        .map_err(|e| CliError::file(path, format!("cannot encode PNG: {e}")))?;
    Ok(buf.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("dispick-cli-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn nothing_is_written_when_one_output_fails() {
        let dir = tmp("out");
        let good = dir.join("a.json");
        let bad = dir.join("no-such-folder").join("b.png");
        let e = write_all_or_nothing(&[(good.clone(), b"{}".to_vec()), (bad, vec![1])]);
        assert!(e.is_err());
        assert!(!good.exists());
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count(),
            0,
            "temporary left behind"
        );
        write_all_or_nothing(&[(good.clone(), b"{}".to_vec())]).unwrap();
        assert_eq!(std::fs::read(&good).unwrap(), b"{}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn symlinks_are_followed_not_replaced() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tmp("link");
        let real = dir.join("real.json");
        std::fs::write(&real, b"old").unwrap();
        std::fs::set_permissions(&real, std::fs::Permissions::from_mode(0o600)).unwrap();
        let link = dir.join("link.json");
        std::os::unix::fs::symlink("real.json", &link).unwrap();
        write_all_or_nothing(&[(link.clone(), b"new".to_vec())]).unwrap();
        assert!(
            std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(std::fs::read(&real).unwrap(), b"new");
        let mode = std::fs::metadata(&real).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o600, "permissions of the replaced file are kept");
        // A dangling link creates its target.
        let dangling = dir.join("dangling.json");
        std::os::unix::fs::symlink("made.json", &dangling).unwrap();
        write_all_or_nothing(&[(dangling.clone(), b"x".to_vec())]).unwrap();
        assert_eq!(std::fs::read(dir.join("made.json")).unwrap(), b"x");
        assert!(
            std::fs::symlink_metadata(&dangling)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        // A loop is an error, not a hang.
        let (a, b) = (dir.join("a"), dir.join("b"));
        std::os::unix::fs::symlink("b", &a).unwrap();
        std::os::unix::fs::symlink("a", &b).unwrap();
        let e = write_all_or_nothing(&[(a, b"x".to_vec())]).unwrap_err();
        assert!(e.one_line().contains("symbolic links"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn devices_are_written_into_not_replaced() {
        // /dev/null stays a device; /dev/full reports the error of the write.
        write_all_or_nothing(&[(PathBuf::from("/dev/null"), b"{}".to_vec())]).unwrap();
        let m = std::fs::metadata("/dev/null").unwrap();
        assert!(!m.is_file());
        if Path::new("/dev/full").exists() {
            let e =
                write_all_or_nothing(&[(PathBuf::from("/dev/full"), b"{}".to_vec())]).unwrap_err();
            assert!(e.one_line().starts_with("/dev/full: cannot write"), "{e}");
            assert!(!std::fs::metadata("/dev/full").unwrap().is_file());
        }
    }

    #[test]
    fn outputs_that_are_inputs_or_repeated_are_refused() {
        let dir = tmp("ids");
        let input = dir.join("camera.json");
        std::fs::write(&input, b"{}").unwrap();
        let x = dir.join("x.png");
        let spelled = dir.join(".").join("x.png");
        let e = check_outputs(&[("--json", &x), ("--overlay", &spelled)], &[]).unwrap_err();
        assert!(e.one_line().starts_with("--overlay:"), "{e}");
        let e = check_outputs(&[("--json", &input)], &[&input]).unwrap_err();
        assert!(
            e.one_line().contains("refusing to overwrite an input"),
            "{e}"
        );
        let link = dir.join("link");
        std::os::unix::fs::symlink(&input, &link).unwrap();
        assert!(check_outputs(&[("--json", &link)], &[&input]).is_err());
        let hard = dir.join("hard.json");
        std::fs::hard_link(&input, &hard).unwrap();
        assert!(check_outputs(&[("--json", &hard)], &[&input]).is_err());
        check_outputs(
            &[("--json", &x), ("--overlay", &dir.join("y.png"))],
            &[&input],
        )
        .unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
