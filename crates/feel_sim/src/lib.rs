//! A simulated Barrett BH8 hand on a positioning table, exploring one of the
//! six objects of METHOD.md §1. It is the default rig everywhere.
//!
//! The hand approaches from above, palm down, at a fixed height over the base;
//! the table turns the wrist to each location's yaw. Each finger closes until
//! its strain gauge reads more than the force threshold (the finger's link
//! capsules pressing into the solid, found with `parry3d`) or it reaches its
//! travel limit. Noise enters at three levels, each from its own seeded
//! stream: per session (where the object sits on the base), per contact (where
//! the fingers land, the threshold), per sample (encoders and gauges).
//! Readings are quantised to the BH8's sensor resolution. The clock is
//! virtual: the rig runs as fast as the CPU allows.
//!
//! ```
//! use feel_rig::{Protocol, Rig, perform_contact};
//! use feel_sim::{SimOptions, SimRig};
//! let mut rig = SimRig::new("box1", 7, 1, SimOptions::default()).unwrap();
//! let contact = perform_contact(&mut rig, &Protocol::default(), 0).unwrap();
//! assert_eq!(contact.hold_samples().len(), 50);
//! ```

mod error;
mod gripper;
mod hand;
mod noise;
mod objects;

use std::collections::BTreeMap;

use feel_rig::bh8::SceneObject;
use feel_rig::{
    Bh8State, FINGERS, FingerStop, OBJECT_NAMES, Rig, RigDescription, RigError, RigSample, TableState,
};
use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::query;
use parry3d_f64::shape::Capsule;

pub use error::ParamError;
pub use gripper::{GripperCommand, GripperOptions, GripperRig, SHARED_SIM_OPTIONS, jaw_pads};
pub use hand::{FingerLinks, HandPose, LINK_RADIUS_M, coupled_outer_rad, finger_links};
pub use objects::{ObjectModel, object_model, top_outline_mm};

use noise::{Noise, Stream};

/// Every parameter of the simulator. The defaults are the calibrated rig used
/// for the reference recordings; all of them are written into each recording.
#[derive(Debug, Clone, PartialEq)]
pub struct SimOptions {
    /// Joint-state sampling rate, Hz.
    pub rate_hz: u32,
    /// Commanded spread of fingers 1 and 2, rad.
    pub spread_rad: f64,
    /// Palm height above the base at the target, m.
    pub palm_height_m: f64,
    /// How far above the target the hand's home position is, m.
    pub home_lift_m: f64,
    /// Finger closing speed, rad/s.
    pub close_speed_rad_s: f64,
    /// Finger opening speed, rad/s.
    pub open_speed_rad_s: f64,
    /// Table yaw speed, rad/s.
    pub yaw_speed_rad_s: f64,
    /// Table vertical speed, m/s.
    pub lift_speed_m_s: f64,
    /// Hand controller period, s: a finger stops within one period of
    /// crossing the threshold.
    pub controller_period_s: f64,
    /// Strain gauge gain: gauge units per metre of link deflection.
    pub strain_per_m: f64,
    /// Force threshold that stops a finger, gauge units.
    pub force_threshold: f64,
    /// Per session: sd of the object's placement on the base, m (x and y).
    pub placement_sd_m: f64,
    /// Per session: sd of the object's yaw on the base, rad.
    pub placement_yaw_sd_rad: f64,
    /// A systematic yaw of the object on the base, rad, added to every
    /// session's placement: the object sits rotated relative to where it sat
    /// when the model was trained (a placement regime, METHOD.md §5).
    pub yaw_offset_rad: f64,
    /// Per contact: sd of where the hand lands relative to the object, m.
    pub landing_sd_m: f64,
    /// Per contact: sd of the unmeasured wrist yaw error (backlash), rad.
    pub landing_yaw_sd_rad: f64,
    /// Per contact: sd of the spread servo error, rad.
    pub spread_sd_rad: f64,
    /// Per contact: sd of each finger's threshold, as a fraction of it.
    pub threshold_sd_fraction: f64,
    /// Per sample: encoder noise, counts.
    pub encoder_sd_counts: f64,
    /// Per sample, while a finger presses on the object: how much it creeps
    /// under the force controller, rad.
    pub hold_creep_sd_rad: f64,
    /// Per sample, while fingers press on the object: spread joint
    /// deflection, rad.
    pub spread_creep_sd_rad: f64,
    /// Sample-to-sample correlation of the creep (AR(1) coefficient, 0–1).
    pub creep_correlation: f64,
    /// Per sample: strain gauge noise, gauge units.
    pub strain_sd: f64,
    /// Per sample: table yaw tracking noise, rad.
    pub table_yaw_sd_rad: f64,
    /// Finger encoder resolution, rad per count.
    pub finger_rad_per_count: f64,
    /// Spread encoder resolution, rad per count.
    pub spread_rad_per_count: f64,
    /// Table yaw encoder resolution, rad per count.
    pub table_yaw_rad_per_count: f64,
    /// Table linear encoder resolution, m per count.
    pub table_m_per_count: f64,
}

