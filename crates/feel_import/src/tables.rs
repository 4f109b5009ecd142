//! Contacts as tables: a folder of per-contact CSV matrices (the paper's
//! layout, `feel import matrices`) and, with the `tables` feature, the
//! contacts table `feel convert` writes (Parquet or CSV, `feel import
//! contacts`). Both name locations by index only and carry the BH8's five
//! channels.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use feel_log::Matrix;
use feel_rig::{FINGERS, FingerStop};

use crate::ImportError;
use crate::session::{ImportedContact, ImportedSession, evenly_stamped};

/// The matrix's columns in a table, the BH8's channels.
pub const MATRIX_COLUMNS: [&str; 5] = feel_log::CHANNEL_NAMES;

/// A session of contacts from a source that names locations by index only:
/// the locations are spread around the whole base.
pub fn indexed_session(
    object: &str,
    session: u32,
    source: &Path,
    locations: usize,
    rate_hz: u32,
    contacts: Vec<ImportedContact>,
) -> ImportedSession {
    ImportedSession {
        object: object.to_owned(),
        session,
        source: source.display().to_string(),
        locations,
        location_step_deg: 360.0 / locations.max(1) as f64,
        rate_hz,
        extra: BTreeMap::new(),
        channel_names: Vec::new(),
        contacts,
    }
}

fn invalid(source: &Path, reason: String) -> ImportError {
    ImportError::Invalid { source_name: source.display().to_string(), reason }
}

/// The last run of digits in `text`.
fn last_number(text: &str) -> Option<u32> {
    let digits: String = text
        .chars()
        .rev()
        .skip_while(|c| !c.is_ascii_digit())
        .take_while(char::is_ascii_digit)
        .collect::<String>()
        .chars()
        .rev()
        .collect();
    digits.parse().ok()
}

/// A folder of per-contact CSV matrices (rows: samples; columns: finger
/// 1–3, spread, wrist yaw; a header row allowed): one session, its contacts
/// in file-name order, each file's location the last number in its name.
/// Object and session come from the path (…/OBJECT/session-NN/) unless
/// given; rows are `rate_hz` apart, contacts a second apart.
pub fn matrices_session(
    folder: &Path,
    object: Option<&str>,
    session: Option<u32>,
    locations: usize,
    rate_hz: u32,
) -> Result<ImportedSession, ImportError> {
    let name = |p: &Path| p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let object = match object {
        Some(o) => o.to_owned(),
        None => folder
            .parent()
            .map(name)
            .filter(|n| !n.is_empty())
            .ok_or_else(|| invalid(folder, "no object in the path; give the object".into()))?,
    };
    let session = match session {
        Some(s) => s,
        None => last_number(&name(folder)).ok_or_else(|| {
            invalid(folder, "no session number in the folder name; give the session".into())
        })?,
    };
    if rate_hz == 0 {
        return Err(invalid(folder, "a rate of 0 Hz".into()));
    }
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| ImportError::Io { path, source }
    };
    let mut files: Vec<PathBuf> = std::fs::read_dir(folder)
        .map_err(io(folder))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "csv"))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(invalid(folder, "no .csv files".into()));
    }
    let period = 1_000_000_000 / u64::from(rate_hz);
    let mut contacts = Vec::new();
    let mut next_start = 0u64;
    for (index, file) in files.iter().enumerate() {
        let stem = file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let location = last_number(&stem)
            .ok_or_else(|| invalid(file, "no location number in the file name".into()))?
            as usize;
        let text = std::fs::read_to_string(file).map_err(io(file))?;
        let mut rows = Vec::new();
        for (line_number, line) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
            let at = || PathBuf::from(format!("{}:{}", file.display(), line_number + 1));
            let fields: Vec<&str> = line.split([',', ';', '\t', ' ']).filter(|f| !f.is_empty()).collect();
            let values: Result<Vec<f64>, _> = fields.iter().map(|f| f.trim().parse::<f64>()).collect();
            match values {
                Ok(v) if v.len() == MATRIX_COLUMNS.len() => rows.push([v[0], v[1], v[2], v[3], v[4]]),
                Ok(v) => {
                    return Err(invalid(
                        &at(),
                        format!("{} columns, expected 5 (finger 1-3, spread, wrist yaw)", v.len()),
                    ));
                }
                // A header row is allowed on the first line.
                Err(_) if line_number == 0 => {}
                Err(_) => return Err(invalid(&at(), format!("'{line}' is not five numbers"))),
            }
        }
        if rows.is_empty() {
            return Err(invalid(file, "no samples".into()));
        }
        let start = next_start;
        next_start = start + (rows.len() as u64 + 50) * period;
        contacts.push(ImportedContact {
            index: index as u32,
            location,
            wrist_yaw_rad: rows[0][4],
            stamps_nanos: evenly_stamped(start, period, rows.len()),
            finger_stop: [FingerStop::ForceThreshold; FINGERS],
            matrix: Matrix::from_rows(&rows),
        });
    }
    Ok(indexed_session(&object, session, folder, locations, rate_hz, contacts))
}

#[cfg(feature = "tables")]
pub use contacts::contacts_sessions;

