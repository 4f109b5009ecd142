//! `feel convert`: recordings as tidy tables for polars; `feel import`:
//! contact tables and folders of per-contact CSV matrices back into feel's
//! MCAP format, so data from elsewhere flows through the same pipeline.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand, ValueEnum};
use feel_import::session::{ImportedSession, session_path};
use feel_log::Recording;
use feel_model::expand_inputs;
use feel_rig::FINGERS;
use feel_tables::{StrColumn, Table};

use crate::Outcome;

#[derive(Clone, Copy, ValueEnum, PartialEq)]
pub enum Format {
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
    to: Format,
    /// Output folder: samples, contacts and (for live sessions) decisions tables, .parquet or .csv, and manifest.json.
    #[arg(long, short = 'o')]
    out: PathBuf,
    /// Replace the output folder if it exists.
    #[arg(long)]
    force: bool,
}

fn write(table: &Table, out: &Path, name: &str, format: Format) -> Result<PathBuf> {
    let path = out.join(format!("{name}.{}", if format == Format::Parquet { "parquet" } else { "csv" }));
    match format {
        Format::Parquet => table.write_parquet(&path).map(|_| ())?,
        Format::Csv => table.write_csv(&path)?,
    }
    Ok(path)
}

pub fn convert(args: ConvertArgs) -> Result<Outcome> {
    crate::output::refuse_existing(&args.out, args.force)?;
    crate::output::refuse_inputs(&args.out, &args.recordings)?;
    let files = expand_inputs(&args.recordings)?;
    let mut samples = SampleColumns::default();
    let mut contacts = ContactColumns::default();
    let mut decisions = DecisionColumns::default();
    let mut lossy = false;
    let mut manifest = Vec::new();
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
        let file = FileKeys::of(&recording);
        samples.add(&recording, &file);
        contacts.add(&recording, &file);
        decisions.add(&recording, &file);
        manifest.push(serde_json::json!({
            "path": crate::output::shown_path(path),
            "blake3": blake3,
            "object": recording.meta.object,
            "session": recording.meta.session,
            "rig": recording.meta.rig_kind,
            "seed": recording.meta.seed,
            "policy": file.policy,
            "threshold": file.threshold,
            "problems": recording.problems,
        }));
        bar.inc(1);
    }
    bar.finish_and_clear();
    let (sample_rows, contact_rows, contact_count, decision_rows) =
        (samples.session.len(), contacts.session.len(), contacts.count, decisions.step.len());
    let partial = crate::output::Partial::folder(&args.out)?;
    let written = partial.path().to_path_buf();
    let samples_path = write(&samples.table(), &written, "samples", args.to)?;
    let contacts_path = write(&contacts.table(), &written, "contacts", args.to)?;
    let decisions_path = if decision_rows > 0 {
        Some(write(&decisions.table(), &written, "decisions", args.to)?)
    } else {
        None
    };
    let manifest_json = serde_json::json!({
        "feel_version": env!("CARGO_PKG_VERSION"),
        "feel_commit": crate::output::GIT_COMMIT,
        "command": "convert",
        "format": if args.to == Format::Parquet { "parquet" } else { "csv" },
        "inputs": manifest,
    });
    let manifest_path = written.join("manifest.json");
    std::fs::write(&manifest_path, serde_json::to_string_pretty(&manifest_json)? + "\n")
        .with_context(|| format!("writing {}", manifest_path.display()))?;
    partial.commit()?;
    let in_place = |p: PathBuf| args.out.join(p.file_name().unwrap_or_default());
    let (samples_path, contacts_path) = (in_place(samples_path), in_place(contacts_path));
    out!("{}: {sample_rows} rows", samples_path.display());
    out!("{}: {contact_rows} rows ({contact_count} contacts)", contacts_path.display());
    if let Some(path) = decisions_path {
        out!("{}: {decision_rows} rows (one per live decision)", in_place(path).display());
    }
    out!("{}: {} inputs with their BLAKE3", args.out.join("manifest.json").display(), files.len());
    Ok(if lossy { Outcome::DataLoss } else { Outcome::Ok })
}

/// What identifies a file's rows: its path and, for a live session, the
/// policy and β that drove it (a batch shares session numbers).
struct FileKeys {
    path: String,
    policy: String,
    threshold: Option<f64>,
    seed: u64,
}

impl FileKeys {
    fn of(recording: &Recording) -> FileKeys {
        let extra = &recording.meta.extra;
        FileKeys {
            path: crate::output::shown_path(&recording.path),
            policy: extra.get("explore.policy").cloned().unwrap_or_default(),
            threshold: extra.get("explore.threshold").and_then(|t| t.parse().ok()),
            seed: recording.meta.seed,
        }
    }
}