impl Default for SimOptions {
    fn default() -> Self {
        let deg = std::f64::consts::PI / 180.0;
        SimOptions {
            rate_hz: 50,
            spread_rad: 60.0 * deg,
            palm_height_m: 0.15,
            home_lift_m: 0.03,
            close_speed_rad_s: 1.6,
            open_speed_rad_s: 3.0,
            yaw_speed_rad_s: 90.0 * deg,
            lift_speed_m_s: 0.125,
            controller_period_s: 0.001,
            strain_per_m: 6.0e5,
            force_threshold: 600.0,
            placement_sd_m: 0.003,
            placement_yaw_sd_rad: 3.0 * deg,
            yaw_offset_rad: 0.0,
            landing_sd_m: 0.002,
            landing_yaw_sd_rad: 0.5 * deg,
            spread_sd_rad: 0.3 * deg,
            threshold_sd_fraction: 0.08,
            encoder_sd_counts: 0.3,
            hold_creep_sd_rad: 0.055,
            spread_creep_sd_rad: 0.3 * deg,
            creep_correlation: 0.7,
            strain_sd: 3.0,
            table_yaw_sd_rad: 0.002 * deg,
            // BH8: 0–195,000 counts over 140° of inner-link travel.
            finger_rad_per_count: hand::INNER_MAX_RAD / 195_000.0,
            // BH8: 0–35,950 counts over 180° of spread.
            spread_rad_per_count: hand::SPREAD_MAX_RAD / 35_950.0,
            // Rotary stage: 0.001° per count.
            table_yaw_rad_per_count: 0.001 * deg,
            // Linear stages: 1 µm per count.
            table_m_per_count: 1e-6,
        }
    }
}

