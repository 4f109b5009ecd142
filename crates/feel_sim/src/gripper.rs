//! A simulated parallel-jaw gripper on the BH8's positioning table, exploring
//! the same six objects at the same placements (`feel record --hand
//! gripper`).
//!
//! Two flat jaws hang below the palm on one drive. The hand approaches from
//! above, jaws open, at a fixed height; the table turns the wrist to each
//! location's yaw. The jaws close until the force on them exceeds the
//! threshold; the wrist is compliant across the jaws, so both jaws come to
//! rest on the object and the opening between them is the object's extent
//! across the jaws (pressed in by the force's depth). Each jaw's joint reads
//! half the opening from its own encoder; the drive's force is each jaw's
//! effort. Noise enters at the BH8 simulator's three levels, from the same
//! seeded streams, and the object sits where the BH8's session put it.

use std::collections::BTreeMap;

use feel_rig::gripper::{JAW_LENGTH_M, JAW_MAX_M, JAW_THICKNESS_M, JAW_WIDTH_M};
use feel_rig::tree::SceneObject;
use feel_rig::{FingerStop, Hand, HandState, Rig, RigDescription, RigError, RigSample, TableState};
use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::query;
use parry3d_f64::shape::Cuboid;

use crate::noise::{self, Noise, Stream};
use crate::{ObjectModel, Placed, SimOptions, SimRig, place_object, table_path, ticks_for};

/// The gripper's own parameters; the table's, the placement's and the
/// landing's are the [`SimOptions`] the BH8 simulator has.
#[derive(Debug, Clone, PartialEq)]
pub struct GripperOptions {
    /// Palm height above the base at the target, m (the jaws reach
    /// [`JAW_LENGTH_M`] below it).
    pub palm_height_m: f64,
    /// Closing speed of the opening, m/s.
    pub close_speed_m_s: f64,
    /// Opening speed, m/s.
    pub open_speed_m_s: f64,
    /// Force on a jaw per metre it presses into the object, N/m.
    pub force_per_m: f64,
    /// Force that stops the jaws, N.
    pub force_threshold_n: f64,
    /// Per sample, while the jaws press on the object: how much each creeps, m.
    pub hold_creep_sd_m: f64,
    /// Per sample: force reading noise, N.
    pub force_sd_n: f64,
    /// Jaw encoder resolution, m per count.
    pub jaw_m_per_count: f64,
}

impl Default for GripperOptions {
    fn default() -> Self {
        GripperOptions {
            palm_height_m: 0.12,
            close_speed_m_s: 0.1,
            open_speed_m_s: 0.2,
            force_per_m: 1.0e4,
            force_threshold_n: 20.0,
            hold_creep_sd_m: 3.0e-4,
            force_sd_n: 0.2,
            jaw_m_per_count: 1.0e-5,
        }
    }
}

impl GripperOptions {
    /// Sets one parameter by its recorded name (`gripper_force_threshold_n`, …).
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), crate::ParamError> {
        if !value.is_finite() || value < 0.0 {
            return Err(crate::ParamError::OutOfRange { rig: "gripper", name: name.into(), value });
        }
        let field = match name {
            "gripper_palm_height_m" => &mut self.palm_height_m,
            "gripper_close_speed_m_s" => &mut self.close_speed_m_s,
            "gripper_open_speed_m_s" => &mut self.open_speed_m_s,
            "gripper_force_per_m" => &mut self.force_per_m,
            "gripper_force_threshold_n" => &mut self.force_threshold_n,
            "gripper_hold_creep_sd_m" => &mut self.hold_creep_sd_m,
            "gripper_force_sd_n" => &mut self.force_sd_n,
            "gripper_jaw_m_per_count" => &mut self.jaw_m_per_count,
            _ => {
                let known: Vec<&'static str> = self.fields().iter().map(|(k, _)| *k).collect();
                return Err(crate::ParamError::Unknown { rig: "gripper", name: name.into(), known });
            }
        };
        *field = value;
        Ok(())
    }

    fn fields(&self) -> [(&'static str, f64); 8] {
        [
            ("gripper_palm_height_m", self.palm_height_m),
            ("gripper_close_speed_m_s", self.close_speed_m_s),
            ("gripper_open_speed_m_s", self.open_speed_m_s),
            ("gripper_force_per_m", self.force_per_m),
            ("gripper_force_threshold_n", self.force_threshold_n),
            ("gripper_hold_creep_sd_m", self.hold_creep_sd_m),
            ("gripper_force_sd_n", self.force_sd_n),
            ("gripper_jaw_m_per_count", self.jaw_m_per_count),
        ]
    }
}

