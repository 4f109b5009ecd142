//! Project chores: `cargo xtask <task>`.

mod calibrate;

use std::process::ExitCode;

const USAGE: &str = "usage: cargo xtask <task>

tasks:
  calibrate [SEED]     is the simulator in the paper's regime? (single-contact error, contacts to 0.99)
";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("calibrate") => calibrate::run(&args[1..]),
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
