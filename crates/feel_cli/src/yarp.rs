//! `feel import yarp`: the options of `feel_import::yarp`, and what it says.

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, ValueEnum};
use feel_import::ImportError;
use feel_import::session::write_kept_session;
use feel_import::yarp::{YarpOptions, import_yarp, parse_columns};
use feel_rig::Protocol;

use crate::Outcome;

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
pub enum Unit {
    /// Degrees (YARP's encoder convention).
    Deg,
    /// Radians.
    Rad,
}

#[derive(Args)]
pub struct YarpArgs {
    /// The joints port's dumper folder (data.log, info.log).
    joints: PathBuf,
    /// The contact port's dumper folder (values: location start|end).
    #[arg(long)]
    contacts: PathBuf,
    /// The hand's channels and the value column (0 = first value after the stamp) each is read from:
    /// the BH8's f1=7,f2=8,f3=9,spread=10,yaw=15, or any hand's, e.g. thumb=0,index=4,middle=8,yaw=15
    /// (channel names are the model's column headers; `yaw` is the wrist).
    #[arg(long, visible_alias = "channels", value_name = "NAME=INDEX,...")]
    columns: String,
    /// Unit of the joint values.
    #[arg(long, value_enum, default_value_t = Unit::Deg)]
    unit: Unit,
    /// Rows per contact (the protocol's samples per hold): a hold window with more lines gives
    /// this many, picked evenly spaced. The recording keeps every line either way.
    #[arg(long, default_value_t = Protocol::default().samples_per_contact)]
    samples: usize,
    /// Object label.
    #[arg(long)]
    object: String,
    /// Session number.
    #[arg(long)]
    session: u32,
    /// Locations of the protocol (around the whole base).
    #[arg(long, default_value_t = Protocol::default().locations)]
    locations: usize,
    /// Output MCAP file.
    #[arg(long, short = 'o')]
    out: PathBuf,
    /// Replace the output if it exists.
    #[arg(long)]
    force: bool,
}

pub fn import(args: &YarpArgs) -> Result<Outcome> {
    let columns = parse_columns(&args.columns).map_err(|e| crate::usage(format!("--columns: {e}")))?;
    if args.samples == 0 {
        return Err(crate::usage("--samples must be at least 1"));
    }
    if !(1..=256).contains(&args.locations) {
        return Err(crate::usage(format!("--locations {} is not 1..=256", args.locations)));
    }
    let options = YarpOptions {
        columns,
        scale: match args.unit {
            Unit::Deg => std::f64::consts::PI / 180.0,
            Unit::Rad => 1.0,
        },
        samples: args.samples,
        locations: args.locations,
        location_step_deg: 360.0 / args.locations as f64,
    };
    let mut imported = import_yarp(&args.joints, &args.contacts, &options).map_err(|e| match e {
        // The library cannot know the flags: say them here.
        ImportError::Invalid { source_name, reason } if reason.contains("fewer than the protocol's") => {
            anyhow::anyhow!("{source_name}: {reason} (--samples {})", args.samples)
        }
        other => other.into(),
    })?;
    for note in &imported.notes {
        eprintln!("note: {note}");
    }
    imported.session.object = args.object.clone();
    imported.session.session = args.session;
    crate::output::refuse_existing(&args.out, args.force)?;
    crate::output::refuse_inputs(&args.out, &[&args.joints, &args.contacts])?;
    let partial = crate::output::Partial::new(&args.out)?;
    write_kept_session(partial.path(), &imported.session, &imported.kept)?;
    partial.commit()?;
    out!(
        "{}: {} session {}, {} contacts from {} joint samples at {} Hz (every line kept on {})",
        args.out.display(),
        args.object,
        args.session,
        imported.session.contacts.len(),
        imported.joint_lines,
        imported.session.rate_hz,
        feel_import::yarp::YARP_TOPIC
    );
    Ok(Outcome::Ok)
}
