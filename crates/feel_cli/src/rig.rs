//! Which rig a command drives (`--rig sim|ros2` and the ROS 2 options), and
//! `feel rig serve`: the simulator as a ROS 2 node.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand, ValueEnum};
use feel_rig::{Hand, OBJECT_NAMES, Protocol, Rig};
use feel_ros2::config::RigConfig;
use feel_ros2::middleware::Middleware;
use feel_ros2::node::ZenohOptions;
use feel_ros2::rig::Ros2Rig;
use feel_ros2::serve::{Pace, serve};
use feel_sim::{GripperOptions, GripperRig, SHARED_SIM_OPTIONS, SimOptions, SimRig};

use crate::{Outcome, UsageError};

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
pub enum RigKind {
    /// The built-in simulator (the BH8, or another hand with --hand).
    Sim,
    /// A hand and a table behind ROS 2 drivers, over rmw_zenoh (see docs/ros2.md).
    Ros2,
    /// The same rig over rcl, in the ROS 2 environment's own middleware (Fast DDS, Cyclone DDS,
    /// rmw_zenoh); needs a feel built with `--features rcl` (docs/ros2.md, "Over rcl").
    Rcl,
}

impl RigKind {
    /// A rig behind ROS 2 drivers, over either middleware.
    pub fn is_ros2(self) -> bool {
        matches!(self, RigKind::Ros2 | RigKind::Rcl)
    }
}

/// The middleware `feel rig serve` serves over.
#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
pub enum MiddlewareKind {
    /// rmw_zenoh's wire layout, through feel's own Zenoh stack.
    Zenoh,
    /// rcl, in the ROS 2 environment's middleware (a feel built with `--features rcl`).
    Rcl,
}

/// rcl where this feel has it; a usage error naming how to build it where not.
fn check_rcl() -> Result<()> {
    if Middleware::Rcl.available() {
        Ok(())
    } else {
        Err(UsageError(
            "this feel was built without rcl: build it with `cargo build --release -p feel_cli --features rcl` \
             where a ROS 2 environment is sourced (docs/ros2.md, \"Over rcl\")"
                .into(),
        )
        .into())
    }
}

/// Where a ROS 2 node's Zenoh session connects.
#[derive(Args, Clone, Debug, Default)]
pub struct ZenohArgs {
    /// The ROS 2 rig file (topics, joints, rates, thresholds, timeouts; docs/rig-ros2.toml).
    #[arg(long)]
    rig_config: Option<PathBuf>,
    /// Zenoh endpoint to connect to (repeatable) [default: rmw_zenoh's router, tcp/localhost:7447].
    #[arg(long = "zenoh-connect")]
    zenoh_connect: Vec<String>,
    /// Zenoh endpoint to listen on (repeatable) [default: a free port of 127.0.0.1].
    #[arg(long = "zenoh-listen")]
    zenoh_listen: Vec<String>,
    /// Be the Zenoh router in this process (on tcp/127.0.0.1:7447 unless --zenoh-listen).
    #[arg(long)]
    zenoh_router: bool,
}

impl ZenohArgs {
    /// The rig file (or the defaults) and the endpoints, the command line first.
    pub fn resolve(&self) -> Result<(RigConfig, ZenohOptions)> {
        let config = match &self.rig_config {
            Some(path) => RigConfig::read(path)?,
            None => RigConfig::default(),
        };
        let defaults = ZenohOptions::default();
        let zenoh = ZenohOptions {
            connect: if !self.zenoh_connect.is_empty() {
                self.zenoh_connect.clone()
            } else {
                config.zenoh.connect.clone().unwrap_or(defaults.connect)
            },
            listen: if !self.zenoh_listen.is_empty() {
                self.zenoh_listen.clone()
            } else {
                config.zenoh.listen.clone().unwrap_or_default()
            },
            router: self.zenoh_router,
            domain_id: config.zenoh.domain_id.unwrap_or(defaults.domain_id),
            attachment: config.zenoh.attachment.unwrap_or(defaults.attachment),
        };
        for endpoint in zenoh.connect.iter().chain(&zenoh.listen) {
            if !endpoint.contains('/') {
                return Err(UsageError(format!(
                    "'{endpoint}' is not a Zenoh endpoint such as tcp/127.0.0.1:7447"
                ))
                .into());
            }
        }
        Ok((config, zenoh))
    }
}

