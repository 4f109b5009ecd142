//! `feel`: active tactile object recognition with a robotic hand, built
//! around recordings.
//!
//! Exit codes: 0 ok, 1 error, 2 usage, 3 completed with data loss (a
//! recording that was read only in part).

// The arguments' doc comments are their `--help` text, where brackets mean
// optional parts (`NAME=[TOPIC:]JOINT`) and formulas index (`B[s][n]`), not
// links; escaping them would show the backslashes to users.
#![allow(rustdoc::broken_intra_doc_links)]

/// `println!` that returns an error instead of panicking when stdout is
/// closed (`feel info … | head`).
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($arg)*)?
    }};
}

/// `print!` counterpart of `out!`.
macro_rules! out_part {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        write!(std::io::stdout().lock(), $($arg)*)?
    }};
}

mod args;
mod classify;
mod convert;
mod explore;
mod info;
mod layout;
mod live_view;
mod model;
mod output;
mod perceive;
mod record;
mod recover;
mod replay;
mod report;
mod rig;
mod rosbag;
mod study;
mod train;
mod view;
mod yarp;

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
    /// Build the histogram measurement model from recordings.
    Train(train::TrainArgs),
    /// Inspect a model file.
    #[command(subcommand)]
    Model(model::ModelCommand),
    /// Score each contact of test sessions alone: confusion matrix and accuracy, per location too.
    Classify(classify::ClassifyArgs),
    /// Replay recorded test sessions under exploration policies and belief thresholds (off-line),
    /// or --verify the decisions of a live session.
    Replay(replay::ReplayArgs),
    /// Why results differ from the paper: one grid of off-line replays at one β over readings × policies × draws × placement regimes × perception (docs/METHOD.md §5).
    Study(study::StudyArgs),
    /// Figures, tables beside the paper's and provenance from results: index.html, summary.md, SVG/PNG.
    Report(report::ReportArgs),
    /// Explore live on a rig: every contact performed and recorded, with each decision. Each
    /// episode (one run until it decides) is recorded as one live session: an .mcap file with
    /// its own session number.
    Explore(explore::ExploreArgs),
    /// Write recordings as tidy tables (samples, contacts) for polars: Parquet or CSV.
    Convert(convert::ConvertArgs),
    /// Show recordings, live sessions and replay results in the Rerun viewer (or write an .rrd file).
    View(view::ViewArgs),
    /// Write a Foxglove layout for a recording or live session: its own topics, channels, joints and classes.
    Layout(layout::LayoutArgs),
    /// Rewrite a killed or damaged recording as a complete MCAP file (summary, indexes) holding
    /// every intact contact, so other tools open it. Exit 0 nothing lost, 3 parts lost.
    Recover(recover::RecoverArgs),
    /// Rigs: serve the simulator as a ROS 2 node.
    #[command(subcommand)]
    Rig(rig::RigCommand),
    /// Bring data from elsewhere into feel's MCAP format.
    #[command(subcommand)]
    Import(convert::ImportCommand),
    /// Print a shell completion script: feel completions bash > ~/.local/share/bash-completion/completions/feel
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
}

/// A command line that parses but cannot be run (a value out of range, an
/// unknown name): exit code 2, like clap's own usage errors.
#[derive(Debug)]
pub struct UsageError(pub String);

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}

/// A usage error (exit 2) saying `message`.
pub fn usage(message: impl Into<String>) -> anyhow::Error {
    UsageError(message.into()).into()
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
        Command::Train(args) => train::run(args),
        Command::Model(command) => model::run(command),
        Command::Classify(args) => classify::run(args),
        Command::Replay(args) => replay::run(args),
        Command::Study(args) => study::run(args),
        Command::Report(args) => report::run(args),
        Command::Explore(args) => explore::run(args),
        Command::Convert(args) => convert::convert(args),
        Command::Import(command) => convert::import(command),
        Command::View(args) => view::run(args),
        Command::Layout(args) => layout::run(args),
        Command::Rig(command) => rig::run(command),
        Command::Recover(args) => recover::run(args),
        Command::Completions { shell } => {
            use clap::CommandFactory;
            clap_complete::generate(shell, &mut Cli::command(), "feel", &mut std::io::stdout());
            Ok(Outcome::Ok)
        }
    };
    match result {
        Ok(Outcome::Ok) => ExitCode::SUCCESS,
        Ok(Outcome::DataLoss) => ExitCode::from(3),
        Err(error) if is_broken_pipe(&error) => ExitCode::SUCCESS,
        Err(error) if error.chain().any(|c| c.downcast_ref::<UsageError>().is_some()) => {
            eprintln!("error: {}", error_text(&error));
            ExitCode::from(2)
        }
        Err(error) => {
            eprintln!("error: {}", error_text(&error));
            say_if_disk_full(error.as_ref());
            ExitCode::from(1)
        }
    }
}

/// Says so if a write failed for want of space (or quota, or a file-size
/// limit), somewhere in the causes of `error`.
pub fn say_if_disk_full(error: &(dyn std::error::Error + 'static)) {
    use std::io::ErrorKind;
    let mut cause = Some(error);
    while let Some(c) = cause {
        let said = match c.downcast_ref::<std::io::Error>().map(std::io::Error::kind) {
            Some(ErrorKind::StorageFull) => Some("the disk is full"),
            Some(ErrorKind::QuotaExceeded) => Some("the disk quota is used up"),
            Some(ErrorKind::FileTooLarge) => {
                Some("a file reached the size limit set for this process (ulimit -f)")
            }
            _ => None,
        };
        if let Some(said) = said {
            eprintln!("error: {said}: free some space and run the command again");
            return;
        }
        cause = c.source();
    }
}

/// The error and its causes, each said once (see [`feel_log::error_chain`]).
fn error_text(error: &anyhow::Error) -> String {
    feel_log::error_chain(error.as_ref())
}

/// `3 contacts`, `1 contact`.
pub fn plural(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

/// A reader that stopped reading our output is not an error of ours.
fn is_broken_pipe(error: &anyhow::Error) -> bool {
    error.chain().any(|cause| {
        cause.downcast_ref::<std::io::Error>().is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe)
    })
}
