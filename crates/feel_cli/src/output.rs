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

/// The file every output folder feel writes holds: `--force` replaces a
/// folder only if it has one, so it never deletes a folder of the user's.
pub const FOLDER_MARK: &str = ".feel-output";

/// Refuses an existing `path` unless `force`, and even with `force` a folder
/// feel did not write.
pub fn refuse_existing(path: &Path, force: bool) -> Result<()> {
    let Ok(meta) = std::fs::symlink_metadata(path) else { return Ok(()) };
    if !force {
        bail!("{} exists; give --force to replace it", path.display());
    }
    if meta.is_dir() && !path.join(FOLDER_MARK).is_file() {
        bail!(
            "{} is a folder feel did not write (it has no {FOLDER_MARK}): --force replaces only feel's own output \
             folders; choose another output, or remove it yourself",
            path.display()
        );
    }
    Ok(())
}

/// Refuses an output that is one of the command's inputs or holds one:
/// replacing it would delete what is being read.
pub fn refuse_inputs<P: AsRef<Path>>(out: &Path, inputs: &[P]) -> Result<()> {
    let Ok(out_at) = std::fs::canonicalize(out) else { return Ok(()) };
    for input in inputs {
        let input = input.as_ref();
        if let Ok(at) = std::fs::canonicalize(input) {
            if at == out_at {
                bail!("{} is both an input and the output; choose another output", input.display());
            }
            if at.starts_with(&out_at) {
                bail!(
                    "the output {} holds the input {}: replacing it would delete it; choose another output",
                    out.display(),
                    input.display()
                );
            }
        }
    }
    Ok(())
}

/// A process as `pid start-time` (the start time in clock ticks since boot,
/// from `/proc`, so a reused pid is told apart); `None` where `/proc` is not.
fn process_identity(pid: u32) -> Option<String> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The fields after the command name, which is in parentheses.
    let fields: Vec<&str> = stat.rsplit_once(')')?.1.split_whitespace().collect();
    Some(format!("{pid} {}", fields.get(19)?))
}

/// True if the owner file names a process that is no longer running (or
/// another process now has its pid). Without an owner file, or where
/// processes cannot be looked up, the owner is taken to be alive.
fn owner_is_gone(owner: &Path) -> bool {
    let Ok(text) = std::fs::read_to_string(owner) else { return false };
    let Some(pid) = text.split_whitespace().next().and_then(|p| p.parse::<u32>().ok()) else { return false };
    if !Path::new("/proc/self/stat").exists() {
        return false;
    }
    process_identity(pid).is_none_or(|now| now != text.trim())
}

/// Writes `bytes` to a file that must not exist yet (`O_EXCL`: never
/// through a link planted at `path`).
fn create_new(path: &Path, bytes: &[u8]) -> Result<()> {
    use std::io::Write;
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)
        .and_then(|mut file| file.write_all(bytes))
        .with_context(|| format!("creating {}", path.display()))
}

/// A file or folder being written under a temporary name.
pub struct Partial {
    target: PathBuf,
    temporary: PathBuf,
    /// Names the process writing it (pid and start time), so a temporary
    /// left by a killed feel is recognised and replaced.
    owner: PathBuf,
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
        let owner = parent.join(format!(".{name}.partial.owner"));
        let create = || {
            if folder {
                std::fs::create_dir(&temporary)
            } else {
                std::fs::OpenOptions::new().write(true).create_new(true).open(&temporary).map(|_| ())
            }
        };
        let mut created = create();
        // Left by a feel that was killed: its owner is no longer running.
        if created.as_ref().is_err_and(|e| e.kind() == std::io::ErrorKind::AlreadyExists)
            && owner_is_gone(&owner)
        {
            let _ = if temporary.is_dir() {
                std::fs::remove_dir_all(&temporary)
            } else {
                std::fs::remove_file(&temporary)
            };
            created = create();
        }
        match created {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => bail!(
                "{} is being written by another feel (its temporary {} exists; if no feel is running, a previous one \
                 was stopped: remove it)",
                target.display(),
                temporary.display()
            ),
            Err(e) => return Err(e).with_context(|| format!("creating {}", temporary.display())),
        }
        // Ours from here: dropped on any failure below, it removes itself.
        let partial = Partial { target: target.to_path_buf(), temporary, owner, folder, committed: false };
        // The owner file, created afresh (a stale one, or a link planted in
        // its place, is removed, not followed).
        let _ = std::fs::remove_file(&partial.owner);
        let identity = process_identity(std::process::id()).unwrap_or_default();
        create_new(&partial.owner, identity.as_bytes())?;
        if folder {
            let mark = partial.temporary.join(FOLDER_MARK);
            create_new(&mark, format!("written by feel {}\n", env!("CARGO_PKG_VERSION")).as_bytes())?;
        }
        Ok(partial)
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
        let _ = std::fs::remove_file(&self.owner);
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
            let _ = std::fs::remove_file(&self.owner);
        }
    }
}

/// feel's git commit, when it was built from a checkout (else empty).
pub const GIT_COMMIT: &str = env!("FEEL_GIT_COMMIT");
