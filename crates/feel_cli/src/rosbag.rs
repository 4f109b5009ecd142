//! `feel import rosbag`: rosbag2 bags into feel sessions.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use feel_import::bag::Bag;
use feel_import::rosbag::{HoldRowsUsed, JointMap, RosbagOptions, Segmentation, TopicWhy, import_bag};
use feel_import::segment::JointSegmentOptions;
use feel_import::session::{session_path, write_kept_session};
use feel_log::Channels;
use feel_rig::Protocol;

use crate::Outcome;
use crate::yarp::Unit;

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
pub enum SegmentBy {
    /// feel's /feel/contact markers if the bag has them, a --contacts-topic if given, else the joints.
    Auto,
    /// feel's /feel/contact markers.
    Markers,
    /// The joint states alone: each grasp's still-closed phase (see --closed-above, --settle, --min-grasp).
    Joints,
}

#[derive(Args)]
pub struct RosbagArgs {
    /// Bags: folders with metadata.yaml, or .mcap / .db3 files.
    #[arg(required = true)]
    bags: Vec<PathBuf>,
    /// Output folder: OUT/OBJECT/session-NN.mcap per bag.
    #[arg(long, short = 'o')]
    out: PathBuf,
    /// Object label (with a single bag; for several, --labels).
    #[arg(long, requires = "session", conflicts_with = "labels")]
    object: Option<String>,
    /// Session number (with --object).
    #[arg(long, requires = "object")]
    session: Option<u32>,
    /// A CSV file with a header row `bag,object,session`: one row per bag, the bag
    /// as given on the command line or its file or folder name.
    #[arg(long)]
    labels: Option<PathBuf>,
    /// The hand's sensor_msgs/msg/JointState topic.
    #[arg(long, default_value = feel_log::HAND_TOPIC)]
    hand_topic: String,
    /// The BH8's joint names of fingers 1–3 (inner links) and the spread, f1=NAME,f2=NAME,f3=NAME,spread=NAME
    /// [default: feel's BH8 names f1=bh_j12_joint,f2=bh_j22_joint,f3=bh_j32_joint,spread=bh_j11_joint].
    #[arg(long, conflicts_with = "channels")]
    joints: Option<String>,
    /// The BH8's wrist yaw topic and joint, TOPIC:JOINT.
    #[arg(long, default_value = "/table/joint_states:table_yaw", conflicts_with = "channels")]
    yaw: String,
    /// Unit of the BH8's joint positions (--joints, --yaw).
    #[arg(long, value_enum, default_value_t = Unit::Rad, conflicts_with = "channels")]
    unit: Unit,
    /// Any hand's channels, the matrix's columns, instead of the BH8's: NAME=[TOPIC:]JOINT[:effort][*SCALE],…
    /// (a JOINT without a TOPIC is on --hand-topic; `:effort` reads the joint's effort; `*deg` for degrees),
    /// or a file of such items, one per line. The first channel's topic is the hand's (its samples are the
    /// rows); the channel named `yaw` is the wrist, which places a hold at a location. E.g.
    /// thumb=joint_12,index=joint_0,yaw=/table/joint_states:yaw.
    #[arg(long, value_name = "SPEC|FILE")]
    channels: Option<String>,
    /// How hold windows are found.
    #[arg(long, value_enum, default_value_t = SegmentBy::Auto)]
    segment: SegmentBy,
    /// A std_msgs/msg/Bool topic, true while the hand holds the object (matched on receive times).
    #[arg(long, conflicts_with = "segment")]
    contacts_topic: Option<String>,
    /// --segment joints: a finger closed further than this (rad) means the hand is grasping.
    #[arg(long, default_value_t = JointSegmentOptions::default().closed_above_rad)]
    closed_above: f64,
    /// --segment joints: seconds after the last finger stops before the hold starts.
    #[arg(long, default_value_t = JointSegmentOptions::default().settle_s)]
    settle: f64,
    /// --segment joints: shortest grasp that counts as a contact, s.
    #[arg(long, default_value_t = JointSegmentOptions::default().min_grasp_s)]
    min_grasp: f64,
    /// Locations of the protocol.
    #[arg(long, default_value_t = Protocol::default().locations)]
    locations: usize,
    /// Wrist yaw between locations, degrees.
    #[arg(long, default_value_t = Protocol::default().location_step_deg)]
    step_deg: f64,
    /// A hold whose yaw is further than this from every location's is skipped, degrees.
    #[arg(long, default_value_t = 3.0)]
    yaw_tolerance_deg: f64,
    /// Rows per contact (the protocol's samples per hold): a hold window with more samples gives
    /// this many, picked evenly spaced (every sample when it holds exactly this many); a window with
    /// fewer is skipped. The recording keeps every sample either way.
    #[arg(long, default_value_t = Protocol::default().samples_per_contact)]
    samples: usize,
    /// Copy a further topic unchanged (its schema and messages), e.g. '/rosout' or '/camera/*'
    /// (`*` any run of characters, `?` one); repeatable. The hand, the wrist yaw, /tf, /tf_static,
    /// /robot_description and a --contacts-topic are always kept.
    #[arg(long = "keep-topic", value_name = "PATTERN")]
    keep_topics: Vec<String>,
    /// Replace sessions that already exist in the output folder.
    #[arg(long)]
    force: bool,
}

