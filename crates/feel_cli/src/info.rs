use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;
use feel_log::Recording;
use feel_model::expand_inputs;
use feel_results::info::{
    BagFileInfo, BagInfo, BagTopicInfo, InfoEntry, RecordingInfo, Unreadable, distinct_locations, document,
    rate_hz, topic_rate,
};

use crate::Outcome;
use crate::plural;

#[derive(Args)]
pub struct InfoArgs {
    /// Recordings (MCAP files), or folders searched for them.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Print JSON (one object per file, in a list) instead of text.
    #[arg(long)]
    json: bool,
    /// Include every contact's samples × 5 matrix (text or JSON).
    #[arg(long)]
    matrices: bool,
    /// Every file in full (the default for a single file); several files otherwise get one line each and totals.
    #[arg(long)]
    long: bool,
}

fn size_text(bytes: u64) -> String {
    match bytes {
        b if b >= 1 << 30 => format!("{:.1} GiB", b as f64 / f64::from(1u32 << 30)),
        b if b >= 1 << 20 => format!("{:.1} MiB", b as f64 / f64::from(1u32 << 20)),
        b => format!("{:.1} KiB", b as f64 / 1024.0),
    }
}

/// A recorded session (not a live episode or an import) that stopped before
/// its protocol's last contact: "incomplete: 12 of 30 contacts".
fn incomplete(recording: &Recording) -> Option<String> {
    let meta = &recording.meta;
    let planned = meta.protocol.locations;
    (live_of(recording).is_none() && meta.rig_kind != "import" && recording.contacts.len() < planned)
        .then(|| format!("incomplete: {} of {planned} contacts", recording.contacts.len()))
}

/// "30 contacts at 30 of 30 locations".
fn contacts_text(recording: &Recording) -> String {
    if let Some(incomplete) = incomplete(recording) {
        return format!(
            "{incomplete}, at {} of {} locations",
            distinct_locations(recording),
            recording.meta.protocol.locations
        );
    }
    format!(
        "{} at {} of {} locations",
        plural(recording.contacts.len(), "contact", "contacts"),
        distinct_locations(recording),
        recording.meta.protocol.locations
    )
}

/// What a live session's metadata says of how it explored (sessions
/// recorded before readings existed read as located).
struct Live<'a> {
    policy: &'a str,
    threshold: Option<&'a str>,
    reading: &'a str,
    perception: &'a str,
    model_blake3: Option<&'a str>,
    /// The last decision, if any.
    last: Option<&'a feel_log::Decision>,
}

fn live_of(recording: &Recording) -> Option<Live<'_>> {
    let keys = feel_results::live::LiveKeys::of(&recording.meta.extra)?;
    Some(Live {
        policy: keys.policy,
        threshold: keys.threshold,
        reading: keys.reading,
        perception: keys.perception,
        model_blake3: keys.model_blake3,
        last: recording.decisions.last(),
    })
}

/// For a live session: how it explored and what it decided.
fn live_text(recording: &Recording) -> Option<String> {
    let live = live_of(recording)?;
    let model = live.model_blake3.unwrap_or("?");
    let decided = match live.last {
        Some(d) if d.done => format!(
            "decided {} after {}{}",
            d.decided_class,
            plural(d.step as usize, "contact", "contacts"),
            if d.capped { " (capped)" } else { "" }
        ),
        Some(d) => format!("undecided after {}", plural(d.step as usize, "contact", "contacts")),
        None => "no decisions".into(),
    };
    Some(format!(
        "policy {}, β {}, reading {}, perception {}, model {}…; {decided}",
        live.policy,
        live.threshold.unwrap_or("?"),
        live.reading,
        live.perception,
        feel_log::prefix(model, 12)
    ))
}

/// True for a path that is a rosbag2 bag rather than feel recordings: a
/// folder with `metadata.yaml`, or a `.db3` file.
fn is_bag(path: &std::path::Path) -> bool {
    (path.is_dir() && path.join("metadata.yaml").is_file())
        || path.extension().is_some_and(|e| e.eq_ignore_ascii_case("db3"))
}

