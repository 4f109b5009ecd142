//! rosbag2 bags as `ros2 bag record` writes them: a folder with
//! `metadata.yaml` and storage files (`.mcap` or `.db3`, optionally
//! compressed with zstd per file or per message), or a storage file alone.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use feel_log::scan::{self, ScanError};
use rusqlite::{Connection, OpenFlags};

use crate::ImportError;

/// A bag's storage format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Storage {
    /// MCAP files (profile `ros2`).
    Mcap,
    /// SQLite3 databases.
    Sqlite3,
}

impl Storage {
    /// As `metadata.yaml` names it.
    pub fn name(self) -> &'static str {
        match self {
            Storage::Mcap => "mcap",
            Storage::Sqlite3 => "sqlite3",
        }
    }
}

/// Bag-level compression (`ros2 bag record --compression-mode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compression {
    /// None.
    None,
    /// Each storage file is a zstd stream.
    File,
    /// Each message's data is a zstd stream.
    Message,
}

/// One topic of a bag.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagTopic {
    /// Topic name.
    pub name: String,
    /// ROS 2 type (`sensor_msgs/msg/JointState`).
    pub type_name: String,
    /// Serialization format (`cdr`).
    pub serialization_format: String,
    /// Encoding of its message definition (`ros2msg`, `ros2idl`); empty if
    /// the bag has none for it.
    pub schema_encoding: String,
    /// The message definition, as the bag holds it.
    pub schema_data: Vec<u8>,
    /// The QoS profiles its publishers offered, as rosbag2 writes them.
    pub offered_qos_profiles: Option<String>,
}

/// One message of a bag, borrowed.
#[derive(Debug, Clone, Copy)]
pub struct BagMessage<'a> {
    /// Its topic.
    pub topic: &'a BagTopic,
    /// When the recorder received it, ns.
    pub receive_nanos: u64,
    /// When it was published, ns, where the storage says (MCAP); else the
    /// receive time.
    pub publish_nanos: u64,
    /// The serialized message.
    pub data: &'a [u8],
}

/// A bag, opened: which files, what storage, what compression.
#[derive(Debug, Clone)]
pub struct Bag {
    /// The path as given (a folder or a file).
    pub path: PathBuf,
    /// Storage files, in order.
    pub files: Vec<PathBuf>,
    /// Storage format.
    pub storage: Storage,
    /// Bag-level compression.
    pub compression: Compression,
    /// BLAKE3 of the bag: each file (`metadata.yaml` first, then the storage
    /// files in order) as its name, its length and its bytes.
    pub blake3: String,
}

/// What reading a bag left unread.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct BagReport {
    /// Damaged parts of MCAP storage files, each naming the file and offset.
    pub damage: Vec<String>,
}

fn bag_error(path: &Path, reason: impl Into<String>) -> ImportError {
    ImportError::Bag { path: path.into(), reason: reason.into() }
}

fn read(path: &Path) -> Result<Vec<u8>, ImportError> {
    feel_log::read_input(path).map_err(|source| ImportError::Io { path: path.into(), source })
}

fn storage_of(file: &Path) -> Option<Storage> {
    let name = file.file_name()?.to_string_lossy().to_lowercase();
    let name = name.strip_suffix(".zstd").unwrap_or(&name);
    if name.ends_with(".mcap") {
        Some(Storage::Mcap)
    } else if name.ends_with(".db3") {
        Some(Storage::Sqlite3)
    } else {
        None
    }
}