/// The rig options of `record` and `explore`.
#[derive(Args, Clone, Debug)]
pub struct RigArgs {
    /// Which rig to drive.
    #[arg(long, value_enum, default_value = "sim")]
    rig: RigKind,
    /// The simulator's hand: bh8 (the paper's Barrett BH8: channels f1, f2, f3, spread, yaw)
    /// or gripper (a parallel-jaw gripper: channels width, yaw).
    #[arg(long, value_name = "HAND", default_value = "bh8", value_parser = parse_hand)]
    hand: Hand,
    /// Simulator parameter NAME=VALUE, repeatable (e.g. yaw_offset_rad=0.2094 places the object rotated 12°); recorded in the metadata.
    #[arg(long = "sim", value_name = "NAME=VALUE")]
    sim: Vec<String>,
    #[command(flatten)]
    zenoh: ZenohArgs,
}

fn parse_hand(name: &str) -> Result<Hand, String> {
    Hand::from_name(name).ok_or_else(|| {
        let names: Vec<&str> = Hand::ALL.iter().map(|h| h.name()).collect();
        format!("unknown hand '{name}': the simulator has {}", names.join(", "))
    })
}

/// Rigs for one or more sessions: a fresh simulator per session (its noise is
/// keyed by object and session), one connection to the ROS 2 drivers for all.
pub struct Rigs {
    args: RigArgs,
    sim: SimOptions,
    gripper: GripperOptions,
    ros2: Option<Ros2Rig>,
}

impl Rigs {
    pub fn new(args: &RigArgs) -> Result<Rigs> {
        let uses_ros2 = args.rig.is_ros2();
        let zenoh = &args.zenoh;
        let gave_zenoh_options =
            !zenoh.zenoh_connect.is_empty() || !zenoh.zenoh_listen.is_empty() || zenoh.zenoh_router;
        if !uses_ros2 && (gave_zenoh_options || zenoh.rig_config.is_some()) {
            return Err(UsageError("--rig-config and --zenoh-* go with --rig ros2 (or rcl)".into()).into());
        }
        if args.rig == RigKind::Rcl {
            if gave_zenoh_options {
                return Err(UsageError(
                    "--zenoh-* go with --rig ros2; over rcl the ROS 2 environment chooses the middleware"
                        .into(),
                )
                .into());
            }
            check_rcl()?;
        }
        if uses_ros2 && !args.sim.is_empty() {
            return Err(
                UsageError("--sim sets simulator parameters; it does not go with --rig ros2".into()).into()
            );
        }
        if uses_ros2 && args.hand != Hand::Bh8 {
            return Err(UsageError(format!(
                "--hand {} is a simulated hand; the ROS 2 rig drives the BH8 its rig file names",
                args.hand
            ))
            .into());
        }
        let mut sim = SimOptions::default();
        let mut gripper = GripperOptions::default();
        for setting in &args.sim {
            let Some((name, value)) = setting.split_once('=') else {
                return Err(UsageError(format!("--sim '{setting}': expected NAME=VALUE")).into());
            };
            let value: f64 = value
                .trim()
                .parse()
                .map_err(|_| UsageError(format!("--sim '{setting}': '{value}' is not a number")))?;
            let name = name.trim();
            match args.hand {
                Hand::Gripper if name.starts_with("gripper_") => {
                    gripper.set(name, value).map_err(|e| UsageError(e.to_string()))?
                }
                Hand::Gripper if !SHARED_SIM_OPTIONS.contains(&name) => {
                    return Err(UsageError(format!(
                        "--sim {name}: the gripper does not have it (it is the BH8's); the gripper's are {} and gripper_*",
                        SHARED_SIM_OPTIONS.join(", ")
                    ))
                    .into());
                }
                _ => sim.set(name, value).map_err(|e| UsageError(e.to_string()))?,
            }
        }
        Ok(Rigs { args: args.clone(), sim, gripper, ros2: None })
    }

    pub fn kind(&self) -> RigKind {
        self.args.rig
    }

    /// The hand the rig carries: the simulator's (`--hand`), or the one
    /// the ROS 2 rig file describes.
    pub fn hand(&self) -> Result<Hand> {
        match self.args.rig {
            RigKind::Sim => Ok(self.args.hand.clone()),
            RigKind::Ros2 | RigKind::Rcl => {
                Ok(self.args.zenoh.resolve()?.0.hand_profile().map_err(UsageError)?)
            }
        }
    }

