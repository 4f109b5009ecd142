//! [`Ros2Rig`]: the [`Rig`] trait on a hand and a table behind ROS 2
//! drivers.
//!
//! feel runs the control loop: after each hand joint state it sends both
//! position controllers their current command (a command stream, as
//! ros2_control's forward position controllers take it), and it reads the
//! state that follows. A closing finger's command advances by
//! `hand.close_step_rad` per state until its effort exceeds
//! `hand.force_threshold` (it touches the object), it reaches
//! `hand.travel_limit_rad`, or closing times out — what the BH8's firmware
//! does. Each [`RigSample`] is a hand joint state, with the driver's stamp,
//! and the latest table state received before it.

use std::collections::BTreeMap;
use std::time::Duration;

use feel_log::cdr_read::JointStateView;
use feel_rig::{
    Bh8State, CustomHand, FINGERS, FingerStop, Hand, HandState, Rig, RigDescription, RigError, RigSample,
    TableState,
};

use crate::Ros2Error;
use crate::bus::{Bus, Inlet, Outlet};
use crate::config::RigConfig;
use crate::middleware::Middleware;
use crate::msgs::encode_command;
use crate::node::{FLOAT64_MULTI_ARRAY, JOINT_STATE};

/// Where the rig file's joints are in a joint-state message.
#[derive(Debug, Clone)]
struct HandIndexes {
    names: Vec<String>,
    fingers: [usize; FINGERS],
    spread: usize,
    spread_2: Option<usize>,
    outer: Option<[usize; FINGERS]>,
}

#[derive(Debug, Clone)]
struct TableIndexes {
    names: Vec<String>,
    joints: [usize; 4],
}

/// A joint state has a position for every joint it names (else why it is
/// left out).
fn check_positions(state: &JointStateView<'_>, joints: usize) -> Result<(), String> {
    if state.position.len() == joints {
        Ok(())
    } else {
        Err(format!("{} positions for {joints} joints", state.position.len()))
    }
}

/// Every value the rig reads from a state is a finite number (else which is
/// not, for the reason it is left out).
fn check_finite(
    state: &JointStateView<'_>,
    names: &[String],
    positions: &[usize],
    efforts: &[usize],
) -> Result<(), String> {
    let bad = |what: &str, i: usize, v: f64| format!("{what} of {} is {v}, not a finite number", names[i]);
    if let Some(&i) = positions.iter().find(|&&i| !state.position.get(i).is_finite()) {
        return Err(bad("the position", i, state.position.get(i)));
    }
    if state.effort.len() == names.len()
        && let Some(&i) = efforts.iter().find(|&&i| !state.effort.get(i).is_finite())
    {
        return Err(bad("the effort", i, state.effort.get(i)));
    }
    Ok(())
}

/// A state left out: why, for [`Rig::take_skipped`].
type Skip = String;

/// Finger `f`'s effort and closing joint's position in a sample of `hand`.
fn finger_reading(hand: &Hand, sample: &RigSample, f: usize) -> (f64, f64) {
    match hand {
        Hand::Custom(profile) => {
            let j = profile.closing[f];
            (sample.hand.effort[j], sample.hand.position[j])
        }
        _ => {
            let read = Bh8State::of(&sample.hand);
            (read.strain[f], read.inner_rad[f])
        }
    }
}

fn index_of(names: &[String], wanted: &str, topic: &str) -> Result<usize, RigError> {
    names.iter().position(|n| n == wanted).ok_or_else(|| {
        RigError::Fault(format!(
            "{topic} has the joints [{}], not '{wanted}' that the rig file names",
            names.join(", ")
        ))
    })
}

/// A hand and a table over ROS 2.
pub struct Ros2Rig {
    config: RigConfig,
    middleware: Middleware,
    _node: Box<dyn Bus>,
    hand_state: Box<dyn Inlet>,
    table_state: Box<dyn Inlet>,
    hand_command: Box<dyn Outlet>,
    table_command: Box<dyn Outlet>,
    hand_indexes: Option<HandIndexes>,
    /// Another hand's: the state's joint names, and where each of the
    /// profile's joints is among them.
    custom_indexes: Option<(Vec<String>, Vec<usize>)>,
    table_indexes: Option<TableIndexes>,
    /// The hand the rig file describes.
    hand: Hand,
    latest_table: Option<TableState>,
    last_stamp: Option<u64>,
    /// Current commands: each finger's; table x, y, z, yaw.
    fingers_rad: Vec<f64>,
    table: [f64; 4],
    /// States left out, by topic and reason, with their count.
    skipped: BTreeMap<String, usize>,
}

