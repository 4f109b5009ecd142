//! `cargo xtask recordings [--check]`: the reference data set, 6 objects × 10
//! sessions on the default simulator (seed 1), in `recordings/`. With
//! `--check`, regenerates into a temporary folder and proves every committed
//! file is byte-identical.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use feel_log::WriterOptions;
use feel_record::{RecordOptions, SessionLabel, record_session};
use feel_rig::OBJECT_NAMES;
use feel_sim::{SimOptions, SimRig};

/// Sessions per object in the reference set.
pub const SESSIONS: u32 = 10;
/// Seed of the reference set.
pub const SEED: u64 = 1;
/// zstd level of the committed files (they stay in history: keep them small).
pub const COMPRESSION_LEVEL: u32 = 19;

/// Relative path of one reference recording.
pub fn relative_path(object: &str, session: u32) -> PathBuf {
    Path::new(object).join(format!("session-{session:02}.mcap"))
}

/// Writes the whole set below `root`, two sessions at a time.
pub fn write_set(root: &Path) -> Result<Vec<PathBuf>, String> {
    let jobs: Vec<(&str, u32)> =
        OBJECT_NAMES.iter().flat_map(|&o| (1..=SESSIONS).map(move |s| (o, s))).collect();
    let next = AtomicUsize::new(0);
    let errors = Mutex::new(Vec::new());
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get()).min(4);
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| {
                while let Some(&(object, session)) = jobs.get(next.fetch_add(1, Ordering::Relaxed)) {
                    if let Err(e) = write_one(root, object, session) {
                        errors.lock().map(|mut v| v.push(e)).ok();
                    }
                }
            });
        }
    });
    let errors = errors.into_inner().unwrap_or_default();
    if !errors.is_empty() {
        return Err(errors.join("\n"));
    }
    Ok(jobs.iter().map(|&(o, s)| relative_path(o, s)).collect())
}

fn write_one(root: &Path, object: &str, session: u32) -> Result<(), String> {
    let path = root.join(relative_path(object, session));
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).map_err(|e| format!("{}: {e}", parent.display()))?;
    }
    let mut rig = SimRig::new(object, session, SEED, SimOptions::default()).map_err(|e| e.to_string())?;
    let label = SessionLabel { object: object.into(), session, seed: SEED };
    let options = RecordOptions {
        writer: WriterOptions { compression_level: COMPRESSION_LEVEL, ..WriterOptions::default() },
        ..RecordOptions::default()
    };
    record_session(&mut rig, &label, &options, &path, &mut |_, _| {}).map_err(|e| e.to_string())?;
    Ok(())
}

pub fn run(root: &Path, args: &[String]) -> Result<(), String> {
    let committed = root.join("recordings");
    match args.first().map(String::as_str) {
        None => {
            let files = write_set(&committed)?;
            let bytes: u64 =
                files.iter().filter_map(|f| std::fs::metadata(committed.join(f)).ok()).map(|m| m.len()).sum();
            println!(
                "wrote {} recordings to {} ({:.1} MiB)",
                files.len(),
                committed.display(),
                bytes as f64 / (1024.0 * 1024.0)
            );
            Ok(())
        }
        Some("--check") => {
            let scratch = std::env::temp_dir().join(format!("feel-recordings-check-{}", std::process::id()));
            let files = write_set(&scratch)?;
            let mut differ = Vec::new();
            for file in &files {
                let fresh = std::fs::read(scratch.join(file)).map_err(|e| e.to_string())?;
                match std::fs::read(committed.join(file)) {
                    Ok(old) if old == fresh => {}
                    Ok(_) => differ.push(format!("{} differs from a fresh regeneration", file.display())),
                    Err(e) => differ.push(format!("{}: {e}", file.display())),
                }
            }
            std::fs::remove_dir_all(&scratch).ok();
            if differ.is_empty() {
                println!("recordings: all {} files regenerate byte-identically", files.len());
                Ok(())
            } else {
                Err(format!("recordings --check:\n  {}", differ.join("\n  ")))
            }
        }
        Some(other) => Err(format!("recordings: unknown argument '{other}'")),
    }
}