    /// Checks an object label: the simulator has its six objects; a real rig
    /// records any label that can name a class and a file.
    pub fn check_object(&self, object: &str) -> Result<()> {
        match self.args.rig {
            RigKind::Sim if !OBJECT_NAMES.contains(&object) => Err(UsageError(format!(
                "unknown object '{object}': the simulator has {}; a real rig (--rig ros2) records any label",
                OBJECT_NAMES.join(", ")
            ))
            .into()),
            RigKind::Ros2 | RigKind::Rcl if !feel_log::valid_label(object) => Err(UsageError(format!(
                "object label '{object}' is not 1–64 letters, digits, '_' or '-' starting with a letter or digit"
            ))
            .into()),
            _ => Ok(()),
        }
    }

    /// The protocol the rig runs: the paper's on the simulator, the rig
    /// file's `[protocol]` on a real rig.
    pub fn protocol(&self) -> Result<Protocol> {
        match self.args.rig {
            RigKind::Sim => Ok(Protocol::default()),
            RigKind::Ros2 | RigKind::Rcl => Ok(self.args.zenoh.resolve()?.0.protocol()),
        }
    }

    /// The rig for `object`'s session `session`.
    pub fn get(&mut self, object: &str, session: u32, seed: u64) -> Result<Box<dyn Rig + '_>> {
        match self.args.rig {
            RigKind::Sim => Ok(match self.args.hand {
                Hand::Gripper => {
                    Box::new(GripperRig::new(object, session, seed, self.sim.clone(), self.gripper.clone())?)
                }
                _ => Box::new(SimRig::new(object, session, seed, self.sim.clone())?),
            }),
            RigKind::Ros2 | RigKind::Rcl => {
                if self.ros2.is_none() {
                    let (config, zenoh) = self.args.zenoh.resolve()?;
                    let middleware = if self.args.rig == RigKind::Rcl {
                        Middleware::Rcl
                    } else {
                        Middleware::Zenoh(zenoh)
                    };
                    let place = middleware.describe();
                    self.ros2 = Some(
                        Ros2Rig::connect(config, middleware)
                            .with_context(|| format!("connecting to the ROS 2 rig ({place})"))?,
                    );
                }
                match self.ros2.as_mut() {
                    Some(rig) => Ok(Box::new(RigRef(rig))),
                    None => bail!("no ROS 2 rig"),
                }
            }
        }
    }
}

/// A borrowed rig as a boxed one.
struct RigRef<'a>(&'a mut Ros2Rig);

impl Rig for RigRef<'_> {
    fn description(&self) -> feel_rig::RigDescription {
        self.0.description()
    }
    fn rate_hz(&self) -> u32 {
        self.0.rate_hz()
    }
    fn hand(&self) -> Hand {
        self.0.hand()
    }
    fn scene_object(&self) -> Option<feel_rig::tree::SceneObject> {
        self.0.scene_object()
    }
    fn approach(&mut self, yaw_rad: f64) -> Result<Vec<feel_rig::RigSample>, feel_rig::RigError> {
        self.0.approach(yaw_rad)
    }
    fn close_fingers(
        &mut self,
    ) -> Result<(Vec<feel_rig::RigSample>, Vec<feel_rig::FingerStop>), feel_rig::RigError> {
        self.0.close_fingers()
    }
    fn hold(&mut self, samples: usize) -> Result<Vec<feel_rig::RigSample>, feel_rig::RigError> {
        self.0.hold(samples)
    }
    fn release(&mut self) -> Result<Vec<feel_rig::RigSample>, feel_rig::RigError> {
        self.0.release()
    }
    fn take_skipped(&mut self) -> Vec<String> {
        self.0.take_skipped()
    }
}

/// Says what the rig left out (states that were not numbers, …) as warnings.
pub fn warn_skipped(rig: &mut dyn Rig) {
    for line in rig.take_skipped() {
        eprintln!("warning: {line}");
    }
}

#[derive(Subcommand)]
pub enum RigCommand {
    /// Serve the simulator as a ROS 2 node (rmw_zenoh): joint states on the rig file's state
    /// topics, position commands taken on its command topics. Lock-step by default: the
    /// simulator steps once per hand command; --realtime steps at its rate.
    Serve(ServeArgs),
}