/// The [`SimOptions`] the gripper uses: every one that is not the BH8's own.
pub const SHARED_SIM_OPTIONS: [&str; 18] = [
    "rate_hz",
    "home_lift_m",
    "yaw_speed_rad_s",
    "lift_speed_m_s",
    "controller_period_s",
    "placement_sd_m",
    "placement_yaw_sd_rad",
    "yaw_offset_rad",
    "landing_sd_m",
    "landing_yaw_sd_rad",
    "threshold_sd_fraction",
    "encoder_sd_counts",
    "creep_correlation",
    "table_yaw_sd_rad",
    "table_yaw_rad_per_count",
    "table_m_per_count",
    "noise_seed",
    "noise_session",
];

/// Where the two jaw pads are for the hand at `palm` (world), turned
/// `yaw_rad`, the jaws' inner faces at `left_m` and `−right_m` along the
/// palm's y axis: each pad's pose and half extents.
pub fn jaw_pads(palm: Vector, yaw_rad: f64, left_m: f64, right_m: f64) -> [(Pose, Vector); 2] {
    let (c, s) = (libm::cos(yaw_rad), libm::sin(yaw_rad));
    let hand_y = Vector::new(-s, c, 0.0);
    let half = Vector::new(JAW_WIDTH_M / 2.0, JAW_THICKNESS_M / 2.0, JAW_LENGTH_M / 2.0);
    let below = Vector::new(0.0, 0.0, -JAW_LENGTH_M / 2.0);
    let pad = |offset: f64| Pose::new(palm + below + hand_y * offset, Vector::new(0.0, 0.0, yaw_rad));
    let outward = JAW_THICKNESS_M / 2.0;
    [(pad(left_m + outward), half), (pad(-(right_m + outward)), half)]
}

/// Per-contact state drawn when the hand approaches.
#[derive(Debug, Clone, Copy, Default)]
struct ContactNoise {
    landing_x_m: f64,
    landing_y_m: f64,
    landing_yaw_rad: f64,
    threshold_n: f64,
}

/// The simulated gripper rig. One instance is one session on one object.
pub struct GripperRig {
    sim: SimOptions,
    options: GripperOptions,
    object: ObjectModel,
    object_pose: Pose,
    scene: SceneObject,
    session: u32,
    seed: u64,
    contact_noise: Noise,
    sample_noise: Noise,
    tick: u64,
    yaw_rad: f64,
    z_m: f64,
    /// Half the true opening, m.
    half_m: f64,
    /// Force on each jaw, N.
    force_n: f64,
    /// Creep of each pressing jaw, m (AR(1)).
    creep_m: [f64; 2],
    current: ContactNoise,
    /// Under [`GripperRig::drive`]: a contact is under way, and where each
    /// jaw's face first touches the object (found when the jaws start closing).
    driving_contact: bool,
    surfaces: Option<(Option<f64>, Option<f64>)>,
}

/// Joint position commands for [`GripperRig::drive`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GripperCommand {
    /// Each jaw's face from the palm centre, m (half the opening).
    pub half_opening_m: f64,
    /// Wrist yaw, rad.
    pub table_yaw_rad: f64,
    /// Palm height above the base, m (the table's z).
    pub table_z_m: f64,
}

impl GripperRig {
    /// A gripper exploring `object` in session `session`; `seed` selects the
    /// noise. The object sits where [`SimRig::new`] with the same `sim`
    /// options puts it. The same arguments always give the same samples.
    pub fn new(
        object: &str,
        session: u32,
        seed: u64,
        sim: SimOptions,
        options: GripperOptions,
    ) -> Result<Self, RigError> {
        let Placed { class, model, pose, scene } = place_object(object, session, seed, &sim)?;
        let finite = options.fields().iter().all(|(_, v)| v.is_finite() && *v >= 0.0);
        if !finite || options.close_speed_m_s <= 0.0 || options.open_speed_m_s <= 0.0 {
            return Err(RigError::InvalidCommand(format!("gripper options {options:?} are not usable")));
        }
        let home_z = options.palm_height_m + sim.home_lift_m;
        Ok(GripperRig {
            object: model,
            object_pose: pose,
            scene,
            session,
            seed,
            contact_noise: noise::stream(seed, class, session, Stream::Contact),
            sample_noise: noise::stream(seed, class, session, Stream::Sample),
            tick: 0,
            yaw_rad: 0.0,
            z_m: home_z,
            half_m: JAW_MAX_M,
            force_n: 0.0,
            creep_m: [0.0; 2],
            current: ContactNoise { threshold_n: options.force_threshold_n, ..ContactNoise::default() },
            driving_contact: false,
            surfaces: None,
            sim,
            options,
        })
    }

