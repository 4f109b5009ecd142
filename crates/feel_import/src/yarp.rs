//! `feel import yarp`: sessions from YARP `yarpdatadumper` logs, kept whole.
//!
//! A dumper folder holds `data.log`, one line per bottle:
//! `counter stamp value value …` (nested bottles print in parentheses, which
//! are flattened), and `info.log` (the port name and type). A hand's joints
//! and a contact port are dumped to two folders; the contact port's values
//! are `location start|end` (or `location 0|1`), one bottle at the start and
//! one at the end of each hold window.
//!
//! The recording keeps every line of the joints' dump as a
//! `sensor_msgs/msg/JointState` on [`YARP_TOPIC`], stamped with the line's
//! stamp, its values in the dump's unit as joints `v0`, `v1`, … (the value
//! columns); the metadata names which of them are the matrix's columns and
//! the unit's factor, and feel's `/feel/contact` markers hold the windows.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use feel_log::channels::Columns;
use feel_log::{
    ChannelSource, Channels, Header, HoldRows, JointSeries, JointState, JointValue, KeptChannel, KeptMarker,
    KeptMessage, Time,
};
use feel_rig::{FINGERS, FingerStop};

use crate::ImportError;
use crate::session::{ImportedContact, ImportedSession, KeptBag};

/// Odd lines named one by one in the notes; the rest are counted.
const MAX_NAMED: usize = 5;

/// The shape most lines share (the first line's among equally common ones).
fn common_shape(lines: &[Line]) -> String {
    let mut counts: BTreeMap<&str, (usize, usize)> = BTreeMap::new();
    for (i, line) in lines.iter().enumerate() {
        counts.entry(&line.shape).or_insert((0, i)).0 += 1;
    }
    counts
        .into_iter()
        .max_by_key(|&(_, (count, first))| (count, std::cmp::Reverse(first)))
        .map(|(shape, _)| shape.to_owned())
        .unwrap_or_default()
}

/// The topic a dump's joint lines are kept on.
pub const YARP_TOPIC: &str = "/yarp/joints";

/// One `data.log` line.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    /// Line number in the file, from 1.
    pub number: usize,
    /// Stamp, s.
    pub stamp: f64,
    /// The values after the stamp, nested bottles flattened.
    pub values: Vec<String>,
    /// How the line's bottle nests: each run of values as its count, each
    /// nested bottle in parentheses (`(4)1 1` is `(a b c d) e f`). Lines of
    /// one port share it; a line that does not would put other values in
    /// the matrix's columns.
    pub shape: String,
}

/// A line's values after the counter and stamp, and its [`Line::shape`].
fn values_and_shape(rest: &str) -> (Vec<String>, String) {
    let mut values = Vec::new();
    let mut shape = String::new();
    let mut run = 0usize;
    let spaced = rest.replace('(', " ( ").replace(')', " ) ");
    for token in spaced.split_whitespace() {
        if token == "(" || token == ")" {
            if run > 0 {
                shape.push_str(&run.to_string());
                run = 0;
            }
            shape.push_str(token);
        } else {
            if run == 0 && shape.ends_with(|c: char| c.is_ascii_digit()) {
                shape.push(' ');
            }
            values.push(token.to_owned());
            run += 1;
        }
    }
    if run > 0 {
        if shape.ends_with(|c: char| c.is_ascii_digit()) {
            shape.push(' ');
        }
        shape.push_str(&run.to_string());
    }
    (values, shape)
}

fn invalid(at: String, reason: String) -> ImportError {
    ImportError::Invalid { source_name: at, reason }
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

/// A line that could not be read, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct BadLine {
    /// Line number in the file, from 1.
    pub number: usize,
    /// What is wrong with it.
    pub reason: String,
}

/// A dump's lines, read.
#[derive(Debug, Clone, PartialEq)]
pub struct DataLog {
    /// The `data.log` file.
    pub file: PathBuf,
    /// Its lines.
    pub lines: Vec<Line>,
    /// Lines that could not be read (no counter or stamp, a stamp before the
    /// line before's), in file order.
    pub bad: Vec<BadLine>,
    /// What the reader noticed (two stamps per line), for the user.
    pub notes: Vec<String>,
}

impl DataLog {
    /// The first bad line as an error, for a dump that must be whole (the
    /// contact port's).
    fn whole(self) -> Result<DataLog, ImportError> {
        match self.bad.first() {
            Some(bad) => Err(invalid(format!("{}:{}", self.file.display(), bad.number), bad.reason.clone())),
            None => Ok(self),
        }
    }
}

