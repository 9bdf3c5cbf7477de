//! Files written whole or not at all: a temporary file in the same folder,
//! flushed and fsynced, then renamed over the target; and the all-or-nothing
//! write of several files (a render and its AOV sidecar).

use super::ImageError;
use super::error::write_err;
use std::fmt::Display;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Counter making temporary file names unique within the process.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Removes the temporary file on drop unless disarmed (covers errors and
/// panics inside the writer callback).
struct TempGuard {
    path: PathBuf,
    armed: bool,
}

impl Drop for TempGuard {
    fn drop(&mut self) {
        if self.armed {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// Writes a file atomically: `write` fills a new temporary file
/// `.NAME.tmp-PID-N` in the same directory as `path`, which is then flushed,
/// fsynced and renamed over `path` (the directory is fsynced too, best
/// effort). If anything fails, the temporary file is removed, an existing
/// `path` is left untouched and a [`ImageError::Write`] naming `path` is
/// returned (the callback's error is formatted with `Display`).
///
/// The writer is seekable (`&mut BufWriter<File>: Write + Seek`), so
/// encoders that need `Seek` (EXR) can use it.
///
/// ```no_run
/// use std::io::Write;
/// dofray::io::atomic::write_atomic(std::path::Path::new("out/plot.svg"), |w| {
///     w.write_all(b"<svg/>")
/// })?;
/// # Ok::<(), dofray::io::ImageError>(())
/// ```
pub fn write_atomic<E, F>(path: &Path, write: F) -> Result<(), ImageError>
where
    E: Display,
    F: FnOnce(&mut BufWriter<File>) -> Result<(), E>,
{
    write_pending(path, write)?.commit()
}

/// A file written whole to its temporary name, not yet renamed over its
/// target ([`write_pending`]); dropped without [`PendingFile::commit`], the
/// temporary file is removed and the target left as it was.
pub struct PendingFile {
    guard: TempGuard,
    target: PathBuf,
    dir: PathBuf,
}

impl PendingFile {
    /// Renames the temporary file over the target (atomic on one file
    /// system) and fsyncs the folder (best effort).
    pub fn commit(mut self) -> Result<(), ImageError> {
        std::fs::rename(&self.guard.path, &self.target)
            .map_err(|e| write_err(&self.target, e.to_string()))?;
        self.guard.armed = false;
        #[cfg(unix)]
        if let Ok(dir) = File::open(&self.dir) {
            let _ = dir.sync_all();
        }
        Ok(())
    }
}

/// The first half of [`write_atomic`]: fills, flushes and fsyncs the
/// temporary file, and hands it back uncommitted, so that several files can
/// all be written before any of them replaces what the user had.
pub fn write_pending<E, F>(path: &Path, write: F) -> Result<PendingFile, ImageError>
where
    E: Display,
    F: FnOnce(&mut BufWriter<File>) -> Result<(), E>,
{
    let file_name = path
        .file_name()
        .ok_or_else(|| write_err(path, "path has no file name"))?;
    let dir = match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    };

    // Create a fresh temporary file (create_new: never reuse or clobber).
    let (temp_path, file) = {
        let mut attempt = 0;
        loop {
            let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
            let mut temp_name = std::ffi::OsString::from(".");
            temp_name.push(file_name);
            temp_name.push(format!(".tmp-{}-{n}", std::process::id()));
            let temp_path = dir.join(temp_name);
            match File::options()
                .write(true)
                .create_new(true)
                .open(&temp_path)
            {
                Ok(file) => break (temp_path, file),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && attempt < 100 => {
                    attempt += 1;
                }
                Err(e) => {
                    return Err(write_err(
                        path,
                        format!("cannot create temporary file in '{}': {e}", dir.display()),
                    ));
                }
            }
        }
    };
    let guard = TempGuard {
        path: temp_path,
        armed: true,
    };

    let mut writer = BufWriter::new(file);
    write(&mut writer).map_err(|e| write_err(path, e.to_string()))?;
    let file = writer
        .into_inner()
        .map_err(|e| write_err(path, e.error().to_string()))?;
    file.sync_all()
        .map_err(|e| write_err(path, e.to_string()))?;
    drop(file);
    Ok(PendingFile {
        guard,
        target: path.to_path_buf(),
        dir: dir.to_path_buf(),
    })
}

/// Renames every pending file over its target, the first file (the main
/// image) last, once all of them are written (see
/// [`crate::io::image::write_outputs`]). A target that has become a folder
/// meanwhile is an error before anything is renamed.
pub fn commit_all(pending: Vec<PendingFile>) -> Result<(), ImageError> {
    if let Some(p) = pending.iter().find(|p| p.target.is_dir()) {
        return Err(write_err(&p.target, "is a folder, not a file name"));
    }
    for p in pending.into_iter().rev() {
        p.commit()?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::test_util::{temp_leftovers, test_dir};
    use std::io::Write;

    #[test]
    fn failed_callback_leaves_the_target_and_no_temporary_file() {
        let dir = test_dir("atomic-callback");
        let path = dir.join("keep.png");
        std::fs::write(&path, b"precious").unwrap();
        let err = write_atomic(&path, |w| {
            w.write_all(b"partial")?;
            Err::<(), _>(std::io::Error::other("simulated failure"))
        })
        .unwrap_err();
        assert!(err.to_string().contains("simulated failure"));
        assert_eq!(std::fs::read(&path).unwrap(), b"precious");
        assert!(
            temp_leftovers(&dir).is_empty(),
            "{:?}",
            temp_leftovers(&dir)
        );
        // A successful write replaces the file.
        write_atomic(&path, |w| w.write_all(b"new")).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
        write_atomic(&dir.join("plot.txt"), |w| w.write_all(b"hello")).unwrap();
        assert_eq!(std::fs::read(dir.join("plot.txt")).unwrap(), b"hello");
        assert!(temp_leftovers(&dir).is_empty());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn write_atomic_rejects_paths_without_file_name() {
        for path in ["/", "..", "a/.."] {
            assert!(matches!(
                write_atomic(Path::new(path), |w| w.write_all(b"x")),
                Err(ImageError::Write { .. })
            ));
        }
    }
}