    /// Palm height at home and at the target, m.
    pub fn heights_m(&self) -> (f64, f64) {
        (self.options.palm_height_m + self.sim.home_lift_m, self.options.palm_height_m)
    }

    /// One sample period under joint position commands, as a driver with
    /// position controllers runs it (`feel rig serve --hand gripper`): the
    /// table moves toward its commanded yaw and height at its speeds, the
    /// jaws toward their commanded opening at the closing or opening speed.
    /// Jaws commanded into the object press into it (the force is the gain
    /// times the depth); stopping them at a threshold is the commander's
    /// job. Each descent from home starts a contact. Returns the sample read
    /// at the end of the period.
    pub fn drive(&mut self, command: &GripperCommand) -> Result<RigSample, RigError> {
        let values = [command.half_opening_m, command.table_yaw_rad, command.table_z_m];
        if values.iter().any(|v| !v.is_finite()) {
            return Err(RigError::InvalidCommand(format!("{command:?} is not finite")));
        }
        let (home_z, _) = self.heights_m();
        let descending = command.table_z_m < home_z - 1e-6;
        let open = self.half_m >= JAW_MAX_M - 1e-9;
        if descending && !self.driving_contact {
            self.draw_contact_noise();
        }
        self.driving_contact = descending || !open;
        let dt = self.dt_s();
        let toward = |from: f64, to: f64, step: f64| from + (to - from).clamp(-step, step);
        self.yaw_rad = toward(self.yaw_rad, command.table_yaw_rad, self.sim.yaw_speed_rad_s * dt);
        self.z_m = toward(self.z_m, command.table_z_m, self.sim.lift_speed_m_s * dt);
        let target = command.half_opening_m.clamp(0.0, JAW_MAX_M);
        // Each jaw moves at half the opening's speed.
        let speed =
            if target < self.half_m { self.options.close_speed_m_s } else { self.options.open_speed_m_s };
        self.half_m = toward(self.half_m, target, speed / 2.0 * dt);
        if self.half_m >= JAW_MAX_M - 1e-9 {
            self.surfaces = None;
            self.force_n = 0.0;
        } else {
            let surfaces = match self.surfaces {
                Some(found) => found,
                None => {
                    let found = (self.jaw_stop(0, 0.0)?, self.jaw_stop(1, 0.0)?);
                    self.surfaces = Some(found);
                    found
                }
            };
            // The compliant wrist centres the jaws: both press equally.
            self.force_n = match surfaces {
                (Some(l), Some(r)) => self.options.force_per_m * (0.5 * (l + r) - self.half_m).max(0.0),
                _ => 0.0,
            };
        }
        Ok(self.sample())
    }

    fn dt_s(&self) -> f64 {
        1.0 / f64::from(self.sim.rate_hz)
    }

    fn draw_contact_noise(&mut self) {
        let (o, n) = (&self.sim, &mut self.contact_noise);
        let threshold_n = self.options.force_threshold_n * (1.0 + n.normal(o.threshold_sd_fraction)).max(0.2);
        self.current = ContactNoise {
            landing_x_m: n.normal(o.landing_sd_m),
            landing_y_m: n.normal(o.landing_sd_m),
            landing_yaw_rad: n.normal(o.landing_yaw_sd_rad),
            threshold_n,
        };
    }

    fn palm(&self) -> (Vector, f64) {
        (
            Vector::new(self.current.landing_x_m, self.current.landing_y_m, self.z_m),
            self.yaw_rad + self.current.landing_yaw_rad,
        )
    }

    /// How deep a jaw (0: left, 1: right) with its inner face `face_m` from
    /// the palm centre presses into the object, m (negative: the gap).
    fn penetration_m(&self, jaw: usize, face_m: f64) -> Result<f64, RigError> {
        let (palm, yaw) = self.palm();
        let (pose, half) = jaw_pads(palm, yaw, face_m, face_m)[jaw];
        let pad = Cuboid::new(half);
        let found = query::contact(&pose, &pad, &self.object_pose, self.object.shape.as_ref(), 1.0)
            .map_err(|_| RigError::Fault(format!("no contact query for {}", self.object.name)))?;
        Ok(found.map_or(f64::NEG_INFINITY, |c| -c.dist))
    }