/// Reads a dumper folder's `data.log` (or the file itself). With two stamps
/// per line (sender's, then receiver's), the sender's is the stamp and the
/// receiver's is dropped, so the values start where they do with one. A line
/// that cannot be read is listed in [`DataLog::bad`], not an error.
pub fn read_data_log(path: &Path) -> Result<DataLog, ImportError> {
    let (file, mut lines, bad) = read_lines(path)?;
    let mut notes = Vec::new();
    if two_stamps(path, &lines) {
        notes.push(format!("{}: two stamps per line (--txTime --rxTime): the first is used", file.display()));
        for line in &mut lines {
            // The shape keeps the receiver's stamp: every line has it.
            line.values.remove(0);
        }
    }
    Ok(DataLog { file, lines, bad, notes })
}

/// One line read: `Err` says why it cannot be.
fn read_line(number: usize, raw: &str, last: Option<f64>) -> Result<Line, String> {
    let mut fields = raw.split_whitespace();
    let (Some(counter), Some(stamp)) = (fields.next(), fields.next()) else {
        return Err(format!("expected `counter stamp values…`, found '{}'", feel_log::prefix(raw, 80)));
    };
    if counter.contains(['(', ')']) || stamp.contains(['(', ')']) {
        return Err(format!("expected `counter stamp values…`, found '{}'", feel_log::prefix(raw, 80)));
    }
    // What follows the counter and the stamp, the two first words.
    let rest = raw.trim_start().strip_prefix(counter).unwrap_or_default();
    let rest = rest.trim_start().strip_prefix(stamp).unwrap_or_default();
    let (values, shape) = values_and_shape(rest);
    if counter.parse::<u64>().is_err() {
        return Err(format!("the counter '{}' is not a whole number", feel_log::prefix(counter, 40)));
    }
    let stamp: f64 = stamp
        .parse()
        .ok()
        .filter(|s: &f64| s.is_finite() && *s >= 0.0 && *s < f64::from(i32::MAX))
        .ok_or_else(|| {
            format!(
                "the stamp '{}' is not a time in seconds from 0 to 2^31 (what a ROS 2 stamp holds)",
                feel_log::prefix(stamp, 40)
            )
        })?;
    if let Some(last) = last
        && stamp < last
    {
        return Err(format!("stamp {stamp} is earlier than the line before ({last})"));
    }
    Ok(Line { number, stamp, values, shape })
}

fn read_lines(path: &Path) -> Result<(PathBuf, Vec<Line>, Vec<BadLine>), ImportError> {
    let file = if path.is_dir() { path.join("data.log") } else { path.to_path_buf() };
    let bytes =
        feel_log::read_input(&file).map_err(|source| ImportError::Io { path: file.clone(), source })?;
    let text = String::from_utf8(bytes).map_err(|e| {
        invalid(file.display().to_string(), format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()))
    })?;
    let mut lines: Vec<Line> = Vec::new();
    let mut bad = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        if raw.trim().is_empty() {
            continue;
        }
        match read_line(i + 1, raw, lines.last().map(|l| l.stamp)) {
            Ok(line) => lines.push(line),
            Err(reason) => bad.push(BadLine { number: i + 1, reason }),
        }
    }
    if lines.is_empty() {
        let why = bad.first().map_or(String::new(), |b| format!(" (line {}: {})", b.number, b.reason));
        return Err(invalid(file.display().to_string(), format!("no data lines{why}")));
    }
    Ok((file, lines, bad))
}

/// The port named in a dumper folder's `info.log`, if there is one.
fn port_name(folder: &Path) -> Option<String> {
    let text = std::fs::read_to_string(folder.join("info.log")).ok()?;
    text.split_whitespace().find(|w| w.starts_with('/')).map(str::to_owned)
}

/// Parses `NAME=INDEX,…` (the BH8's `f1=7,f2=8,f3=9,spread=10,yaw=15`, or
/// any hand's channels) into the channels' names and value columns, in the
/// order given; the BH8's five, given in any order, in theirs.
pub fn parse_columns(text: &str) -> Result<Vec<(String, usize)>, String> {
    let mut out: Vec<(String, usize)> = Vec::new();
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (name, index) = part.split_once('=').ok_or_else(|| format!("'{part}' is not NAME=INDEX"))?;
        let name = name.trim();
        if !feel_log::channels::valid_channel_name(name) {
            return Err(format!(
                "'{name}' is not a usable channel name (letters, digits, '_' or '-', starting with a letter)"
            ));
        }
        if out.iter().any(|(n, _)| n == name) {
            return Err(format!("channel '{name}' is given twice"));
        }
        let index: usize = index.trim().parse().map_err(|_| format!("'{index}' is not a column number"))?;
        out.push((name.to_owned(), index));
    }
    if out.is_empty() {
        return Err("no channels named".into());
    }
    let bh8 = feel_log::CHANNEL_NAMES;
    if out.iter().all(|(n, _)| bh8.contains(&n.as_str())) {
        // The BH8's names: all five, in its order (some only is one forgotten).
        if let Some(missing) = bh8.iter().find(|b| !out.iter().any(|(n, _)| n == *b)) {
            return Err(format!("no column given for {missing}"));
        }
        out.sort_by_key(|(n, _)| bh8.iter().position(|b| b == n));
    }
    Ok(out)
}