impl SimOptions {
    /// Every parameter but the rate, by name, for descriptions and overrides.
    fn fields_mut(&mut self) -> [(&'static str, &mut f64); 27] {
        [
            ("spread_rad", &mut self.spread_rad),
            ("palm_height_m", &mut self.palm_height_m),
            ("home_lift_m", &mut self.home_lift_m),
            ("close_speed_rad_s", &mut self.close_speed_rad_s),
            ("open_speed_rad_s", &mut self.open_speed_rad_s),
            ("yaw_speed_rad_s", &mut self.yaw_speed_rad_s),
            ("lift_speed_m_s", &mut self.lift_speed_m_s),
            ("controller_period_s", &mut self.controller_period_s),
            ("strain_per_m", &mut self.strain_per_m),
            ("force_threshold", &mut self.force_threshold),
            ("placement_sd_m", &mut self.placement_sd_m),
            ("placement_yaw_sd_rad", &mut self.placement_yaw_sd_rad),
            ("yaw_offset_rad", &mut self.yaw_offset_rad),
            ("landing_sd_m", &mut self.landing_sd_m),
            ("landing_yaw_sd_rad", &mut self.landing_yaw_sd_rad),
            ("spread_sd_rad", &mut self.spread_sd_rad),
            ("threshold_sd_fraction", &mut self.threshold_sd_fraction),
            ("encoder_sd_counts", &mut self.encoder_sd_counts),
            ("hold_creep_sd_rad", &mut self.hold_creep_sd_rad),
            ("spread_creep_sd_rad", &mut self.spread_creep_sd_rad),
            ("creep_correlation", &mut self.creep_correlation),
            ("strain_sd", &mut self.strain_sd),
            ("table_yaw_sd_rad", &mut self.table_yaw_sd_rad),
            ("finger_rad_per_count", &mut self.finger_rad_per_count),
            ("spread_rad_per_count", &mut self.spread_rad_per_count),
            ("table_yaw_rad_per_count", &mut self.table_yaw_rad_per_count),
            ("table_m_per_count", &mut self.table_m_per_count),
        ]
    }

    pub(crate) fn as_params(&self) -> BTreeMap<String, String> {
        let mut copy = self.clone();
        let mut params: BTreeMap<String, String> =
            copy.fields_mut().into_iter().map(|(k, v)| (k.to_owned(), format!("{v:e}"))).collect();
        // Recorded only when set, so recordings of the default regime keep
        // the metadata they always had.
        if self.yaw_offset_rad == 0.0 {
            params.remove("yaw_offset_rad");
        }
        params.insert("rate_hz".into(), self.rate_hz.to_string());
        params
    }

    /// The options a session's metadata recorded (`feel.session` rig
    /// parameters); keys that are not parameters (object dimensions, noise
    /// seed) are skipped, missing ones keep their defaults.
    pub fn from_params(params: &BTreeMap<String, String>) -> Result<SimOptions, ParamError> {
        let mut options = SimOptions::default();
        let names = SimOptions::parameter_names();
        for (name, text) in params {
            if !names.contains(&name.as_str()) {
                continue;
            }
            let value: f64 = text.parse().map_err(|_| ParamError::NotANumber {
                rig: "sim",
                name: name.clone(),
                text: text.clone(),
            })?;
            options.set(name, value)?;
        }
        Ok(options)
    }

    /// Names of the parameters [`SimOptions::set`] accepts.
    pub fn parameter_names() -> Vec<&'static str> {
        let mut names: Vec<&'static str> =
            SimOptions::default().fields_mut().into_iter().map(|(k, _)| k).collect();
        names.push("rate_hz");
        names
    }

    /// Sets one parameter by name (as written in the recordings' metadata).
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), ParamError> {
        if !value.is_finite() || value < 0.0 {
            return Err(ParamError::OutOfRange { rig: "sim", name: name.into(), value });
        }
        if name == "rate_hz" {
            self.rate_hz = value as u32;
            return Ok(());
        }
        match self.fields_mut().into_iter().find(|(k, _)| *k == name) {
            Some((_, field)) => {
                *field = value;
                Ok(())
            }
            None => Err(ParamError::Unknown {
                rig: "sim",
                name: name.into(),
                known: SimOptions::parameter_names(),
            }),
        }
    }
}

/// Per-contact state drawn when the hand approaches.
#[derive(Debug, Clone, Copy)]
struct ContactNoise {
    landing_x_m: f64,
    landing_y_m: f64,
    landing_yaw_rad: f64,
    spread_error_rad: f64,
    threshold: [f64; FINGERS],
}

/// The object of a session where the session's noise put it on the base.
pub(crate) struct Placed {
    /// Class index.
    pub(crate) class: usize,
    /// Its solid.
    pub(crate) model: ObjectModel,
    /// Its pose on the base.
    pub(crate) pose: Pose,
    /// As the robot description draws it.
    pub(crate) scene: SceneObject,
}

/// Places `object` on the base for a session: the same draw for every hand,
/// so a session of another hand explores the object where the BH8's did.
pub(crate) fn place_object(
    object: &str,
    session: u32,
    seed: u64,
    options: &SimOptions,
) -> Result<Placed, RigError> {
    let unknown = || RigError::UnknownObject { name: object.to_owned(), expected: OBJECT_NAMES.join(", ") };
    let class = feel_rig::object_index(object).ok_or_else(unknown)?;
    let model = object_model(object).ok_or_else(unknown)?;
    if options.rate_hz == 0 || 1_000_000_000 % options.rate_hz != 0 {
        return Err(RigError::InvalidCommand(format!(
            "rate {} Hz does not divide one second into whole nanoseconds",
            options.rate_hz
        )));
    }
    let mut placement = noise::stream(seed, class, session, Stream::Session);
    let (x, y) = (placement.normal(options.placement_sd_m), placement.normal(options.placement_sd_m));
    let yaw = placement.normal(options.placement_yaw_sd_rad) + options.yaw_offset_rad;
    let pose = model.pose(x, y, yaw);
    let scene = SceneObject {
        name: model.name.into(),
        geometry: model.scene.clone(),
        centre_m: [x, y, model.centre_height_m],
        yaw_rad: yaw,
        roll_rad: model.scene_roll_rad,
    };
    Ok(Placed { class, model, pose, scene })
}