/// The file, policy, threshold and seed columns every table starts with.
#[derive(Default)]
struct KeyColumns {
    file: StrColumn,
    policy: StrColumn,
    threshold: Vec<Option<f64>>,
    seed: Vec<u64>,
}

impl KeyColumns {
    fn push(&mut self, keys: &FileKeys) {
        self.push_repeat(keys, 1);
    }

    fn push_repeat(&mut self, keys: &FileKeys, rows: usize) {
        self.file.push_repeat(&keys.path, rows);
        self.policy.push_repeat(&keys.policy, rows);
        self.threshold.extend(std::iter::repeat_n(keys.threshold, rows));
        self.seed.extend(std::iter::repeat_n(keys.seed, rows));
    }

    fn into_table(self, t: &mut Table) {
        t.strs("file", self.file)
            .strs("policy", self.policy)
            .opt_f64("threshold", self.threshold)
            .u64("seed", self.seed);
    }
}

/// `decisions`: one row per `/feel/decision` of live sessions (the live
/// counterpart of replay's steps.parquet).
#[derive(Default)]
struct DecisionColumns {
    keys: KeyColumns,
    object: StrColumn,
    session: Vec<u32>,
    episode: Vec<u32>,
    step: Vec<u32>,
    contact: Vec<u32>,
    location: Vec<u32>,
    reading: StrColumn,
    perception: StrColumn,
    done: Vec<bool>,
    capped: Vec<bool>,
    next_location: Vec<i64>,
    decided_class: StrColumn,
    yaw_offset: Vec<i64>,
    /// Per class name: P(class) per row (None where a session lacks it).
    posterior: BTreeMap<String, Vec<Option<f64>>>,
    /// Per location: I_t(s) per row (None where unused).
    interestingness: Vec<Vec<Option<f64>>>,
}

impl DecisionColumns {
    fn add(&mut self, recording: &Recording, keys: &FileKeys) {
        let locations = recording.meta.protocol.locations;
        if self.interestingness.len() < locations {
            let rows = self.step.len();
            self.interestingness.resize(locations, vec![None; rows]);
        }
        for d in &recording.decisions {
            let row = self.step.len();
            self.keys.push(keys);
            self.object.push(&recording.meta.object);
            self.session.push(recording.meta.session);
            self.episode.push(d.episode);
            self.step.push(d.step);
            self.contact.push(d.contact_index);
            self.location.push(u32::from(d.location_index));
            self.reading.push(&d.reading);
            self.perception.push(&d.perception);
            self.done.push(d.done);
            self.capped.push(d.capped);
            self.next_location.push(i64::from(d.next_location));
            self.decided_class.push(&d.decided_class);
            self.yaw_offset.push(i64::from(d.yaw_offset));
            for (class, p) in d.classes.iter().zip(&d.posterior) {
                let column = self.posterior.entry(class.clone()).or_insert_with(|| vec![None; row]);
                column.resize(row, None);
                column.push(Some(*p));
            }
            for (s, column) in self.interestingness.iter_mut().enumerate() {
                column.resize(row, None);
                column.push(d.interestingness.get(s).copied());
            }
        }
    }

    fn table(self) -> Table {
        let rows = self.step.len();
        let mut t = Table::new();
        self.keys.into_table(&mut t);
        t.strs("object", self.object)
            .u32("session", self.session)
            .u32("episode", self.episode)
            .u32("step", self.step)
            .u32("contact", self.contact)
            .u32("location", self.location)
            .strs("reading", self.reading)
            .strs("perception", self.perception)
            .bool("done", self.done)
            .bool("capped", self.capped)
            .i64("next_location", self.next_location)
            .strs("decided_class", self.decided_class)
            .i64("yaw_offset", self.yaw_offset);
        for (class, mut column) in self.posterior {
            column.resize(rows, None);
            t.opt_f64(&format!("posterior_{class}"), column);
        }
        for (s, mut column) in self.interestingness.into_iter().enumerate() {
            column.resize(rows, None);
            t.opt_f64(&format!("interestingness_{s:02}"), column);
        }
        t
    }
}

/// `samples`: one row per joint per joint-state message.
#[derive(Default)]
struct SampleColumns {
    keys: KeyColumns,
    session: Vec<u32>,
    object: StrColumn,
    stamp_nanos: Vec<u64>,
    topic: StrColumn,
    joint: StrColumn,
    position: Vec<f64>,
    effort: Vec<Option<f64>>,
}

