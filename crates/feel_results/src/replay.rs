//! Replay's results folder (`feel replay --out DIR`): run.json and four
//! tables, written and read here (docs/METHOD.md §5).
//!
//! - `episodes.parquet`: one row per episode.
//! - `steps.parquet`: one row per step of the first `--steps-repeats`
//!   repetitions, with the posterior per class (in class order) and the
//!   interestingness per location.
//! - `interestingness.parquet`: mean interestingness per policy, β, class
//!   and location.
//! - `visits.parquet`: contacts per policy, β, class and location.

use std::path::{Path, PathBuf};

use feel_replay::{EpisodeResult, Interestingness, ReplayOptions, ReplayTotals, Step, Visits};
use feel_tables::{ReadTable, Table, TableWriter};

use crate::ResultsError;
use crate::run::RunJson;

/// `episodes.parquet`.
pub const EPISODES: &str = "episodes.parquet";
/// `steps.parquet`.
pub const STEPS: &str = "steps.parquet";
/// `interestingness.parquet`.
pub const INTERESTINGNESS: &str = "interestingness.parquet";
/// `visits.parquet`.
pub const VISITS: &str = "visits.parquet";

/// The columns' names, each written and read by this name only.
pub mod columns {
    /// The policy's name.
    pub const POLICY: &str = "policy";
    /// β.
    pub const THRESHOLD: &str = "threshold";
    /// Repetition number within (policy, β).
    pub const REPETITION: &str = "repetition";
    /// The object touched.
    pub const TRUE_CLASS: &str = "true_class";
    /// The class decided.
    pub const DECIDED_CLASS: &str = "decided_class";
    /// Whether the two agree.
    pub const CORRECT: &str = "correct";
    /// Contacts made (the reaction time).
    pub const CONTACTS: &str = "contacts";
    /// Whether the cap stopped the episode.
    pub const CAPPED: &str = "capped";
    /// Where the episode began.
    pub const FIRST_LOCATION: &str = "first_location";
    /// Distinct locations touched.
    pub const DISTINCT_LOCATIONS: &str = "distinct_locations";
    /// Times the MAP class changed.
    pub const MAP_CHANGES: &str = "map_changes";
    /// The reading of Eq. 9.
    pub const READING: &str = "reading";
    /// located or what-where.
    pub const PERCEPTION: &str = "perception";
    /// How test contacts were drawn.
    pub const DRAWS: &str = "draws";
    /// What-where: the MAP yaw offset, in location steps.
    pub const YAW_OFFSET: &str = "yaw_offset";
    /// A step's number within its episode, from 1.
    pub const STEP: &str = "step";
    /// A location, 0 to locations − 1.
    pub const LOCATION: &str = "location";
    /// The recording a step's contact came from ([`crate::paths::shown_path`]).
    pub const RECORDING: &str = "recording";
    /// Its BLAKE3.
    pub const RECORDING_BLAKE3: &str = "recording_blake3";
    /// The contact's index in its recording.
    pub const CONTACT: &str = "contact";
    /// A class's name.
    pub const CLASS: &str = "class";
    /// Mean interestingness.
    pub const MEAN_INTERESTINGNESS: &str = "mean_interestingness";
    /// Steps counted.
    pub const STEPS: &str = "steps";
    /// A share of contacts.
    pub const FRACTION: &str = "fraction";

    /// The posterior of `class` after a step.
    pub fn posterior(class: &str) -> String {
        format!("posterior_{class}")
    }

    /// The interestingness of `location` after a step.
    pub fn interestingness(location: usize) -> String {
        format!("interestingness_{location:02}")
    }
}

use columns as col;

/// What a replay's tables are made of.
pub struct ReplayTables<'a> {
    /// The policies' names, as results' policy indexes.
    pub policies: &'a [&'a str],
    /// The classes, in class order.
    pub classes: &'a [String],
    /// Every recording's path ([`crate::paths::shown_path`]) and BLAKE3, as
    /// the steps' recording indexes.
    pub recordings: &'a [(String, String)],
    /// Locations of the protocol.
    pub locations: usize,
    /// The replay's options.
    pub options: &'a ReplayOptions,
}

/// Episodes per row group of `episodes.parquet`: the writer holds no more.
const EPISODE_ROWS: usize = 1 << 16;