/// The simulated rig. One instance is one session on one object.
pub struct SimRig {
    options: SimOptions,
    object: ObjectModel,
    object_pose: Pose,
    /// The object as the recording's robot description draws it.
    scene: SceneObject,
    session: u32,
    seed: u64,
    contact_noise: Noise,
    sample_noise: Noise,
    /// Index of the next sample; the clock is `tick / rate`.
    tick: u64,
    /// Commanded table state.
    yaw_rad: f64,
    z_m: f64,
    /// True finger state.
    inner_rad: [f64; FINGERS],
    strain: [f64; FINGERS],
    /// Creep of each pressing finger, and of the spread, rad (AR(1)).
    creep_rad: [f64; FINGERS],
    spread_creep_rad: f64,
    /// Commanded spread, rad (the option's, unless driven).
    spread_command_rad: f64,
    /// Under [`SimRig::drive`]: a contact is under way.
    driving_contact: bool,
    current: ContactNoise,
}

/// Joint position commands for [`SimRig::drive`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveCommand {
    /// Inner links of fingers 1–3, rad.
    pub fingers_rad: [f64; FINGERS],
    /// Spread of fingers 1 and 2, rad.
    pub spread_rad: f64,
    /// Wrist yaw, rad.
    pub table_yaw_rad: f64,
    /// Palm height above the base, m (the table's z).
    pub table_z_m: f64,
}

impl SimRig {
    /// A rig exploring `object` in session `session`; `seed` selects the
    /// noise. The same arguments always give the same samples.
    pub fn new(object: &str, session: u32, seed: u64, options: SimOptions) -> Result<Self, RigError> {
        let Placed { class, model, pose: object_pose, scene } =
            place_object(object, session, seed, &options)?;
        let home_z = options.palm_height_m + options.home_lift_m;
        Ok(SimRig {
            scene,
            object_pose,
            object: model,
            session,
            seed,
            contact_noise: noise::stream(seed, class, session, Stream::Contact),
            sample_noise: noise::stream(seed, class, session, Stream::Sample),
            tick: 0,
            yaw_rad: 0.0,
            z_m: home_z,
            inner_rad: [0.0; FINGERS],
            strain: [0.0; FINGERS],
            creep_rad: [0.0; FINGERS],
            spread_creep_rad: 0.0,
            spread_command_rad: options.spread_rad,
            driving_contact: false,
            current: ContactNoise {
                landing_x_m: 0.0,
                landing_y_m: 0.0,
                landing_yaw_rad: 0.0,
                spread_error_rad: 0.0,
                threshold: [options.force_threshold; FINGERS],
            },
            options,
        })
    }

    /// The object being explored.
    pub fn object(&self) -> &ObjectModel {
        &self.object
    }

    /// The object's pose on the base this session.
    pub fn object_pose(&self) -> Pose {
        self.object_pose
    }

    /// Where the hand lands this contact, and the fingers' thresholds.
    fn draw_contact_noise(&mut self) {
        let o = &self.options;
        let n = &mut self.contact_noise;
        let mut threshold = [0.0; FINGERS];
        for t in &mut threshold {
            *t = o.force_threshold * (1.0 + n.normal(o.threshold_sd_fraction)).max(0.2);
        }
        self.current = ContactNoise {
            landing_x_m: n.normal(o.landing_sd_m),
            landing_y_m: n.normal(o.landing_sd_m),
            landing_yaw_rad: n.normal(o.landing_yaw_sd_rad),
            spread_error_rad: n.normal(o.spread_sd_rad),
            threshold,
        };
    }

    /// Palm height at home and at the target, m.
    pub fn heights_m(&self) -> (f64, f64) {
        (self.options.palm_height_m + self.options.home_lift_m, self.options.palm_height_m)
    }