impl Bag {
    /// Opens a bag folder (with `metadata.yaml`) or a single `.mcap`/`.db3` file.
    pub fn open(path: &Path) -> Result<Bag, ImportError> {
        let mut hasher = blake3::Hasher::new();
        let mut hash = |name: &str, bytes: &[u8]| {
            hasher.update(&(name.len() as u64).to_le_bytes());
            hasher.update(name.as_bytes());
            hasher.update(&(bytes.len() as u64).to_le_bytes());
            hasher.update(bytes);
        };
        let (files, storage, compression) = if path.is_dir() {
            let metadata = path.join("metadata.yaml");
            if !metadata.exists() {
                return Err(bag_error(
                    path,
                    "a folder without metadata.yaml is not a rosbag2 bag (give the .mcap or .db3 file itself)",
                ));
            }
            let text = read(&metadata)?;
            hash("metadata.yaml", &text);
            let text = String::from_utf8(text).map_err(|_| bag_error(&metadata, "not UTF-8"))?;
            let (names, storage, compression) = parse_metadata(&text).map_err(|e| bag_error(&metadata, e))?;
            (names.iter().map(|n| path.join(n)).collect::<Vec<_>>(), storage, compression)
        } else if path.is_file() {
            let storage = storage_of(path).ok_or_else(|| {
                bag_error(path, "not a rosbag2 storage file (expected .mcap or .db3, or a bag folder)")
            })?;
            (vec![path.to_path_buf()], storage, Compression::None)
        } else {
            return Err(ImportError::Io {
                path: path.into(),
                source: std::io::Error::new(std::io::ErrorKind::NotFound, "no such file or folder"),
            });
        };
        for file in &files {
            let name = file.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            hash(&name, &read(file)?);
        }
        Ok(Bag {
            path: path.into(),
            files,
            storage,
            compression,
            blake3: hasher.finalize().to_hex().to_string(),
        })
    }

    /// Calls `visit` for every message on one of `topics`, file by file, in
    /// each file's order.
    pub fn read(
        &self,
        topics: &[&str],
        visit: &mut dyn FnMut(BagMessage<'_>) -> Result<(), String>,
    ) -> Result<BagReport, ImportError> {
        let mut report = BagReport::default();
        let mut inflated = Vec::new();
        for file in &self.files {
            let bytes = read(file)?;
            let mut visit_one = |message: BagMessage<'_>| -> Result<(), String> {
                if self.compression == Compression::Message {
                    inflated = inflate_bounded(message.data, MAX_MESSAGE_BYTES)
                        .map_err(|e| format!("{}: a message {e}", message.topic.name))?;
                    visit(BagMessage { data: &inflated, ..message })
                } else {
                    visit(message)
                }
            };
            match self.storage {
                Storage::Mcap => {
                    let bytes = inflate_file(file, bytes, self.compression)?;
                    read_mcap(file, &bytes, topics, &mut visit_one, &mut report)?
                }
                Storage::Sqlite3 => {
                    let log = PathBuf::from(format!("{}-wal", file.display()));
                    if std::fs::metadata(&log).is_ok_and(|m| m.len() > 0) {
                        report.damage.push(format!(
                            "{}: its write-ahead log {} is not read (the recorder did not close the bag); the messages in it are missing",
                            file.display(),
                            log.display()
                        ));
                    }
                    read_sqlite(file, bytes, self.compression, topics, &mut visit_one)?
                }
            }
        }
        Ok(report)
    }

    /// Every topic of the bag.
    pub fn topics(&self) -> Result<Vec<BagTopic>, ImportError> {
        let mut all: BTreeMap<String, BagTopic> = BTreeMap::new();
        for file in &self.files {
            let topics = match self.storage {
                Storage::Mcap => mcap_topics(file, &inflate_file(file, read(file)?, self.compression)?)?,
                Storage::Sqlite3 => {
                    with_database(file, read(file)?, self.compression, |db| sqlite_topics(file, db))?
                }
            };
            for topic in topics {
                all.entry(topic.name.clone()).or_insert(topic);
            }
        }
        Ok(all.into_values().collect())
    }
}

/// One topic of a bag, as `ros2 bag info` lists it.
#[derive(Debug, Clone, PartialEq)]
pub struct TopicSummary {
    /// The topic.
    pub topic: BagTopic,
    /// Messages.
    pub messages: u64,
    /// First and last receive time, ns.
    pub span_nanos: Option<(u64, u64)>,
    /// For a `sensor_msgs/msg/JointState` topic, the joint names of its first message.
    pub joints: Option<Vec<String>>,
}