#[cfg(feature = "tables")]
mod contacts {
    use std::collections::{BTreeMap, BTreeSet};
    use std::path::Path;

    use feel_log::Matrix;
    use feel_results::convert::columns as col;
    use feel_rig::FingerStop;
    use feel_tables::ReadTable;

    use super::{indexed_session, invalid};
    use crate::ImportError;
    use crate::session::{ImportedContact, ImportedSession, evenly_stamped};

    /// The contacts table `feel convert` writes (Parquet or CSV), back to
    /// sessions: one per (object, session), in that order; rows of one
    /// (object, session) from several files (a live batch) are refused.
    pub fn contacts_sessions(path: &Path, locations: usize) -> Result<Vec<ImportedSession>, ImportError> {
        let table = ContactsTable::read(path)?;
        // (object, session) → contact index → rows
        let mut sessions: BTreeMap<(String, u32), BTreeMap<u32, Vec<usize>>> = BTreeMap::new();
        for row in 0..table.rows {
            sessions
                .entry((table.object[row].clone(), table.session[row]))
                .or_default()
                .entry(table.contact[row])
                .or_default()
                .push(row);
        }
        table.check_one_file_per_session()?;
        // Labels first: a label that cannot name a file is the first thing to say.
        for (object, _) in sessions.keys() {
            crate::session::check_label(object, &path.display().to_string())?;
        }
        let mut out = Vec::with_capacity(sessions.len());
        for ((object, session), by_contact) in &sessions {
            // A table of several hands fills the channels a session lacks with NaN: its own are the rest.
            let rows: Vec<usize> = by_contact.values().flatten().copied().collect();
            let kept: Vec<usize> = (0..table.columns.len())
                .filter(|&m| rows.iter().any(|&r| !table.columns[m][r].is_nan()))
                .collect();
            let mut contacts = Vec::new();
            for (&index, rows) in by_contact {
                let what = format!("{object} session {session} contact {index}");
                contacts.push(table.contact(&what, index, rows, &kept)?);
            }
            let rate = contacts
                .first()
                .and_then(|c| c.stamps_nanos.get(..2))
                .map_or(50, |s| (1_000_000_000 / (s[1] - s[0]).max(1)) as u32);
            let mut imported = indexed_session(object, *session, path, locations, rate, contacts);
            imported.channel_names = kept.iter().map(|&m| table.channel_names[m].clone()).collect();
            out.push(imported);
        }
        if out.is_empty() {
            return Err(invalid(path, "the table has no rows".into()));
        }
        Ok(out)
    }