    /// One sample period under joint position commands, as a hardware
    /// driver with position controllers runs it: the table moves toward its
    /// commanded yaw and height at its speeds, each finger toward its
    /// commanded angle at the closing or opening speed. A finger commanded
    /// into the object presses into it (its strain is the gain times the
    /// depth); stopping it at a force threshold is the commander's job. Each
    /// descent from home starts a contact (where the hand lands is drawn
    /// then). Returns the sample read at the end of the period.
    pub fn drive(&mut self, command: &DriveCommand) -> Result<RigSample, RigError> {
        let finite = command.fingers_rad.iter().chain([
            &command.spread_rad,
            &command.table_yaw_rad,
            &command.table_z_m,
        ]);
        if finite.into_iter().any(|v| !v.is_finite()) {
            return Err(RigError::InvalidCommand(format!("{command:?} is not finite")));
        }
        let (home_z, _) = self.heights_m();
        let descending = command.table_z_m < home_z - 1e-6;
        if descending && !self.driving_contact {
            self.draw_contact_noise();
        }
        self.driving_contact = descending || self.inner_rad.iter().any(|&a| a > 1e-9);
        let dt = self.dt_s();
        let toward = |from: f64, to: f64, step: f64| from + (to - from).clamp(-step, step);
        self.yaw_rad = toward(self.yaw_rad, command.table_yaw_rad, self.options.yaw_speed_rad_s * dt);
        self.z_m = toward(self.z_m, command.table_z_m, self.options.lift_speed_m_s * dt);
        self.spread_command_rad = command.spread_rad.clamp(0.0, hand::SPREAD_MAX_RAD);
        let pose = self.hand_pose();
        for f in 0..FINGERS {
            let target = command.fingers_rad[f].clamp(0.0, hand::INNER_MAX_RAD);
            let speed = if target > self.inner_rad[f] {
                self.options.close_speed_rad_s
            } else {
                self.options.open_speed_rad_s
            };
            self.inner_rad[f] = toward(self.inner_rad[f], target, speed * dt);
            let depth = self.penetration_m(pose, f, self.inner_rad[f])?;
            self.strain[f] = self.options.strain_per_m * depth.max(0.0);
        }
        Ok(self.sample())
    }

    fn dt_s(&self) -> f64 {
        1.0 / f64::from(self.options.rate_hz)
    }

    fn period_nanos(&self) -> u64 {
        1_000_000_000 / u64::from(self.options.rate_hz)
    }

    fn spread_true_rad(&self) -> f64 {
        self.spread_command_rad + self.current.spread_error_rad
    }

    fn hand_pose(&self) -> HandPose {
        HandPose {
            palm: Vector::new(self.current.landing_x_m, self.current.landing_y_m, self.z_m),
            yaw_rad: self.yaw_rad + self.current.landing_yaw_rad,
        }
    }

    /// How deep finger `finger`'s links press into the object at inner angle
    /// `inner_rad`, m (negative: the gap to the object).
    fn penetration_m(&self, pose: HandPose, finger: usize, inner_rad: f64) -> Result<f64, RigError> {
        let links = finger_links(pose, self.spread_true_rad(), finger, inner_rad);
        let mut depth = f64::NEG_INFINITY;
        for (a, b) in [(links.knuckle, links.joint), (links.joint, links.tip)] {
            let capsule = Capsule::new(a, b, hand::LINK_RADIUS_M);
            let found =
                query::contact(&Pose::IDENTITY, &capsule, &self.object_pose, self.object.shape.as_ref(), 1.0)
                    .map_err(|_| RigError::Fault(format!("no contact query for {}", self.object.name)))?;
            if let Some(contact) = found {
                depth = depth.max(-contact.dist);
            }
        }
        Ok(depth)
    }

