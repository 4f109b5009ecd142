//! `feel convert`: recordings as tidy tables for polars; `feel import`:
//! contact tables and folders of per-contact CSV matrices back into feel's
//! MCAP format, so data from elsewhere flows through the same pipeline.

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use clap::{Args, Subcommand, ValueEnum};
use feel_import::session::{ImportedSession, session_path};
use feel_model::expand_inputs;
use feel_results::convert::{CONTACTS, ConvertTables, DECISIONS, Format, MANIFEST, SAMPLES, table_path};

use crate::Outcome;

#[derive(Clone, Copy, ValueEnum, PartialEq)]
pub enum FormatArg {
    /// Apache Parquet (zstd).
    Parquet,
    /// Comma-separated values with a header row.
    Csv,
}

#[derive(Args)]
pub struct ConvertArgs {
    /// Recordings (MCAP files), or folders searched for them.
    #[arg(required = true)]
    recordings: Vec<PathBuf>,
    /// Table format.
    #[arg(long, value_enum, default_value = "parquet")]
    to: FormatArg,
    /// Output folder: samples, contacts and (for live sessions) decisions tables, .parquet or .csv, and manifest.json.
    #[arg(long, short = 'o')]
    out: PathBuf,
    /// Replace the output folder if it exists.
    #[arg(long)]
    force: bool,
}