/// A hold window from the contact port.
#[derive(Debug, Clone, PartialEq)]
pub struct Window {
    /// Location.
    pub location: usize,
    /// Start, s.
    pub start: f64,
    /// End, s.
    pub end: f64,
}

/// Pairs the contact port's start and end bottles into hold windows.
pub fn windows(file: &Path, lines: &[Line]) -> Result<Vec<Window>, ImportError> {
    let mut out = Vec::new();
    let mut open: Option<(usize, f64, usize)> = None;
    for line in lines {
        let at = || format!("{}:{}", file.display(), line.number);
        let [location, phase, ..] = &line.values[..] else {
            return Err(invalid(at(), "expected `location start|end`".into()));
        };
        let location: usize = location
            .parse()
            .map_err(|_| invalid(at(), format!("the location '{location}' is not a whole number")))?;
        let start = match phase.trim_matches('"') {
            "start" | "0" => true,
            "end" | "1" => false,
            other => return Err(invalid(at(), format!("phase '{other}' is neither start nor end"))),
        };
        match (start, open) {
            (true, None) => open = Some((location, line.stamp, line.number)),
            (true, Some((_, _, n))) => {
                return Err(invalid(
                    at(),
                    format!("a hold starts while the one from line {n} is still open"),
                ));
            }
            (false, Some((l, s, n))) => {
                if l != location {
                    return Err(invalid(
                        at(),
                        format!("the hold from line {n} starts at location {l} but ends at {location}"),
                    ));
                }
                out.push(Window { location, start: s, end: line.stamp });
                open = None;
            }
            (false, None) => return Err(invalid(at(), "a hold ends that never started".into())),
        }
    }
    if let Some((_, _, n)) = open {
        return Err(invalid(format!("{}:{n}", file.display()), "the last hold never ends".into()));
    }
    Ok(out)
}

/// What `feel import yarp` needs besides the two dumps.
#[derive(Debug, Clone, PartialEq)]
pub struct YarpOptions {
    /// The channels and the value column each is read from (the BH8's
    /// finger 1–3, spread and wrist yaw, or any hand's; `yaw` is the wrist).
    pub columns: Vec<(String, usize)>,
    /// Multiplies every value (π/180 for degrees).
    pub scale: f64,
    /// Rows per contact (the protocol's samples per hold).
    pub samples: usize,
    /// Locations of the protocol.
    pub locations: usize,
    /// Wrist yaw between locations, degrees.
    pub location_step_deg: f64,
}

/// One dump's import: the session (without its labels), the dump's lines as
/// the recording keeps them, and notes for the user.
#[derive(Debug, Clone, PartialEq)]
pub struct YarpImport {
    /// Contacts, rate and provenance.
    pub session: ImportedSession,
    /// Every joint line, and the hold markers.
    pub kept: KeptBag,
    /// Joint lines read.
    pub joint_lines: usize,
    /// What the readers noticed.
    pub notes: Vec<String>,
}