impl Ros2Rig {
    /// Connects to the drivers over `middleware` (a [`ZenohOptions`] for
    /// rmw_zenoh's wire layout, or [`Middleware::Rcl`]). Waits (up to five
    /// times `timeouts.state_s`) until both command topics have a subscriber.
    ///
    /// [`ZenohOptions`]: crate::node::ZenohOptions
    pub fn connect(config: RigConfig, middleware: impl Into<Middleware>) -> Result<Ros2Rig, Ros2Error> {
        let middleware = middleware.into();
        let mut node = middleware.open("feel")?;
        let hand_state = node.subscriber(&config.hand.state_topic, &JOINT_STATE)?;
        let table_state = node.subscriber(&config.table.state_topic, &JOINT_STATE)?;
        let hand_command = node.publisher(&config.hand.command_topic, &FLOAT64_MULTI_ARRAY)?;
        let table_command = node.publisher(&config.table.command_topic, &FLOAT64_MULTI_ARRAY)?;
        let wait = Duration::from_secs_f64(config.timeouts.state_s.max(1.0) * 5.0);
        for (publisher, topic) in
            [(&hand_command, &config.hand.command_topic), (&table_command, &config.table.command_topic)]
        {
            if !publisher.wait_for_subscriber(wait)? {
                return Err(Ros2Error::Zenoh(format!(
                    "no driver subscribes to {topic} (waited {:.0} s; {})",
                    wait.as_secs_f64(),
                    middleware.describe()
                )));
            }
        }
        let t = &config.table;
        let table = [t.x_m, t.y_m, t.home_z_m, 0.0];
        let hand =
            config.hand_profile().map_err(|reason| Ros2Error::Zenoh(format!("the rig file: {reason}")))?;
        Ok(Ros2Rig {
            middleware,
            _node: node,
            hand_state,
            table_state,
            hand_command,
            table_command,
            hand_indexes: None,
            custom_indexes: None,
            table_indexes: None,
            hand,
            latest_table: None,
            last_stamp: None,
            fingers_rad: vec![config.hand.open_position; config.hand.fingers.len()],
            table,
            skipped: BTreeMap::new(),
            config,
        })
    }

    fn send_commands(&self) -> Result<(), RigError> {
        let h = &self.config.hand;
        let hand: Vec<f64> = h
            .command_joints
            .iter()
            .map(|joint| match h.fingers.iter().position(|f| f == joint) {
                Some(f) => self.fingers_rad[f],
                None => h.spread_rad,
            })
            .collect();
        let fault = |e: cdr::Error| RigError::Fault(format!("encoding a command: {e}"));
        let table = encode_command(&self.table).map_err(fault)?;
        let hand = encode_command(&hand).map_err(fault)?;
        // The table first: a driver stepping on the hand's command sees both.
        self.table_command.put(table).map_err(|e| RigError::Fault(e.to_string()))?;
        self.hand_command.put(hand).map_err(|e| RigError::Fault(e.to_string()))
    }

    /// Reads a table state; `Ok(Err(why))` if it is left out.
    fn table_from(&mut self, bytes: &[u8]) -> Result<Result<(), Skip>, RigError> {
        let topic = &self.config.table.state_topic;
        let state = match JointStateView::read(bytes) {
            Ok(state) => state,
            Err(e) => return Ok(Err(format!("a joint state does not decode: {e}"))),
        };
        let fresh = self.table_indexes.as_ref().is_none_or(|t| !state.names.equals(&t.names));
        if fresh {
            let names: Vec<String> = state.names.iter().map(str::to_owned).collect();
            let mut joints = [0; 4];
            for (slot, joint) in joints.iter_mut().zip(&self.config.table.joints) {
                *slot = index_of(&names, joint, topic)?;
            }
            self.table_indexes = Some(TableIndexes { names, joints });
        }
        let Some(t) = &self.table_indexes else { return Ok(Ok(())) };
        if let Err(why) = check_positions(&state, t.names.len())
            .and_then(|()| check_finite(&state, &t.names, &t.joints, &[]))
        {
            return Ok(Err(why));
        }
        let [x, y, z, yaw] = t.joints.map(|i| state.position.get(i));
        self.latest_table = Some(TableState { x_m: x, y_m: y, z_m: z, yaw_rad: yaw });
        Ok(Ok(()))
    }