/// What a bag holds, read once.
#[derive(Debug, Clone, PartialEq)]
pub struct BagSummary {
    /// Total size of the storage files, bytes.
    pub bytes: u64,
    /// Every topic, by name.
    pub topics: Vec<TopicSummary>,
    /// Parts that could not be read.
    pub damage: Vec<String>,
}

impl BagSummary {
    /// First and last receive time over all topics, ns.
    pub fn span_nanos(&self) -> Option<(u64, u64)> {
        let spans = self.topics.iter().filter_map(|t| t.span_nanos);
        spans.reduce(|a, b| (a.0.min(b.0), a.1.max(b.1)))
    }

    /// How this bag's joints would be imported, guessed from the joint-state
    /// topics and the joint names it has (a starting point to check).
    pub fn import_guess(&self) -> Option<ImportGuess> {
        let joint_topics: Vec<(&str, &[String])> = self
            .topics
            .iter()
            .filter_map(|t| t.joints.as_deref().map(|j| (t.topic.name.as_str(), j)))
            .filter(|(_, j)| !j.is_empty())
            .collect();
        // The hand: the topic with the most joints (fingers and spread).
        let (hand, joints) = *joint_topics.iter().max_by_key(|(t, j)| (j.len(), std::cmp::Reverse(*t)))?;
        let find = |wanted: &[&str]| joints.iter().find(|j| wanted.iter().any(|w| j.contains(w))).cloned();
        let yaw = joint_topics.iter().find_map(|(t, j)| {
            j.iter().find(|n| n.to_lowercase().contains("yaw")).map(|n| format!("{t}:{n}"))
        });
        let bh8 = [("f1", "j12"), ("f2", "j22"), ("f3", "j32"), ("spread", "j11")];
        let picked: Option<Vec<(String, String)>> = bh8
            .iter()
            .map(|(channel, bh8_name)| find(&[bh8_name]).map(|n| ((*channel).to_owned(), n)))
            .collect();
        let joints = match picked {
            // The BH8 driver's joint names: its five channels.
            Some(picked) => GuessedJoints::Bh8 { joints: picked },
            // Another hand: every joint of its topic a channel, and the wrist.
            None => {
                let mut names: Vec<String> = Vec::new();
                let mut channels: Vec<(String, String)> = Vec::new();
                let on_hand = |j: &String| yaw.as_deref() == Some(format!("{hand}:{j}").as_str());
                for joint in joints.iter().filter(|j| !on_hand(j)) {
                    let name = channel_name_for(joint, &names);
                    channels.push((name.clone(), joint.clone()));
                    names.push(name);
                }
                GuessedJoints::Channels { channels }
            }
        };
        Some(ImportGuess { hand_topic: hand.to_owned(), joints, yaw })
    }
}

/// A bag's joints as an import would name them ([`BagSummary::import_guess`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ImportGuess {
    /// The topic with the most joints.
    pub hand_topic: String,
    /// Its joints as channels.
    pub joints: GuessedJoints,
    /// The wrist's yaw as `topic:joint`, if a joint's name says yaw.
    pub yaw: Option<String>,
}

/// The hand's joints, as channels.
#[derive(Debug, Clone, PartialEq)]
pub enum GuessedJoints {
    /// The BH8 driver's joint names: (f1, f2, f3, spread) and each one's joint.
    Bh8 {
        /// Each channel and its joint.
        joints: Vec<(String, String)>,
    },
    /// Another hand: each joint of the hand's topic a channel (but the yaw).
    Channels {
        /// Each channel's name and its joint.
        channels: Vec<(String, String)>,
    },
}

/// A channel name for `joint` (letters, digits, `_`, `-`; starting with a
/// letter), distinct from `taken`.
fn channel_name_for(joint: &str, taken: &[String]) -> String {
    let mut name: String =
        joint.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '_' }).take(60).collect();
    if !name.starts_with(|c: char| c.is_ascii_alphabetic()) {
        name.insert(0, 'j');
    }
    if name == feel_log::WRIST_NAME {
        name.push_str("_joint");
    }
    let mut candidate = name.clone();
    let mut k = 2;
    while taken.contains(&candidate) {
        candidate = format!("{name}_{k}");
        k += 1;
    }
    candidate
}

