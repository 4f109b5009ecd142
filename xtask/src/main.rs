//! Project chores: `cargo xtask <task>`.

mod bench;
mod calibrate;
mod ci;
mod recordings;
mod reproduce;
mod scaling;
mod unify;

use std::path::PathBuf;
use std::process::ExitCode;

const USAGE: &str = "usage: cargo xtask <task>

tasks:
  reproduce [DIR]      the paper's experiments: train, off-line replay of every policy, real-time batch on the simulator
  ci                   everything CI checks: fmt, clippy, recordings --check, third-party readers, tests
  recordings [--check] write the reference recordings (6 objects x 10 sessions) / prove they regenerate byte-identically
  bench [SECTION…]     throughput benchmarks (prints numbers); sections: record decode perception
                       sweep infogain replay ros2 commands readings study scaling
  unify [--build DIR]  feel without the viewer and the full feel compile every shared package alike
                       (--build: build both, release, into DIR and name every unit compiled twice)
  calibrate [k=v ...]  is the simulator in the paper's regime? (single-contact error, contacts to 0.99);
                       k=v overrides a sim parameter, seed=N the seed
";

fn workspace_root() -> PathBuf {
    let manifest = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    manifest.parent().map(PathBuf::from).unwrap_or(manifest)
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let root = workspace_root();
    let rest = args.get(1..).unwrap_or(&[]);
    let result = match args.first().map(String::as_str) {
        Some("ci") => ci::run(&root, rest),
        Some("recordings") => recordings::run(&root, rest),
        Some("reproduce") => reproduce::run(&root, rest),
        Some("bench") => bench::run(&root, rest),
        // One cell of `bench scaling`, in a process of its own.
        Some("bench-cell") => scaling::cell(&root, rest),
        Some("calibrate") => calibrate::run(rest),
        Some("unify") => match rest {
            [flag, dir] if flag == "--build" => unify::build_check(&root, std::path::Path::new(dir)),
            _ => unify::check(&root),
        },
        _ => {
            eprint!("{USAGE}");
            return ExitCode::from(2);
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask: {e}");
            ExitCode::FAILURE
        }
    }
}