    /// Reads every table state waiting, counting those left out.
    fn drain_table(&mut self) -> Result<(), RigError> {
        while let Some(bytes) = self.table_state.try_recv().map_err(|e| RigError::Fault(e.to_string()))? {
            if let Err(why) = self.table_from(&bytes)? {
                let topic = self.config.table.state_topic.clone();
                self.skip(&topic, why);
            }
        }
        Ok(())
    }

    /// The states left out, one line per kind.
    fn said_skipped(&self) -> Vec<String> {
        self.skipped
            .iter()
            .map(|(what, n)| format!("{n} state{} left out: {what}", if *n == 1 { "" } else { "s" }))
            .collect()
    }

    fn skip(&mut self, topic: &str, why: Skip) {
        *self.skipped.entry(format!("{topic}: {why}")).or_default() += 1;
    }

    /// Reads a hand state; `Ok(Err(why))` if it is left out.
    fn hand_from(&mut self, bytes: &[u8]) -> Result<Result<RigSample, Skip>, RigError> {
        let topic = self.config.hand.state_topic.clone();
        let state = match JointStateView::read(bytes) {
            Ok(state) => state,
            Err(e) => return Ok(Err(format!("a joint state does not decode: {e}"))),
        };
        let stamp =
            state.stamp.to_nanos().ok_or_else(|| RigError::Fault(format!("{topic}: a negative stamp")))?;
        if let Some(last) = self.last_stamp
            && stamp <= last
        {
            return Err(RigError::Fault(format!(
                "{topic}: the stamp goes backwards ({}.{:09} s after {}.{:09} s)",
                stamp / 1_000_000_000,
                stamp % 1_000_000_000,
                last / 1_000_000_000,
                last % 1_000_000_000
            )));
        }
        let hand = match self.hand.clone() {
            Hand::Custom(profile) => self.custom_state(&state, &profile, &topic)?,
            _ => self.bh8_state(&state, &topic)?,
        };
        let hand = match hand {
            Ok(hand) => hand,
            Err(why) => return Ok(Err(why)),
        };
        let table = self.latest_table.ok_or_else(|| {
            RigError::Fault(format!("{topic} arrived before any {}", self.config.table.state_topic))
        })?;
        self.last_stamp = Some(stamp);
        Ok(Ok(RigSample { stamp_nanos: stamp, hand, table }))
    }

    /// Another hand's readings: its profile's joints, by name.
    fn custom_state(
        &mut self,
        state: &JointStateView<'_>,
        profile: &CustomHand,
        topic: &str,
    ) -> Result<Result<HandState, Skip>, RigError> {
        let fresh = self.custom_indexes.as_ref().is_none_or(|(names, _)| !state.names.equals(names));
        if fresh {
            let names: Vec<String> = state.names.iter().map(str::to_owned).collect();
            let at = profile.joints.iter().map(|j| index_of(&names, j, topic)).collect::<Result<_, _>>()?;
            self.custom_indexes = Some((names, at));
        }
        let Some((names, at)) = &self.custom_indexes else {
            return Err(RigError::Fault(format!("{topic}: no joints")));
        };
        if let Err(why) =
            check_positions(state, names.len()).and_then(|()| check_finite(state, names, at, at))
        {
            return Ok(Err(why));
        }
        // A driver that reports no efforts: NaN, not measured.
        let efforts = state.effort.len() == names.len();
        Ok(Ok(HandState {
            position: at.iter().map(|&i| state.position.get(i)).collect(),
            effort: at.iter().map(|&i| if efforts { state.effort.get(i) } else { f64::NAN }).collect(),
        }))
    }