impl Bag {
    /// Every topic with its message count and time span, and each joint-state
    /// topic's joint names.
    pub fn summary(&self) -> Result<BagSummary, ImportError> {
        let topics = self.topics()?;
        let mut summary: Vec<TopicSummary> = topics
            .into_iter()
            .map(|topic| TopicSummary { topic, messages: 0, span_nanos: None, joints: None })
            .collect();
        let names: Vec<String> = summary.iter().map(|t| t.topic.name.clone()).collect();
        let wanted: Vec<&str> = names.iter().map(String::as_str).collect();
        let report = self.read(&wanted, &mut |message| {
            let Some(t) = summary.iter_mut().find(|t| t.topic.name == message.topic.name) else {
                return Ok(());
            };
            t.messages += 1;
            let r = message.receive_nanos;
            t.span_nanos = Some(t.span_nanos.map_or((r, r), |(a, b)| (a.min(r), b.max(r))));
            if t.joints.is_none() && message.topic.type_name == feel_log::JOINT_STATE_TYPE {
                t.joints = feel_log::cdr_read::JointStateView::read(message.data)
                    .ok()
                    .map(|s| s.names.iter().map(str::to_owned).collect());
            }
            Ok(())
        })?;
        let mut bytes = 0;
        for file in &self.files {
            bytes += std::fs::metadata(file)
                .map_err(|source| ImportError::Io { path: file.clone(), source })?
                .len();
        }
        Ok(BagSummary { bytes, topics: summary, damage: report.damage })
    }
}

/// A storage file's bytes, decompressed if the bag compresses whole files.
fn inflate_file(file: &Path, bytes: Vec<u8>, compression: Compression) -> Result<Vec<u8>, ImportError> {
    if compression != Compression::File {
        return Ok(bytes);
    }
    inflate_bounded(&bytes, MAX_FILE_BYTES).map_err(|e| bag_error(file, e))
}

/// The most a compressed storage file may inflate to (4 GiB).
const MAX_FILE_BYTES: u64 = 4 << 30;
/// The most one compressed message may inflate to (64 MiB).
const MAX_MESSAGE_BYTES: u64 = 64 << 20;
/// How many times its size a compressed file or message may inflate to:
/// joint states and markers compress a few times, a decompression bomb
/// thousands of times.
const MAX_RATIO: u64 = 200;

/// `data` decompressed (zstd), refused once it passes `cap` or `MAX_RATIO`
/// times its compressed size (at least 1 MiB), before that much is held.
fn inflate_bounded(data: &[u8], cap: u64) -> Result<Vec<u8>, String> {
    use std::io::Read;
    let limit = cap.min((data.len() as u64).saturating_mul(MAX_RATIO).max(1 << 20));
    let mut decoder =
        zstd::stream::read::Decoder::new(data).map_err(|e| format!("does not decompress (zstd): {e}"))?;
    let mut out = Vec::new();
    (&mut decoder)
        .take(limit + 1)
        .read_to_end(&mut out)
        .map_err(|e| format!("does not decompress (zstd): {e}"))?;
    if out.len() as u64 > limit {
        return Err(format!(
            "inflates to more than {limit} bytes from {} (over {MAX_RATIO} times its size, or the cap of {cap}): \
             refused as a decompression bomb",
            data.len()
        ));
    }
    Ok(out)
}