    /// Inner angle at which finger `finger` stops and the strain it then
    /// reads, or `None` if it closes fully without reaching the threshold.
    fn stop_angle(&mut self, finger: usize) -> Result<Option<(f64, f64)>, RigError> {
        let pose = self.hand_pose();
        let target_m = self.current.threshold[finger] / self.options.strain_per_m;
        let step = 1f64.to_radians();
        let mut below = 0.0;
        let mut angle = step;
        while angle <= hand::INNER_MAX_RAD {
            if self.penetration_m(pose, finger, angle)? >= target_m {
                break;
            }
            below = angle;
            angle += step;
        }
        if angle > hand::INNER_MAX_RAD {
            return Ok(None);
        }
        let mut above = angle;
        for _ in 0..30 {
            let mid = 0.5 * (below + above);
            if self.penetration_m(pose, finger, mid)? >= target_m {
                above = mid;
            } else {
                below = mid;
            }
        }
        // The controller notices the crossing at its next tick.
        let overshoot =
            self.contact_noise.uniform() * self.options.close_speed_rad_s * self.options.controller_period_s;
        let stop = (above + overshoot).min(hand::INNER_MAX_RAD);
        let strain = self.options.strain_per_m * self.penetration_m(pose, finger, stop)?.max(0.0);
        Ok(Some((stop, strain)))
    }

    pub(crate) fn quantise(value: f64, resolution: f64) -> f64 {
        (value / resolution).round() * resolution
    }

    /// Advances an AR(1) creep with stationary sd `sd`; a creep that starts
    /// is drawn from the stationary distribution.
    pub(crate) fn step_creep(
        noise: &mut Noise,
        creep: f64,
        starting: bool,
        sd: f64,
        correlation: f64,
    ) -> f64 {
        if starting {
            noise.normal(sd)
        } else {
            correlation * creep + (1.0 - correlation * correlation).max(0.0).sqrt() * noise.normal(sd)
        }
    }

    /// Reads every sensor once (with noise) and advances the clock.
    fn sample(&mut self) -> RigSample {
        let o = &self.options;
        let n = &mut self.sample_noise;
        let finger_count = o.finger_rad_per_count;
        let mut inner = [0.0; FINGERS];
        let mut outer = [0.0; FINGERS];
        let mut strain = [0.0; FINGERS];
        let mut pressing = false;
        for f in 0..FINGERS {
            if self.strain[f] > 0.0 {
                let starting = self.creep_rad[f] == 0.0;
                self.creep_rad[f] = Self::step_creep(
                    n,
                    self.creep_rad[f],
                    starting,
                    o.hold_creep_sd_rad,
                    o.creep_correlation,
                );
                pressing = true;
            } else {
                self.creep_rad[f] = 0.0;
            }
            let position = self.inner_rad[f] + self.creep_rad[f];
            let reading = position + n.normal(o.encoder_sd_counts) * finger_count;
            inner[f] = Self::quantise(reading.clamp(0.0, hand::INNER_MAX_RAD), finger_count);
            let outer_reading = coupled_outer_rad(position) + n.normal(o.encoder_sd_counts) * finger_count;
            outer[f] = Self::quantise(outer_reading.clamp(0.0, hand::OUTER_MAX_RAD), finger_count);
            strain[f] = (self.strain[f] + n.normal(o.strain_sd)).max(0.0).round();
        }
        self.spread_creep_rad = if pressing {
            let starting = self.spread_creep_rad == 0.0;
            Self::step_creep(n, self.spread_creep_rad, starting, o.spread_creep_sd_rad, o.creep_correlation)
        } else {
            0.0
        };
        let spread_true = self.spread_command_rad + self.current.spread_error_rad + self.spread_creep_rad;
        let mut spread = [0.0; 2];
        for s in &mut spread {
            let reading = spread_true + n.normal(o.encoder_sd_counts) * o.spread_rad_per_count;
            *s = Self::quantise(reading, o.spread_rad_per_count);
        }
        let yaw = Self::quantise(self.yaw_rad + n.normal(o.table_yaw_sd_rad), o.table_yaw_rad_per_count);
        let stamp_nanos = self.tick * self.period_nanos();
        self.tick += 1;
        RigSample {
            stamp_nanos,
            hand: Bh8State { spread_rad: spread, inner_rad: inner, outer_rad: outer, strain }.into(),
            table: TableState {
                x_m: 0.0,
                y_m: 0.0,
                z_m: Self::quantise(self.z_m, o.table_m_per_count),
                yaw_rad: yaw,
            },
        }
    }