/// Imports a joints dump and its contact dump: the joint lines read as
/// joint states, a contact cut from each hold window, the provenance said.
pub fn import_yarp(
    joints_path: &Path,
    contacts_path: &Path,
    options: &YarpOptions,
) -> Result<YarpImport, ImportError> {
    let joints = read_data_log(joints_path)?;
    let contacts_log = read_data_log(contacts_path)?.whole()?;
    let holds = windows(&contacts_log.file, &contacts_log.lines)?;
    let joints_name = joints.file.display().to_string();
    let contacts_name = contacts_log.file.display().to_string();
    if holds.is_empty() {
        return Err(invalid(contacts_name, "no hold windows".into()));
    }
    if options.samples == 0 {
        return Err(invalid(joints_name, "samples per contact must be at least 1".into()));
    }
    let mut notes = joints.notes.clone();
    notes.extend(contacts_log.notes.iter().cloned());
    let read = read_joint_lines(&joints, options, &mut notes)?;
    let columns = Channels::new(
        options
            .columns
            .iter()
            .map(|(name, column)| ChannelSource {
                name: name.clone(),
                topic: YARP_TOPIC.into(),
                joint: format!("v{column}"),
                value: JointValue::Position,
                scale: options.scale,
                // --unit deg|rad: either way the values are radians.
                unit: feel_log::channels::BH8_UNIT.to_owned(),
            })
            .collect(),
    )
    .map_err(|e| invalid(joints_name.clone(), format!("the columns: {e}")))?;
    let series = vec![(YARP_TOPIC.to_owned(), read.series)];
    // Every column is a value column of the lines, checked above.
    let found = Columns::find(&columns, &series)
        .map_err(|m| invalid(joints_name.clone(), format!("no value column '{}' in the lines", m.joint)))?;
    let cutter = HoldCut {
        joints_name: &joints_name,
        contacts_name: &contacts_name,
        options,
        columns: &columns,
        found: &found,
        left_out: &read.left_out,
        stamps: &read.stamps,
    };
    let (contacts, markers) = cutter.contacts(&holds, &mut notes)?;
    if contacts.is_empty() {
        return Err(invalid(
            contacts_name,
            format!("none of its {} hold windows could be cut: {}", holds.len(), notes.join("; ")),
        ));
    }
    let rate_hz = crate::session::median_rate_hz(&read.stamps).unwrap_or(1);
    let source = match port_name(joints_path) {
        Some(port) => format!("{joints_name} (port {port})"),
        None => joints_name.clone(),
    };
    let extra = BTreeMap::from([
        (
            "import.source_blake3".to_owned(),
            sources_blake3(&[joints.file.as_path(), contacts_log.file.as_path()])?,
        ),
        ("import.format".to_owned(), "yarp".to_owned()),
        ("import.contacts_source".to_owned(), contacts_name),
        ("import.samples".to_owned(), options.samples.to_string()),
        ("import.scale".to_owned(), format!("{:e}", options.scale)),
    ]);
    let channel = KeptChannel {
        topic: YARP_TOPIC.into(),
        schema_name: feel_log::JOINT_STATE_TYPE.into(),
        schema_encoding: "ros2msg".into(),
        schema_data: feel_log::schema::ros2msg_schema(feel_log::JOINT_STATE_TYPE)
            .unwrap_or_default()
            .into_bytes(),
        message_encoding: "cdr".into(),
        metadata: BTreeMap::new(),
    };
    Ok(YarpImport {
        session: ImportedSession {
            object: String::new(),
            session: 0,
            source,
            locations: options.locations,
            location_step_deg: options.location_step_deg,
            rate_hz,
            extra,
            channel_names: Vec::new(),
            contacts,
        },
        kept: KeptBag { channels: vec![channel], messages: read.messages, markers, columns },
        joint_lines: read.lines,
        notes,
    })
}

/// A joints dump's lines read as joint states.
struct JointLines {
    /// The lines kept, as the recording's reader will read them.
    series: JointSeries,
    /// The lines kept, as joint-state messages.
    messages: Vec<KeptMessage>,
    /// Each kept line's stamp, ns.
    stamps: Vec<u64>,
    /// Lines left out, each with the stamps it may stand at (ns) and its number.
    left_out: Vec<(u64, u64, usize)>,
    /// Lines of the common shape.
    lines: usize,
}