#[derive(Args)]
pub struct ServeArgs {
    /// Object on the base: triangle, cylinder, ball1, ball2, box1 or box2.
    #[arg(long)]
    object: String,
    /// Session number (selects the simulator's placement noise).
    #[arg(long, default_value_t = 1)]
    session: u32,
    /// Seed of the simulator's noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Step at the simulator's rate, whatever arrives, as hardware does.
    #[arg(long)]
    realtime: bool,
    /// With --realtime: rig seconds per wall second.
    #[arg(long, default_value_t = 1.0, requires = "realtime")]
    speed: f64,
    /// Stop after publishing this many samples.
    #[arg(long)]
    samples: Option<u64>,
    /// The simulated hand: bh8, or gripper (its joints gripper_finger_joint1/2 under their own
    /// names; the rig file names them: docs/rig-ros2-gripper.toml).
    #[arg(long, value_name = "HAND", default_value = "bh8", value_parser = parse_hand)]
    hand: Hand,
    /// The middleware to serve over: zenoh (rmw_zenoh's wire layout, feel's own stack) or rcl
    /// (the ROS 2 environment's middleware; a feel built with --features rcl).
    #[arg(long, value_enum, default_value = "zenoh")]
    middleware: MiddlewareKind,
    #[command(flatten)]
    zenoh: ZenohArgs,
}

pub fn run(command: RigCommand) -> Result<Outcome> {
    let RigCommand::Serve(args) = command;
    if !OBJECT_NAMES.contains(&args.object.as_str()) {
        return Err(UsageError(format!(
            "unknown object '{}': expected one of {}",
            args.object,
            OBJECT_NAMES.join(", ")
        ))
        .into());
    }
    if !(args.speed.is_finite() && (1e-3..=1e6).contains(&args.speed)) {
        return Err(UsageError(format!("--speed {} is not in 0.001..=1000000", args.speed)).into());
    }
    let (config, mut zenoh) = args.zenoh.resolve()?;
    if args.zenoh.zenoh_connect.is_empty() && config.zenoh.connect.is_none() && !zenoh.listen.is_empty() {
        // Listening for the commander: nothing to connect to.
        zenoh.connect.clear();
    }
    let pace = if args.realtime { Pace::Realtime { speed: args.speed } } else { Pace::LockStep };
    let middleware = match args.middleware {
        MiddlewareKind::Zenoh => Middleware::Zenoh(zenoh.clone()),
        MiddlewareKind::Rcl => {
            let z = &args.zenoh;
            if !z.zenoh_connect.is_empty() || !z.zenoh_listen.is_empty() || z.zenoh_router {
                return Err(UsageError("--zenoh-* go with --middleware zenoh".into()).into());
            }
            check_rcl()?;
            Middleware::Rcl
        }
    };
    // The rig file's hand must be the served one's.
    let described = config.hand_profile().map_err(UsageError)?;
    let fits = match &described {
        Hand::Custom(profile) => {
            args.hand != Hand::Bh8 && profile.joints.iter().all(|j| args.hand.joints().contains(&j.as_str()))
        }
        _ => args.hand == Hand::Bh8,
    };
    if !fits {
        return Err(UsageError(format!(
            "--hand {}: the rig file describes {} (joints {}); serve the hand it names (docs/rig-ros2-gripper.toml is the gripper's)",
            args.hand.name(),
            if described == Hand::Bh8 { "the BH8".to_owned() } else { "another hand".to_owned() },
            described.joints().join(", ")
        ))
        .into());
    }
    eprintln!(
        "serving the simulated {} ({} session {}, seed {}) on {} and {}, commands on {} and {}{}",
        args.hand,
        args.object,
        args.session,
        args.seed,
        config.hand.state_topic,
        config.table.state_topic,
        config.hand.command_topic,
        config.table.command_topic,
        match &middleware {
            Middleware::Zenoh(zenoh) if !zenoh.listen.is_empty() =>
                format!("; listening on {}", zenoh.listen.join(", ")),
            Middleware::Rcl => format!("; {}", middleware.describe()),
            _ => String::new(),
        }
    );
    let stop = AtomicBool::new(false);
    let mut log = |line: &str| eprintln!("warning: {line}");
    let (object, session, seed) = (&args.object, args.session, args.seed);
    let summary = match args.hand {
        Hand::Gripper => {
            let rig =
                GripperRig::new(object, session, seed, SimOptions::default(), GripperOptions::default())?;
            serve(rig, &config, &middleware, pace, args.samples, &stop, &mut log)?
        }
        _ => {
            let rig = SimRig::new(object, session, seed, SimOptions::default())?;
            serve(rig, &config, &middleware, pace, args.samples, &stop, &mut log)?
        }
    };
    out!("served {} samples, {} commands", summary.samples, summary.commands);
    Ok(Outcome::Ok)
}