    /// A contacts table's columns.
    struct ContactsTable<'a> {
        path: &'a Path,
        rows: usize,
        session: Vec<u32>,
        object: Vec<String>,
        contact: Vec<u32>,
        location: Vec<u32>,
        yaw: Vec<f64>,
        start: Vec<u64>,
        end: Vec<u64>,
        sample: Vec<u32>,
        stops: [Vec<String>; 3],
        /// Each row's stamp, if the table has them.
        stamps: Option<Vec<u64>>,
        /// The source file of each row, if the table says.
        file: Option<Vec<String>>,
        /// The channels' names and values.
        channel_names: Vec<String>,
        columns: Vec<Vec<f64>>,
    }

    impl<'a> ContactsTable<'a> {
        fn read(path: &'a Path) -> Result<ContactsTable<'a>, ImportError> {
            // The table's own errors name the file and the column.
            let t = ReadTable::open(path)?;
            let (session, object, contact, location) =
                (t.u32(col::SESSION)?, t.str(col::OBJECT)?, t.u32(col::CONTACT)?, t.u32(col::LOCATION)?);
            let (yaw, start, end, sample) = (
                t.f64(col::WRIST_YAW_RAD)?,
                t.u64(col::START_NANOS)?,
                t.u64(col::END_NANOS)?,
                t.u32(col::SAMPLE)?,
            );
            let stops = [t.str(&col::stop(0))?, t.str(&col::stop(1))?, t.str(&col::stop(2))?];
            // Tables written before convert kept each row's stamp have none:
            // their rows are spread evenly over the hold.
            let stamps = if t.has(col::STAMP_NANOS) { Some(t.u64(col::STAMP_NANOS)?) } else { None };
            // The channels are the columns after `sample`, a name that clashes
            // with a key column prefixed `channel_` (as convert writes them).
            let names = t.names();
            let after = names.iter().position(|n| n == col::SAMPLE).map_or(names.len(), |i| i + 1);
            let channel_columns: Vec<&String> = names[after..].iter().collect();
            if channel_columns.is_empty() {
                return Err(invalid(
                    path,
                    "no channel columns after 'sample' (f1, f2, f3, spread, yaw for the BH8)".into(),
                ));
            }
            let channel_names: Vec<String> = channel_columns
                .iter()
                .map(|n| match n.strip_prefix(col::CHANNEL_PREFIX) {
                    Some(key) if names[..after].iter().any(|k| k == key) => key.to_owned(),
                    _ => (*n).clone(),
                })
                .collect();
            let columns: Vec<Vec<f64>> =
                channel_columns.iter().map(|m| t.f64(m)).collect::<Result<_, _>>()?;
            let file = if t.has(col::FILE) { Some(t.str(col::FILE)?) } else { None };
            Ok(ContactsTable {
                path,
                rows: t.rows(),
                session,
                object,
                contact,
                location,
                yaw,
                start,
                end,
                sample,
                stops,
                stamps,
                file,
                channel_names,
                columns,
            })
        }

        /// Refuses an (object, session) whose rows come from several files.
        fn check_one_file_per_session(&self) -> Result<(), ImportError> {
            let Some(file) = &self.file else { return Ok(()) };
            let mut sources: BTreeMap<(&str, u32), BTreeSet<&str>> = BTreeMap::new();
            for row in 0..self.rows {
                sources.entry((&self.object[row], self.session[row])).or_default().insert(&file[row]);
            }
            match sources.iter().find(|(_, f)| f.len() > 1) {
                Some(((o, s), files)) => {
                    let list: Vec<&str> = files.iter().copied().take(3).collect();
                    Err(invalid(
                        self.path,
                        format!(
                            "{o} session {s} comes from {} files ({}{}): import one file's rows at a time (filter the table on its file column)",
                            files.len(),
                            list.join(", "),
                            if files.len() > 3 { ", …" } else { "" }
                        ),
                    ))
                }
                None => Ok(()),
            }
        }

        /// One contact from its rows, with the channels `kept`.
        fn contact(
            &self,
            what: &str,
            index: u32,
            rows: &[usize],
            kept: &[usize],
        ) -> Result<ImportedContact, ImportError> {
            let path = self.path;
            let mut rows = rows.to_vec();
            rows.sort_by_key(|&r| self.sample[r]);
            if rows.iter().enumerate().any(|(i, &r)| self.sample[r] as usize != i) {
                return Err(invalid(path, format!("{what}: sample numbers are not 0..{}", rows.len())));
            }
            let first = rows[0];
            let (start, end) = (self.start[first], self.end[first]);
            let n = rows.len() as u64;
            if end < start {
                return Err(invalid(
                    path,
                    format!("{what}: it ends ({end} ns) before it starts ({start} ns)"),
                ));
            }
            let period = if n > 1 { (end - start) / (n - 1) } else { 20_000_000 };
            let mut finger_stop = [FingerStop::ForceThreshold; 3];
            for (stop, names) in finger_stop.iter_mut().zip(&self.stops) {
                *stop = FingerStop::from_name(&names[first]).ok_or_else(|| {
                    invalid(
                        path,
                        format!(
                            "{what}: unknown finger stop '{}' (expected force, travel-limit or timeout)",
                            names[first]
                        ),
                    )
                })?;
            }
            let mut matrix = Matrix::with_capacity(kept.len(), rows.len());
            let mut values = Vec::with_capacity(kept.len());
            for &r in &rows {
                values.clear();
                values.extend(kept.iter().map(|&m| self.columns[m][r]));
                matrix.push_row(&values);
            }
            let stamps_nanos = match &self.stamps {
                Some(stamps) => {
                    let own: Vec<u64> = rows.iter().map(|&r| stamps[r]).collect();
                    if own.windows(2).any(|w| w[1] <= w[0]) {
                        return Err(invalid(path, format!("{what}: its samples' stamps do not increase")));
                    }
                    own
                }
                None => evenly_stamped(start, period, rows.len()),
            };
            Ok(ImportedContact {
                index,
                location: self.location[first] as usize,
                wrist_yaw_rad: self.yaw[first],
                stamps_nanos,
                finger_stop,
                matrix,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_taken_from_the_end_of_names() {
        assert_eq!(last_number("session-07"), Some(7));
        assert_eq!(last_number("contact_3_loc12"), Some(12));
        assert_eq!(last_number("box1"), Some(1));
        assert_eq!(last_number("none"), None);
    }

    #[test]
    fn matrices_name_their_location_object_and_session_from_the_path() {
        let scratch = tempfile::Builder::new().prefix("feel-import-matrices-").tempdir().unwrap();
        let dir = scratch.path();
        let folder = dir.join("box2").join("session-04");
        std::fs::create_dir_all(&folder).unwrap();
        std::fs::write(folder.join("loc-07.csv"), "f1,f2,f3,spread,yaw\n1,2,3,4,0.5\n1,2,3,4,0.5\n").unwrap();
        let session = matrices_session(&folder, None, None, 30, 50).unwrap();
        assert_eq!((session.object.as_str(), session.session), ("box2", 4));
        let c = &session.contacts[0];
        assert_eq!((c.location, c.matrix.samples(), c.wrist_yaw_rad), (7, 2, 0.5));
        assert_eq!(c.stamps_nanos, [0, 20_000_000]);
        std::fs::write(folder.join("loc-08.csv"), "1,2,3,4,5\nx,2,3,4,5\n").unwrap();
        let err = matrices_session(&folder, None, None, 30, 50).unwrap_err().to_string();
        assert!(err.contains("loc-08.csv:2: 'x,2,3,4,5' is not five numbers"), "{err}");
    }
}
