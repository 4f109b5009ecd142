//! The middleware a rig talks over. The rig and the served simulator see only
//! CDR messages on topics: [`Middleware::Zenoh`] is rmw_zenoh's wire layout
//! through feel's own Zenoh stack ([`crate::node`], no ROS installation);
//! [`Middleware::Rcl`] is ROS 2's own client library through r2r
//! (`crate::rcl`, the `rcl` feature), so feel joins whatever middleware
//! the lab's ROS 2 runs (Fast DDS, Cyclone DDS, Zenoh).

use std::collections::BTreeMap;
use std::time::Duration;

use crate::Ros2Error;
use crate::node::{Node, Publisher, RosType, Subscriber, ZenohOptions};

/// Publishes one topic's CDR messages.
pub trait Outlet: Send {
    /// Publishes one message.
    fn put(&self, cdr: Vec<u8>) -> Result<(), Ros2Error>;
    /// Waits until some subscriber matches, up to `timeout`; false if none did.
    fn wait_for_subscriber(&self, timeout: Duration) -> Result<bool, Ros2Error>;
}

/// Receives one topic's CDR messages in arrival order.
pub trait Inlet: Send {
    /// The next message, or `None` after `timeout`.
    fn recv_timeout(&self, timeout: Duration) -> Result<Option<Vec<u8>>, Ros2Error>;
    /// The next message if one is waiting.
    fn try_recv(&self) -> Result<Option<Vec<u8>>, Ros2Error>;
}

/// A ROS 2 node on some middleware.
pub trait Bus: Send {
    /// A publisher of `ty` on `topic`.
    fn publisher(&mut self, topic: &str, ty: &RosType) -> Result<Box<dyn Outlet>, Ros2Error>;
    /// A publisher whose last message subscribers that join later receive
    /// too (transient local, keep last 1), as robot_state_publisher's
    /// `/robot_description` and `/tf_static`.
    fn latched_publisher(&mut self, topic: &str, ty: &RosType) -> Result<Box<dyn Outlet>, Ros2Error>;
    /// A subscription to `ty` on `topic`.
    fn subscriber(&mut self, topic: &str, ty: &RosType) -> Result<Box<dyn Inlet>, Ros2Error>;
}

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

impl Outlet for Publisher {
    fn put(&self, cdr: Vec<u8>) -> Result<(), Ros2Error> {
        Publisher::put(self, cdr)
    }

    fn wait_for_subscriber(&self, timeout: Duration) -> Result<bool, Ros2Error> {
        Publisher::wait_for_subscriber(self, timeout)
    }
}

impl Inlet for Subscriber {
    fn recv_timeout(&self, timeout: Duration) -> Result<Option<Vec<u8>>, Ros2Error> {
        Subscriber::recv_timeout(self, timeout)
    }

    fn try_recv(&self) -> Result<Option<Vec<u8>>, Ros2Error> {
        Subscriber::try_recv(self)
    }
}

impl Bus for Node {
    fn publisher(&mut self, topic: &str, ty: &RosType) -> Result<Box<dyn Outlet>, Ros2Error> {
        Ok(Box::new(Node::publisher(self, topic, ty)?))
    }

    fn latched_publisher(&mut self, topic: &str, ty: &RosType) -> Result<Box<dyn Outlet>, Ros2Error> {
        Ok(Box::new(Node::latched_publisher(self, topic, ty)?))
    }

    fn subscriber(&mut self, topic: &str, ty: &RosType) -> Result<Box<dyn Inlet>, Ros2Error> {
        Ok(Box::new(Node::subscriber(self, topic, ty)?))
    }
}
