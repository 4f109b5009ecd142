//! The one form every result gives a file's path in: replay's steps and
//! run.json, convert's tables and manifest.

use std::path::{Component, Path, PathBuf};

/// `path` as results record it: relative to the current folder when it lies
/// below it (`recordings/box1/session-06.mcap`, not a machine's absolute
/// path), else absolute; `.` and `..` are resolved by their names (links are
/// not followed). Two commands run in one folder name one file alike, so
/// their tables join on it.
pub fn shown_path(path: &Path) -> String {
    let Ok(cwd) = std::env::current_dir() else { return path.display().to_string() };
    shown_from(&cwd, path)
}

/// [`shown_path`] seen from the folder `cwd`.
pub fn shown_from(cwd: &Path, path: &Path) -> String {
    let absolute = normalise(&if path.is_absolute() { path.to_path_buf() } else { cwd.join(path) });
    match absolute.strip_prefix(normalise(cwd)) {
        Ok(relative) if !relative.as_os_str().is_empty() => relative.display().to_string(),
        _ => absolute.display().to_string(),
    }
}

/// `path` with `.` left out and each `..` taking away the name before it.
fn normalise(path: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for component in path.components() {
        match component {
            Component::CurDir => {}
            Component::ParentDir => {
                if !out.pop() {
                    out.push(component);
                }
            }
            other => out.push(other),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_below_the_folder_are_relative_and_others_absolute() {
        let cwd = Path::new("/lab/work");
        assert_eq!(
            shown_from(cwd, Path::new("recordings/box1/session-06.mcap")),
            "recordings/box1/session-06.mcap"
        );
        assert_eq!(shown_from(cwd, Path::new("./recordings/../recordings/box1")), "recordings/box1");
        assert_eq!(shown_from(cwd, Path::new("/lab/work/recordings/box1")), "recordings/box1");
        assert_eq!(shown_from(cwd, Path::new("../data/a.mcap")), "/lab/data/a.mcap");
        assert_eq!(shown_from(cwd, Path::new("/elsewhere/a.mcap")), "/elsewhere/a.mcap");
        assert_eq!(shown_from(cwd, Path::new(".")), "/lab/work");
    }
}