/// Storage file names, storage and compression from `metadata.yaml`.
fn parse_metadata(text: &str) -> Result<(Vec<String>, Storage, Compression), String> {
    let docs = yaml_rust2::YamlLoader::load_from_str(text).map_err(|e| format!("not YAML: {e}"))?;
    let info = docs
        .first()
        .map(|d| &d["rosbag2_bagfile_information"])
        .filter(|i| !i.is_badvalue())
        .ok_or("no 'rosbag2_bagfile_information'")?;
    let storage = match info["storage_identifier"].as_str() {
        Some("mcap") => Storage::Mcap,
        Some("sqlite3") => Storage::Sqlite3,
        Some(other) => return Err(format!("storage '{other}': feel reads mcap and sqlite3 bags")),
        None => return Err("no 'storage_identifier'".into()),
    };
    let files: Vec<String> = info["relative_file_paths"]
        .as_vec()
        .ok_or("no 'relative_file_paths'")?
        .iter()
        .map(|f| f.as_str().map(str::to_owned).ok_or("a relative file path is not a string"))
        .collect::<Result<_, _>>()?;
    if files.is_empty() {
        return Err("'relative_file_paths' is empty".into());
    }
    for f in &files {
        if f.contains("..") || f.starts_with('/') {
            return Err(format!("relative file path '{f}' points outside the bag"));
        }
    }
    let format = info["compression_format"].as_str().unwrap_or("");
    let compression = match info["compression_mode"].as_str().unwrap_or("").to_lowercase().as_str() {
        "" | "none" => Compression::None,
        mode if format != "zstd" => {
            return Err(format!("compression '{format}' ({mode}): feel reads zstd-compressed bags"));
        }
        "file" => Compression::File,
        "message" => Compression::Message,
        other => return Err(format!("compression mode '{other}' is not file or message")),
    };
    Ok((files, storage, compression))
}

fn scan_error(file: &Path, error: ScanError) -> ImportError {
    match error {
        ScanError::NotMcap(reason) => bag_error(file, format!("not an MCAP file: {reason}")),
        ScanError::Visit(reason) => bag_error(file, reason),
    }
}

fn topic_of(channel: &scan::ChannelInfo) -> BagTopic {
    BagTopic {
        name: channel.topic.clone(),
        type_name: channel.schema_name.clone(),
        serialization_format: channel.message_encoding.clone(),
        schema_encoding: channel.schema_encoding.clone(),
        schema_data: channel.schema_data.clone(),
        offered_qos_profiles: channel.metadata.get("offered_qos_profiles").cloned(),
    }
}

fn mcap_topics(file: &Path, bytes: &[u8]) -> Result<Vec<BagTopic>, ImportError> {
    let scanned = scan::scan(bytes, &mut |_| Ok(())).map_err(|e| scan_error(file, e))?;
    Ok(scanned.channels.values().map(|c| topic_of(c)).collect())
}

