//! `feel view`: recordings, live sessions and replay results in the Rerun
//! viewer.
//!
//! Per session (entity `sessions/<object>-<session>`; live sessions
//! `sessions/<object>-<session>-<policy>-b<β>`; a name met twice gets the
//! file's stem, so every file has its own entity):
//! - `world/object`: the object as a mesh, where the simulator put it (from
//!   the session's recorded parameters and seed; at the origin for other rigs);
//! - `world/hand`: the palm and the three fingers' links from forward
//!   kinematics of every joint-state sample, turning with the wrist;
//! - `world/contacts/NN`: the fingertips at the end of each hold window;
//! - `joints/<joint>`, `strain/<joint>`, `wrist/yaw_deg`: the joint time series;
//! - `events`: hold windows as text events (start, end, why each finger stopped);
//! - live sessions also `decision/posterior/<class>` and `decision/posterior`
//!   (bar chart) after each contact, and `world/interestingness`: the 30
//!   locations around the object coloured by their interestingness.
//!
//! Replay results (entity `replay/<policy>/b<β>`): the posterior per class
//! over the steps of the first episodes kept in `steps.parquet`, on the
//! `step` timeline, and the mean interestingness of every location around
//! each object (`maps/…`). Timelines: `session_time` (rig clock) and `step`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use feel_log::{JointSeries, Recording, TABLE_JOINTS};
use feel_report::inputs::{OfflineRun, sessions_in};
use feel_results::live::LiveKeys;
use feel_results::replay::columns as col;
use feel_sim::{HandPose, SimOptions, SimRig, finger_links, object_model, top_outline_mm};
use parry3d_f64::math::{Pose, Vector};
use rerun::RecordingStream;
use thiserror::Error;

pub use rerun::RecordingStreamBuilder;