/// `episodes.parquet` written as a replay streams its episodes
/// ([`feel_replay::replay_streamed`]), then the other three tables.
pub struct EpisodesWriter<'a> {
    tables: &'a ReplayTables<'a>,
    folder: PathBuf,
    writer: TableWriter,
    /// Episodes not yet written, as their columns.
    buffer: EpisodeColumns,
    /// The episodes whose steps were kept, for `steps.parquet`.
    kept: Vec<EpisodeResult>,
}

impl EpisodesWriter<'_> {
    /// Takes the next episodes, in the replay's order.
    pub fn push(&mut self, episodes: Vec<EpisodeResult>) -> Result<(), ResultsError> {
        let thresholds = &self.tables.options.thresholds;
        for episode in episodes {
            self.buffer.push(&episode, thresholds);
            if episode.steps.is_some() {
                self.kept.push(episode);
            }
            if self.buffer.rows() >= EPISODE_ROWS {
                self.flush()?;
            }
        }
        Ok(())
    }

    fn flush(&mut self) -> Result<(), ResultsError> {
        if self.buffer.rows() > 0 {
            let columns = std::mem::replace(&mut self.buffer, EpisodeColumns::with_capacity(EPISODE_ROWS));
            self.writer.write(&self.tables.episode_table(columns))?;
        }
        Ok(())
    }

    /// Writes what is left, then the steps, interestingness and visits tables.
    pub fn finish(mut self, totals: &ReplayTotals) -> Result<(), ResultsError> {
        let tables = self.tables;
        let kept = std::mem::take(&mut self.kept);
        let folder = self.folder.clone();
        // The other three tables are written while the last row group is;
        // an error is the episodes' first, then the others' in order.
        let others = || -> Result<(), ResultsError> {
            tables.steps(&kept).write_parquet(&folder.join(STEPS))?;
            tables.interestingness(&totals.interestingness).write_parquet(&folder.join(INTERESTINGNESS))?;
            tables.visits(&totals.visits).write_parquet(&folder.join(VISITS))?;
            Ok(())
        };
        let (episodes, others) = std::thread::scope(|scope| {
            let others = scope.spawn(others);
            let episodes = self.flush().and_then(|()| {
                self.writer.finish(&tables.episode_table(EpisodeColumns::default()))?;
                Ok(())
            });
            (episodes, others.join())
        });
        episodes?;
        others.unwrap_or_else(|panic| std::panic::resume_unwind(panic))
    }
}

/// Episodes as the columns of `episodes.parquet` (classes and policies as
/// indexes), filled an episode at a time: the writer keeps no episode whole.
#[derive(Default)]
struct EpisodeColumns {
    policy: Vec<usize>,
    threshold: Vec<f64>,
    repetition: Vec<u32>,
    true_class: Vec<usize>,
    decided_class: Vec<usize>,
    correct: Vec<bool>,
    contacts: Vec<u32>,
    capped: Vec<bool>,
    first_location: Vec<u32>,
    distinct: Vec<u32>,
    map_changes: Vec<u32>,
    yaw_offset: Vec<i64>,
}

impl EpisodeColumns {
    fn with_capacity(rows: usize) -> EpisodeColumns {
        EpisodeColumns {
            policy: Vec::with_capacity(rows),
            threshold: Vec::with_capacity(rows),
            repetition: Vec::with_capacity(rows),
            true_class: Vec::with_capacity(rows),
            decided_class: Vec::with_capacity(rows),
            correct: Vec::with_capacity(rows),
            contacts: Vec::with_capacity(rows),
            capped: Vec::with_capacity(rows),
            first_location: Vec::with_capacity(rows),
            distinct: Vec::with_capacity(rows),
            map_changes: Vec::with_capacity(rows),
            yaw_offset: Vec::with_capacity(rows),
        }
    }

    fn push(&mut self, x: &EpisodeResult, thresholds: &[f64]) {
        self.policy.push(x.policy);
        self.threshold.push(thresholds[x.threshold]);
        self.repetition.push(x.repetition);
        self.true_class.push(x.true_class);
        self.decided_class.push(x.decided_class);
        self.correct.push(x.true_class == x.decided_class);
        self.contacts.push(x.contacts as u32);
        self.capped.push(x.capped);
        self.first_location.push(x.first_location as u32);
        self.distinct.push(x.diagnostics.distinct_locations);
        self.map_changes.push(x.diagnostics.map_changes);
        self.yaw_offset.push(x.diagnostics.yaw_offset.unwrap_or(0));
    }

