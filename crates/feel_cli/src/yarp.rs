//! `feel import yarp`: sessions from YARP `yarpdatadumper` logs.
//!
//! A dumper folder holds `data.log`, one line per bottle:
//! `counter stamp value value …` (nested bottles print in parentheses, which
//! are flattened), and `info.log` (the port name and type). A hand's joints
//! and a contact port are dumped to two folders; the contact port's values
//! are `location start|end` (or `location 0|1`), one bottle at the start and
//! one at the end of each hold window.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use feel_rig::{FINGERS, FingerStop};

use crate::Outcome;
use crate::convert::write_session;
use feel_import::session::ImportedContact;

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
pub enum Unit {
    /// Degrees (YARP's encoder convention).
    Deg,
    /// Radians.
    Rad,
}

#[derive(Args)]
pub struct YarpArgs {
    /// The joints port's dumper folder (data.log, info.log).
    joints: PathBuf,
    /// The contact port's dumper folder (values: location start|end).
    #[arg(long)]
    contacts: PathBuf,
    /// Which value columns (0 = first value after the stamp) are finger 1, finger 2, finger 3, spread and wrist yaw,
    /// e.g. f1=7,f2=8,f3=9,spread=10,yaw=15.
    #[arg(long)]
    columns: String,
    /// Unit of the joint values.
    #[arg(long, value_enum, default_value_t = Unit::Deg)]
    unit: Unit,
    /// Rows per contact: each hold window's samples are resampled to this many, evenly spaced.
    #[arg(long, default_value_t = 50)]
    samples: usize,
    /// Object label.
    #[arg(long)]
    object: String,
    /// Session number.
    #[arg(long)]
    session: u32,
    /// Locations of the protocol.
    #[arg(long, default_value_t = 30)]
    locations: usize,
    /// Output MCAP file.
    #[arg(long, short = 'o')]
    out: PathBuf,
    /// Replace the output if it exists.
    #[arg(long)]
    force: bool,
}

/// One `data.log` line.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    /// Line number in the file, from 1.
    pub number: usize,
    /// Stamp, s.
    pub stamp: f64,
    /// The values after the stamp, nested bottles flattened.
    pub values: Vec<String>,
}

/// True if a dump carries two stamps per line (`yarpdatadumper --txTime
/// --rxTime`): its `info.log` says so, or every line's first value is a time
/// within a minute of its stamp.
fn two_stamps(folder: &Path, lines: &[Line]) -> bool {
    let info = std::fs::read_to_string(folder.join("info.log")).unwrap_or_default().to_lowercase();
    let said = info.contains("rx") && info.contains("tx");
    let looks = !lines.is_empty()
        && lines.iter().all(|l| {
            l.values
                .first()
                .and_then(|v| v.parse::<f64>().ok())
                .is_some_and(|second| l.stamp > 1e6 && (second - l.stamp).abs() < 60.0)
        });
    said || looks
}

/// Reads a dumper folder's `data.log` (or the file itself). With two stamps
/// per line (sender's, then receiver's), the sender's is the stamp and the
/// receiver's is dropped, so the values start where they do with one.
pub fn read_data_log(path: &Path) -> Result<(PathBuf, Vec<Line>)> {
    let (file, mut lines) = read_lines(path)?;
    if two_stamps(path, &lines) {
        eprintln!("note: {}: two stamps per line (--txTime --rxTime): the first is used", file.display());
        for line in &mut lines {
            line.values.remove(0);
        }
    }
    Ok((file, lines))
}

fn read_lines(path: &Path) -> Result<(PathBuf, Vec<Line>)> {
    let file = if path.is_dir() { path.join("data.log") } else { path.to_path_buf() };
    let text = std::fs::read_to_string(&file).with_context(|| format!("reading {}", file.display()))?;
    let mut lines = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let number = i + 1;
        let flat = raw.replace(['(', ')'], " ");
        let mut fields = flat.split_whitespace();
        let (Some(counter), Some(stamp)) = (fields.next(), fields.next()) else {
            if raw.trim().is_empty() {
                continue;
            }
            bail!("{}:{number}: expected `counter stamp values…`, found '{raw}'", file.display());
        };
        if counter.parse::<u64>().is_err() {
            bail!("{}:{number}: the counter '{counter}' is not a whole number", file.display());
        }
        let stamp: f64 = stamp
            .parse()
            .ok()
            .filter(|s: &f64| s.is_finite() && *s >= 0.0 && *s < f64::from(i32::MAX))
            .with_context(|| {
                format!(
                    "{}:{number}: the stamp '{stamp}' is not a time in seconds from 0 to 2^31 (what a ROS 2 stamp holds)",
                    file.display()
                )
            })?;
        if let Some(last) = lines.last().map(|l: &Line| l.stamp)
            && stamp < last
        {
            bail!("{}:{number}: stamp {stamp} is earlier than the line before ({last})", file.display());
        }
        lines.push(Line { number, stamp, values: fields.map(str::to_owned).collect() });
    }
    if lines.is_empty() {
        bail!("{}: no data lines", file.display());
    }
    Ok((file, lines))
}