    /// Where a jaw's face comes to rest, closing from open: pressed
    /// `depth_m` into the object, or `None` if it closes fully untouched.
    fn jaw_stop(&self, jaw: usize, depth_m: f64) -> Result<Option<f64>, RigError> {
        let step = 0.001;
        let mut outside = JAW_MAX_M;
        let mut face = JAW_MAX_M - step;
        while face >= 0.0 {
            if self.penetration_m(jaw, face)? >= depth_m {
                break;
            }
            outside = face;
            face -= step;
        }
        if face < 0.0 {
            return Ok(None);
        }
        let mut inside = face;
        for _ in 0..30 {
            let mid = 0.5 * (outside + inside);
            if self.penetration_m(jaw, mid)? >= depth_m {
                inside = mid;
            } else {
                outside = mid;
            }
        }
        Ok(Some(inside))
    }

    /// Reads every sensor once (with noise) and advances the clock.
    fn sample(&mut self) -> RigSample {
        let (sim, o, n) = (&self.sim, &self.options, &mut self.sample_noise);
        let pressing = self.force_n > 0.0;
        let mut position = vec![0.0; 2];
        let mut effort = vec![0.0; 2];
        for jaw in 0..2 {
            self.creep_m[jaw] = if pressing {
                let starting = self.creep_m[jaw] == 0.0;
                SimRig::step_creep(n, self.creep_m[jaw], starting, o.hold_creep_sd_m, sim.creep_correlation)
            } else {
                0.0
            };
            let reading =
                self.half_m + self.creep_m[jaw] + n.normal(sim.encoder_sd_counts) * o.jaw_m_per_count;
            position[jaw] = SimRig::quantise(reading.clamp(0.0, JAW_MAX_M), o.jaw_m_per_count);
            let force = if pressing { (self.force_n + n.normal(o.force_sd_n)).max(0.0) } else { 0.0 };
            effort[jaw] = SimRig::quantise(force, 0.01);
        }
        let yaw =
            SimRig::quantise(self.yaw_rad + n.normal(sim.table_yaw_sd_rad), sim.table_yaw_rad_per_count);
        let stamp_nanos = self.tick * (1_000_000_000 / u64::from(sim.rate_hz));
        self.tick += 1;
        RigSample {
            stamp_nanos,
            hand: HandState { position, effort },
            table: TableState {
                x_m: 0.0,
                y_m: 0.0,
                z_m: SimRig::quantise(self.z_m, sim.table_m_per_count),
                yaw_rad: yaw,
            },
        }
    }

    /// Moves the table linearly in yaw and z over whole ticks, sampling each.
    fn move_table(&mut self, yaw_rad: f64, z_m: f64, out: &mut Vec<RigSample>) {
        let speeds = (self.sim.yaw_speed_rad_s, self.sim.lift_speed_m_s);
        for (yaw, z) in table_path((self.yaw_rad, self.z_m), (yaw_rad, z_m), speeds, self.dt_s()) {
            self.yaw_rad = yaw;
            self.z_m = z;
            out.push(self.sample());
        }
    }

    /// Moves the jaws to half opening `half_m` at `speed` (of the opening), sampling each tick.
    fn move_jaws(&mut self, half_m: f64, speed: f64, out: &mut Vec<RigSample>) {
        let ticks = ticks_for(2.0 * (half_m - self.half_m), speed, self.dt_s());
        let start = self.half_m;
        for k in 1..=ticks {
            self.half_m = start + (half_m - start) * (k as f64 / ticks as f64);
            out.push(self.sample());
        }
    }
}

impl Rig for GripperRig {
    fn description(&self) -> RigDescription {
        let mut params: BTreeMap<String, String> = self
            .sim
            .as_params()
            .into_iter()
            .filter(|(k, _)| SHARED_SIM_OPTIONS.contains(&k.as_str()))
            .collect();
        params.extend(self.options.fields().into_iter().map(|(k, v)| (k.to_owned(), format!("{v:e}"))));
        params.insert("hand".into(), Hand::Gripper.name().into());
        params.insert("object_dimensions".into(), self.object.dimensions.into());
        params.insert("noise_seed".into(), self.seed.to_string());
        params.insert("noise_session".into(), self.session.to_string());
        RigDescription { kind: "sim".into(), params }
    }

    fn rate_hz(&self) -> u32 {
        self.sim.rate_hz
    }

    fn hand(&self) -> Hand {
        Hand::Gripper
    }

    fn scene_object(&self) -> Option<SceneObject> {
        Some(self.scene.clone())
    }

