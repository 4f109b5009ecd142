//! The check that `feel` without the viewer (what `cargo xtask reproduce`
//! builds) and the full `feel` resolve every shared package with the same
//! features, so building the second after the first compiles only what the
//! viewer adds. `crates/feel_unify` makes it so; this says when it no longer
//! does.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::process::Command;

/// Package (with what it is built for) → its features. `cargo tree` can
/// show one package with fewer features on some paths than others: the
/// union is what is compiled.
type Features = BTreeMap<String, BTreeSet<String>>;

/// `cargo tree`'s packages and features for `feel_cli` with `extra` flags,
/// each package named with what it is built for ("for build scripts and
/// proc-macros" or the target): the two are resolved apart.
fn tree(root: &Path, extra: &[&str]) -> Result<Features, String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let output = Command::new(cargo)
        .args([
            "tree",
            "--quiet",
            "-p",
            "feel_cli",
            "-e",
            "normal,build",
            "--prefix",
            "indent",
            "-f",
            "{p}|{f}",
        ])
        .args(extra)
        .current_dir(root)
        .output()
        .map_err(|e| format!("cargo tree: cannot start: {e}"))?;
    if !output.status.success() {
        return Err(format!("cargo tree failed: {}", String::from_utf8_lossy(&output.stderr)));
    }
    Ok(parse_tree(&String::from_utf8_lossy(&output.stdout)))
}

/// Reads `cargo tree --prefix indent` (four columns a level): a package is
/// built for the host when it is a proc-macro, sits under a
/// `[build-dependencies]` heading, or under such a package.
fn parse_tree(text: &str) -> Features {
    let mut features = Features::new();
    // Per level: whether the package there is built for the host.
    let mut host_at: Vec<bool> = Vec::new();
    // The level whose packages are build-dependencies (until a shallower line).
    let mut build_section: Option<usize> = None;
    for line in text.lines() {
        let Some(column) = line.chars().position(|c| c.is_alphanumeric() || c == '[') else {
            continue;
        };
        let level = column / 4;
        let entry: String = line.chars().skip(column).collect();
        if entry.starts_with("[build-dependencies]") {
            // The heading sits one level left of the packages under it.
            build_section = Some(level + 1);
            continue;
        }
        if build_section.is_some_and(|b| level < b) {
            build_section = None;
        }
        let proc_macro = entry.contains(" (proc-macro)");
        let parent_host = level > 0 && host_at.get(level - 1).copied().unwrap_or(false);
        let host = proc_macro || parent_host || build_section == Some(level);
        host_at.truncate(level);
        host_at.push(host);
        let entry = entry.replace(" (*)", "").replace(" (proc-macro)", "");
        if let Some((package, set)) = entry.split_once('|') {
            let kind = if host { "for build scripts and proc-macros" } else { "for the target" };
            let all = features.entry(format!("{package} {kind}")).or_default();
            all.extend(set.split(',').filter(|f| !f.is_empty()).map(str::to_string));
        }
    }
    features
}

/// Packages in both builds whose features differ, with both sets.
fn differences(without: &Features, with: &Features) -> Vec<String> {
    without
        .iter()
        .filter(|(package, _)| !package.starts_with("feel_cli "))
        .filter_map(|(package, sets)| {
            let other = with.get(package)?;
            (sets != other).then(|| {
                let show = |s: &BTreeSet<String>| s.iter().cloned().collect::<Vec<_>>().join(",");
                format!("  {package}: without the viewer [{}], with it [{}]", show(sets), show(other))
            })
        })
        .collect()
}

/// Fails naming every shared package whose features differ between the two
/// builds, for the target and for build scripts and proc-macros alike.
pub fn check(root: &Path) -> Result<(), String> {
    eprintln!("ci: one build (feel without the viewer and the full feel share every compiled package)");
    let found = differences(&tree(root, &["--no-default-features"])?, &tree(root, &[])?);
    if found.is_empty() {
        return Ok(());
    }
    Err(format!(
        "building the full feel after `cargo xtask reproduce` would compile these again; add their features to crates/feel_unify/Cargo.toml:\n{}",
        found.join("\n")
    ))
}

/// A compiled unit: package, target kind, features, and whether it is
/// built for the host (build scripts, proc-macros and their dependencies).
type Unit = (String, String, String, bool);

/// Runs `cargo build --release -p feel_cli` with `extra` into `dir`, for the
/// host's target given explicitly (so host and target units land in
/// separate folders); returns each unit compiled (`fresh` false) or reused,
/// and the seconds it took.
fn build_units(
    root: &Path,
    dir: &Path,
    triple: &str,
    extra: &[&str],
) -> Result<(Vec<(Unit, bool)>, f64), String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let started = std::time::Instant::now();
    let output = Command::new(cargo)
        .args(["build", "--release", "-p", "feel_cli", "--message-format=json", "--target", triple])
        .args(extra)
        .env("CARGO_TARGET_DIR", dir)
        .current_dir(root)
        .output()
        .map_err(|e| format!("cargo build: cannot start: {e}"))?;
    if !output.status.success() {
        return Err(format!("cargo build {extra:?} failed: {}", String::from_utf8_lossy(&output.stderr)));
    }
    let target_dir = dir.join(triple);
    let mut units = Vec::new();
    for line in String::from_utf8_lossy(&output.stdout).lines() {
        let Ok(m) = serde_json::from_str::<serde_json::Value>(line) else { continue };
        if m["reason"] != "compiler-artifact" {
            continue;
        }
        let text = |v: &serde_json::Value| v.as_str().unwrap_or_default().to_string();
        let features: Vec<String> = m["features"].as_array().into_iter().flatten().map(text).collect();
        let host = m["filenames"]
            .as_array()
            .into_iter()
            .flatten()
            .all(|f| !Path::new(f.as_str().unwrap_or_default()).starts_with(&target_dir));
        let unit = (text(&m["package_id"]), text(&m["target"]["kind"][0]), features.join(","), host);
        units.push((unit, m["fresh"].as_bool().unwrap_or(false)));
    }
    Ok((units, started.elapsed().as_secs_f64()))
}