fn usage(message: String) -> anyhow::Error {
    crate::UsageError(message).into()
}

/// `f1=a,f2=b,f3=c,spread=d` into the four names.
fn parse_joints(text: &str) -> Result<[String; 4]> {
    const NAMES: [&str; 4] = ["f1", "f2", "f3", "spread"];
    let mut found: [Option<String>; 4] = Default::default();
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (key, name) =
            part.split_once('=').ok_or_else(|| usage(format!("--joints: '{part}' is not KEY=JOINT")))?;
        let slot = NAMES
            .iter()
            .position(|n| *n == key.trim())
            .ok_or_else(|| usage(format!("--joints: unknown key '{key}' (expected f1, f2, f3, spread)")))?;
        if name.trim().is_empty() {
            return Err(usage(format!("--joints: no joint name for {key}")));
        }
        found[slot] = Some(name.trim().to_owned());
    }
    let mut out: [String; 4] = Default::default();
    for (i, f) in found.into_iter().enumerate() {
        out[i] = f.ok_or_else(|| usage(format!("--joints: no joint given for {}", NAMES[i])))?;
    }
    Ok(out)
}

/// `(bag, object, session)` rows of a labels file.
fn read_labels(path: &Path) -> Result<Vec<(String, String, u32)>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines.next().with_context(|| format!("{}: empty", path.display()))?;
    let columns: Vec<&str> = header.split(',').map(str::trim).collect();
    let column = |name: &str| {
        columns.iter().position(|c| *c == name).with_context(|| {
            format!("{}:1: the header has no column '{name}' (expected bag,object,session)", path.display())
        })
    };
    let (bag, object, session) = (column("bag")?, column("object")?, column("session")?);
    let mut rows = Vec::new();
    for (i, line) in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != columns.len() {
            bail!("{}:{}: {} fields, the header has {}", path.display(), i + 1, fields.len(), columns.len());
        }
        let number: u32 = fields[session].parse().with_context(|| {
            format!(
                "{}:{}: session '{}' is not a whole number from 0 to 2^32−1",
                path.display(),
                i + 1,
                fields[session]
            )
        })?;
        rows.push((fields[bag].to_owned(), fields[object].to_owned(), number));
    }
    Ok(rows)
}

/// The labels of `bag`: the row naming it as given, or by its last component.
fn labels_for(bag: &Path, rows: &[(String, String, u32)], file: &Path) -> Result<(String, u32)> {
    let given = bag.display().to_string();
    let name = bag.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let matching: Vec<_> = rows.iter().filter(|(b, _, _)| *b == given || *b == name).collect();
    match matching[..] {
        [(_, object, session)] => Ok((object.clone(), *session)),
        [] => bail!("{}: no row for the bag {given}", file.display()),
        _ => bail!("{}: {} rows for the bag {given}", file.display(), matching.len()),
    }
}

/// The hand's channels: `--channels` (items, or a file of them), else the
/// BH8's from `--joints`, `--yaw` and `--unit`.
fn channels(args: &RosbagArgs) -> Result<Channels> {
    if let Some(spec) = &args.channels {
        let path = Path::new(spec);
        let (text, from) = if !spec.contains('=') && path.is_file() {
            let text =
                std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
            (text, format!("{}: ", path.display()))
        } else {
            (spec.clone(), String::new())
        };
        return Channels::parse(&text, &args.hand_topic).map_err(|e| usage(format!("--channels: {from}{e}")));
    }
    let joints = match &args.joints {
        Some(text) => parse_joints(text)?,
        None => JointMap::default().joints,
    };
    let (yaw_topic, yaw_joint) = args
        .yaw
        .rsplit_once(':')
        .filter(|(t, j)| !t.is_empty() && !j.is_empty())
        .ok_or_else(|| usage(format!("--yaw: '{}' is not TOPIC:JOINT", args.yaw)))?;
    let map = JointMap {
        hand_topic: args.hand_topic.clone(),
        joints,
        yaw_topic: yaw_topic.to_owned(),
        yaw_joint: yaw_joint.to_owned(),
        scale: if args.unit == Unit::Deg { std::f64::consts::PI / 180.0 } else { 1.0 },
    };
    Ok(map.channels())
}

