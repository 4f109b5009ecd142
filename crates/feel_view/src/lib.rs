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
//! Replay results (entity `replay/<policy>/b<β>/episode-<r>`): the posterior
//! per class and the interestingness per location over the steps of the
//! first episodes kept in `steps.parquet`, on the `step` timeline, and the
//! mean interestingness and contacts per location as images (`maps/…`).
//! Timelines: `session_time` (rig clock) and `step`.
//!
//! Each input's layout ([`layout`]) is sent as Rerun's blueprint with the
//! data; [`LiveView`] shows a session while it is recorded.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use feel_log::{Decision, JointSeries, Recording, SessionMeta, TABLE_JOINTS};
use feel_report::inputs::{OfflineRun, sessions_in};
use feel_results::live::LiveKeys;
use feel_results::replay::columns as col;
use feel_sim::{HandPose, SimOptions, SimRig, finger_links, object_model, top_outline_mm};
use parry3d_f64::math::{Pose, Vector};
use rerun::RecordingStream;
use thiserror::Error;

pub mod layout;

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
        ViewTarget::Spawn => spawn_local(builder),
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
    /// The layout of each item logged, in order.
    pub layouts: Vec<layout::Layout>,
}

/// The entity name of a recording: `<object>-<session>`, and for a live
/// session also its policy and β (a batch shares session numbers across
/// policies and thresholds); a name already taken in this view gets the
/// file's stem, so every file has an entity of its own.
fn session_name(meta: &SessionMeta, path: &Path, taken: &std::collections::BTreeSet<String>) -> String {
    let mut name = format!("{}-{:02}", meta.object, meta.session);
    if let Some(live) = LiveKeys::of(&meta.extra) {
        name = format!("{name}-{}-b{}", live.policy, live.threshold.unwrap_or("?"));
    }
    if taken.contains(&name) {
        let stem = path.file_stem().map_or_else(String::new, |s| s.to_string_lossy().into_owned());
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
fn object_pose(meta: &SessionMeta) -> Option<(feel_sim::ObjectModel, Pose)> {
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
    let name = session_name(&recording.meta, &recording.path, &logged.names);
    logged.names.insert(name.clone());
    let base = format!("sessions/{name}");
    let placed = log_session_start(rec, &base, &recording.meta, &info_text(recording))?;
    let drawn = Drawn::new(
        &recording.meta,
        &recording.hand,
        &recording.table,
        &recording.hand_topic,
        &recording.table_topic,
    );
    log_series_names(rec, &base, &drawn)?;
    let motion = drawn.motion(logged);
    let classes = recording.decisions.first().map(|d| d.classes.clone()).unwrap_or_default();
    logged.layouts.push(layout::session(&drawn.parts(&name, &base, &motion, classes)));
    send_motion(rec, &base, &drawn, motion)?;
    let holds: Vec<Hold> = recording.contacts.iter().map(Hold::of_window).collect();
    log_holds(rec, &base, &drawn, &holds, logged)?;
    if let Some(first) = recording.decisions.first() {
        log_class_names(rec, &base, &first.classes)?;
    }
    for d in &recording.decisions {
        log_decision(rec, &base, d, &recording.meta.object, placed.as_ref(), logged)?;
    }
    rec.reset_time();
    logged.sessions += 1;
    Ok(())
}

/// A session's static parts: its world's axes, the object where it sat,
/// the info panel, the joint series' names; returns the object's pose.
fn log_session_start(
    rec: &RecordingStream,
    base: &str,
    meta: &SessionMeta,
    info: &str,
) -> Result<Option<Pose>, ViewError> {
    rec.log_static(format!("{base}/world"), &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
    let placed = object_pose(meta);
    if let Some((model, pose)) = &placed
        && let Some(mesh) = mesh(model, pose)
    {
        rec.log_static(format!("{base}/world/object"), &mesh)?;
    }
    rec.log_static(format!("{base}/info"), &rerun::TextDocument::new(info))?;
    rec.log_static(
        format!("{base}/wrist/yaw_deg"),
        &rerun::SeriesLines::new().with_names(["wrist yaw (°)"]),
    )?;
    Ok(placed.map(|(_, pose)| pose))
}

/// The joint series' names (position and strain per joint), logged once;
/// a finger's inner link in its finger's colour in the 3-D view.
fn log_series_names(rec: &RecordingStream, base: &str, drawn: &Drawn<'_>) -> Result<(), ViewError> {
    let fingers = drawn.inner.len();
    for (j, name) in drawn.hand.names.iter().enumerate() {
        let finger = drawn.inner.iter().position(|i| *i == Some(j));
        let tone = finger.unwrap_or(fingers + j);
        for series in ["joints", "strain"] {
            rec.log_static(
                format!("{base}/{series}/{name}"),
                &rerun::SeriesLines::new().with_names([name.as_str()]).with_colors([colour(tone)]),
            )?;
        }
    }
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
    fn new(
        meta: &'a SessionMeta,
        hand: &'a JointSeries,
        table: &'a JointSeries,
        hand_topic: &str,
        table_topic: &str,
    ) -> Drawn<'a> {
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
            if table_topic.is_empty() || wrist.is_some_and(|w| w.topic == hand_topic) { hand } else { table };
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

    /// The session's layout: which joints are the fingers' inner links, the
    /// spread and the rest, and which series have data.
    fn parts(&self, title: &str, base: &str, m: &Motion, classes: Vec<String>) -> layout::SessionParts {
        let names = &self.hand.names;
        let fingers: Vec<usize> = self.inner.iter().flatten().copied().collect();
        let (inner, spread, others) = if fingers.is_empty() {
            (names.clone(), None, Vec::new())
        } else {
            let spread = self.spread.map(|j| names[j].clone());
            let others = (0..names.len())
                .filter(|j| !fingers.contains(j) && Some(*j) != self.spread && Some(*j) != self.yaw_on_hand())
                .map(|j| names[j].clone())
                .collect();
            (fingers.iter().map(|&j| names[j].clone()).collect(), spread, others)
        };
        layout::SessionParts {
            title: title.to_owned(),
            base: format!("/{base}"),
            inner,
            spread,
            others,
            strain: m.strains.iter().any(|s| !s.0.is_empty()),
            yaw: !m.yaws.0.is_empty(),
            classes,
        }
    }

    /// The wrist yaw's joint when it is on the hand's own topic.
    fn yaw_on_hand(&self) -> Option<usize> {
        if std::ptr::eq(self.hand, self.table) { self.yaw } else { None }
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

/// A hold window, read from a file or just made by a rig.
struct Hold {
    contact_index: u32,
    location: usize,
    wrist_yaw_rad: f64,
    start_nanos: u64,
    end_nanos: u64,
    finger_stop: Vec<&'static str>,
}

impl Hold {
    fn of_window(c: &feel_log::ContactWindow) -> Hold {
        Hold {
            contact_index: c.contact_index,
            location: c.location,
            wrist_yaw_rad: c.wrist_yaw_rad,
            start_nanos: c.start_nanos,
            end_nanos: c.end_nanos,
            finger_stop: c.finger_stop.iter().map(|s| s.name()).collect(),
        }
    }

    fn of_run(run: &feel_rig::ContactRun, contact_index: u32) -> Option<Hold> {
        let hold = run.hold_samples();
        Some(Hold {
            contact_index,
            location: run.location,
            wrist_yaw_rad: run.yaw_rad,
            start_nanos: hold.first()?.stamp_nanos,
            end_nanos: hold.last()?.stamp_nanos,
            finger_stop: run.finger_stop.iter().map(|s| s.name()).collect(),
        })
    }
}

/// Each hold window as two events, and the fingertips at its end.
fn log_holds(
    rec: &RecordingStream,
    base: &str,
    drawn: &Drawn<'_>,
    holds: &[Hold],
    logged: &mut Logged,
) -> Result<(), ViewError> {
    let hand = drawn.hand;
    for c in holds {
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
        let stops = &c.finger_stop;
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

/// The posterior's series, one per class, named and coloured as in the report.
fn log_class_names(rec: &RecordingStream, base: &str, classes: &[String]) -> Result<(), ViewError> {
    for (n, class) in classes.iter().enumerate() {
        rec.log_static(
            format!("{base}/decision/posterior/{class}"),
            &rerun::SeriesLines::new().with_names([class.as_str()]).with_colors([colour(n)]),
        )?;
    }
    Ok(())
}

/// One decision of a live session: the posterior per class, the location,
/// the interestingness ring and an event.
fn log_decision(
    rec: &RecordingStream,
    base: &str,
    d: &Decision,
    object: &str,
    placed: Option<&Pose>,
    logged: &mut Logged,
) -> Result<(), ViewError> {
    rec.set_duration_secs("session_time", d.header.stamp.to_nanos().unwrap_or(0) as f64 * 1e-9);
    rec.set_time_sequence("step", i64::from(d.step));
    for (class, p) in d.classes.iter().zip(&d.posterior) {
        rec.log(format!("{base}/decision/posterior/{class}"), &rerun::Scalars::single(*p))?;
    }
    rec.log(format!("{base}/decision/posterior"), &rerun::BarChart::new(d.posterior.clone()))?;
    rec.log(format!("{base}/decision/location"), &rerun::Scalars::single(f64::from(d.location_index)))?;
    if !d.interestingness.is_empty() {
        let points = ring(object, placed, d.interestingness.len());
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
    Ok(())
}

/// Logs a replay results folder: the first `options.episodes` episodes of
/// each policy and threshold in `steps.parquet` (posterior per class and
/// interestingness per location, per step), and the mean interestingness and
/// visit maps as images.
pub fn log_results(
    rec: &RecordingStream,
    dir: &Path,
    options: &ViewOptions,
    logged: &mut Logged,
) -> Result<(), ViewError> {
    let run = OfflineRun::read(dir)?;
    let classes = run.classes();
    // The title of each episode drawn (the first `options.episodes` repetitions).
    let episodes = &run.episodes;
    let (e_policy, e_threshold, e_rep, e_truth, e_decided, e_contacts) = (
        episodes.str(col::POLICY)?,
        episodes.f64(col::THRESHOLD)?,
        episodes.u32(col::REPETITION)?,
        episodes.str(col::TRUE_CLASS)?,
        episodes.str(col::DECIDED_CLASS)?,
        episodes.u32(col::CONTACTS)?,
    );
    let titles: BTreeMap<(&str, u64, u32), String> = (0..e_policy.len())
        .filter(|&i| e_rep[i] < options.episodes)
        .map(|i| {
            let contacts = if e_contacts[i] == 1 {
                "1 contact".to_string()
            } else {
                format!("{} contacts", e_contacts[i])
            };
            let title =
                format!("repetition {}: {} taken for {} in {contacts}", e_rep[i], e_truth[i], e_decided[i]);
            ((e_policy[i].as_str(), e_threshold[i].to_bits(), e_rep[i]), title)
        })
        .collect();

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
    // One tab per policy and threshold, in the table's order.
    let mut tabs: Vec<(String, String, Vec<layout::EpisodePart>)> = Vec::new();
    for i in 0..policy.len() {
        if repetition[i] >= options.episodes {
            continue;
        }
        let (p, beta) = (policy[i].as_str(), threshold[i]);
        let base = format!("replay/{p}/b{beta}/episode-{:03}", repetition[i]);
        let values: Option<Vec<f64>> = interest.iter().map(|c| c[i]).collect();
        let tab_name = format!("{p} β {beta}");
        let tab = match tabs.iter().position(|t| t.0 == tab_name) {
            Some(t) => t,
            None => {
                tabs.push((tab_name, format!("/maps/{p}/b{beta}"), Vec::new()));
                tabs.len() - 1
            }
        };
        let episode_path = format!("/{base}");
        if !tabs[tab].2.iter().any(|e| e.base == episode_path) {
            let title = titles
                .get(&(p, beta.to_bits(), repetition[i]))
                .cloned()
                .unwrap_or_else(|| format!("repetition {}", repetition[i]));
            rec.log_static(
                format!("{base}/info"),
                &rerun::TextDocument::new(format!("{p} at β {beta}, {title}")),
            )?;
            rec.log_static(
                format!("{base}/posterior"),
                &rerun::SeriesLines::new()
                    .with_names(classes.iter().map(String::as_str))
                    .with_colors((0..classes.len()).map(colour)),
            )?;
            tabs[tab].2.push(layout::EpisodePart { base: episode_path, title, interest: values.is_some() });
            logged.episodes += 1;
        }
        rec.set_time_sequence("step", i64::from(step[i]));
        rec.log(format!("{base}/posterior"), &rerun::Scalars::new(posterior.iter().map(|column| column[i])))?;
        rec.log(format!("{base}/location"), &rerun::Scalars::single(f64::from(location[i])))?;
        if let Some(values) = values {
            rec.log(format!("{base}/interestingness"), &rerun::BarChart::new(values))?;
        }
    }
    rec.reset_time();
    let mut maps = Vec::new();
    if let Some(table) = &run.interestingness {
        maps.extend(log_map(rec, table, classes, col::MEAN_INTERESTINGNESS, "interestingness")?);
    }
    if let Some(table) = &run.visits {
        maps.extend(log_map(rec, table, classes, col::CONTACTS, "visits")?);
    }
    let title =
        dir.file_name().map_or_else(|| dir.display().to_string(), |n| n.to_string_lossy().into_owned());
    logged.layouts.push(layout::results(&title, &tabs, &maps));
    Ok(())
}

/// Pixels a map cell is drawn with.
const CELL_PX: usize = 16;

/// A map per policy and threshold (`maps/<policy>/b<β>/<name>`): an image
/// with a row per class (in the model's order) and a column per location,
/// white at 0 and darkest at the map's largest value, with the classes and
/// that value as labels beside it.
fn log_map(
    rec: &RecordingStream,
    table: &feel_tables::ReadTable,
    classes: &[String],
    value_column: &str,
    name: &str,
) -> Result<Vec<String>, ViewError> {
    let (policy, threshold, class, loc) = (
        table.str(col::POLICY)?,
        table.f64(col::THRESHOLD)?,
        table.str(col::CLASS)?,
        table.u32(col::LOCATION)?,
    );
    let value = match table.f64(value_column) {
        Ok(v) => v,
        Err(_) => table.u64(value_column)?.iter().map(|&v| v as f64).collect(),
    };
    // (policy, β bits) → (class row, location, value).
    type Cells = Vec<(usize, usize, f64)>;
    let mut maps: BTreeMap<(&str, u64), Cells> = BTreeMap::new();
    for i in 0..policy.len() {
        if let Some(row) = classes.iter().position(|c| *c == class[i]) {
            maps.entry((policy[i].as_str(), threshold[i].to_bits())).or_default().push((
                row,
                loc[i] as usize,
                value[i],
            ));
        }
    }
    let mut logged = Vec::new();
    for ((policy, bits), cells) in maps {
        let max = cells.iter().map(|c| c.2).filter(|v| v.is_finite()).fold(0.0_f64, f64::max);
        let columns = cells.iter().map(|c| c.1 + 1).max().unwrap_or(0);
        if columns == 0 || max <= 0.0 {
            continue;
        }
        let (width, height) = (columns * CELL_PX, classes.len() * CELL_PX);
        // Light grey where a location was never scored.
        let mut rgb = vec![230u8; width * height * 3];
        for &(row, location, v) in &cells {
            if !v.is_finite() {
                continue;
            }
            let (r, g, b) = feel_report::palette::blues(v / max);
            for y in row * CELL_PX..(row + 1) * CELL_PX {
                for x in location * CELL_PX..(location + 1) * CELL_PX {
                    rgb[(y * width + x) * 3..][..3].copy_from_slice(&[r, g, b]);
                }
            }
        }
        let base = format!("maps/{policy}/b{}/{name}", f64::from_bits(bits));
        rec.log_static(
            format!("{base}/image"),
            &rerun::Image::from_rgb24(rgb, [width as u32, height as u32]),
        )?;
        let half = CELL_PX as f32 / 2.0;
        let mut positions: Vec<[f32; 2]> =
            (0..classes.len()).map(|row| [-4.0 * half, row as f32 * CELL_PX as f32 + half]).collect();
        let mut labels: Vec<String> = classes.to_vec();
        positions.push([width as f32 / 2.0, height as f32 + half]);
        labels.push(format!(
            "locations 0–{}; darkest {}",
            columns - 1,
            if max >= 10.0 { format!("{max:.0}") } else { format!("{max:.3}") }
        ));
        // Unlabelled corners, so the view's bounds hold the labels' text.
        positions.extend([[-12.0 * half, -half], [width as f32 + half, height as f32 + 3.0 * half]]);
        labels.extend([String::new(), String::new()]);
        rec.log_static(
            format!("{base}/labels"),
            &rerun::Points2D::new(positions).with_radii([0.5]).with_labels(labels),
        )?;
        logged.push(format!("/{base}"));
    }
    Ok(logged)
}

/// Sends the layout of everything logged as the viewer's blueprint (the
/// session clock's timeline when there are sessions, else the steps').
pub fn send_layout(rec: &RecordingStream, logged: &mut Logged) -> Result<(), ViewError> {
    let timeline = if logged.sessions > 0 { "session_time" } else { "step" };
    if let Some(root) = layout::root(std::mem::take(&mut logged.layouts)) {
        layout::blueprint(&root, timeline).send(rec, rerun::blueprint::BlueprintActivation::default())?;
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
    send_layout(rec, &mut logged)?;
    rec.flush_blocking().map_err(|e| ViewError::Rerun(e.to_string()))?;
    Ok(logged)
}

/// Where a live view streams: a viewer it starts, or one already running.
#[derive(Debug, Clone)]
pub enum LiveTarget {
    /// Start the `rerun` executable on PATH, listening on 127.0.0.1 only.
    Spawn,
    /// A running viewer or Rerun server at this gRPC address
    /// (`rerun+http://127.0.0.1:9876/proxy`).
    Connect(String),
}

/// A viewer shown each session as it is written: the hand moving contact
/// by contact, the events, and for a live exploration the posterior and
/// each decision as the step ends, laid out as `feel view` lays out a live
/// session. Give it to `feel_record::record_session_watched` or
/// `feel_explore::explore_watched`.
pub struct LiveView {
    rec: RecordingStream,
    logged: Logged,
    /// Layouts of the sessions before the current one.
    done: Vec<layout::Layout>,
    session: Option<LiveSession>,
    /// The first error Rerun gave, if any (watching never stops a session).
    failure: Option<ViewError>,
}

struct LiveSession {
    name: String,
    base: String,
    meta: SessionMeta,
    placed: Option<Pose>,
    parts: Option<layout::SessionParts>,
    classes: Vec<String>,
}

impl LiveView {
    /// Opens the stream: a started viewer, or a connection to a running one.
    pub fn open(target: &LiveTarget) -> Result<LiveView, ViewError> {
        let rec = match target {
            LiveTarget::Spawn => spawn_local(RecordingStreamBuilder::new("feel").recording_id("feel-live"))?,
            LiveTarget::Connect(url) => RecordingStreamBuilder::new("feel")
                .recording_id("feel-live")
                .connect_grpc_opts(url.clone())?,
        };
        Ok(LiveView { rec, logged: Logged::default(), done: Vec::new(), session: None, failure: None })
    }

    /// A live view into `rec` (a file or memory sink, for tests).
    pub fn with_stream(rec: RecordingStream) -> LiveView {
        LiveView { rec, logged: Logged::default(), done: Vec::new(), session: None, failure: None }
    }

    /// What was shown so far.
    pub fn logged(&self) -> &Logged {
        &self.logged
    }

    /// Sends what is buffered; the first error Rerun gave while watching, if any.
    pub fn finish(mut self) -> Result<Logged, ViewError> {
        self.rec.flush_blocking().map_err(|e| ViewError::Rerun(e.to_string()))?;
        match self.failure.take() {
            Some(e) => Err(e),
            None => Ok(std::mem::take(&mut self.logged)),
        }
    }

    fn note(&mut self, result: Result<(), ViewError>) {
        if let Err(e) = result
            && self.failure.is_none()
        {
            self.failure = Some(e);
        }
    }

    /// Sends the layout of every session so far, the current one last.
    fn send_layouts(&mut self) -> Result<(), ViewError> {
        let mut items = self.done.clone();
        if let Some(s) = &self.session
            && let Some(parts) = &s.parts
        {
            let mut parts = parts.clone();
            parts.classes = s.classes.clone();
            items.push(layout::session(&parts));
        }
        if let Some(root) = layout::root(items) {
            layout::blueprint(&root, "session_time")
                .send(&self.rec, rerun::blueprint::BlueprintActivation::default())?;
        }
        Ok(())
    }

    fn start(&mut self, meta: &SessionMeta) -> Result<(), ViewError> {
        let path = PathBuf::from(format!("{}-{:03}", meta.object, meta.session));
        let name = session_name(meta, &path, &self.logged.names);
        self.logged.names.insert(name.clone());
        let base = format!("sessions/{name}");
        let info = format!(
            "live: object {} · session {} · rig {} · seed {} · feel {}",
            meta.object, meta.session, meta.rig_kind, meta.seed, meta.feel_version
        );
        let placed = log_session_start(&self.rec, &base, meta, &info)?;
        self.session =
            Some(LiveSession { name, base, meta: meta.clone(), placed, parts: None, classes: Vec::new() });
        Ok(())
    }

    fn show_contact(&mut self, run: &feel_rig::ContactRun, contact_index: u32) -> Result<(), ViewError> {
        let Some(s) = self.session.as_mut() else { return Ok(()) };
        let (hand, table) = JointSeries::of_run(run);
        let drawn = Drawn::new(&s.meta, &hand, &table, feel_log::HAND_TOPIC, feel_log::TABLE_TOPIC);
        let motion = drawn.motion(&mut self.logged);
        let first = s.parts.is_none();
        if first {
            log_series_names(&self.rec, &s.base, &drawn)?;
            s.parts = Some(drawn.parts(&s.name, &s.base, &motion, Vec::new()));
        }
        let base = s.base.clone();
        send_motion(&self.rec, &base, &drawn, motion)?;
        let holds: Vec<Hold> = Hold::of_run(run, contact_index).into_iter().collect();
        log_holds(&self.rec, &base, &drawn, &holds, &mut self.logged)?;
        // A live session's layout waits for its classes (the step's decision follows).
        if first && LiveKeys::of(&s.meta.extra).is_none() {
            self.send_layouts()?;
        }
        Ok(())
    }

    fn show_decision(&mut self, stamp_nanos: u64, d: &Decision) -> Result<(), ViewError> {
        let Some(s) = self.session.as_mut() else { return Ok(()) };
        let first = s.classes.is_empty();
        if first {
            s.classes = d.classes.clone();
            log_class_names(&self.rec, &s.base, &d.classes)?;
        }
        let mut d = d.clone();
        d.header.stamp = feel_log::Time::from_nanos(stamp_nanos);
        let (base, object, placed) = (s.base.clone(), s.meta.object.clone(), s.placed);
        log_decision(&self.rec, &base, &d, &object, placed.as_ref(), &mut self.logged)?;
        if first {
            self.send_layouts()?;
        }
        Ok(())
    }
}

impl feel_log::Watch for LiveView {
    fn session(&mut self, meta: &SessionMeta) {
        let started = self.start(meta);
        self.note(started);
    }

    fn contact(&mut self, run: &feel_rig::ContactRun, contact_index: u32) {
        let shown = self.show_contact(run, contact_index);
        self.note(shown);
    }

    fn decision(&mut self, stamp_nanos: u64, decision: &Decision) {
        let shown = self.show_decision(stamp_nanos, decision);
        self.note(shown);
    }

    fn finished(&mut self) {
        if let Some(s) = self.session.take()
            && let Some(mut parts) = s.parts
        {
            parts.classes = s.classes;
            self.done.push(layout::session(&parts));
        }
        self.logged.sessions += 1;
        self.rec.reset_time();
    }
}

/// Starts the `rerun` executable on PATH listening on 127.0.0.1 only.
fn spawn_local(builder: RecordingStreamBuilder) -> Result<RecordingStream, ViewError> {
    let options =
        rerun::SpawnOptions { extra_args: vec!["--bind".into(), "127.0.0.1".into()], ..Default::default() };
    builder.spawn_opts(&options).map_err(|e| match e {
        rerun::RecordingStreamError::SpawnViewer(inner) => ViewError::NoViewer(inner.to_string()),
        other => ViewError::from(other),
    })
}