/// The port named in a dumper folder's `info.log`, if there is one.
fn port_name(folder: &Path) -> Option<String> {
    let text = std::fs::read_to_string(folder.join("info.log")).ok()?;
    text.split_whitespace().find(|w| w.starts_with('/')).map(str::to_owned)
}

/// Parses `f1=7,f2=8,f3=9,spread=10,yaw=15` into the five column indexes.
pub fn parse_columns(text: &str) -> Result<[usize; 5]> {
    const NAMES: [&str; 5] = ["f1", "f2", "f3", "spread", "yaw"];
    let mut found: [Option<usize>; 5] = [None; 5];
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (name, index) =
            part.split_once('=').with_context(|| format!("--columns: '{part}' is not NAME=INDEX"))?;
        let slot = NAMES.iter().position(|n| *n == name.trim()).with_context(|| {
            format!("--columns: unknown joint '{name}' (expected f1, f2, f3, spread, yaw)")
        })?;
        let index: usize =
            index.trim().parse().with_context(|| format!("--columns: '{index}' is not a column number"))?;
        found[slot] = Some(index);
    }
    let mut out = [0; 5];
    for (i, f) in found.iter().enumerate() {
        out[i] = f.with_context(|| format!("--columns: no column given for {}", NAMES[i]))?;
    }
    Ok(out)
}

/// A hold window from the contact port.
#[derive(Debug, Clone, PartialEq)]
pub struct Window {
    /// Location.
    pub location: usize,
    /// Start and end, s.
    pub start: f64,
    /// End, s.
    pub end: f64,
}

/// Pairs the contact port's start and end bottles into hold windows.
pub fn windows(file: &Path, lines: &[Line]) -> Result<Vec<Window>> {
    let mut out = Vec::new();
    let mut open: Option<(usize, f64, usize)> = None;
    for line in lines {
        let [location, phase, ..] = &line.values[..] else {
            bail!("{}:{}: expected `location start|end`", file.display(), line.number);
        };
        let location: usize = location.parse().with_context(|| {
            format!("{}:{}: the location '{location}' is not a whole number", file.display(), line.number)
        })?;
        let start = match phase.trim_matches('"') {
            "start" | "0" => true,
            "end" | "1" => false,
            other => bail!("{}:{}: phase '{other}' is neither start nor end", file.display(), line.number),
        };
        match (start, open) {
            (true, None) => open = Some((location, line.stamp, line.number)),
            (true, Some((_, _, n))) => {
                bail!(
                    "{}:{}: a hold starts while the one from line {n} is still open",
                    file.display(),
                    line.number
                )
            }
            (false, Some((l, s, n))) => {
                if l != location {
                    bail!(
                        "{}:{}: the hold from line {n} starts at location {l} but ends at {location}",
                        file.display(),
                        line.number
                    );
                }
                out.push(Window { location, start: s, end: line.stamp });
                open = None;
            }
            (false, None) => bail!("{}:{}: a hold ends that never started", file.display(), line.number),
        }
    }
    if let Some((_, _, n)) = open {
        bail!("{}:{n}: the last hold never ends", file.display());
    }
    Ok(out)
}