/// What can go wrong.
#[derive(Debug, Error)]
pub enum ViewError {
    /// An input is missing or malformed.
    #[error("{path}: {reason}")]
    Input {
        /// The file or folder.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A recording could not be read.
    #[error(transparent)]
    Log(#[from] feel_log::LogError),
    /// A results table could not be read.
    #[error(transparent)]
    Table(#[from] feel_tables::TableError),
    /// An input is missing or malformed.
    #[error(transparent)]
    Results(#[from] feel_report::ReportError),
    /// A results folder is missing or malformed.
    #[error(transparent)]
    Folder(#[from] feel_results::ResultsError),
    /// Rerun refused the data or the sink.
    #[error("rerun: {0}")]
    Rerun(String),
    /// No viewer to spawn.
    #[error(
        "no Rerun viewer found on PATH ({0}). Install the one matching feel's Rerun 0.36 with `pip install rerun-sdk==0.36.*` (or `cargo binstall rerun-cli@0.36.3`), or write an .rrd file and open it later with `rerun FILE.rrd`"
    )]
    NoViewer(String),
}

impl From<rerun::RecordingStreamError> for ViewError {
    fn from(e: rerun::RecordingStreamError) -> ViewError {
        ViewError::Rerun(e.to_string())
    }
}

/// Options of a view.
#[derive(Debug, Clone)]
pub struct ViewOptions {
    /// Episodes per policy and threshold drawn from replay results.
    pub episodes: u32,
}

impl Default for ViewOptions {
    fn default() -> ViewOptions {
        ViewOptions { episodes: 3 }
    }
}

/// Where `feel view` sends its recording.
#[derive(Debug, Clone, Copy)]
pub enum ViewTarget<'a> {
    /// An `.rrd` file.
    File(&'a Path),
    /// Standard output, for `rerun -` at the other end of a pipe.
    Stdout,
    /// A viewer started from the `rerun` executable on PATH.
    Spawn,
}

/// Opens a stream to `target`.
pub fn open(target: ViewTarget<'_>) -> Result<RecordingStream, ViewError> {
    // A fixed recording id: the same inputs make the same recording, whichever viewer opens it.
    let builder = RecordingStreamBuilder::new("feel").recording_id("feel-view");
    match target {
        ViewTarget::Spawn => builder.spawn().map_err(|e| match e {
            rerun::RecordingStreamError::SpawnViewer(inner) => ViewError::NoViewer(inner.to_string()),
            other => ViewError::from(other),
        }),
        ViewTarget::Stdout => Ok(builder.stdout()?),
        ViewTarget::File(out) => Ok(builder.save(out)?),
    }
}

/// What was logged.
#[derive(Debug, Clone, Default)]
pub struct Logged {
    /// Sessions (recordings and live sessions).
    pub sessions: usize,
    /// Hand samples drawn.
    pub samples: usize,
    /// Contacts.
    pub contacts: usize,
    /// Decisions of live sessions.
    pub decisions: usize,
    /// Replay episodes.
    pub episodes: usize,
    /// Session entity names used so far (each file gets its own).
    pub names: std::collections::BTreeSet<String>,
}

/// The entity name of a recording: `<object>-<session>`, and for a live
/// session also its policy and β (a batch shares session numbers across
/// policies and thresholds); a name already taken in this view gets the
/// file's stem, so every file has an entity of its own.
fn session_name(recording: &Recording, taken: &std::collections::BTreeSet<String>) -> String {
    let meta = &recording.meta;
    let mut name = format!("{}-{:02}", meta.object, meta.session);
    if let Some(live) = LiveKeys::of(&meta.extra) {
        name = format!("{name}-{}-b{}", live.policy, live.threshold.unwrap_or("?"));
    }
    if taken.contains(&name) {
        let stem = recording.path.file_stem().map_or_else(String::new, |s| s.to_string_lossy().into_owned());
        let with_stem = format!("{name}-{stem}");
        name = with_stem.clone();
        let mut n = 2;
        while taken.contains(&name) {
            name = format!("{with_stem}-{n}");
            n += 1;
        }
    }
    name
}

/// The report's colours, so a policy or class looks the same in both.
fn colour(i: usize) -> rerun::Color {
    let (r, g, b) = feel_report::palette::series(i);
    rerun::Color::from_rgb(r, g, b)
}

/// Light to dark blue for `t` in [0, 1] (the report's interestingness scale).
fn blue(t: f64) -> rerun::Color {
    let (r, g, b) = feel_report::palette::blues(t);
    rerun::Color::from_rgb(r, g, b)
}

fn p3(v: Vector) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// Where the object sat: rebuilt from a simulated session's parameters and
/// seed (exactly where the simulator put it), else at the origin.
fn object_pose(recording: &Recording) -> Option<(feel_sim::ObjectModel, Pose)> {
    let meta = &recording.meta;
    let model = object_model(&meta.object)?;
    if meta.rig_kind == "sim"
        && let Ok(options) = SimOptions::from_params(&meta.rig_params)
        && let Ok(rig) = SimRig::new(&meta.object, meta.session, meta.seed, options)
    {
        return Some((model, rig.object_pose()));
    }
    let pose = model.pose(0.0, 0.0, 0.0);
    Some((model, pose))
}

fn mesh(model: &feel_sim::ObjectModel, pose: &Pose) -> Option<rerun::Mesh3D> {
    let shape = model.shape.as_ref();
    let (vertices, triangles) = if let Some(ball) = shape.as_ball() {
        ball.to_trimesh(24, 12)
    } else if let Some(cuboid) = shape.as_cuboid() {
        cuboid.to_trimesh()
    } else if let Some(cylinder) = shape.as_cylinder() {
        cylinder.to_trimesh(32)
    } else if let Some(hull) = shape.as_convex_polyhedron() {
        hull.to_trimesh()
    } else {
        return None;
    };
    let vertices: Vec<[f32; 3]> = vertices.into_iter().map(|v| p3(pose.transform_point(v))).collect();
    Some(
        rerun::Mesh3D::new(vertices)
            .with_triangle_indices(triangles)
            .with_albedo_factor(rerun::datatypes::Rgba32::from_unmultiplied_rgba(170, 170, 170, 200)),
    )
}

/// The protocol's locations as points on a ring around the object at palm-contact height.
fn ring(object: &str, pose: Option<&Pose>, locations: usize) -> Vec<[f32; 3]> {
    let reach =
        top_outline_mm(object).map_or(60.0, |o| o.iter().map(|[x, y]| x.hypot(*y)).fold(0.0, f64::max));
    let r = (reach + 20.0) / 1000.0;
    let (cx, cy, z) = pose.map_or((0.0, 0.0, 0.0), |p| (p.translation.x, p.translation.y, 0.005));
    (0..locations)
        .map(|s| {
            let theta = 2.0 * std::f64::consts::PI * s as f64 / locations as f64;
            [(cx + r * theta.cos()) as f32, (cy + r * theta.sin()) as f32, z as f32]
        })
        .collect()
}

fn colours_for(values: &[f64]) -> Vec<rerun::Color> {
    let finite = values.iter().copied().filter(|v| v.is_finite());
    let lo = finite.clone().fold(f64::INFINITY, f64::min);
    let hi = finite.fold(f64::NEG_INFINITY, f64::max);
    values.iter().map(|&v| if hi > lo { blue((v - lo) / (hi - lo)) } else { blue(0.5) }).collect()
}

/// The locations as points shaded by `values` (interestingness), each
/// labelled with its location and value (shown on hover).
fn shaded_ring(points: Vec<[f32; 3]>, values: &[f64]) -> rerun::Points3D {
    let labels: Vec<String> = values.iter().enumerate().map(|(s, v)| format!("{s}: {v:.3}")).collect();
    rerun::Points3D::new(points)
        .with_radii([0.006])
        .with_colors(colours_for(values))
        .with_labels(labels)
        .with_show_labels(false)
}

/// Logs one recording (or live session) under `sessions/<name>`.
pub fn log_recording(
    rec: &RecordingStream,
    recording: &Recording,
    logged: &mut Logged,
) -> Result<(), ViewError> {
    let name = session_name(recording, &logged.names);
    logged.names.insert(name.clone());
    let base = format!("sessions/{name}");
    rec.log_static(format!("{base}/world"), &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
    let placed = object_pose(recording);
    if let Some((model, pose)) = &placed
        && let Some(mesh) = mesh(model, pose)
    {
        rec.log_static(format!("{base}/world/object"), &mesh)?;
    }
    rec.log_static(format!("{base}/info"), &rerun::TextDocument::new(info_text(recording)))?;
    let drawn = Drawn::of(recording);
    for name in &recording.hand.names {
        rec.log_static(
            format!("{base}/joints/{name}"),
            &rerun::SeriesLines::new().with_names([name.as_str()]),
        )?;
    }
    let motion = drawn.motion(logged);
    send_motion(rec, &base, &drawn, motion)?;
    log_holds(rec, &base, &drawn, recording, logged)?;
    log_decisions(rec, &base, recording, placed.as_ref().map(|(_, p)| p), logged)?;
    rec.reset_time();
    logged.sessions += 1;
    Ok(())
}

/// The session's info panel.
fn info_text(recording: &Recording) -> String {
    let meta = &recording.meta;
    format!(
        "{}\n\nobject {} · session {} · rig {} · seed {} · feel {}\n{} contacts{}",
        recording.path.display(),
        meta.object,
        meta.session,
        meta.rig_kind,
        meta.seed,
        meta.feel_version,
        recording.contacts.len(),
        if recording.decisions.is_empty() {
            String::new()
        } else {
            format!(", {} decisions", recording.decisions.len())
        }
    )
}

/// The joints a recording's hand is drawn from. The BH8's channels name
/// finger 1–3's inner links, the spread and the wrist yaw (feel's joint
/// names, or an imported file's own): its 3-D hand is drawn from them.
/// Another hand's joints are plotted, not drawn.
struct Drawn<'a> {
    hand: &'a JointSeries,
    /// The series the wrist yaw and the palm's position are read from.
    table: &'a JointSeries,
    spread: Option<usize>,
    inner: [Option<usize>; 3],
    /// A simulated gripper's jaws, drawn instead of fingers.
    jaws: Option<(usize, usize)>,
    yaw: Option<usize>,
    xyz: [Option<usize>; 3],
}

/// Every sample's values gathered per entity, to be sent as columns: one
/// chunk per series instead of one row per call (smaller, faster).
struct Motion {
    joints: Vec<(Vec<f64>, Vec<f64>)>,
    strains: Vec<(Vec<f64>, Vec<f64>)>,
    yaws: (Vec<f64>, Vec<f64>),
    pose_times: Vec<f64>,
    strips: Vec<Vec<[f32; 3]>>,
    palms: Vec<[f32; 3]>,
}

impl<'a> Drawn<'a> {
    fn of(recording: &'a Recording) -> Drawn<'a> {
        let (meta, hand) = (&recording.meta, &recording.hand);
        let channels = &meta.channels;
        let source = |name: &str| channels.columns.iter().find(|c| c.name == name);
        let bh8_joint = |name: &str| {
            if channels.are_bh8() { source(name).and_then(|c| hand.joint(&c.joint)) } else { None }
        };
        // A simulated gripper's session: its jaws are drawn from their joints.
        let jaws = (meta.rig_params.get("hand").map(String::as_str) == Some(feel_rig::Hand::Gripper.name()))
            .then(|| feel_rig::gripper::JOINTS.map(|j| hand.joint(j)))
            .and_then(|[left, right]| Some((left?, right?)));
        // The yaw may sit on the hand's own topic.
        let wrist = source(feel_log::WRIST_NAME);
        let table =
            if recording.table_topic.is_empty() || wrist.is_some_and(|w| w.topic == recording.hand_topic) {
                hand
            } else {
                &recording.table
            };
        let [x_name, y_name, z_name, _] = TABLE_JOINTS;
        Drawn {
            hand,
            table,
            spread: bh8_joint("spread"),
            inner: [bh8_joint("f1"), bh8_joint("f2"), bh8_joint("f3")],
            jaws,
            yaw: wrist.and_then(|w| table.joint(&w.joint)),
            xyz: [table.joint(x_name), table.joint(y_name), table.joint(z_name)],
        }
    }

    /// Strips drawn per sample: two jaws or three fingers.
    fn per_sample(&self) -> usize {
        if self.jaws.is_some() { 2 } else { self.inner.len() }
    }

    /// The palm's position and the wrist yaw at table sample `t`.
    fn palm_yaw(&self, t: usize) -> (Vector, f64) {
        let get = |j: Option<usize>| j.map_or(f64::NAN, |j| self.table.position(t, j));
        (Vector::new(get(self.xyz[0]), get(self.xyz[1]), get(self.xyz[2])), get(self.yaw))
    }

    /// The joint series and the hand's pose at every sample.
    fn motion(&self, logged: &mut Logged) -> Motion {
        let (hand, table) = (self.hand, self.table);
        let names = hand.names.len();
        let mut m = Motion {
            joints: vec![(Vec::new(), Vec::new()); names],
            strains: vec![(Vec::new(), Vec::new()); names],
            yaws: (Vec::new(), Vec::new()),
            pose_times: Vec::new(),
            strips: Vec::new(),
            palms: Vec::new(),
        };
        for i in 0..hand.len() {
            let stamp = hand.stamps_nanos[i];
            let time = stamp as f64 * 1e-9;
            for (j, (joint, strain)) in m.joints.iter_mut().zip(m.strains.iter_mut()).enumerate() {
                let position = hand.position(i, j);
                if position.is_finite() {
                    joint.0.push(time);
                    joint.1.push(position);
                }
                let effort = hand.effort(i, j);
                if effort.is_finite() && effort != 0.0 {
                    strain.0.push(time);
                    strain.1.push(effort);
                }
            }
            // Imported tables keep their own stamps: the nearest sample.
            let Some(t) = table.at(stamp).or_else(|| feel_log::channels::nearest(&table.stamps_nanos, stamp))
            else {
                continue;
            };
            let (palm, yaw) = self.palm_yaw(t);
            if yaw.is_finite() {
                m.yaws.0.push(time);
                m.yaws.1.push(yaw.to_degrees());
            }
            if let Some((left, right)) = self.jaws {
                let (left, right) = (hand.position(i, left), hand.position(i, right));
                if !(palm.is_finite() && yaw.is_finite() && left.is_finite() && right.is_finite()) {
                    continue;
                }
                m.pose_times.push(time);
                // Each jaw pad as a thick line down its middle.
                for (pad, half) in feel_sim::jaw_pads(palm, yaw, left, right) {
                    let down = Vector::new(0.0, 0.0, half.z);
                    m.strips.push(vec![p3(pad.translation + down), p3(pad.translation - down)]);
                }
                m.palms.push(p3(palm));
                logged.samples += 1;
                continue;
            }
            let spread_rad = self.spread.map_or(f64::NAN, |j| hand.position(i, j));
            if !(palm.is_finite() && yaw.is_finite() && spread_rad.is_finite()) {
                continue;
            }
            let pose = HandPose { palm, yaw_rad: yaw };
            m.pose_times.push(time);
            for (f, j) in self.inner.iter().enumerate() {
                // A missing finger joint keeps its strip, degenerate at the palm.
                let links = j.map(|j| finger_links(pose, spread_rad, f, hand.position(i, j)));
                m.strips.push(
                    links.map_or_else(|| vec![p3(palm); 3], |l| vec![p3(l.knuckle), p3(l.joint), p3(l.tip)]),
                );
            }
            m.palms.push(p3(palm));
            logged.samples += 1;
        }
        m
    }
}

/// Sends the joint series and the hand's poses as columns.
fn send_motion(rec: &RecordingStream, base: &str, drawn: &Drawn<'_>, m: Motion) -> Result<(), ViewError> {
    let column = |path: String, (times, values): (Vec<f64>, Vec<f64>)| -> Result<(), ViewError> {
        if times.is_empty() {
            return Ok(());
        }
        let scalars = rerun::Scalars::update_fields()
            .with_scalars(values)
            .columns_of_unit_batches()
            .map_err(|e| ViewError::Rerun(e.to_string()))?;
        rec.send_columns(path, [rerun::TimeColumn::new_duration_secs("session_time", times)], scalars)?;
        Ok(())
    };
    for ((name, joint), strain) in drawn.hand.names.iter().zip(m.joints).zip(m.strains) {
        column(format!("{base}/joints/{name}"), joint)?;
        column(format!("{base}/strain/{name}"), strain)?;
    }
    column(format!("{base}/wrist/yaw_deg"), m.yaws)?;
    if m.pose_times.is_empty() {
        return Ok(());
    }
    let fingers = format!("{base}/world/hand/fingers");
    rec.log_static(
        fingers.clone(),
        &rerun::LineStrips3D::update_fields()
            .with_radii([if drawn.jaws.is_some() {
                feel_rig::gripper::JAW_THICKNESS_M as f32 / 2.0
            } else {
                feel_sim::LINK_RADIUS_M as f32
            }])
            .with_colors((0..drawn.per_sample()).map(colour)),
    )?;
    let lines = rerun::LineStrips3D::update_fields()
        .with_strips(m.strips)
        .columns(std::iter::repeat_n(drawn.per_sample(), m.pose_times.len()))
        .map_err(|e| ViewError::Rerun(e.to_string()))?;
    rec.send_columns(
        fingers,
        [rerun::TimeColumn::new_duration_secs("session_time", m.pose_times.clone())],
        lines,
    )?;
    // The palm: a disc drawn once, moved by a translation per sample.
    let palm_path = format!("{base}/world/hand/palm");
    let disc: Vec<[f32; 3]> = (0..=24)
        .map(|k| {
            let a = f64::from(k) * std::f64::consts::PI / 12.0;
            [(0.045 * a.cos()) as f32, (0.045 * a.sin()) as f32, 0.0]
        })
        .collect();
    rec.log_static(
        format!("{palm_path}/disc"),
        &rerun::LineStrips3D::new([disc])
            .with_radii([0.004])
            .with_colors([rerun::Color::from_rgb(80, 80, 80)]),
    )?;
    let moves = rerun::Transform3D::update_fields()
        .with_many_translation(m.palms)
        .columns_of_unit_batches()
        .map_err(|e| ViewError::Rerun(e.to_string()))?;
    rec.send_columns(palm_path, [rerun::TimeColumn::new_duration_secs("session_time", m.pose_times)], moves)?;
    Ok(())
}

/// Each hold window as two events, and the fingertips at its end.
fn log_holds(
    rec: &RecordingStream,
    base: &str,
    drawn: &Drawn<'_>,
    recording: &Recording,
    logged: &mut Logged,
) -> Result<(), ViewError> {
    let hand = drawn.hand;
    for c in &recording.contacts {
        rec.set_duration_secs("session_time", c.start_nanos as f64 * 1e-9);
        rec.log(
            format!("{base}/events"),
            &rerun::TextLog::new(format!(
                "contact {} at location {} (wrist yaw {:.0}°): hold starts",
                c.contact_index,
                c.location,
                c.wrist_yaw_rad.to_degrees()
            ))
            .with_level(rerun::TextLogLevel::INFO),
        )?;
        rec.set_duration_secs("session_time", c.end_nanos as f64 * 1e-9);
        let stops: Vec<&str> = c.finger_stop.iter().map(|s| s.name()).collect();
        rec.log(
            format!("{base}/events"),
            &rerun::TextLog::new(format!(
                "contact {} at location {}: hold ends; fingers stopped by {}",
                c.contact_index,
                c.location,
                stops.join(", ")
            ))
            .with_level(rerun::TextLogLevel::DEBUG),
        )?;
        // Fingertips at the end of the hold (from the last hold sample).
        if let (Some(i), Some(t)) = (hand.at(c.end_nanos), drawn.table.at(c.end_nanos)) {
            let (palm, yaw_rad) = drawn.palm_yaw(t);
            let pose = HandPose { palm, yaw_rad };
            let spread_rad = drawn.spread.map_or(f64::NAN, |j| hand.position(i, j));
            let tips: Vec<[f32; 3]> = drawn
                .inner
                .iter()
                .enumerate()
                .filter_map(|(f, j)| {
                    j.map(|j| p3(finger_links(pose, spread_rad, f, hand.position(i, j)).tip))
                })
                .filter(|p| p.iter().all(|v| v.is_finite()))
                .collect();
            if !tips.is_empty() {
                rec.log(
                    format!("{base}/world/contacts/{:02}", c.contact_index),
                    &rerun::Points3D::new(tips)
                        .with_radii([0.004])
                        .with_colors([colour(0), colour(1), colour(2)])
                        .with_labels([format!("{}", c.location)]),
                )?;
            }
        }
        logged.contacts += 1;
    }
    Ok(())
}

/// A live session's decisions: the posterior per class, the location, the
/// interestingness ring and an event per step.
fn log_decisions(
    rec: &RecordingStream,
    base: &str,
    recording: &Recording,
    placed: Option<&Pose>,
    logged: &mut Logged,
) -> Result<(), ViewError> {
    if let Some(first) = recording.decisions.first() {
        for (n, class) in first.classes.iter().enumerate() {
            rec.log_static(
                format!("{base}/decision/posterior/{class}"),
                &rerun::SeriesLines::new().with_names([class.as_str()]).with_colors([colour(n)]),
            )?;
        }
    }
    for d in &recording.decisions {
        rec.set_duration_secs("session_time", d.header.stamp.to_nanos().unwrap_or(0) as f64 * 1e-9);
        rec.set_time_sequence("step", i64::from(d.step));
        for (class, p) in d.classes.iter().zip(&d.posterior) {
            rec.log(format!("{base}/decision/posterior/{class}"), &rerun::Scalars::single(*p))?;
        }
        rec.log(format!("{base}/decision/posterior"), &rerun::BarChart::new(d.posterior.clone()))?;
        rec.log(format!("{base}/decision/location"), &rerun::Scalars::single(f64::from(d.location_index)))?;
        if !d.interestingness.is_empty() {
            let points = ring(&recording.meta.object, placed, d.interestingness.len());
            rec.log(format!("{base}/world/interestingness"), &shaded_ring(points, &d.interestingness))?;
        }
        let text = if d.done {
            format!(
                "step {} at location {}: decided {}{}",
                d.step,
                d.location_index,
                d.decided_class,
                if d.capped { " (capped)" } else { "" }
            )
        } else {
            format!("step {} at location {}: next location {}", d.step, d.location_index, d.next_location)
        };
        let level = if d.done { rerun::TextLogLevel::WARN } else { rerun::TextLogLevel::INFO };
        rec.log(format!("{base}/events"), &rerun::TextLog::new(text).with_level(level))?;
        logged.decisions += 1;
    }
    Ok(())
}

/// Logs a replay results folder: the first `options.episodes` episodes of
/// each policy and threshold in `steps.parquet`, and the mean
/// interestingness maps of `interestingness.parquet`.
pub fn log_results(
    rec: &RecordingStream,
    dir: &Path,
    options: &ViewOptions,
    logged: &mut Logged,
) -> Result<(), ViewError> {
    let run = OfflineRun::read(dir)?;
    let classes = run.classes();
    // The true object of each episode drawn (the first `options.episodes` repetitions).
    let episodes = &run.episodes;
    let (e_policy, e_threshold, e_rep, e_truth) = (
        episodes.str(col::POLICY)?,
        episodes.f64(col::THRESHOLD)?,
        episodes.u32(col::REPETITION)?,
        episodes.str(col::TRUE_CLASS)?,
    );
    let truth: BTreeMap<(&str, u64, u32), &str> = (0..e_policy.len())
        .filter(|&i| e_rep[i] < options.episodes)
        .map(|i| ((e_policy[i].as_str(), e_threshold[i].to_bits(), e_rep[i]), e_truth[i].as_str()))
        .collect();
    let truth_of =
        |policy: &str, threshold: f64, rep: u32| truth.get(&(policy, threshold.to_bits(), rep)).copied();

    let steps = run.steps()?;
    let (policy, threshold, repetition, step, location) = (
        steps.str(col::POLICY)?,
        steps.f64(col::THRESHOLD)?,
        steps.u32(col::REPETITION)?,
        steps.u32(col::STEP)?,
        steps.u32(col::LOCATION)?,
    );
    let posterior: Vec<Vec<f64>> =
        classes.iter().map(|c| steps.f64(&col::posterior(c))).collect::<Result<_, _>>()?;
    // interestingness_00, _01, … (missing for policies that do not use it).
    let mut interest: Vec<Vec<Option<f64>>> = Vec::new();
    while let Ok(column) = steps.opt_f64(&col::interestingness(interest.len())) {
        interest.push(column);
    }
    let mut seen: Vec<(String, u64, u32)> = Vec::new();
    for i in 0..policy.len() {
        if repetition[i] >= options.episodes {
            continue;
        }
        let base = format!("replay/{}/b{:.2}/episode-{:03}", policy[i], threshold[i], repetition[i]);
        let key = (policy[i].clone(), threshold[i].to_bits(), repetition[i]);
        if !seen.contains(&key) {
            let truth = truth_of(&policy[i], threshold[i], repetition[i]).unwrap_or("?");
            rec.log_static(
                format!("{base}/info"),
                &rerun::TextDocument::new(format!(
                    "{} at β {:.2}, repetition {}: true object {truth}",
                    policy[i], threshold[i], repetition[i]
                )),
            )?;
            for (n, class) in classes.iter().enumerate() {
                rec.log_static(
                    format!("{base}/posterior/{class}"),
                    &rerun::SeriesLines::new().with_names([class.as_str()]).with_colors([colour(n)]),
                )?;
            }
            seen.push(key);
            logged.episodes += 1;
        }
        rec.set_time_sequence("step", i64::from(step[i]));
        for (n, class) in classes.iter().enumerate() {
            rec.log(format!("{base}/posterior/{class}"), &rerun::Scalars::single(posterior[n][i]))?;
        }
        rec.log(format!("{base}/location"), &rerun::Scalars::single(f64::from(location[i])))?;
        let values: Option<Vec<f64>> = interest.iter().map(|c| c[i]).collect();
        if let (Some(values), Some(truth)) = (values, truth_of(&policy[i], threshold[i], repetition[i])) {
            rec.log(
                format!("{base}/interestingness"),
                &shaded_ring(ring(truth, None, values.len()), &values),
            )?;
        }
    }
    rec.reset_time();
    if let Some(table) = &run.interestingness {
        log_maps(rec, table)?;
    }
    Ok(())
}

/// The mean interestingness of every location around each object, per
/// policy and threshold (`maps/…`), with the object's outline.
fn log_maps(rec: &RecordingStream, table: &feel_tables::ReadTable) -> Result<(), ViewError> {
    let (policy, threshold, class, loc, mean) = (
        table.str(col::POLICY)?,
        table.f64(col::THRESHOLD)?,
        table.str(col::CLASS)?,
        table.u32(col::LOCATION)?,
        table.f64(col::MEAN_INTERESTINGNESS)?,
    );
    // (policy, β bits, class) → (location, mean).
    type Cells = Vec<(u32, f64)>;
    let mut groups: BTreeMap<(&str, u64, &str), Cells> = BTreeMap::new();
    for i in 0..policy.len() {
        groups
            .entry((policy[i].as_str(), threshold[i].to_bits(), class[i].as_str()))
            .or_default()
            .push((loc[i], mean[i]));
    }
    for ((policy, bits, class), mut cells) in groups {
        cells.sort_by_key(|c| c.0);
        let values: Vec<f64> = cells.iter().map(|c| c.1).collect();
        if !values.iter().any(|v| v.is_finite()) {
            continue;
        }
        let base = format!("maps/{policy}/b{:.2}/{class}", f64::from_bits(bits));
        if let Some(outline) = top_outline_mm(class) {
            let mut strip: Vec<[f32; 3]> =
                outline.iter().map(|[x, y]| [(x / 1000.0) as f32, (y / 1000.0) as f32, 0.0]).collect();
            if let Some(first) = strip.first().copied() {
                strip.push(first);
            }
            rec.log_static(
                format!("{base}/outline"),
                &rerun::LineStrips3D::new([strip]).with_radii([0.001]),
            )?;
        }
        rec.log_static(format!("{base}/locations"), &shaded_ring(ring(class, None, values.len()), &values))?;
    }
    Ok(())
}

/// Logs every input: recordings and live sessions (`.mcap`, or folders of
/// them) and replay results folders (with `run.json`).
pub fn log_inputs(
    rec: &RecordingStream,
    inputs: &[PathBuf],
    options: &ViewOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Logged, ViewError> {
    // Everything to log, known (and checked) before anything is logged.
    enum Item {
        Results(PathBuf),
        Recording(PathBuf),
    }
    let mut items = Vec::new();
    for path in inputs {
        if path.is_dir() && OfflineRun::is_one(path) {
            items.push(Item::Results(path.clone()));
        } else if path.is_dir() {
            let files = sessions_in(path)?;
            items.extend(files.into_iter().map(Item::Recording));
        } else if path.extension().is_some_and(|e| e == "mcap") {
            items.push(Item::Recording(path.clone()));
        } else if !path.exists() {
            return Err(ViewError::Input { path: path.clone(), reason: "no such file or folder".into() });
        } else {
            return Err(ViewError::Input {
                path: path.clone(),
                reason: "not a recording (.mcap) or a replay results folder".into(),
            });
        }
    }
    let mut logged = Logged::default();
    for (done, item) in items.iter().enumerate() {
        progress(done, items.len());
        match item {
            Item::Results(dir) => log_results(rec, dir, options, &mut logged)?,
            Item::Recording(file) => log_recording(rec, &Recording::open(file)?, &mut logged)?,
        }
    }
    progress(items.len(), items.len());
    rec.flush_blocking().map_err(|e| ViewError::Rerun(e.to_string()))?;
    Ok(logged)
}