pub fn convert(args: ConvertArgs) -> Result<Outcome> {
    crate::output::refuse_existing(&args.out, args.force)?;
    crate::output::refuse_inputs(&args.out, &args.recordings)?;
    let format = match args.to {
        FormatArg::Parquet => Format::Parquet,
        FormatArg::Csv => Format::Csv,
    };
    let files = expand_inputs(&args.recordings)?;
    let mut tables = ConvertTables::default();
    let mut lossy = false;
    let bar = indicatif::ProgressBar::new(files.len() as u64).with_style(
        indicatif::ProgressStyle::with_template("convert [{bar:30}] {pos}/{len} files {elapsed}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    for path in &files {
        let (recording, blake3) = feel_model::open_recording(path)?;
        for problem in &recording.problems {
            bar.suspend(|| eprintln!("warning: {}: {problem}", path.display()));
        }
        lossy |= recording.is_lossy();
        tables.add(&recording, &blake3);
        bar.inc(1);
    }
    bar.finish_and_clear();
    let partial = crate::output::Partial::folder(&args.out)?;
    let written = tables.write(partial.path(), format, crate::output::GIT_COMMIT)?;
    partial.commit()?;
    let shown = |name: &str| table_path(&args.out, name, format).display().to_string();
    out!("{}: {} rows", shown(SAMPLES), written.samples);
    out!("{}: {} rows ({} contacts)", shown(CONTACTS), written.contact_rows, written.contacts);
    if written.decisions > 0 {
        out!("{}: {} rows (one per live decision)", shown(DECISIONS), written.decisions);
    }
    out!("{}: {} inputs with their BLAKE3", args.out.join(MANIFEST).display(), files.len());
    Ok(if lossy { Outcome::DataLoss } else { Outcome::Ok })
}

#[derive(Subcommand)]
pub enum ImportCommand {
    /// A contacts table (as `feel convert` writes it, Parquet or CSV): one MCAP file per session.
    Contacts {
        /// The table.
        table: PathBuf,
        /// Locations of the protocol the contacts come from.
        #[arg(long, default_value_t = feel_rig::Protocol::default().locations)]
        locations: usize,
        /// Output folder (OBJECT/session-NN.mcap).
        #[arg(long, short = 'o')]
        out: PathBuf,
        /// Replace sessions that exist.
        #[arg(long)]
        force: bool,
    },
    /// A folder of per-contact CSV matrices (rows: samples; columns: finger 1-3,
    /// spread, wrist yaw — the paper's layout). The location is the last number
    /// in each file name; object and session come from the path
    /// (…/OBJECT/session-NN/…) unless given.
    Matrices {
        /// The folder.
        folder: PathBuf,
        /// Object label (default: the folder's parent's name).
        #[arg(long)]
        object: Option<String>,
        /// Session number (default: the number in the folder's name).
        #[arg(long)]
        session: Option<u32>,
        /// Locations of the protocol.
        #[arg(long, default_value_t = feel_rig::Protocol::default().locations)]
        locations: usize,
        /// Sampling rate of the matrices' rows, Hz.
        #[arg(long, default_value_t = 50)]
        rate_hz: u32,
        /// Output MCAP file.
        #[arg(long, short = 'o')]
        out: PathBuf,
        /// Replace the output if it exists.
        #[arg(long)]
        force: bool,
    },
    /// YARP `yarpdatadumper` logs: a joints port's folder (data.log lines
    /// `counter stamp values…`, info.log) and a contacts port's folder whose
    /// values are `location start|end` (or 0|1), marking each hold window.
    /// Each window's samples are resampled to --samples rows, evenly spaced.
    Yarp(crate::yarp::YarpArgs),
    /// rosbag2 bags (MCAP or SQLite3 storage, a bag folder or its storage
    /// file): the hand's joint states cut into contacts, by markers or by the
    /// joint states alone. One session per bag: OUT/OBJECT/session-NN.mcap.
    Rosbag(crate::rosbag::RosbagArgs),
}

/// Writes an imported session at `out` (through a temporary file; an
/// existing `out` only with `force`).
pub(crate) fn write_imported(out: &Path, force: bool, imported: &ImportedSession) -> Result<()> {
    crate::output::refuse_existing(out, force)?;
    let partial = crate::output::Partial::new(out)?;
    feel_import::session::write_session(partial.path(), imported)?;
    partial.commit()
}

pub fn import(command: ImportCommand) -> Result<Outcome> {
    match command {
        ImportCommand::Contacts { table, locations, out, force } => {
            import_contacts(&table, locations, &out, force)
        }
        ImportCommand::Matrices { folder, object, session, locations, rate_hz, out, force } => {
            import_matrices(&folder, object, session, locations, rate_hz, &out, force)
        }
        ImportCommand::Yarp(args) => crate::yarp::import(&args),
        ImportCommand::Rosbag(args) => crate::rosbag::import(&args),
    }
}

fn import_contacts(path: &Path, locations: usize, out: &Path, force: bool) -> Result<Outcome> {
    let sessions = feel_import::tables::contacts_sessions(path, locations)?;
    // Every output is known good before anything is written.
    for s in &sessions {
        crate::output::refuse_existing(&session_path(out, &s.object, s.session)?, force)?;
    }
    for s in &sessions {
        let file = session_path(out, &s.object, s.session)?;
        write_imported(&file, force, s)?;
        out!("{}: {} session {}, {} contacts", file.display(), s.object, s.session, s.contacts.len());
    }
    Ok(Outcome::Ok)
}

fn import_matrices(
    folder: &Path,
    object: Option<String>,
    session: Option<u32>,
    locations: usize,
    rate_hz: u32,
    out: &Path,
    force: bool,
) -> Result<Outcome> {
    if rate_hz == 0 {
        bail!("--rate-hz must be positive");
    }
    let imported =
        feel_import::tables::matrices_session(folder, object.as_deref(), session, locations, rate_hz)
            .map_err(|e| match e {
                // The library cannot know the flags: say them here.
                feel_import::ImportError::Invalid { source_name, reason } => anyhow::anyhow!(
                    "{source_name}: {}",
                    reason
                        .replace("give the object", "give --object")
                        .replace("give the session", "give --session")
                ),
                other => other.into(),
            })?;
    write_imported(out, force, &imported)?;
    out!(
        "{}: {} session {}, {} contacts",
        out.display(),
        imported.object,
        imported.session,
        imported.contacts.len()
    );
    Ok(Outcome::Ok)
}