pub fn import(args: &YarpArgs) -> Result<Outcome> {
    let columns = parse_columns(&args.columns)?;
    if args.samples == 0 {
        bail!("--samples must be at least 1");
    }
    let (joints_file, joints) = read_data_log(&args.joints)?;
    let (contacts_file, contact_lines) = read_data_log(&args.contacts)?;
    let holds = windows(&contacts_file, &contact_lines)?;
    if holds.is_empty() {
        bail!("{}: no hold windows", contacts_file.display());
    }
    let scale = match args.unit {
        Unit::Deg => std::f64::consts::PI / 180.0,
        Unit::Rad => 1.0,
    };
    let mut contacts = Vec::new();
    for (index, hold) in holds.iter().enumerate() {
        let inside: Vec<&Line> =
            joints.iter().filter(|l| l.stamp >= hold.start && l.stamp <= hold.end).collect();
        if inside.len() < args.samples {
            bail!(
                "{}: the hold window {} ({:.6}–{:.6} s, location {}) has {} joint samples in {}, fewer than --samples {}",
                contacts_file.display(),
                index,
                hold.start,
                hold.end,
                hold.location,
                inside.len(),
                joints_file.display(),
                args.samples
            );
        }
        let mut matrix = Vec::with_capacity(args.samples);
        let mut stamps = Vec::with_capacity(args.samples);
        for k in 0..args.samples {
            let line = inside[k * inside.len() / args.samples];
            let mut row = [0.0; 5];
            for (c, &column) in columns.iter().enumerate() {
                let text = line.values.get(column).with_context(|| {
                    format!(
                        "{}:{}: no value column {column} (the line has {})",
                        joints_file.display(),
                        line.number,
                        line.values.len()
                    )
                })?;
                let value: f64 = text.parse().with_context(|| {
                    format!(
                        "{}:{}: value column {column} '{text}' is not a number",
                        joints_file.display(),
                        line.number
                    )
                })?;
                row[c] = value * scale;
            }
            matrix.push(row);
            stamps.push((line.stamp * 1e9).round() as u64);
        }
        contacts.push(ImportedContact {
            index: index as u32,
            location: hold.location,
            wrist_yaw_rad: matrix[0][4],
            stamps_nanos: stamps,
            finger_stop: [FingerStop::ForceThreshold; FINGERS],
            matrix,
        });
    }
    // The joints' median sampling period gives the session's rate.
    let mut periods: Vec<f64> =
        joints.windows(2).map(|w| w[1].stamp - w[0].stamp).filter(|p| *p > 0.0).collect();
    periods.sort_by(f64::total_cmp);
    let rate_hz = periods.get(periods.len() / 2).map_or(50, |p| (1.0 / p).round().max(1.0) as u32);
    let source = match port_name(&args.joints) {
        Some(port) => PathBuf::from(format!("{} (port {port})", joints_file.display())),
        None => joints_file.clone(),
    };
    let count = contacts.len();
    write_session(
        &args.out,
        args.force,
        &args.object,
        args.session,
        &source,
        args.locations,
        rate_hz,
        contacts,
    )?;
    out!(
        "{}: {} session {}, {count} contacts from {} joint samples at {rate_hz} Hz",
        args.out.display(),
        args.object,
        args.session,
        joints.len()
    );
    Ok(Outcome::Ok)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(number: usize, stamp: f64, values: &[&str]) -> Line {
        Line { number, stamp, values: values.iter().map(|v| v.to_string()).collect() }
    }

    #[test]
    fn columns_parse_and_missing_ones_are_named() {
        assert_eq!(parse_columns("f1=0, f2=1,f3=2,spread=3,yaw=7").unwrap(), [0, 1, 2, 3, 7]);
        let err = parse_columns("f1=0,f2=1,f3=2,spread=3").unwrap_err().to_string();
        assert!(err.contains("no column given for yaw"), "{err}");
        assert!(parse_columns("thumb=1").unwrap_err().to_string().contains("unknown joint 'thumb'"));
    }

    #[test]
    fn windows_pair_starts_and_ends() {
        let f = Path::new("contacts/data.log");
        let lines = [
            line(1, 1.0, &["3", "start"]),
            line(2, 2.0, &["3", "end"]),
            line(3, 3.0, &["4", "0"]),
            line(4, 4.0, &["4", "1"]),
        ];
        let w = windows(f, &lines).unwrap();
        assert_eq!(
            w,
            [Window { location: 3, start: 1.0, end: 2.0 }, Window { location: 4, start: 3.0, end: 4.0 }]
        );
        let err = windows(f, &lines[..3]).unwrap_err().to_string();
        assert!(err.contains("contacts/data.log:3") && err.contains("never ends"), "{err}");
        let err = windows(f, &[line(1, 1.0, &["3", "start"]), line(2, 2.0, &["5", "end"])])
            .unwrap_err()
            .to_string();
        assert!(err.contains(":2:") && err.contains("ends at 5"), "{err}");
        let err = windows(f, &[line(7, 1.0, &["3", "end"])]).unwrap_err().to_string();
        assert!(err.contains(":7:") && err.contains("never started"), "{err}");
    }
}