/// Every line as a joint state. A line that cannot be read, whose bottle
/// nests otherwise than most lines' (an extra nested bottle would put other
/// values in the matrix's columns), whose matrix values are not numbers or
/// whose stamp is not after the line before's is left out and named, and so
/// is any hold it falls in.
fn read_joint_lines(
    joints: &DataLog,
    options: &YarpOptions,
    notes: &mut Vec<String>,
) -> Result<JointLines, ImportError> {
    let joints_name = joints.file.display().to_string();
    let shape = common_shape(&joints.lines);
    let mut left_out: Vec<(u64, u64, usize)> = Vec::new();
    let mut leave_out = |lo: u64, hi: u64, number: usize, reason: String, notes: &mut Vec<String>| {
        left_out.push((lo, hi, number));
        if left_out.len() <= MAX_NAMED {
            notes.push(format!("{joints_name}:{number}: {reason}: line left out"));
        }
    };
    let nanos = |seconds: f64| (seconds * 1e9).round() as u64;
    // A line that cannot be read lies between the lines around it.
    for bad in &joints.bad {
        let after = joints.lines.partition_point(|l| l.number < bad.number);
        let lo = after.checked_sub(1).map_or(0, |i| nanos(joints.lines[i].stamp) + 1);
        let hi = joints.lines.get(after).map_or(u64::MAX, |l| nanos(l.stamp).saturating_sub(1));
        leave_out(lo, hi, bad.number, bad.reason.clone(), notes);
    }
    let mut lines: Vec<&Line> = Vec::with_capacity(joints.lines.len());
    for line in &joints.lines {
        if line.shape != shape {
            let t = nanos(line.stamp);
            let reason = format!("its bottle nests as '{}', most lines' as '{shape}'", line.shape);
            leave_out(t, t, line.number, reason, notes);
        } else {
            lines.push(line);
        }
    }
    let width = lines[0].values.len();
    let names: Vec<String> = (0..width).map(|i| format!("v{i}")).collect();
    for &(_, column) in &options.columns {
        if column >= width {
            return Err(invalid(
                format!("{}:{}", joints_name, lines[0].number),
                format!("no value column {column} (the line has {width})"),
            ));
        }
    }
    let mut series = JointSeries::default();
    let mut messages = Vec::with_capacity(lines.len());
    let mut stamps = Vec::with_capacity(lines.len());
    for line in &lines {
        let at = || format!("{joints_name}:{}", line.number);
        let stamp = nanos(line.stamp);
        let unreadable =
            options.columns.iter().find(|&&(_, column)| line.values[column].parse::<f64>().is_err());
        if let Some(&(_, column)) = unreadable {
            let reason = format!(
                "value column {column} '{}' is not a number",
                feel_log::prefix(&line.values[column], 40)
            );
            leave_out(stamp, stamp, line.number, reason, notes);
            continue;
        }
        if stamps.last().is_some_and(|&last| last >= stamp) {
            let reason = format!("stamp {} is not after the line before's", line.stamp);
            leave_out(stamp, stamp, line.number, reason, notes);
            continue;
        }
        let state = JointState {
            header: Header { stamp: Time::from_nanos(stamp), frame_id: String::new() },
            name: names.clone(),
            position: line.values.iter().map(|v| v.parse::<f64>().unwrap_or(f64::NAN)).collect(),
            velocity: Vec::new(),
            effort: Vec::new(),
        };
        let data = feel_log::encode(&state)
            .map_err(|e| invalid(at(), format!("cannot encode the line as a joint state: {e}")))?;
        let view =
            feel_log::cdr_read::JointStateView::read(&data).map_err(|e| invalid(at(), e.to_string()))?;
        series.push(stamp, &view).map_err(|e| invalid(at(), e.to_string()))?;
        messages.push(KeptMessage { channel: 0, log_time: stamp, publish_time: stamp, data });
        stamps.push(stamp);
    }
    if left_out.len() > MAX_NAMED {
        notes.push(format!("{joints_name}: {} lines in all are left out", left_out.len()));
    }
    Ok(JointLines { series, messages, stamps, left_out, lines: lines.len() })
}

/// Cuts the contacts of a contact dump's hold windows from the joint lines.
struct HoldCut<'a> {
    joints_name: &'a str,
    contacts_name: &'a str,
    options: &'a YarpOptions,
    columns: &'a Channels,
    found: &'a Columns<'a>,
    left_out: &'a [(u64, u64, usize)],
    stamps: &'a [u64],
}

impl HoldCut<'_> {
    /// A contact from each hold window whose lines are all kept, and the
    /// kept markers in log-time order.
    fn contacts(
        &self,
        holds: &[Window],
        notes: &mut Vec<String>,
    ) -> Result<(Vec<ImportedContact>, Vec<KeptMarker>), ImportError> {
        let (joints_name, options, columns) = (self.joints_name, self.options, self.columns);
        let mut contacts = Vec::new();
        let mut markers = Vec::new();
        for (index, hold) in holds.iter().enumerate() {
            let (start, end) = ((hold.start * 1e9).round() as u64, (hold.end * 1e9).round() as u64);
            let name = format!(
                "hold window {index} ({:.6}–{:.6} s, location {})",
                hold.start, hold.end, hold.location
            );
            if let Some(&(_, _, number)) = self.left_out.iter().find(|&&(lo, hi, _)| lo <= end && hi >= start)
            {
                notes.push(format!(
                    "{}: the {name} holds line {number} of {joints_name}, left out above: contact left out",
                    self.contacts_name
                ));
                continue;
            }
            let cut =
                self.found.cut(start, end, options.samples, HoldRows::EvenlySpaced).map_err(|reason| {
                    invalid(self.contacts_name.to_owned(), format!("the {name} in {joints_name}: {reason}"))
                })?;
            if hold.location >= options.locations || hold.location > usize::from(u8::MAX) {
                return Err(invalid(
                    self.contacts_name.to_owned(),
                    format!(
                        "the hold window {index} is at location {}, outside 0..{}",
                        hold.location, options.locations
                    ),
                ));
            }
            if let Some(bad) = cut.matrix.values().iter().position(|v| !v.is_finite()) {
                let (row, column) = (bad / columns.len(), bad % columns.len());
                notes.push(format!(
                    "{}: the {name}: {} (value column {}) is not a finite number at {:.6} s in {joints_name}: contact left out",
                    self.contacts_name,
                    columns.columns[column].name,
                    options.columns[column].1,
                    cut.stamps_nanos[row] as f64 * 1e-9
                ));
                continue;
            }
            let wrist_yaw_rad = match columns.wrist() {
                Some(wrist) => cut.matrix.row(0)[wrist],
                None => (hold.location as f64 * options.location_step_deg).to_radians(),
            };
            let contact = ImportedContact {
                index: index as u32,
                location: hold.location,
                wrist_yaw_rad,
                stamps_nanos: cut.stamps_nanos,
                finger_stop: [FingerStop::ForceThreshold; FINGERS],
                matrix: cut.matrix,
            };
            let at = |sample: usize| (self.stamps[sample], self.stamps[sample]);
            markers.extend(
                contact
                    .markers(at(cut.window.0), at(cut.window.1))
                    .map_err(|reason| invalid(self.contacts_name.to_owned(), reason.to_string()))?,
            );
            contacts.push(contact);
        }
        markers.sort_by_key(|m| m.log_time);
        Ok((contacts, markers))
    }
}