    fn rows(&self) -> usize {
        self.policy.len()
    }
}

impl<'a> ReplayTables<'a> {
    /// A writer of the tables into `folder`, fed episodes as they come.
    pub fn writer(&'a self, folder: &Path) -> Result<EpisodesWriter<'a>, ResultsError> {
        Ok(EpisodesWriter {
            tables: self,
            folder: folder.to_path_buf(),
            writer: TableWriter::create(&folder.join(EPISODES))?,
            buffer: EpisodeColumns::with_capacity(EPISODE_ROWS),
            kept: Vec::new(),
        })
    }

    /// The episodes' table from their columns.
    fn episode_table(&self, c: EpisodeColumns) -> Table {
        let options = self.options;
        let class_names: Vec<&str> = self.classes.iter().map(String::as_str).collect();
        let rows = c.rows();
        let mut episodes = Table::new();
        episodes
            .str_of(col::POLICY, self.policies, c.policy.into_iter())
            .f64(col::THRESHOLD, c.threshold)
            .u32(col::REPETITION, c.repetition)
            .str_of(col::TRUE_CLASS, &class_names, c.true_class.into_iter())
            .str_of(col::DECIDED_CLASS, &class_names, c.decided_class.into_iter())
            .bool(col::CORRECT, c.correct)
            .u32(col::CONTACTS, c.contacts)
            .bool(col::CAPPED, c.capped)
            .u32(col::FIRST_LOCATION, c.first_location)
            .u32(col::DISTINCT_LOCATIONS, c.distinct)
            .u32(col::MAP_CHANGES, c.map_changes)
            .str_const(col::READING, options.exploration.reading.name(), rows)
            .str_const(col::PERCEPTION, options.exploration.perception.name(), rows)
            .str_const(col::DRAWS, options.draws.name(), rows);
        if matches!(options.exploration.perception, feel_policy::Perception::WhatWhere { .. }) {
            episodes.i64(col::YAW_OFFSET, c.yaw_offset);
        }
        episodes
    }

    /// One row per step of the episodes whose steps were kept.
    fn steps(&self, episodes: &[EpisodeResult]) -> Table {
        let kept: Vec<(&EpisodeResult, usize, &Step)> = episodes
            .iter()
            .filter_map(|x| x.steps.as_ref().map(|s| (x, s)))
            .flat_map(|(x, steps)| steps.iter().enumerate().map(move |(i, s)| (x, i + 1, s)))
            .collect();
        let paths: Vec<&str> = self.recordings.iter().map(|(path, _)| path.as_str()).collect();
        let hashes: Vec<&str> = self.recordings.iter().map(|(_, hash)| hash.as_str()).collect();
        let thresholds = &self.options.thresholds;
        let mut steps = Table::new();
        steps
            .str_of(col::POLICY, self.policies, kept.iter().map(|(x, _, _)| x.policy))
            .f64(col::THRESHOLD, kept.iter().map(|(x, _, _)| thresholds[x.threshold]).collect())
            .u32(col::REPETITION, kept.iter().map(|(x, _, _)| x.repetition).collect())
            .u32(col::STEP, kept.iter().map(|(_, i, _)| *i as u32).collect())
            .u32(col::LOCATION, kept.iter().map(|(_, _, s)| s.location as u32).collect())
            .str_of(col::RECORDING, &paths, kept.iter().map(|(_, _, s)| s.source.recording as usize))
            .str_of(col::RECORDING_BLAKE3, &hashes, kept.iter().map(|(_, _, s)| s.source.recording as usize))
            .u32(col::CONTACT, kept.iter().map(|(_, _, s)| s.source.contact).collect());
        for (n, class) in self.classes.iter().enumerate() {
            steps.f64(&col::posterior(class), kept.iter().map(|(_, _, s)| s.posterior[n]).collect());
        }
        for location in 0..self.locations {
            steps.opt_f64(
                &col::interestingness(location),
                kept.iter().map(|(_, _, s)| s.interestingness.as_ref().map(|i| i[location])).collect(),
            );
        }
        steps
    }

    /// One row per (policy, β, class, location).
    fn interestingness(&self, sums: &[Interestingness]) -> Table {
        let (mut policy, mut threshold, mut class, mut location, mut mean, mut steps) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for block in sums {
            for (n, name) in self.classes.iter().enumerate() {
                for (s, sum) in block.sum[n].iter().enumerate() {
                    let counted = block.steps[n];
                    policy.push(self.policies[block.policy].to_owned());
                    threshold.push(self.options.thresholds[block.threshold]);
                    class.push(name.clone());
                    location.push(s as u32);
                    mean.push(if counted == 0 { f64::NAN } else { sum / counted as f64 });
                    steps.push(counted);
                }
            }
        }
        let mut table = Table::new();
        table
            .str(col::POLICY, policy)
            .f64(col::THRESHOLD, threshold)
            .str(col::CLASS, class)
            .u32(col::LOCATION, location)
            .f64(col::MEAN_INTERESTINGNESS, mean)
            .u64(col::STEPS, steps);
        table
    }

    /// One row per (policy, β, class, location): how often it was touched.
    fn visits(&self, visits: &[Visits]) -> Table {
        let (mut policy, mut threshold, mut class, mut location, mut contacts, mut fraction) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for v in visits {
            for (n, name) in self.classes.iter().enumerate() {
                let total: u64 = v.contacts[n].iter().sum();
                for (s, &count) in v.contacts[n].iter().enumerate() {
                    policy.push(self.policies[v.policy].to_owned());
                    threshold.push(self.options.thresholds[v.threshold]);
                    class.push(name.clone());
                    location.push(s as u32);
                    contacts.push(count);
                    fraction.push(if total == 0 { f64::NAN } else { count as f64 / total as f64 });
                }
            }
        }
        let mut table = Table::new();
        table
            .str(col::POLICY, policy)
            .f64(col::THRESHOLD, threshold)
            .str(col::CLASS, class)
            .u32(col::LOCATION, location)
            .u64(col::CONTACTS, contacts)
            .f64(col::FRACTION, fraction);
        table
    }
}

/// A results folder, read back: run.json typed, the tables checked.
#[derive(Debug, Clone)]
pub struct ResultsFolder {
    /// The folder.
    pub dir: PathBuf,
    /// Its run.json.
    pub run: RunJson,
    /// `episodes.parquet`.
    pub episodes: ReadTable,
    /// `interestingness.parquet`, if present.
    pub interestingness: Option<ReadTable>,
    /// `visits.parquet`, if present (older folders lack it).
    pub visits: Option<ReadTable>,
}

impl ResultsFolder {
    /// Whether `dir` is a results folder (it holds run.json).
    pub fn is_one(dir: &Path) -> bool {
        dir.join(crate::run::RUN_JSON).is_file()
    }

