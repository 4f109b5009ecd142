//! Data from elsewhere into feel's MCAP format.
//!
//! - [`bag`]: rosbag2 bags, MCAP or SQLite3 storage, as `ros2 bag record`
//!   writes them (bag-level zstd compression included);
//! - [`rosbag`]: a bag's joint states cut into contacts, by markers or by
//!   [`segment`]ing the joint states alone;
//! - [`yarp`]: YARP `yarpdatadumper` logs, every line kept;
//! - [`tables`]: per-contact CSV matrices and (feature `tables`) the
//!   contacts table `feel convert` writes;
//! - [`session`]: the writers every importer shares.
//!
//! ```no_run
//! use feel_import::{bag::Bag, rosbag::{RosbagOptions, import_bag}, session::write_session};
//! let bag = Bag::open("run_0.db3".as_ref()).unwrap();
//! let mut imported = import_bag(&bag, &RosbagOptions::default()).unwrap();
//! imported.session.object = "box1".into();
//! imported.session.session = 3;
//! write_session("box1-03.mcap".as_ref(), &imported.session).unwrap();
//! ```

pub mod bag;
mod error;
pub mod rosbag;
pub mod segment;
pub mod session;
pub mod tables;
pub mod yarp;

pub use error::ImportError;