pub fn import(args: &RosbagArgs) -> Result<Outcome> {
    let options = options(args)?;
    let labels = match (&args.labels, &args.object, args.session) {
        (Some(file), _, _) => Some((read_labels(file)?, file.clone())),
        (None, Some(_), Some(_)) if args.bags.len() == 1 => None,
        (None, Some(_), Some(_)) => {
            return Err(usage(format!(
                "{} bags need --labels FILE.csv (one --object/--session names one bag)",
                args.bags.len()
            )));
        }
        _ => return Err(usage("give --object and --session, or --labels FILE.csv".into())),
    };
    // Every label and output path is known good before anything is written.
    let mut plan = Vec::new();
    for bag in &args.bags {
        let (object, session) = match &labels {
            Some((rows, file)) => labels_for(bag, rows, file)?,
            None => (args.object.clone().unwrap_or_default(), args.session.unwrap_or_default()),
        };
        let out = session_path(&args.out, &object, session)?;
        crate::output::refuse_existing(&out, args.force)?;
        crate::output::refuse_inputs(&out, &args.bags)?;
        if plan.iter().any(|(_, _, _, o): &(&PathBuf, String, u32, PathBuf)| *o == out) {
            bail!("two bags would be written to {} ({object} session {session})", out.display());
        }
        plan.push((bag, object, session, out));
    }
    let mut lossy = false;
    // Every session is written under a temporary name and all are put in
    // place only once every bag has imported: a bag that fails leaves none.
    let mut written = Vec::new();
    let mut lines = Vec::new();
    for (bag_path, object, session, out) in plan {
        let bag = Bag::open(bag_path)?;
        let mut imported = import_bag(&bag, &options)?;
        for problem in &imported.skipped {
            eprintln!("warning: {problem}");
        }
        lossy |= !imported.skipped.is_empty();
        if imported.session.contacts.is_empty() {
            bail!(
                "{}: no contacts found ({} joint states on {}, segmented by {})",
                bag_path.display(),
                imported.hand_samples,
                args.hand_topic,
                imported.segmented_by
            );
        }
        imported.session.object = object.clone();
        imported.session.session = session;
        let partial = crate::output::Partial::new(&out)?;
        write_kept_session(partial.path(), &imported.session, &imported.kept)?;
        written.push(partial);
        lines.extend(describe(&imported, &bag, &out, &object, session));
    }
    for partial in written {
        partial.commit()?;
    }
    for line in &lines {
        out!("{line}");
    }
    Ok(if lossy { Outcome::DataLoss } else { Outcome::Ok })
}

/// What importing one bag came to, line by line.
fn describe(
    imported: &feel_import::rosbag::RosbagImport,
    bag: &Bag,
    out: &Path,
    object: &str,
    session: u32,
) -> Vec<String> {
    let mut lines = Vec::new();
    let n = imported.session.contacts.len();
    lines.push(format!(
        "{}: {object} session {session}, {n} contact{} ({} storage, segmented by {}, {} joint states at {} Hz{})",
        out.display(),
        if n == 1 { "" } else { "s" },
        bag.storage.name(),
        imported.segmented_by,
        imported.hand_samples,
        imported.session.rate_hz,
        if imported.skipped.is_empty() {
            String::new()
        } else {
            format!(", {} skipped", imported.skipped.len())
        }
    ));
    if let Some(rows) = imported.rows {
        lines.push(format!("  rows: {}", rows_used(&rows)));
    }
    for topic in &imported.topics {
        if topic.kept {
            lines.push(format!(
                "  kept {} ({}, {} message{}): {}",
                topic.topic,
                topic.type_name,
                topic.messages,
                if topic.messages == 1 { "" } else { "s" },
                why(&topic.why)
            ));
        } else {
            lines.push(format!("  left out {} ({}): {}", topic.topic, topic.type_name, why(&topic.why)));
        }
    }
    lines
}