    /// Reads a results folder as `feel replay` writes it: run.json, and the
    /// episodes' columns present, typed and of run.json's classes.
    pub fn read(dir: &Path) -> Result<ResultsFolder, ResultsError> {
        let run = RunJson::read(dir)?;
        let episodes_path = dir.join(EPISODES);
        let episodes = ReadTable::open(&episodes_path)?;
        // Typed reads report a missing or mistyped column with the file's name.
        // In the columns' order, so the first missing one is named.
        episodes.str(col::POLICY)?;
        episodes.f64(col::THRESHOLD)?;
        episodes.str(col::TRUE_CLASS)?;
        episodes.str(col::DECIDED_CLASS)?;
        episodes.bool(col::CORRECT)?;
        episodes.u32(col::CONTACTS)?;
        episodes.bool(col::CAPPED)?;
        for class in episodes.str(col::TRUE_CLASS)?.iter().chain(&episodes.str(col::DECIDED_CLASS)?) {
            if !run.classes.contains(class) {
                return Err(ResultsError::Invalid {
                    path: episodes_path,
                    reason: format!("class '{class}' is not in run.json's classes"),
                });
            }
        }
        let optional = |name: &str| {
            let path = dir.join(name);
            if path.is_file() { ReadTable::open(&path).map(Some) } else { Ok(None) }
        };
        Ok(ResultsFolder {
            dir: dir.to_path_buf(),
            interestingness: optional(INTERESTINGNESS)?,
            visits: optional(VISITS)?,
            run,
            episodes,
        })
    }

    /// `steps.parquet`, read when asked for (it is the largest table).
    pub fn steps(&self) -> Result<ReadTable, ResultsError> {
        Ok(ReadTable::open(&self.dir.join(STEPS))?)
    }

    /// BLAKE3 of the model the results came from.
    pub fn model_blake3(&self) -> &str {
        &self.run.model.blake3
    }

    /// The model's classes, in class order.
    pub fn classes(&self) -> &[String] {
        &self.run.classes
    }
}