    fn ticks_for(&self, distance: f64, speed: f64) -> u64 {
        ticks_for(distance, speed, self.dt_s())
    }

    /// Moves the table linearly in yaw and z over whole ticks, sampling each.
    fn move_table(&mut self, yaw_rad: f64, z_m: f64, out: &mut Vec<RigSample>) {
        let speeds = (self.options.yaw_speed_rad_s, self.options.lift_speed_m_s);
        for (yaw, z) in table_path((self.yaw_rad, self.z_m), (yaw_rad, z_m), speeds, self.dt_s()) {
            self.yaw_rad = yaw;
            self.z_m = z;
            out.push(self.sample());
        }
    }
}

/// Whole ticks of `dt_s` to cover `distance` at `speed` (at least one).
pub(crate) fn ticks_for(distance: f64, speed: f64, dt_s: f64) -> u64 {
    let ticks = (distance.abs() / (speed * dt_s)).ceil();
    if ticks.is_finite() { ticks.max(1.0) as u64 } else { 1 }
}

/// The table's (yaw, z) at each tick of a linear move from `from` to `to`
/// at `speeds` (yaw, lift), both axes arriving together.
pub(crate) fn table_path(
    from: (f64, f64),
    to: (f64, f64),
    speeds: (f64, f64),
    dt_s: f64,
) -> impl Iterator<Item = (f64, f64)> {
    let ticks = ticks_for(to.0 - from.0, speeds.0, dt_s).max(ticks_for(to.1 - from.1, speeds.1, dt_s));
    (1..=ticks).map(move |k| {
        let t = k as f64 / ticks as f64;
        (from.0 + (to.0 - from.0) * t, from.1 + (to.1 - from.1) * t)
    })
}

impl Rig for SimRig {
    fn scene_object(&self) -> Option<SceneObject> {
        Some(self.scene.clone())
    }

    fn description(&self) -> RigDescription {
        let mut params = self.options.as_params();
        params.insert("object_dimensions".into(), self.object.dimensions.into());
        params.insert("noise_seed".into(), self.seed.to_string());
        params.insert("noise_session".into(), self.session.to_string());
        RigDescription { kind: "sim".into(), params }
    }

    fn rate_hz(&self) -> u32 {
        self.options.rate_hz
    }

    fn approach(&mut self, yaw_rad: f64) -> Result<Vec<RigSample>, RigError> {
        if !yaw_rad.is_finite() {
            return Err(RigError::InvalidCommand(format!("wrist yaw {yaw_rad} is not finite")));
        }
        self.draw_contact_noise();
        let mut out = Vec::new();
        let home_z = self.options.palm_height_m + self.options.home_lift_m;
        self.move_table(yaw_rad, home_z, &mut out);
        self.move_table(yaw_rad, self.options.palm_height_m, &mut out);
        Ok(out)
    }

    fn close_fingers(&mut self) -> Result<(Vec<RigSample>, Vec<FingerStop>), RigError> {
        let mut stops = [(hand::INNER_MAX_RAD, 0.0); FINGERS];
        let mut reasons = [FingerStop::TravelLimit; FINGERS];
        for f in 0..FINGERS {
            if let Some(found) = self.stop_angle(f)? {
                stops[f] = found;
                reasons[f] = FingerStop::ForceThreshold;
            }
        }
        let furthest = stops.iter().map(|s| s.0).fold(0.0, f64::max);
        let ticks = self.ticks_for(furthest, self.options.close_speed_rad_s);
        let step = self.options.close_speed_rad_s * self.dt_s();
        let mut out = Vec::new();
        // One more tick after the last finger stops, for the readings to settle.
        for k in 1..=ticks + 1 {
            for f in 0..FINGERS {
                let swept = step * k as f64;
                if swept >= stops[f].0 {
                    self.inner_rad[f] = stops[f].0;
                    self.strain[f] = stops[f].1;
                } else {
                    self.inner_rad[f] = swept;
                }
            }
            out.push(self.sample());
        }
        Ok((out, reasons.to_vec()))
    }

    fn hold(&mut self, samples: usize) -> Result<Vec<RigSample>, RigError> {
        Ok((0..samples).map(|_| self.sample()).collect())
    }