fn read_mcap(
    file: &Path,
    bytes: &[u8],
    topics: &[&str],
    visit: &mut dyn FnMut(BagMessage<'_>) -> Result<(), String>,
    report: &mut BagReport,
) -> Result<(), ImportError> {
    let mut known: BTreeMap<u16, BagTopic> = BTreeMap::new();
    let scanned = scan::scan(bytes, &mut |message| {
        if !topics.contains(&message.channel.topic.as_str()) {
            return Ok(());
        }
        let topic = known.entry(message.channel.id).or_insert_with(|| topic_of(message.channel));
        visit(BagMessage {
            topic,
            receive_nanos: message.log_time,
            publish_nanos: message.publish_time,
            data: message.data,
        })
    })
    .map_err(|e| scan_error(file, e))?;
    for damage in &scanned.damage {
        report.damage.push(format!(
            "{}: damaged data at offset {} ({} bytes skipped): {}",
            file.display(),
            damage.offset,
            damage.skipped_bytes,
            damage.reason
        ));
    }
    if scanned.ending != scan::Ending::Finished {
        report.damage.push(format!(
            "{}: the file ends without its summary (its recorder stopped early); read up to its last complete chunk",
            file.display()
        ));
    }
    if scanned.data_crc_ok == Some(false) {
        report.damage.push(format!(
            "{}: the data section's CRC does not match its contents (the damage is outside the chunks read)",
            file.display()
        ));
    }
    for (channel, count) in &scanned.undeclared {
        report.damage.push(format!("{}: {count} messages on undeclared channel {channel}", file.display()));
    }
    Ok(())
}

/// How long one query of a bag's database may run: a bag is read in one
/// pass, so anything longer is a database that is not a bag (a recursive
/// view, say).
const QUERY_LIMIT: std::time::Duration = std::time::Duration::from_secs(120);

/// Opens a storage database from its bytes, in memory and read-only: no
/// temporary file, nothing written beside the input (a write-ahead-log bag
/// leaves no `-wal`/`-shm` behind; read-only media work), a time limit on
/// every query, and its `topics` and `messages` must be tables, not views.
fn with_database<T>(
    file: &Path,
    bytes: Vec<u8>,
    compression: Compression,
    body: impl FnOnce(&Connection) -> Result<T, ImportError>,
) -> Result<T, ImportError> {
    let sqlite = |e: rusqlite::Error| bag_error(file, format!("SQLite: {e}"));
    let mut bytes = inflate_file(file, bytes, compression)?;
    // A database in write-ahead-log mode (rosbag2's resilient preset) says so
    // in bytes 18 and 19; in memory it is read as a rollback-journal one. A
    // log its recorder never folded back (it was killed) is not read.
    if bytes.len() >= 100 && bytes[18] == 2 && bytes[19] == 2 {
        bytes[18] = 1;
        bytes[19] = 1;
    }
    let mut db = Connection::open_in_memory_with_flags(
        OpenFlags::SQLITE_OPEN_READ_WRITE | OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )
    .map_err(sqlite)?;
    db.deserialize_read_exact(rusqlite::MAIN_DB, &bytes[..], bytes.len(), true).map_err(sqlite)?;
    drop(bytes);
    let started = std::time::Instant::now();
    db.progress_handler(100_000, Some(move || started.elapsed() > QUERY_LIMIT)).map_err(sqlite)?;
    for name in ["topics", "messages"] {
        let kind: Option<String> =
            db.query_row("SELECT type FROM sqlite_master WHERE name = ?1", [name], |row| row.get(0)).ok();
        match kind.as_deref() {
            Some("table") => {}
            Some(other) => {
                return Err(bag_error(
                    file,
                    format!("its '{name}' is a {other}, not a table: not a rosbag2 bag"),
                ));
            }
            None => return Err(bag_error(file, format!("it has no '{name}' table: not a rosbag2 bag"))),
        }
    }
    body(&db).map_err(|e| match e {
        ImportError::Bag { reason, .. } if reason.contains("interrupted") => bag_error(
            file,
            format!("a query ran longer than {} s and was stopped: not a rosbag2 bag", QUERY_LIMIT.as_secs()),
        ),
        other => other,
    })
}

/// Every topic of a storage database with its id, its QoS profiles (a
/// column since Foxy) and its message definition (a table since Iron).
fn sqlite_topic_rows(file: &Path, db: &Connection) -> Result<Vec<(i64, BagTopic)>, ImportError> {
    let sqlite = |e: rusqlite::Error| bag_error(file, format!("SQLite: {e}"));
    let with_qos =
        "SELECT id, name, type, serialization_format, offered_qos_profiles FROM topics ORDER BY id";
    let (mut statement, qos) = match db.prepare(with_qos) {
        Ok(statement) => (statement, true),
        Err(_) => (
            db.prepare("SELECT id, name, type, serialization_format FROM topics ORDER BY id")
                .map_err(sqlite)?,
            false,
        ),
    };
    let mut definitions: BTreeMap<String, (String, Vec<u8>)> = BTreeMap::new();
    if let Ok(mut defs) =
        db.prepare("SELECT topic_type, encoding, encoded_message_definition FROM message_definitions")
    {
        let rows = defs
            .query_map([], |row| {
                Ok((row.get::<_, String>(0)?, row.get::<_, String>(1)?, row.get::<_, String>(2)?))
            })
            .map_err(sqlite)?;
        for row in rows {
            let (type_name, encoding, text) = row.map_err(sqlite)?;
            if !encoding.is_empty() && encoding != "unknown" && !text.is_empty() {
                definitions.insert(type_name, (encoding, text.into_bytes()));
            }
        }
    }
    let rows = statement
        .query_map([], |row| {
            let type_name: String = row.get(2)?;
            let (schema_encoding, schema_data) = definitions.get(&type_name).cloned().unwrap_or_default();
            Ok((
                row.get(0)?,
                BagTopic {
                    name: row.get(1)?,
                    type_name,
                    serialization_format: row.get(3)?,
                    schema_encoding,
                    schema_data,
                    offered_qos_profiles: if qos { row.get(4)? } else { None },
                },
            ))
        })
        .map_err(sqlite)?;
    rows.collect::<Result<Vec<_>, _>>().map_err(sqlite)
}

fn sqlite_topics(file: &Path, db: &Connection) -> Result<Vec<BagTopic>, ImportError> {
    Ok(sqlite_topic_rows(file, db)?.into_iter().map(|(_, topic)| topic).collect())
}

fn read_sqlite(
    file: &Path,
    bytes: Vec<u8>,
    compression: Compression,
    topics: &[&str],
    visit: &mut dyn FnMut(BagMessage<'_>) -> Result<(), String>,
) -> Result<(), ImportError> {
    with_database(file, bytes, compression, |db| {
        let sqlite = |e: rusqlite::Error| bag_error(file, format!("SQLite: {e}"));
        let by_id: BTreeMap<i64, BagTopic> = sqlite_topic_rows(file, db)?
            .into_iter()
            .filter(|(_, topic)| topics.contains(&topic.name.as_str()))
            .collect();
        if by_id.is_empty() {
            return Ok(());
        }
        let ids: Vec<String> = by_id.keys().map(i64::to_string).collect();
        let mut statement = db
            .prepare(&format!(
                "SELECT topic_id, timestamp, data FROM messages WHERE topic_id IN ({}) ORDER BY timestamp, id",
                ids.join(",")
            ))
            .map_err(sqlite)?;
        let mut rows = statement.query([]).map_err(sqlite)?;
        while let Some(row) = rows.next().map_err(sqlite)? {
            let id: i64 = row.get(0).map_err(sqlite)?;
            let stamp: i64 = row.get(1).map_err(sqlite)?;
            let data = row
                .get_ref(2)
                .map_err(sqlite)?
                .as_blob()
                .map_err(|e| bag_error(file, format!("SQLite: {e}")))?;
            let Some(topic) = by_id.get(&id) else { continue };
            let receive_nanos = u64::try_from(stamp).map_err(|_| {
                bag_error(file, format!("{}: a message has the negative timestamp {stamp}", topic.name))
            })?;
            visit(BagMessage { topic, receive_nanos, publish_nanos: receive_nanos, data })
                .map_err(|e| bag_error(file, e))?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_decompression_bomb_is_refused_before_it_is_held() {
        // 64 MiB of zeros compress to a few kB.
        let bomb = zstd::bulk::compress(&vec![0u8; 64 << 20], 3).unwrap();
        assert!(bomb.len() < 64 << 10, "{}", bomb.len());
        let err = inflate_bounded(&bomb, MAX_MESSAGE_BYTES).unwrap_err();
        assert!(err.contains("decompression bomb") && err.contains(&format!("from {}", bomb.len())), "{err}");
        // Ordinary data inflates.
        let data: Vec<u8> = (0..100_000u32).flat_map(|i| (f64::from(i).sin()).to_le_bytes()).collect();
        let packed = zstd::bulk::compress(&data, 3).unwrap();
        assert_eq!(inflate_bounded(&packed, MAX_MESSAGE_BYTES).unwrap(), data);
    }

    /// A one-message rosbag2 SQLite3 bag in `dir`, in write-ahead-log mode,
    /// with `messages` a view over a table when `view`.
    fn sqlite_bag(dir: &Path, view: bool) -> PathBuf {
        std::fs::create_dir_all(dir).unwrap();
        let path = dir.join("run_0.db3");
        let _ = std::fs::remove_file(&path);
        let db = Connection::open(&path).unwrap();
        let _: String = db.query_row("PRAGMA journal_mode=WAL", [], |r| r.get(0)).unwrap();
        db.execute_batch(
            "CREATE TABLE topics (id INTEGER PRIMARY KEY, name TEXT, type TEXT, serialization_format TEXT, offered_qos_profiles TEXT);
             INSERT INTO topics VALUES (1, '/rosout', 'rcl_interfaces/msg/Log', 'cdr', '');",
        )
        .unwrap();
        let table = if view { "stored" } else { "messages" };
        db.execute_batch(&format!(
            "CREATE TABLE {table} (id INTEGER PRIMARY KEY, topic_id INTEGER, timestamp INTEGER, data BLOB);
             INSERT INTO {table} VALUES (1, 1, 42, x'00010000');"
        ))
        .unwrap();
        if view {
            db.execute_batch("CREATE VIEW messages AS SELECT * FROM stored;").unwrap();
        }
        drop(db);
        path
    }

    fn files_in(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn sqlite_bags_are_read_in_memory_and_leave_their_folder_untouched() {
        let scratch = tempfile::Builder::new().prefix("feel-bag-wal-").tempdir().unwrap();
        let dir = scratch.path();
        let path = sqlite_bag(dir, false);
        let before = files_in(dir);
        assert_eq!(std::fs::read(&path).unwrap()[18], 2, "the bag is in WAL mode");
        let bag = Bag::open(&path).unwrap();
        let mut seen = Vec::new();
        let report = bag.read(&["/rosout"], &mut |m| {
            seen.push((m.receive_nanos, m.data.to_vec()));
            Ok(())
        });
        assert!(report.unwrap().damage.is_empty());
        assert_eq!(seen, [(42, vec![0, 1, 0, 0])]);
        assert_eq!(files_in(dir), before, "no -wal, -shm or temporary file beside the bag");
        // A log its recorder never folded back is said to be missing.
        std::fs::write(dir.join("run_0.db3-wal"), b"not folded back").unwrap();
        let report = bag.read(&["/rosout"], &mut |_| Ok(())).unwrap();
        assert!(report.damage.iter().any(|d| d.contains("write-ahead log")), "{:?}", report.damage);
    }

    #[test]
    fn a_database_whose_messages_are_a_view_is_not_a_bag() {
        let scratch = tempfile::Builder::new().prefix("feel-bag-view-").tempdir().unwrap();
        let bag = Bag::open(&sqlite_bag(scratch.path(), true)).unwrap();
        let err = bag.read(&["/rosout"], &mut |_| Ok(())).unwrap_err().to_string();
        assert!(err.contains("run_0.db3") && err.contains("'messages' is a view, not a table"), "{err}");
    }

    #[test]
    fn metadata_names_files_storage_and_compression() {
        let text = "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: sqlite3\n  \
                    relative_file_paths:\n    - run_0.db3\n    - run_1.db3\n  compression_format: \"\"\n  \
                    compression_mode: \"\"\n";
        let (files, storage, compression) = parse_metadata(text).unwrap();
        assert_eq!(files, ["run_0.db3", "run_1.db3"]);
        assert_eq!((storage, compression), (Storage::Sqlite3, Compression::None));
        let zstd = text
            .replace("compression_format: \"\"", "compression_format: zstd")
            .replace("compression_mode: \"\"", "compression_mode: MESSAGE");
        assert_eq!(parse_metadata(&zstd).unwrap().2, Compression::Message);
        let err = parse_metadata(&text.replace("sqlite3", "rosbag_v2")).unwrap_err();
        assert!(err.contains("storage 'rosbag_v2'"), "{err}");
        let err = parse_metadata(&text.replace("run_1.db3", "../../etc/passwd")).unwrap_err();
        assert!(err.contains("outside the bag"), "{err}");
        assert!(parse_metadata("other: 1\n").unwrap_err().contains("rosbag2_bagfile_information"));
    }
}