/// `cargo xtask unify --build DIR`: builds feel without the viewer, then the
/// full feel, in DIR, and names every unit the second build compiled that
/// the first had built alike (same package, kind, features, host or
/// target): what compiling a crate twice means.
pub fn build_check(root: &Path, dir: &Path) -> Result<(), String> {
    let rustc = Command::new("rustc").arg("-vV").output().map_err(|e| format!("rustc -vV: {e}"))?;
    let info = String::from_utf8_lossy(&rustc.stdout).into_owned();
    let triple =
        info.lines().find_map(|l| l.strip_prefix("host: ")).ok_or("rustc -vV names no host")?.to_string();
    eprintln!("unify: building feel without the viewer into {}", dir.display());
    let (first, first_secs) = build_units(root, dir, &triple, &["--no-default-features"])?;
    eprintln!("unify: then the full feel");
    let (second, second_secs) = build_units(root, dir, &triple, &[])?;
    let built: BTreeSet<&Unit> = first.iter().map(|(u, _)| u).collect();
    let compiled: Vec<&Unit> = second.iter().filter(|(_, fresh)| !fresh).map(|(u, _)| u).collect();
    let twice: Vec<&&Unit> = compiled.iter().filter(|u| built.contains(**u)).collect();
    println!(
        "without the viewer: {} units, {first_secs:.0} s; the full feel after it: {} units compiled ({} reused), {second_secs:.0} s",
        first.len(),
        compiled.len(),
        second.len() - compiled.len()
    );
    // feel_cli itself gains the viewer: it is compiled again by design.
    let twice: Vec<&&Unit> = twice.into_iter().filter(|u| !u.0.contains("feel_cli")).collect();
    if twice.is_empty() {
        println!("no unit of the first build was compiled again");
        return Ok(());
    }
    for (package, kind, features, host) in &twice {
        println!(
            "  compiled twice: {package} {kind} [{features}]{}",
            if *host { " (for the host)" } else { "" }
        );
    }
    Err(format!("{} units compiled twice", twice.len()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn features(rows: &[(&str, &str)]) -> Features {
        let mut f = Features::new();
        for (p, s) in rows {
            f.entry((*p).to_string()).or_default().extend(s.split(',').map(str::to_string));
        }
        f
    }

    #[test]
    fn a_feature_only_the_viewer_adds_is_named() {
        let without = features(&[("serde v1.0.0", "derive,std"), ("feel_cli v0.1.0 for the target", "")]);
        let with = features(&[
            ("serde v1.0.0", "derive,rc,std"),
            ("feel_cli v0.1.0 for the target", "default,view"),
        ]);
        let found = differences(&without, &with);
        assert_eq!(found.len(), 1, "{found:?}");
        assert!(found[0].contains("serde v1.0.0") && found[0].contains("derive,rc,std"), "{found:?}");
    }

    #[test]
    fn build_dependencies_and_proc_macros_are_told_apart() {
        let text = "feel_cli v0.1.0|\n├── serde v1.0.0|std\n│   └── serde_derive v1.0.0 (proc-macro)|default\n│       └── syn v2.0.0|full\n│   [build-dependencies]\n│   └── cc v1.0.0|\n│       └── shlex v1.0.0|std\n└── shlex v1.0.0|default\n";
        let f = parse_tree(text);
        let kinds: Vec<&str> = f.keys().map(String::as_str).collect();
        assert_eq!(
            kinds,
            [
                "cc v1.0.0 for build scripts and proc-macros",
                "feel_cli v0.1.0 for the target",
                "serde v1.0.0 for the target",
                "serde_derive v1.0.0 for build scripts and proc-macros",
                "shlex v1.0.0 for build scripts and proc-macros",
                "shlex v1.0.0 for the target",
                "syn v2.0.0 for build scripts and proc-macros",
            ]
        );
        assert_eq!(f["shlex v1.0.0 for the target"], BTreeSet::from(["default".to_string()]));
        assert_eq!(f["shlex v1.0.0 for build scripts and proc-macros"], BTreeSet::from(["std".to_string()]));
    }

    #[test]
    fn packages_only_the_viewer_builds_are_not_differences() {
        let without = features(&[("serde v1.0.0", "std")]);
        let with = features(&[("serde v1.0.0", "std"), ("rerun v0.36.3", "sdk")]);
        assert!(differences(&without, &with).is_empty());
    }
}