    fn release(&mut self) -> Result<Vec<RigSample>, RigError> {
        let start = self.inner_rad;
        let furthest = start.iter().copied().fold(0.0, f64::max);
        let ticks = self.ticks_for(furthest, self.options.open_speed_rad_s);
        let mut out = Vec::new();
        self.strain = [0.0; FINGERS];
        for k in 1..=ticks {
            let t = k as f64 / ticks as f64;
            for f in 0..FINGERS {
                self.inner_rad[f] = start[f] * (1.0 - t);
            }
            out.push(self.sample());
        }
        let home_z = self.options.palm_height_m + self.options.home_lift_m;
        self.move_table(self.yaw_rad, home_z, &mut out);
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use feel_rig::{Protocol, perform_contact};

    #[test]
    fn keeps_the_rig_contract() {
        for object in OBJECT_NAMES {
            let mut rig = SimRig::new(object, 1, 1, SimOptions::default()).unwrap();
            feel_rig::contract::check_rig(&mut rig, &[0, 1, 29, 7, 7]).unwrap();
        }
    }

    #[test]
    fn options_come_back_from_the_recorded_parameters() {
        let mut options = SimOptions::default();
        options.set("hold_creep_sd_rad", 0.01).unwrap();
        options.set("rate_hz", 100.0).unwrap();
        let rig = SimRig::new("box1", 3, 7, options.clone()).unwrap();
        let back = SimOptions::from_params(&feel_rig::Rig::description(&rig).params).unwrap();
        assert_eq!(back, options);
        let mut bad = feel_rig::Rig::description(&rig).params;
        bad.insert("hold_creep_sd_rad".into(), "lots".into());
        assert!(SimOptions::from_params(&bad).unwrap_err().to_string().contains("'lots'"));
    }

    #[test]
    fn unknown_object_is_an_error() {
        let err = SimRig::new("teapot", 1, 1, SimOptions::default()).err().unwrap();
        assert!(err.to_string().contains("teapot"));
        assert!(err.to_string().contains("box2"));
    }

    #[test]
    fn fingers_stop_on_every_object() {
        for object in OBJECT_NAMES {
            let mut rig = SimRig::new(object, 1, 1, SimOptions::default()).unwrap();
            for location in [0, 5, 10, 20] {
                let run = perform_contact(&mut rig, &Protocol::default(), location).unwrap();
                let held = Bh8State::of(&run.hold_samples()[0].hand).strain;
                let touching: Vec<usize> =
                    (0..FINGERS).filter(|&f| run.finger_stop[f] == FingerStop::ForceThreshold).collect();
                // The lying cylinder lets a finger slide past its end at some
                // yaws; every other object stops all three fingers.
                let needed = if object == "cylinder" { 2 } else { 3 };
                assert!(touching.len() >= needed, "{object} at {location}: {:?}", run.finger_stop);
                for f in 0..FINGERS {
                    if touching.contains(&f) {
                        assert!(held[f] > 300.0, "{object}: finger {f} strain {}", held[f]);
                    } else {
                        assert!(held[f] < 50.0, "{object}: free finger {f} strain {}", held[f]);
                    }
                }
            }
        }
    }

    #[test]
    fn same_seed_same_samples_other_seed_other_samples() {
        let run = |seed| {
            let mut rig = SimRig::new("triangle", 3, seed, SimOptions::default()).unwrap();
            perform_contact(&mut rig, &Protocol::default(), 4).unwrap().samples
        };
        assert_eq!(run(5), run(5));
        assert_ne!(run(5), run(6));
    }

    #[test]
    fn readings_are_quantised_to_the_encoders() {
        let mut rig = SimRig::new("ball1", 1, 1, SimOptions::default()).unwrap();
        let run = perform_contact(&mut rig, &Protocol::default(), 0).unwrap();
        let count = SimOptions::default().finger_rad_per_count;
        for s in run.hold_samples() {
            for v in Bh8State::of(&s.hand).inner_rad {
                let counts = v / count;
                assert!((counts - counts.round()).abs() < 1e-6);
            }
            for v in Bh8State::of(&s.hand).strain {
                assert_eq!(v, v.round());
            }
        }
    }
}
