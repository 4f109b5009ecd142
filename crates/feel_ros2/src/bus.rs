//! What a rig talks over: a node ([`Bus`]) publishing and subscribing CDR
//! messages on topics. The rig and the served simulator see only these;
//! `crate::middleware` says which implementation a node is.

use std::time::Duration;

use crate::Ros2Error;
use crate::node::{Node, Publisher, RosType, Subscriber};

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