/// `feel info` of an MCAP file or bag that is not a feel recording: what
/// `ros2 bag info` prints, and a ready `feel import rosbag` command.
fn bag_info(path: &std::path::Path, json_out: bool) -> Result<InfoEntry> {
    let bag = feel_import::bag::Bag::open(path)?;
    let summary = bag.summary()?;
    let (first, last) = summary.span_nanos().unwrap_or((0, 0));
    let messages: u64 = summary.topics.iter().map(|t| t.messages).sum();
    let command = summary.import_guess().map(|guess| crate::rosbag::import_command(path, &guess));
    let rate = |t: &feel_import::bag::TopicSummary| t.span_nanos.and_then(|(a, b)| rate_hz(t.messages, a, b));
    if !json_out {
        out!("{}: not a feel recording (no feel.session metadata): a rosbag2 bag", path.display());
        out!(
            "  storage    {}, {}, {}, {}",
            bag.storage.name(),
            match bag.compression {
                feel_import::bag::Compression::None => "uncompressed",
                feel_import::bag::Compression::File => "zstd per file",
                feel_import::bag::Compression::Message => "zstd per message",
            },
            plural(bag.files.len(), "file", "files"),
            size_text(summary.bytes)
        );
        out!(
            "  duration   {:.2} s, {} to {}",
            (last - first) as f64 / 1e9,
            feel_log::utc_text(first),
            feel_log::utc_text(last)
        );
        out!("  messages   {messages}");
        out!("  topics");
        for t in &summary.topics {
            let noun = if t.messages == 1 { "message " } else { "messages" };
            let rate = rate(t).map_or_else(|| "—".into(), |r| format!("{r:.1} Hz"));
            out!("    {:22} {:34} {:>7} {noun}  {rate}", t.topic.name, t.topic.type_name, t.messages);
            if let Some(joints) = &t.joints {
                out!("      joints: {}", joints.join(", "));
            }
        }
        for damage in &summary.damage {
            out!("  problem    {damage}");
        }
        match &command {
            Some(command) => {
                out!("  to import it (check the joints and the yaw, name the object and session):");
                out!("    {command}");
            }
            None => out!("  it has no sensor_msgs/msg/JointState topic for feel to import"),
        }
    }
    Ok(InfoEntry::Bag(BagInfo {
        bag: BagFileInfo {
            bytes: summary.bytes,
            duration_nanos: last - first,
            end_utc: feel_log::utc_text(last),
            files: bag.files.len(),
            messages,
            start_utc: feel_log::utc_text(first),
            storage: bag.storage.name().to_owned(),
        },
        import_command: command,
        path: path.display().to_string(),
        problems: summary.damage.clone(),
        topics: summary
            .topics
            .iter()
            .map(|t| {
                let info = BagTopicInfo {
                    joints: t.joints.clone(),
                    messages: t.messages,
                    rate_hz: rate(t),
                    message_type: t.topic.type_name.clone(),
                };
                (t.topic.name.clone(), info)
            })
            .collect(),
    }))
}

pub fn run(args: InfoArgs) -> Result<Outcome> {
    let (bags, given): (Vec<PathBuf>, Vec<PathBuf>) = args.files.iter().cloned().partition(|p| is_bag(p));
    let mut reports = Vec::new();
    for bag in &bags {
        reports.push(bag_info(bag, args.json)?);
    }
    if given.is_empty() {
        if args.json {
            out!("{}", document(&reports));
        }
        return Ok(Outcome::Ok);
    }
    let files = expand_inputs(&given)?;
    let long = args.long || files.len() == 1;
    let mut lossy = false;
    let mut failed = 0;
    let (mut contacts, mut bytes, mut nanos, mut damaged) = (0usize, 0u64, 0u64, 0usize);
    // Read in parallel (what info tells needs no joint-state series), told
    // in the files' order.
    let read: Vec<_> = {
        use rayon::prelude::*;
        files.par_iter().with_max_len(1).map(|path| Recording::open_contacts(path)).collect()
    };
    for (path, read) in files.iter().zip(read) {
        match read {
            Ok(recording) => {
                lossy |= recording.is_lossy();
                contacts += recording.contacts.len();
                bytes += recording.file.bytes;
                nanos += recording.duration_nanos();
                damaged += usize::from(!recording.problems.is_empty());
                if args.json {
                    reports
                        .push(InfoEntry::Recording(Box::new(RecordingInfo::of(&recording, args.matrices))));
                } else if long {
                    print_text(&recording, args.matrices)?;
                } else {
                    print_line(&recording)?;
                }
            }
            // Any other MCAP file (a lab's bag): what it holds instead.
            Err(feel_log::LogError::NotFeel { .. }) if !is_damaged_feel(path) => {
                reports.push(bag_info(path, args.json)?);
            }
            Err(error) => {
                failed += 1;
                eprintln!("error: {error}");
                if args.json {
                    reports.push(InfoEntry::Unreadable(Unreadable {
                        error: error.to_string(),
                        path: path.display().to_string(),
                    }));
                }
            }
        }
    }
    if args.json {
        out!("{}", document(&reports));
    } else if files.len() > 1 {
        out!(
            "{}: {}, {}, {:.1} min of rig time, {} with problems{}",
            plural(files.len(), "file", "files"),
            plural(contacts, "contact", "contacts"),
            size_text(bytes),
            nanos as f64 / 60e9,
            damaged,
            if failed > 0 { format!(", {failed} unreadable") } else { String::new() }
        );
    }
    if failed > 0 {
        bail!("{failed} of {} files could not be read", files.len());
    }
    Ok(if lossy { Outcome::DataLoss } else { Outcome::Ok })
}

