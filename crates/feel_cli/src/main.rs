//! `feel`: active tactile object recognition with a robotic hand, built
//! around recordings.
//!
//! Exit codes: 0 ok, 1 error, 2 usage, 3 completed with data loss (a
//! recording that was read only in part).

mod info;
mod record;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Active tactile object recognition with a robotic hand, built around recordings.
#[derive(Parser)]
#[command(name = "feel", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Drive a rig through one session of the exploration protocol and write it to MCAP.
    Record(record::RecordArgs),
    /// Print what recordings hold: object, session, contacts, channels, problems.
    Info(info::InfoArgs),
}

/// Outcome of a command that ran to the end.
pub enum Outcome {
    /// Everything as expected.
    Ok,
    /// Done, but some input was read only in part.
    DataLoss,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Record(args) => record::run(args),
        Command::Info(args) => info::run(args),
    };
    match result {
        Ok(Outcome::Ok) => ExitCode::SUCCESS,
        Ok(Outcome::DataLoss) => ExitCode::from(3),
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::from(1)
        }
    }
}