    /// The BH8's readings: the rig file's fingers, spread and outer links.
    fn bh8_state(
        &mut self,
        state: &JointStateView<'_>,
        topic: &str,
    ) -> Result<Result<HandState, Skip>, RigError> {
        let fresh = self.hand_indexes.as_ref().is_none_or(|h| !state.names.equals(&h.names));
        if fresh {
            let h = &self.config.hand;
            let names: Vec<String> = state.names.iter().map(str::to_owned).collect();
            let mut fingers = [0; FINGERS];
            for (slot, joint) in fingers.iter_mut().zip(&h.fingers) {
                *slot = index_of(&names, joint, topic)?;
            }
            let spread = index_of(&names, &h.spread, topic)?;
            let spread_2 = h.spread_2.as_ref().and_then(|j| names.iter().position(|n| n == j));
            let outer = match &h.outer {
                Some(joints) => {
                    let found: Vec<usize> =
                        joints.iter().filter_map(|j| names.iter().position(|n| n == j)).collect();
                    <[usize; FINGERS]>::try_from(found).ok()
                }
                None => None,
            };
            self.hand_indexes = Some(HandIndexes { names, fingers, spread, spread_2, outer });
        }
        let Some(h) = &self.hand_indexes else { return Err(RigError::Fault(format!("{topic}: no joints"))) };
        let read: Vec<usize> = h
            .fingers
            .iter()
            .copied()
            .chain([h.spread])
            .chain(h.spread_2)
            .chain(h.outer.into_iter().flatten())
            .collect();
        if let Err(why) = check_positions(state, h.names.len())
            .and_then(|()| check_finite(state, &h.names, &read, &h.fingers))
        {
            return Ok(Err(why));
        }
        let position = |i: usize| state.position.get(i);
        let effort =
            |i: usize| if state.effort.len() == h.names.len() { state.effort.get(i) } else { f64::NAN };
        Ok(Ok(Bh8State {
            spread_rad: [position(h.spread), h.spread_2.map_or(f64::NAN, position)],
            inner_rad: h.fingers.map(position),
            outer_rad: h.outer.map_or([f64::NAN; FINGERS], |o| o.map(position)),
            strain: h.fingers.map(effort),
        }
        .into()))
    }

    /// Sends the commands and returns the next hand joint state. A state left
    /// out (see [`Rig::take_skipped`]) is counted and the commands sent again, so
    /// a driver that steps once per command steps on.
    fn step(&mut self) -> Result<RigSample, RigError> {
        self.send_commands()?;
        let timeout = Duration::from_secs_f64(self.config.timeouts.state_s);
        let started = std::time::Instant::now();
        let mut left_out = 0usize;
        loop {
            self.drain_table()?;
            let left = timeout.saturating_sub(started.elapsed());
            let slice = left.min(Duration::from_millis(20));
            if let Some(bytes) =
                self.hand_state.recv_timeout(slice).map_err(|e| RigError::Fault(e.to_string()))?
            {
                self.drain_table()?;
                match self.hand_from(&bytes)? {
                    Ok(sample) => return Ok(sample),
                    Err(why) => {
                        let topic = self.config.hand.state_topic.clone();
                        self.skip(&topic, why);
                        left_out += 1;
                        self.send_commands()?;
                    }
                }
            }
            if started.elapsed() >= timeout {
                let topic = &self.config.hand.state_topic;
                let seconds = timeout.as_secs_f64();
                return Err(RigError::Fault(if left_out == 0 {
                    format!("no joint state on {topic} for {seconds:.1} s: the driver has stopped publishing")
                } else {
                    format!(
                        "no usable joint state on {topic} for {seconds:.1} s: {left_out} left out ({})",
                        self.said_skipped().join("; ")
                    )
                }));
            }
        }
    }

    fn samples_for(&self, seconds: f64) -> usize {
        (seconds * f64::from(self.config.hand.rate_hz)).ceil().max(1.0) as usize
    }

    /// Steps until `done` holds for a sample, at most `limit` samples.
    fn step_until(
        &mut self,
        limit: usize,
        what: &str,
        out: &mut Vec<RigSample>,
        done: impl Fn(&RigSample) -> bool,
    ) -> Result<(), RigError> {
        for _ in 0..limit {
            let sample = self.step()?;
            let finished = done(&sample);
            out.push(sample);
            if finished {
                return Ok(());
            }
        }
        Err(RigError::Fault(format!("{what} did not finish within {limit} joint states")))
    }
}