/// True if the file was written by feel (its header says so) but its
/// session cannot be read: damage, not another kind of file.
fn is_damaged_feel(path: &std::path::Path) -> bool {
    let Ok(bytes) = feel_log::read_input(path) else { return false };
    feel_log::scan::scan(&bytes, &mut |_| Ok(())).is_ok_and(|s| s.library == "feel")
}

/// One line per file, for folders.
fn print_line(recording: &Recording) -> Result<()> {
    let meta = &recording.meta;
    let live = live_text(recording).map_or_else(String::new, |l| format!("  [{l}]"));
    let problems = match recording.problems.len() {
        0 => String::new(),
        n => format!("  ({})", plural(n, "problem", "problems")),
    };
    out!(
        "{}  {} #{}  {}  {}  {:.1} s  {}{live}{problems}",
        recording.path.display(),
        meta.object,
        meta.session,
        meta.rig_kind,
        contacts_text(recording),
        recording.duration_nanos() as f64 / 1e9,
        size_text(recording.file.bytes)
    );
    Ok(())
}

fn print_text(recording: &Recording, matrices: bool) -> Result<()> {
    let meta = &recording.meta;
    let file = &recording.file;
    out!("{}", recording.path.display());
    out!("  object     {}", meta.object);
    out!("  session    {}", meta.session);
    out!("  rig        {} (seed {}), recorded by feel {}", meta.rig_kind, meta.seed, meta.feel_version);
    let compression = if file.compression.iter().all(String::is_empty) {
        "uncompressed".to_owned()
    } else {
        file.compression.iter().filter(|c| !c.is_empty()).cloned().collect::<Vec<_>>().join(", ")
    };
    out!(
        "  file       {}, MCAP profile {}, {}, {}{}",
        size_text(file.bytes),
        if file.profile.is_empty() { "(none)" } else { &file.profile },
        compression,
        plural(file.chunks, "chunk", "chunks"),
        if file.damaged > 0 { format!(", {} damaged and skipped", file.damaged) } else { String::new() }
    );
    out!("  contacts   {}, {} samples each", contacts_text(recording), meta.protocol.samples_per_contact);
    if meta.channels != feel_log::Channels::default() {
        let columns: Vec<String> = meta
            .channels
            .columns
            .iter()
            .map(|c| {
                let scale = if c.scale == 1.0 { String::new() } else { format!(" × {}", c.scale) };
                let value = if c.value == feel_log::JointValue::Position {
                    String::new()
                } else {
                    format!(" {}", c.value.name())
                };
                let unit = if c.unit.is_empty() { String::new() } else { format!(" ({})", c.unit) };
                format!("{} = {} {}{value}{scale}{unit}", c.name, c.topic, c.joint)
            })
            .collect();
        out!("  channels   {}: {}", meta.channels.len(), columns.join("; "));
    }
    let first = recording.topics.values().map(|t| t.first_nanos).min().unwrap_or(0);
    let last = recording.topics.values().map(|t| t.last_nanos).max().unwrap_or(0);
    out!(
        "  duration   {:.2} s, {} to {}",
        recording.duration_nanos() as f64 / 1e9,
        feel_log::utc_text(first),
        feel_log::utc_text(last)
    );
    if let Some(live) = live_text(recording) {
        out!("  live       {live}");
    }
    out!("  topics");
    for (topic, stats) in &recording.topics {
        let noun = if stats.messages == 1 { "message " } else { "messages" };
        out!("    {topic:22} {:34} {:>7} {noun}  {}", stats.message_type, stats.messages, rate_text(stats));
    }
    if recording.problems.is_empty() {
        out!("  problems   none");
    } else {
        out!("  problems");
        for problem in &recording.problems {
            out!("    - {problem}");
        }
    }
    for note in &recording.notes {
        out!("  note       {note}");
    }
    if matrices {
        for c in &recording.contacts {
            out!(
                "  contact {} at location {} ({})",
                c.contact_index,
                c.location,
                meta.channels.names().join(", ")
            );
            for row in c.matrix.rows() {
                let cells: Vec<String> = row.iter().map(|v| format!("{v:>10.6}")).collect();
                out!("    {}", cells.join(" "));
            }
        }
    }
    Ok(())
}

/// Messages per second over the channel's span, as text.
fn rate_text(stats: &feel_log::TopicStats) -> String {
    topic_rate(stats).map_or_else(|| "—".into(), |r| format!("{r:.1} Hz"))
}