/// The BLAKE3 of the source files together: each file's length (u64, little
/// endian) and bytes, in turn.
fn sources_blake3(files: &[&Path]) -> Result<String, ImportError> {
    let mut blake3 = blake3::Hasher::new();
    for &file in files {
        let bytes =
            feel_log::read_input(file).map_err(|source| ImportError::Io { path: file.to_owned(), source })?;
        blake3.update(&(bytes.len() as u64).to_le_bytes());
        blake3.update(&bytes);
    }
    Ok(blake3.finalize().to_hex().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(number: usize, stamp: f64, values: &[&str]) -> Line {
        let values: Vec<String> = values.iter().map(|v| v.to_string()).collect();
        let shape = values_and_shape(&values.join(" ")).1;
        Line { number, stamp, values, shape }
    }

    #[test]
    fn columns_parse_and_missing_ones_are_named() {
        let indexes =
            |text: &str| -> Vec<usize> { parse_columns(text).unwrap().into_iter().map(|(_, c)| c).collect() };
        assert_eq!(indexes("f1=0, f2=1,f3=2,spread=3,yaw=7"), [0, 1, 2, 3, 7]);
        // The BH8's five in its order, whatever order they are given in.
        assert_eq!(indexes("yaw=7,spread=3,f3=2,f2=1,f1=0"), [0, 1, 2, 3, 7]);
        let err = parse_columns("f1=0,f2=1,f3=2,spread=3").unwrap_err();
        assert!(err.contains("no column given for yaw"), "{err}");
        // Any other hand: its channels in the order given.
        let hand = parse_columns("thumb=4,index=1,yaw=9").unwrap();
        assert_eq!(hand, [("thumb".to_owned(), 4), ("index".to_owned(), 1), ("yaw".to_owned(), 9)]);
        assert!(parse_columns("9lives=1").unwrap_err().contains("not a usable channel name"));
        assert!(parse_columns("a=1,a=2").unwrap_err().contains("given twice"));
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

    #[test]
    fn shapes_say_how_a_bottle_nests() {
        assert_eq!(values_and_shape(" (1 2 3 4) 7 0.5").1, "(4)2");
        assert_eq!(values_and_shape("(1 2 3) (4 7) 0.5").1, "(3)(2)1");
        assert_eq!(values_and_shape("1 2 (3)").1, "2(1)");
        assert_eq!(values_and_shape("1 2").0, ["1", "2"]);
    }

    /// A 4 s dump at 100 Hz with two holds; `edit` may change any line.
    fn dump(dir: &Path, edit: impl Fn(u32, String) -> String) -> (PathBuf, PathBuf) {
        let (joints, contacts) = (dir.join("hand"), dir.join("contacts"));
        for d in [&joints, &contacts] {
            std::fs::create_dir_all(d).unwrap();
        }
        let mut data = String::new();
        for i in 0..400u32 {
            let t = 1_700_000_000.0 + f64::from(i) * 0.01;
            let v = f64::from(i) * 0.001;
            data.push_str(&edit(i, format!("{i} {t:.6} ({v:.4} {v:.4} {v:.4} {v:.4}) 7 {:.4}", v * 0.1)));
            data.push('\n');
        }
        std::fs::write(joints.join("data.log"), data).unwrap();
        std::fs::write(
            contacts.join("data.log"),
            "0 1700000000.5 3 start\n1 1700000001.5 3 end\n2 1700000002.0 4 0\n3 1700000003.0 4 1\n",
        )
        .unwrap();
        (joints, contacts)
    }

    fn options() -> YarpOptions {
        YarpOptions {
            columns: parse_columns("f1=1,f2=2,f3=3,spread=0,yaw=5").unwrap(),
            scale: 1.0,
            samples: 50,
            locations: 30,
            location_step_deg: 12.0,
        }
    }

    #[test]
    fn a_line_that_nests_otherwise_or_a_nan_costs_only_its_contact() {
        let scratch = tempfile::Builder::new().prefix("feel-yarp-shape-").tempdir().unwrap();
        let dir = scratch.path();
        // Line 121 (inside the first hold) carries an extra nested bottle of
        // the same number of values: flattened, its columns would shift.
        let (joints, contacts) = dump(&dir.join("nested"), |i, line| {
            if i == 120 { format!("{i} 1700000001.200000 (9 9 9) (9 7) 9") } else { line }
        });
        let import = import_yarp(&joints, &contacts, &options()).unwrap();
        let kept: Vec<u32> = import.session.contacts.iter().map(|c| c.index).collect();
        assert_eq!(kept, [1], "{:?}", import.notes);
        assert_eq!(import.joint_lines, 399);
        let notes = import.notes.join("\n");
        assert!(
            notes.contains("data.log:121: its bottle nests as '(3)(2)1', most lines' as '(4)2'"),
            "{notes}"
        );
        assert!(notes.contains("hold window 0") && notes.contains("holds line 121"), "{notes}");
        assert!(import.session.contacts[0].matrix.values().iter().all(|v| *v < 1.0));

        // A NaN in the second hold: that contact is left out and named.
        let (joints, contacts) =
            dump(
                &dir.join("nan"),
                |i, line| {
                    if i == 250 { line.replacen("(0.2500", "(nan", 1) } else { line }
                },
            );
        let import = import_yarp(&joints, &contacts, &options()).unwrap();
        let kept: Vec<u32> = import.session.contacts.iter().map(|c| c.index).collect();
        assert_eq!(kept, [0], "{:?}", import.notes);
        let notes = import.notes.join("\n");
        assert!(
            notes.contains("hold window 1")
                && notes.contains("spread (value column 0) is not a finite number"),
            "{notes}"
        );
    }

    /// A change to one line of a joints dump.
    #[derive(Debug, Clone)]
    enum LineChange {
        /// A value (at this share of the line's words) replaced.
        Value(f64, &'static str),
        /// A parenthesis inserted before this share's word.
        Paren(f64, bool),
        /// The line cut to this share of its characters.
        Cut(f64),
        /// The line removed.
        Remove,
        /// The line said twice.
        Twice,
        /// The stamp moved by this many seconds.
        Stamp(f64),
    }

    fn line_change() -> impl proptest::strategy::Strategy<Value = LineChange> {
        use proptest::prelude::*;
        let value = prop_oneof![
            Just("nan"),
            Just("inf"),
            Just("-inf"),
            Just("1e308"),
            Just("abc"),
            Just("\"x y\""),
            Just("()"),
            Just("((1 2))"),
            Just("9"),
        ];
        prop_oneof![
            (0.0..1.0, value).prop_map(|(at, v)| LineChange::Value(at, v)),
            (0.0..1.0, any::<bool>()).prop_map(|(at, open)| LineChange::Paren(at, open)),
            (0.0..1.0).prop_map(LineChange::Cut),
            Just(LineChange::Remove),
            Just(LineChange::Twice),
            prop_oneof![Just(-1.0), Just(-0.01), Just(0.0), Just(0.005), Just(1e9)]
                .prop_map(LineChange::Stamp),
        ]
    }

    fn changed_line(line: &str, change: &LineChange) -> Vec<String> {
        let words: Vec<&str> = line.split(' ').collect();
        let at = |share: f64| ((share * words.len() as f64) as usize).min(words.len() - 1);
        match change {
            LineChange::Value(share, v) => {
                let k = at(*share).max(2);
                let mut w: Vec<String> = words.iter().map(|s| (*s).to_owned()).collect();
                if k < w.len() {
                    w[k] = (*v).to_owned();
                }
                vec![w.join(" ")]
            }
            LineChange::Paren(share, open) => {
                let k = at(*share);
                let mut w: Vec<String> = words.iter().map(|s| (*s).to_owned()).collect();
                w.insert(k, if *open { "(".into() } else { ")".into() });
                vec![w.join(" ")]
            }
            LineChange::Cut(share) => vec![line.chars().take((share * line.len() as f64) as usize).collect()],
            LineChange::Remove => vec![],
            LineChange::Twice => vec![line.to_owned(), line.to_owned()],
            LineChange::Stamp(by) => {
                let stamp: f64 = words[1].parse().unwrap_or(0.0);
                let mut w: Vec<String> = words.iter().map(|s| (*s).to_owned()).collect();
                w[1] = format!("{:.6}", stamp + by);
                vec![w.join(" ")]
            }
        }
    }

    proptest::proptest! {
        // 256 cases in every test run; PROPTEST_CASES=N for a longer search.
        #![proptest_config(proptest::prelude::ProptestConfig {
            cases: feel_fuzz::cases(256),
            ..Default::default()
        })]

        /// Lines changed anywhere: nothing panics; the import is refused
        /// with the file named, or every contact it keeps holds finite values
        /// and a hold no change touched is kept exactly.
        #[test]
        fn changed_lines_cost_at_most_the_contacts_they_fall_in(
            changes in proptest::collection::vec((0usize..400, line_change()), 1..4)
        ) {
            use std::sync::atomic::{AtomicUsize, Ordering};
            static CASE: AtomicUsize = AtomicUsize::new(0);
            static ORIGINAL: std::sync::OnceLock<Vec<ImportedContact>> = std::sync::OnceLock::new();
            std::thread_local! {
                // The cases' folder, removed when the test's thread ends.
                static BASE: tempfile::TempDir =
                    tempfile::Builder::new().prefix("feel-yarp-fuzz-").tempdir().unwrap();
            }
            let base = BASE.with(|dir| dir.path().to_path_buf());
            let original = ORIGINAL.get_or_init(|| {
                let (joints, contacts) = dump(&base.join("original"), |_, line| line);
                import_yarp(&joints, &contacts, &options()).unwrap().session.contacts
            });
            let dir = base.join(format!("case-{}", CASE.fetch_add(1, Ordering::Relaxed)));
            let lines: Vec<String> = (0..400u32)
                .map(|i| {
                    let t = 1_700_000_000.0 + f64::from(i) * 0.01;
                    let v = f64::from(i) * 0.001;
                    format!("{i} {t:.6} ({v:.4} {v:.4} {v:.4} {v:.4}) 7 {:.4}", v * 0.1)
                })
                .collect();
            let mut text = String::new();
            let mut touched = Vec::new();
            for (i, line) in lines.iter().enumerate() {
                let mut out = vec![line.clone()];
                for (_, change) in changes.iter().filter(|(k, _)| *k == i) {
                    out = out.iter().flat_map(|l| changed_line(l, change)).collect();
                    touched.push(i);
                }
                for l in out {
                    text.push_str(&l);
                    text.push('\n');
                }
            }
            let (joints, contacts) = dump(&dir, |_, line| line);
            std::fs::write(joints.join("data.log"), text).unwrap();
            let imported = import_yarp(&joints, &contacts, &options());
            std::fs::remove_dir_all(&dir).unwrap();
            match imported {
                Err(e) => {
                    // Grouped by reason: the text after the file, numbers left out.
                    let said = e.to_string();
                    let reason = said.split_once("data.log").map_or(said.as_str(), |(_, r)| r);
                    let reason: String = reason.chars().filter(|c| !c.is_ascii_digit()).take(90).collect();
                    feel_fuzz::tally("yarp", &format!("refused{reason}"));
                    proptest::prop_assert!(e.to_string().contains("data.log"), "{e}");
                }
                Ok(import) => {
                    let kept = import.session.contacts.len();
                    let named = import.notes.iter().any(|n| n.contains("left out"));
                    feel_fuzz::tally("yarp", match (kept, named) {
                        (2, false) => "imported whole",
                        (_, true) => "imported, lines or contacts left out and named",
                        _ => "imported, contacts missing without a note",
                    });
                    for c in &import.session.contacts {
                        proptest::prop_assert!(c.matrix.values().iter().all(|v| v.is_finite()));
                    }
                    // Holds: lines 50..=150 and 200..=300.
                    for (k, range) in [(0u32, 50usize..=150usize), (1, 200..=300)] {
                        let near = |i: &usize| (range.start().saturating_sub(1)..=range.end() + 1).contains(i);
                        if !touched.iter().any(near) {
                            let kept = import.session.contacts.iter().find(|c| c.index == k);
                            let was = original.iter().find(|c| c.index == k);
                            proptest::prop_assert_eq!(kept, was, "notes: {:?}", import.notes);
                        }
                    }
                }
            }
        }
    }
}
