//! The middleware a rig talks over: [`Middleware::Zenoh`] is rmw_zenoh's
//! wire layout through feel's own Zenoh stack ([`crate::node`], no ROS
//! installation); [`Middleware::Rcl`] is ROS 2's own client library through
//! r2r (`crate::rcl`, the `rcl` feature), so feel joins whatever middleware
//! the lab's ROS 2 runs (Fast DDS, Cyclone DDS, Zenoh).

use std::collections::BTreeMap;

use crate::Ros2Error;
use crate::bus::Bus;
use crate::node::{Node, ZenohOptions};

/// Which middleware, and how to reach the graph.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Middleware {
    /// rmw_zenoh's wire layout over feel's Zenoh stack.
    Zenoh(ZenohOptions),
    /// rcl through r2r: the middleware, domain and discovery of the ROS 2
    /// environment feel runs in (`RMW_IMPLEMENTATION`, `ROS_DOMAIN_ID`, …).
    Rcl,
}

impl From<ZenohOptions> for Middleware {
    fn from(options: ZenohOptions) -> Middleware {
        Middleware::Zenoh(options)
    }
}

impl Middleware {
    /// Whether this feel can talk over it.
    pub fn available(&self) -> bool {
        match self {
            Middleware::Zenoh(_) => true,
            Middleware::Rcl => cfg!(feature = "rcl"),
        }
    }

    /// Opens the node `name` on the graph.
    pub fn open(&self, name: &str) -> Result<Box<dyn Bus>, Ros2Error> {
        match self {
            Middleware::Zenoh(options) => Ok(Box::new(Node::open(options, name)?)),
            #[cfg(feature = "rcl")]
            Middleware::Rcl => Ok(Box::new(crate::rcl::RclNode::open(name)?)),
            #[cfg(not(feature = "rcl"))]
            Middleware::Rcl => Err(Ros2Error::Zenoh(
                "this feel was built without rcl: build it with `--features rcl` where a ROS 2 \
                 environment is sourced (docs/ros2.md, \"Over rcl\")"
                    .into(),
            )),
        }
    }

    /// What a recording's rig description says of it.
    pub fn params(&self) -> BTreeMap<String, String> {
        let mut params = BTreeMap::new();
        match self {
            Middleware::Zenoh(options) => {
                params.insert("zenoh.connect".into(), options.connect.join(","));
                params.insert("zenoh.domain_id".into(), options.domain_id.to_string());
            }
            Middleware::Rcl => {
                params.insert("middleware".into(), "rcl".into());
                for var in ["RMW_IMPLEMENTATION", "ROS_DOMAIN_ID", "ROS_DISTRO"] {
                    if let Ok(value) = std::env::var(var) {
                        params.insert(format!("rcl.{}", var.to_lowercase()), value);
                    }
                }
            }
        }
        params
    }

    /// Where it reaches the graph, for messages.
    pub fn describe(&self) -> String {
        match self {
            Middleware::Zenoh(options) => format!("connected to {:?}", options.connect),
            Middleware::Rcl => format!(
                "over rcl, {}",
                std::env::var("RMW_IMPLEMENTATION").unwrap_or_else(|_| "the default middleware".into())
            ),
        }
    }
}