    fn approach(&mut self, yaw_rad: f64) -> Result<Vec<RigSample>, RigError> {
        if !yaw_rad.is_finite() {
            return Err(RigError::InvalidCommand(format!("wrist yaw {yaw_rad} is not finite")));
        }
        self.draw_contact_noise();
        let mut out = Vec::new();
        let home_z = self.options.palm_height_m + self.sim.home_lift_m;
        self.move_table(yaw_rad, home_z, &mut out);
        self.move_table(yaw_rad, self.options.palm_height_m, &mut out);
        Ok(out)
    }

    fn close_fingers(&mut self) -> Result<(Vec<RigSample>, Vec<FingerStop>), RigError> {
        let depth_m = self.current.threshold_n / self.options.force_per_m;
        // Both jaws come to rest on the object: the opening is the distance
        // between the faces where each presses in by the threshold's depth.
        let (left, right) = (self.jaw_stop(0, depth_m)?, self.jaw_stop(1, depth_m)?);
        let (half, stop) = match (left, right) {
            (Some(l), Some(r)) => {
                // The drive notices the threshold at its next tick.
                let overshoot = self.contact_noise.uniform()
                    * self.options.close_speed_m_s
                    * self.sim.controller_period_s;
                ((0.5 * (l + r) - overshoot / 2.0).max(0.0), FingerStop::ForceThreshold)
            }
            _ => (0.0, FingerStop::TravelLimit),
        };
        let mut out = Vec::new();
        self.move_jaws(half, self.options.close_speed_m_s, &mut out);
        if stop == FingerStop::ForceThreshold {
            self.force_n = self.current.threshold_n;
        }
        // One more tick after the jaws stop, for the readings to settle.
        out.push(self.sample());
        Ok((out, vec![stop]))
    }

    fn hold(&mut self, samples: usize) -> Result<Vec<RigSample>, RigError> {
        Ok((0..samples).map(|_| self.sample()).collect())
    }

    fn release(&mut self) -> Result<Vec<RigSample>, RigError> {
        let mut out = Vec::new();
        self.force_n = 0.0;
        self.move_jaws(JAW_MAX_M, self.options.open_speed_m_s, &mut out);
        let home_z = self.options.palm_height_m + self.sim.home_lift_m;
        self.move_table(self.yaw_rad, home_z, &mut out);
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use feel_rig::{OBJECT_NAMES, Protocol, perform_contact};

    fn rig(object: &str, session: u32, seed: u64) -> GripperRig {
        GripperRig::new(object, session, seed, SimOptions::default(), GripperOptions::default()).unwrap()
    }

    #[test]
    fn keeps_the_rig_contract() {
        for object in OBJECT_NAMES {
            feel_rig::contract::check_rig(&mut rig(object, 1, 1), &[0, 1, 29, 7, 7]).unwrap();
        }
    }

    #[test]
    fn the_opening_is_the_objects_extent_across_the_jaws() {
        // box1 is 60 mm along x, 80 mm along y: at yaw 0 the jaws close
        // along y, on its 80 mm; at location 7 (84°) nearly along x, where
        // the 22 mm pads meet its 60 mm faces 6° askew: about 62 mm between
        // them (a pad's edge on each face). Each jaw presses in 2 mm.
        let mut r = rig("box1", 1, 1);
        let protocol = Protocol::default();
        let width = |run: &feel_rig::ContactRun| run.matrix().column(0).sum::<f64>() / run.hold.len() as f64;
        let run = perform_contact(&mut r, &protocol, 0).unwrap();
        assert_eq!(run.finger_stop, vec![FingerStop::ForceThreshold]);
        // The yaw between the jaws (+ placement noise) and the threshold's depth.
        assert!((width(&run) - 0.076).abs() < 0.004, "{}", width(&run));
        let run = perform_contact(&mut r, &protocol, 7).unwrap();
        assert!((width(&run) - 0.058).abs() < 0.004, "{}", width(&run));
        let effort = run.hold_samples()[0].hand.effort[0];
        assert!((effort - 20.0).abs() < 5.0, "{effort}");
    }

    #[test]
    fn sits_the_object_where_the_bh8_session_did() {
        let bh8 = SimRig::new("ball2", 4, 3, SimOptions::default()).unwrap();
        let gripper = rig("ball2", 4, 3);
        assert_eq!(bh8.scene_object(), gripper.scene_object());
        let back = SimOptions::from_params(&gripper.description().params).unwrap();
        assert_eq!(back, SimOptions::default());
    }

    #[test]
    fn same_seed_same_samples_other_seed_other_samples() {
        let run =
            |seed| perform_contact(&mut rig("triangle", 3, seed), &Protocol::default(), 4).unwrap().samples;
        assert_eq!(run(5), run(5));
        assert_ne!(run(5), run(6));
    }
}
