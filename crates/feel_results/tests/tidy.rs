//! Every file feel writes has one crate that writes and reads it: for its
//! own result formats that is this crate, so no other crate's code names a
//! live session's metadata key or a results file by a string of its own.

use std::path::{Path, PathBuf};

/// The names other crates reach through this crate's constants.
fn owned_literals() -> Vec<String> {
    let mut names: Vec<&str> = feel_results::live::KEYS.to_vec();
    names.extend([
        feel_results::run::RUN_JSON,
        feel_results::replay::EPISODES,
        feel_results::replay::STEPS,
        feel_results::replay::INTERESTINGNESS,
        feel_results::replay::VISITS,
        feel_results::convert::MANIFEST,
        feel_results::study::STUDY_JSON,
        feel_results::study::STUDY_PARQUET,
        feel_results::study::STUDY_CSV,
    ]);
    names.into_iter().map(|n| format!("\"{n}\"")).collect()
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    let mut entries: Vec<PathBuf> = entries.flatten().map(|e| e.path()).collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The library code of a source file: what comes before its unit tests.
fn code(text: &str) -> &str {
    text.find("#[cfg(test)]").map_or(text, |at| text.split_at(at).0)
}

#[test]
fn no_other_crate_spells_a_result_format_name() {
    let crates = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let literals = owned_literals();
    let mut files = Vec::new();
    let mut found = Vec::new();
    for entry in std::fs::read_dir(&crates).expect("the crates folder").flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if name == "feel_results" {
            continue;
        }
        rust_files(&entry.path().join("src"), &mut files);
    }
    assert!(files.len() > 50, "only {} source files found under {}", files.len(), crates.display());
    for file in &files {
        let text = std::fs::read_to_string(file).expect("a source file");
        for (n, line) in code(&text).lines().enumerate() {
            if line.trim_start().starts_with("//") {
                continue;
            }
            for literal in &literals {
                if line.contains(literal.as_str()) {
                    found.push(format!("{}:{}: {literal}", file.display(), n + 1));
                }
            }
        }
    }
    assert!(found.is_empty(), "use feel_results' constants instead:\n{}", found.join("\n"));
}

#[test]
fn the_check_sees_a_planted_name() {
    // The scan above would be blind if `code` or the literals were wrong.
    let planted = "fn f() { let _ = dir.join(\"run.json\"); }\n#[cfg(test)]\nmod tests {}";
    let literals = owned_literals();
    assert!(literals.iter().any(|l| code(planted).contains(l.as_str())));
    assert!(
        !literals.iter().any(|l| code("#[cfg(test)]\nfn g() { \"explore.policy\" }").contains(l.as_str()))
    );
}
