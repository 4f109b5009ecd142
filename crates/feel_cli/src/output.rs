//! Outputs that are never left half-written and never silently replaced.
//!
//! A [`Partial`] is written under a temporary name beside its final path —
//! `.NAME.partial`, created exclusively, so a second feel writing the same
//! output at the same time is refused — and renamed into place only when it
//! is complete. If the command fails (a full disk, bad input found late) the
//! temporary is removed and the final path is untouched. An existing output
//! is replaced only with `--force`.
//!
//! Recordings are the exception: a recorder writes its file in place, chunk
//! by chunk, so that a recorder that is killed leaves every completed
//! contact under the real name; [`feel_log::SessionWriter`] locks the file
//! so that a second recorder is refused instead.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

/// `-`: the output goes to standard output.
pub fn is_stdout(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// Refuses an existing `path` unless `force`.
pub fn refuse_existing(path: &Path, force: bool) -> Result<()> {
    if path.exists() && !force {
        bail!("{} exists; give --force to replace it", path.display());
    }
    Ok(())
}

/// A file or folder being written under a temporary name.
pub struct Partial {
    target: PathBuf,
    temporary: PathBuf,
    folder: bool,
    committed: bool,
}

impl Partial {
    fn start(target: &Path, folder: bool) -> Result<Partial> {
        let name = target
            .file_name()
            .with_context(|| format!("{}: not a file or folder name", target.display()))?
            .to_string_lossy()
            .into_owned();
        let parent = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent).with_context(|| format!("creating {}", parent.display()))?;
        let temporary = parent.join(format!(".{name}.partial"));
        let created = if folder {
            std::fs::create_dir(&temporary)
        } else {
            std::fs::OpenOptions::new().write(true).create_new(true).open(&temporary).map(|_| ())
        };
        match created {
            Ok(()) => Ok(Partial { target: target.to_path_buf(), temporary, folder, committed: false }),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => bail!(
                "{} is being written by another feel (its temporary {} exists; if no feel is running, a previous one \
                 was stopped: remove it)",
                target.display(),
                temporary.display()
            ),
            Err(e) => Err(e).with_context(|| format!("creating {}", temporary.display())),
        }
    }

    /// A file at `target`, written under a temporary name.
    pub fn new(target: &Path) -> Result<Partial> {
        Partial::start(target, false)
    }

    /// A folder at `target`, written under a temporary name.
    pub fn folder(target: &Path) -> Result<Partial> {
        Partial::start(target, true)
    }

    /// Where to write.
    pub fn path(&self) -> &Path {
        &self.temporary
    }

    /// Moves the finished output into place (replacing what was there, which
    /// the caller has allowed).
    pub fn commit(mut self) -> Result<()> {
        if self.folder && self.target.is_dir() {
            std::fs::remove_dir_all(&self.target)
                .with_context(|| format!("replacing {}", self.target.display()))?;
        }
        std::fs::rename(&self.temporary, &self.target)
            .with_context(|| format!("moving {} to {}", self.temporary.display(), self.target.display()))?;
        self.committed = true;
        Ok(())
    }
}

impl Drop for Partial {
    fn drop(&mut self) {
        if !self.committed {
            let _ = if self.folder {
                std::fs::remove_dir_all(&self.temporary)
            } else {
                std::fs::remove_file(&self.temporary)
            };
        }
    }
}

/// feel's git commit, when it was built from a checkout (else empty).
pub const GIT_COMMIT: &str = env!("FEEL_GIT_COMMIT");

/// A path as results record it: relative to the current folder when it lies
/// below it (results then name `recordings/box1/…`, not a machine's absolute
/// path), else as given.
pub fn shown_path(path: &Path) -> String {
    let relative = std::env::current_dir().ok().and_then(|cwd| {
        let absolute = if path.is_absolute() { path.to_path_buf() } else { cwd.join(path) };
        absolute.strip_prefix(&cwd).ok().map(Path::to_path_buf)
    });
    relative.filter(|r| !r.as_os_str().is_empty()).unwrap_or_else(|| path.to_path_buf()).display().to_string()
}