impl Rig for Ros2Rig {
    fn description(&self) -> RigDescription {
        let mut params: BTreeMap<String, String> = self.config.params();
        params.extend(self.middleware.params());
        RigDescription { kind: "ros2".into(), params }
    }

    fn rate_hz(&self) -> u32 {
        self.config.hand.rate_hz
    }

    fn hand(&self) -> Hand {
        self.hand.clone()
    }

    fn take_skipped(&mut self) -> Vec<String> {
        let said = self.said_skipped();
        self.skipped.clear();
        said
    }

    fn approach(&mut self, yaw_rad: f64) -> Result<Vec<RigSample>, RigError> {
        if !yaw_rad.is_finite() {
            return Err(RigError::InvalidCommand(format!("wrist yaw {yaw_rad} is not finite")));
        }
        let t = self.config.table.clone();
        let limit = self.samples_for(self.config.timeouts.move_s);
        let mut out = Vec::new();
        self.fingers_rad.fill(self.config.hand.open_position);
        self.table = [t.x_m, t.y_m, t.home_z_m, yaw_rad];
        self.step_until(limit, "turning the table at home", &mut out, |s| {
            (s.table.yaw_rad - yaw_rad).abs() <= t.yaw_tolerance_rad
                && (s.table.z_m - t.home_z_m).abs() <= t.z_tolerance_m
        })?;
        self.table[2] = t.target_z_m;
        self.step_until(limit, "bringing the hand down to the object", &mut out, |s| {
            (s.table.z_m - t.target_z_m).abs() <= t.z_tolerance_m
        })?;
        Ok(out)
    }

    fn close_fingers(&mut self) -> Result<(Vec<RigSample>, Vec<FingerStop>), RigError> {
        let h = self.config.hand.clone();
        let fingers = h.fingers.len();
        let limit = self.samples_for(self.config.timeouts.close_s);
        let mut stops: Vec<Option<FingerStop>> = vec![None; fingers];
        let mut out = Vec::new();
        let toward = h.closing_sign();
        let step = toward * h.close_step_rad;
        for _ in 0..limit {
            for f in 0..fingers {
                if stops[f].is_none() {
                    let next = self.fingers_rad[f] + step;
                    self.fingers_rad[f] = if toward > 0.0 {
                        next.min(h.travel_limit_rad)
                    } else {
                        next.max(h.travel_limit_rad)
                    };
                }
            }
            let sample = self.step()?;
            for (f, stop) in stops.iter_mut().enumerate() {
                if stop.is_some() {
                    continue;
                }
                // A stopped finger keeps its last command: it presses no further.
                let (effort, position) = finger_reading(&self.hand, &sample, f);
                if effort > h.force_threshold {
                    *stop = Some(FingerStop::ForceThreshold);
                } else if toward * (position - h.travel_limit_rad) >= -0.25 * h.close_step_rad {
                    *stop = Some(FingerStop::TravelLimit);
                }
            }
            out.push(sample);
            if stops.iter().all(Option::is_some) {
                break;
            }
        }
        let stops = stops.into_iter().map(|s| s.unwrap_or(FingerStop::Timeout)).collect();
        for _ in 0..h.settle_samples {
            out.push(self.step()?);
        }
        Ok((out, stops))
    }

    fn hold(&mut self, samples: usize) -> Result<Vec<RigSample>, RigError> {
        (0..samples).map(|_| self.step()).collect()
    }

    fn release(&mut self) -> Result<Vec<RigSample>, RigError> {
        let t = self.config.table.clone();
        let h = self.config.hand.clone();
        let toward = h.closing_sign();
        let limit = self.samples_for(self.config.timeouts.move_s);
        let mut out = Vec::new();
        self.fingers_rad.fill(h.open_position);
        let hand = self.hand.clone();
        self.step_until(limit, "opening the fingers", &mut out, |s| {
            (0..h.fingers.len())
                .all(|f| toward * (finger_reading(&hand, s, f).1 - h.open_position) < h.open_below_rad)
        })?;
        self.table[2] = t.home_z_m;
        self.step_until(limit, "lifting the hand home", &mut out, |s| {
            (s.table.z_m - t.home_z_m).abs() <= t.z_tolerance_m
        })?;
        Ok(out)
    }
}