/// The import's options from the flags, each checked.
fn options(args: &RosbagArgs) -> Result<RosbagOptions> {
    let channels = channels(args)?;
    for (name, value, ok) in [
        ("--closed-above", args.closed_above, args.closed_above.is_finite() && args.closed_above > 0.0),
        ("--settle", args.settle, args.settle.is_finite() && (0.0..=60.0).contains(&args.settle)),
        ("--min-grasp", args.min_grasp, args.min_grasp.is_finite() && (0.0..=60.0).contains(&args.min_grasp)),
        (
            "--step-deg",
            args.step_deg,
            args.step_deg.is_finite() && args.step_deg > 0.0 && args.step_deg <= 360.0,
        ),
        (
            "--yaw-tolerance-deg",
            args.yaw_tolerance_deg,
            args.yaw_tolerance_deg.is_finite() && args.yaw_tolerance_deg >= 0.0,
        ),
    ] {
        if !ok {
            return Err(usage(format!("{name} {value} is out of range")));
        }
    }
    if !(1..=256).contains(&args.locations) {
        return Err(usage(format!("--locations {} is not 1..=256", args.locations)));
    }
    if !(1..=100_000).contains(&args.samples) {
        return Err(usage(format!("--samples {} is not 1..=100000", args.samples)));
    }
    let segmentation = match (&args.contacts_topic, args.segment) {
        (Some(topic), _) => Segmentation::BoolTopic(topic.clone()),
        (None, SegmentBy::Auto) => Segmentation::Auto,
        (None, SegmentBy::Markers) => Segmentation::FeelMarkers,
        (None, SegmentBy::Joints) => Segmentation::Joints(JointSegmentOptions {
            closed_above_rad: args.closed_above,
            settle_s: args.settle,
            min_grasp_s: args.min_grasp,
        }),
    };
    Ok(RosbagOptions {
        channels,
        segmentation,
        locations: args.locations,
        step_deg: args.step_deg,
        yaw_tolerance_deg: args.yaw_tolerance_deg,
        samples: args.samples,
        keep_topics: args.keep_topics.clone(),
    })
}

/// The `feel import rosbag` command a bag's guessed joints make (`feel info`
/// of a bag prints it as a starting point).
pub fn import_command(bag: &Path, guess: &feel_import::bag::ImportGuess) -> String {
    use feel_import::bag::GuessedJoints;
    let yaw = guess.yaw.clone().unwrap_or_else(|| "TOPIC:JOINT".into());
    let pairs = |pairs: &[(String, String)]| -> Vec<String> {
        pairs.iter().map(|(c, j)| format!("{c}={j}")).collect()
    };
    let mapping = match &guess.joints {
        GuessedJoints::Bh8 { joints } => format!("--joints {} --yaw {yaw}", pairs(joints).join(",")),
        GuessedJoints::Channels { channels } => {
            let mut items = pairs(channels);
            items.push(format!("yaw={yaw}"));
            format!("--channels {}", items.join(","))
        }
    };
    format!(
        "feel import rosbag {} --out imported/ --object OBJECT --session 1 --hand-topic {} {mapping}",
        bag.display(),
        guess.hand_topic
    )
}

/// Why a topic was kept or left out, in the flags' words.
fn why(why: &TopicWhy) -> String {
    match why {
        TopicWhy::KeepPattern(p) => format!("--keep-topic {p}"),
        TopicWhy::NotAsked => "not asked for (--keep-topic)".into(),
        other => other.describe(),
    }
}

/// How a hold's rows were chosen, for the import's closing line.
fn rows_used(rows: &HoldRowsUsed) -> String {
    let (least, most) = rows.held;
    let held = if least == most { format!("{least}") } else { format!("{least}–{most}") };
    if most == rows.rows {
        format!("holds of {held} samples, every one a row")
    } else {
        format!(
            "holds of {held} samples, {} rows each picked evenly spaced (about one sample in {}; --samples {least} would take every sample of the shortest hold)",
            rows.rows,
            (least as f64 / rows.rows as f64).round().max(1.0)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joints_parse_and_missing_ones_are_named() {
        assert_eq!(parse_joints("f1=a, f2=b,f3=c,spread=d").unwrap(), ["a", "b", "c", "d"]);
        assert!(
            parse_joints("f1=a,f2=b,f3=c").unwrap_err().to_string().contains("no joint given for spread")
        );
        assert!(parse_joints("thumb=a").unwrap_err().to_string().contains("unknown key 'thumb'"));
    }
}
