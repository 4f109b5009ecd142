//! Records the git commit feel is built from (when built from a checkout),
//! so results can name it, and links `feel` as a position-dependent
//! executable on Linux.

fn main() {
    let commit = std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_owned())
        .filter(|s| s.len() == 40 && s.bytes().all(|b| b.is_ascii_hexdigit()))
        .unwrap_or_default();
    println!("cargo:rustc-env=FEEL_GIT_COMMIT={commit}");
    // A position-independent `feel` spends its first milliseconds on
    // relocations: the loader rewrites about 120,000 pointers (the vtables
    // and tables of everything linked in, Parquet and the figures among
    // them), faulting in 2.4 MB of pages, before `main` runs. That was 4 of
    // the 6 ms `feel --version` took, and every command paid it. Linked at
    // a fixed address, the pointers are written at link time. The libraries,
    // heap and stack are still placed at random; `FEEL_PIE=1` keeps the
    // executable position-independent as well.
    println!("cargo:rerun-if-env-changed=FEEL_PIE");
    let os = std::env::var("CARGO_CFG_TARGET_OS").unwrap_or_default();
    let env = std::env::var("CARGO_CFG_TARGET_ENV").unwrap_or_default();
    if os == "linux" && env == "gnu" && std::env::var_os("FEEL_PIE").is_none_or(|v| v != "1") {
        println!("cargo:rustc-link-arg-bin=feel=-no-pie");
    }
    // Rebuild when HEAD moves (a commit, a checkout).
    for path in ["../../.git/HEAD", "../../.git/refs/heads"] {
        if std::path::Path::new(path).exists() {
            println!("cargo:rerun-if-changed={path}");
        }
    }
}