impl SampleColumns {
    fn add(&mut self, recording: &Recording, keys: &FileKeys) {
        for (topic, series) in [
            (recording.hand_topic.as_str(), &recording.hand),
            (recording.table_topic.as_str(), &recording.table),
        ] {
            if topic.is_empty() {
                continue;
            }
            let joints = series.names.len();
            let rows = series.stamps_nanos.len() * joints;
            // Columns constant over the series in one go; the joints by code.
            self.keys.push_repeat(keys, rows);
            self.session.extend(std::iter::repeat_n(recording.meta.session, rows));
            self.object.push_repeat(&recording.meta.object, rows);
            self.topic.push_repeat(topic, rows);
            let codes: Vec<u32> = series.names.iter().map(|name| self.joint.code(name)).collect();
            for (i, &stamp) in series.stamps_nanos.iter().enumerate() {
                for (j, &code) in codes.iter().enumerate() {
                    self.stamp_nanos.push(stamp);
                    self.joint.push_code(code);
                    self.position.push(series.positions[i * joints + j]);
                    self.effort.push(series.efforts.get(i * joints + j).copied());
                }
            }
        }
    }

    fn table(self) -> Table {
        let mut t = Table::new();
        self.keys.into_table(&mut t);
        t.u32("session", self.session)
            .strs("object", self.object)
            .u64("stamp_nanos", self.stamp_nanos)
            .strs("topic", self.topic)
            .strs("joint", self.joint)
            .f64("position", self.position)
            .opt_f64("effort", self.effort);
        t
    }
}

/// `contacts`: one row per hold sample of every contact, with its matrix row.
#[derive(Default)]
struct ContactColumns {
    keys: KeyColumns,
    session: Vec<u32>,
    object: StrColumn,
    contact: Vec<u32>,
    location: Vec<u32>,
    wrist_yaw_rad: Vec<f64>,
    start_nanos: Vec<u64>,
    end_nanos: Vec<u64>,
    stops: [StrColumn; FINGERS],
    sample: Vec<u32>,
    /// One column per channel, by name, as the recordings list them (the
    /// BH8's f1, f2, f3, spread, yaw); NaN in rows of a recording without it.
    matrix: Vec<(String, Vec<f64>)>,
    /// Contacts added.
    count: usize,
}

impl ContactColumns {
    fn add(&mut self, recording: &Recording, keys: &FileKeys) {
        let before = self.sample.len();
        let columns: Vec<usize> = recording
            .meta
            .channels
            .columns
            .iter()
            .map(|channel| match self.matrix.iter().position(|(name, _)| *name == channel.name) {
                Some(m) => m,
                None => {
                    self.matrix.push((channel.name.clone(), vec![f64::NAN; before]));
                    self.matrix.len() - 1
                }
            })
            .collect();
        for c in &recording.contacts {
            self.count += 1;
            for (j, row) in c.matrix.rows().enumerate() {
                self.keys.push(keys);
                self.session.push(recording.meta.session);
                self.object.push(&recording.meta.object);
                self.contact.push(c.contact_index);
                self.location.push(c.location as u32);
                self.wrist_yaw_rad.push(c.wrist_yaw_rad);
                self.start_nanos.push(c.start_nanos);
                self.end_nanos.push(c.end_nanos);
                for f in 0..FINGERS {
                    self.stops[f].push(c.finger_stop[f].name());
                }
                self.sample.push(j as u32);
                for (&m, v) in columns.iter().zip(row) {
                    self.matrix[m].1.push(*v);
                }
            }
        }
        let rows = self.sample.len();
        for (_, values) in &mut self.matrix {
            values.resize(rows, f64::NAN);
        }
    }

    fn table(self) -> Table {
        let mut t = Table::new();
        self.keys.into_table(&mut t);
        t.u32("session", self.session)
            .strs("object", self.object)
            .u32("contact", self.contact)
            .u32("location", self.location)
            .f64("wrist_yaw_rad", self.wrist_yaw_rad)
            .u64("start_nanos", self.start_nanos)
            .u64("end_nanos", self.end_nanos);
        let [s1, s2, s3] = self.stops;
        t.strs("stop_f1", s1).strs("stop_f2", s2).strs("stop_f3", s3).u32("sample", self.sample);
        for (name, values) in self.matrix {
            // A channel named like one of the columns above keeps both.
            let name = if t.has(&name) { format!("channel_{name}") } else { name };
            t.f64(&name, values);
        }
        t
    }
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
