//! A ROS 2 node as rmw_zenoh (ROS 2's Zenoh middleware) lays it out on the
//! wire, so ROS 2 nodes running rmw_zenoh see feel's topics and feel sees
//! theirs, without a ROS installation:
//!
//! - data on the key `<domain>/<topic without its leading slash>/<DDS type
//!   name>/<type hash>`, e.g.
//!   `0/hand/joint_states/sensor_msgs::msg::dds_::JointState_/RIHS01_a13e…`,
//!   the payload a CDR message;
//! - each sample's attachment: sequence number (i64), source timestamp (i64,
//!   ns since the Unix epoch), publisher GID (16 bytes), as Zenoh's
//!   serializer writes them (little-endian integers; the GID's length as a
//!   LEB128 varint before its bytes);
//! - the ROS graph from liveliness tokens
//!   `@ros2_lv/<domain>/<zid>/<node id>/<entity id>/<NN|MP|MS>/<enclave>/<namespace>/<node>[/<topic>/<type>/<hash>/<qos>]`,
//!   every `/` inside a component written `%`, `%` for an empty one.
//!
//! Subscriptions match any type hash, so publishers that do not compute one
//! (`TypeHashNotSupported`) are heard too.

use std::sync::atomic::{AtomicI64, Ordering};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use zenoh::Wait;
use zenoh::bytes::ZBytes;
use zenoh::handlers::FifoChannelHandler;
use zenoh::liveliness::LivelinessToken;
use zenoh::qos::CongestionControl;
use zenoh::sample::Sample;

use crate::Ros2Error;

/// A ROS 2 message type: its name and its type hash (Jazzy and later).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RosType {
    /// `package/msg/Name`.
    pub name: &'static str,
    /// `RIHS01_…`.
    pub hash: &'static str,
}

/// `sensor_msgs/msg/JointState`.
pub const JOINT_STATE: RosType = RosType {
    name: "sensor_msgs/msg/JointState",
    hash: "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e",
};

/// `std_msgs/msg/Float64MultiArray`, the command of ros2_control's forward
/// position controllers.
pub const FLOAT64_MULTI_ARRAY: RosType = RosType {
    name: "std_msgs/msg/Float64MultiArray",
    hash: "RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f",
};

impl RosType {
    /// The DDS name rmw_zenoh uses in keys: `sensor_msgs::msg::dds_::JointState_`.
    pub fn dds_name(&self) -> String {
        let mut parts: Vec<&str> = self.name.split('/').collect();
        let last = parts.pop().unwrap_or_default();
        format!("{}::dds_::{last}_", parts.join("::"))
    }
}

/// Where the node's Zenoh session connects and listens.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ZenohOptions {
    /// Endpoints to connect to (rmw_zenoh's default: its router at `tcp/localhost:7447`).
    pub connect: Vec<String>,
    /// Endpoints to listen on.
    pub listen: Vec<String>,
    /// Run as a Zenoh router (other nodes connect to this process).
    pub router: bool,
    /// ROS domain id.
    pub domain_id: u32,
}

impl Default for ZenohOptions {
    fn default() -> Self {
        ZenohOptions {
            connect: vec!["tcp/localhost:7447".into()],
            listen: Vec::new(),
            router: false,
            domain_id: 0,
        }
    }
}

/// `/` inside a liveliness component written `%`, `%` for an empty one.
fn mangle(text: &str) -> String {
    if text.is_empty() { "%".into() } else { text.replace('/', "%") }
}

/// rmw_zenoh's encoding of the default QoS (reliable, volatile, keep last 10).
const DEFAULT_QOS: &str = "::,10:,:,:,,";

/// An open node: a Zenoh session and the node's liveliness token.
pub struct Node {
    session: zenoh::Session,
    name: String,
    domain_id: u32,
    zid: String,
    next_entity: u32,
    tokens: Vec<LivelinessToken>,
}

fn zenoh_error(what: &str, e: impl std::fmt::Display) -> Ros2Error {
    Ros2Error::Zenoh(format!("{what}: {e}"))
}

impl Node {
    /// Opens a session and announces the node `name` (namespace `/`).
    /// Multicast scouting is always off; without listen endpoints the node
    /// listens on a free port of 127.0.0.1 only.
    pub fn open(options: &ZenohOptions, name: &str) -> Result<Node, Ros2Error> {
        let mut config = zenoh::Config::default();
        let json = |list: &[String]| {
            format!("[{}]", list.iter().map(|e| format!("{e:?}")).collect::<Vec<_>>().join(","))
        };
        let listen = if options.listen.is_empty() {
            if options.router {
                vec!["tcp/127.0.0.1:7447".to_owned()]
            } else {
                vec!["tcp/127.0.0.1:0".to_owned()]
            }
        } else {
            options.listen.clone()
        };
        let connect = if options.router
            && options.listen.is_empty()
            && options.connect == ZenohOptions::default().connect
        {
            Vec::new()
        } else {
            options.connect.clone()
        };
        for (key, value) in [
            ("mode", if options.router { "\"router\"".to_owned() } else { "\"peer\"".to_owned() }),
            ("connect/endpoints", json(&connect)),
            ("listen/endpoints", json(&listen)),
            ("scouting/multicast/enabled", "false".into()),
            // Retry connecting for a while: the other side may still be starting.
            ("connect/timeout_ms", "10000".into()),
            ("connect/exit_on_failure", "true".into()),
        ] {
            config
                .insert_json5(key, &value)
                .map_err(|e| zenoh_error(&format!("zenoh config {key} = {value}"), e))?;
        }
        let session = zenoh::open(config).wait().map_err(|e| {
            zenoh_error(&format!("opening a zenoh session (connect {connect:?}, listen {listen:?})"), e)
        })?;
        let zid = session.zid().to_string();
        let mut node = Node {
            session,
            name: name.to_owned(),
            domain_id: options.domain_id,
            zid,
            next_entity: 1,
            tokens: Vec::new(),
        };
        let token = format!("@ros2_lv/{}/{}/0/0/NN/%/%/{}", node.domain_id, node.zid, mangle(name));
        node.announce(&token)?;
        Ok(node)
    }

    fn announce(&mut self, key: &str) -> Result<(), Ros2Error> {
        let token = self
            .session
            .liveliness()
            .declare_token(key)
            .wait()
            .map_err(|e| zenoh_error(&format!("liveliness token {key}"), e))?;
        self.tokens.push(token);
        Ok(())
    }

    fn data_key(&self, topic: &str, ty: &RosType, hash: &str) -> String {
        format!("{}/{}/{}/{hash}", self.domain_id, topic.trim_matches('/'), ty.dds_name())
    }

    fn endpoint(&mut self, kind: &str, topic: &str, ty: &RosType) -> Result<u32, Ros2Error> {
        let id = self.next_entity;
        self.next_entity += 1;
        let token = format!(
            "@ros2_lv/{}/{}/0/{id}/{kind}/%/%/{}/{}/{}/{}/{DEFAULT_QOS}",
            self.domain_id,
            self.zid,
            mangle(&self.name),
            mangle(topic),
            mangle(&ty.dds_name()),
            ty.hash
        );
        self.announce(&token)?;
        Ok(id)
    }

    /// A publisher of `ty` on `topic`.
    pub fn publisher(&mut self, topic: &str, ty: &RosType) -> Result<Publisher, Ros2Error> {
        let id = self.endpoint("MP", topic, ty)?;
        let key = self.data_key(topic, ty, ty.hash);
        let publisher = self
            .session
            .declare_publisher(key.clone())
            .congestion_control(CongestionControl::Block)
            .wait()
            .map_err(|e| zenoh_error(&format!("publisher on {key}"), e))?;
        // The GID: the session id's bytes, then the entity id.
        let mut gid = [0u8; 16];
        for (slot, byte) in gid.iter_mut().zip(self.zid.bytes()) {
            *slot = byte;
        }
        gid[12..].copy_from_slice(&id.to_le_bytes());
        Ok(Publisher { publisher, topic: topic.to_owned(), gid, sequence: AtomicI64::new(1) })
    }

    /// A subscription to `ty` on `topic` (any type hash).
    pub fn subscriber(&mut self, topic: &str, ty: &RosType) -> Result<Subscriber, Ros2Error> {
        self.endpoint("MS", topic, ty)?;
        let key = self.data_key(topic, ty, "*");
        let subscriber = self
            .session
            .declare_subscriber(key.clone())
            .wait()
            .map_err(|e| zenoh_error(&format!("subscriber on {key}"), e))?;
        Ok(Subscriber { subscriber, topic: topic.to_owned() })
    }
}

/// Publishes CDR messages with rmw_zenoh's attachment.
pub struct Publisher {
    publisher: zenoh::pubsub::Publisher<'static>,
    topic: String,
    gid: [u8; 16],
    sequence: AtomicI64,
}

impl Publisher {
    /// Publishes one message.
    pub fn put(&self, cdr: Vec<u8>) -> Result<(), Ros2Error> {
        let sequence = self.sequence.fetch_add(1, Ordering::Relaxed);
        let now = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_nanos() as i64);
        let mut attachment = Vec::with_capacity(33);
        attachment.extend_from_slice(&sequence.to_le_bytes());
        attachment.extend_from_slice(&now.to_le_bytes());
        attachment.push(16);
        attachment.extend_from_slice(&self.gid);
        self.publisher
            .put(cdr)
            .attachment(ZBytes::from(attachment))
            .wait()
            .map_err(|e| zenoh_error(&format!("publishing on {}", self.topic), e))
    }

    /// Waits until some subscriber matches, up to `timeout`; false if none did.
    pub fn wait_for_subscriber(&self, timeout: Duration) -> Result<bool, Ros2Error> {
        let start = Instant::now();
        loop {
            let status = self
                .publisher
                .matching_status()
                .wait()
                .map_err(|e| zenoh_error(&format!("matching status of {}", self.topic), e))?;
            if status.matching() {
                return Ok(true);
            }
            if start.elapsed() >= timeout {
                return Ok(false);
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

/// Receives a topic's messages in arrival order.
pub struct Subscriber {
    subscriber: zenoh::pubsub::Subscriber<FifoChannelHandler<Sample>>,
    topic: String,
}

impl Subscriber {
    /// The topic.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// The next message's CDR bytes, or `None` after `timeout`.
    pub fn recv_timeout(&self, timeout: Duration) -> Result<Option<Vec<u8>>, Ros2Error> {
        match self.subscriber.recv_timeout(timeout) {
            Ok(Some(sample)) => Ok(Some(sample.payload().to_bytes().into_owned())),
            Ok(None) => Ok(None),
            Err(e) => Err(zenoh_error(&format!("receiving on {}", self.topic), e)),
        }
    }

    /// The next message if one is waiting.
    pub fn try_recv(&self) -> Result<Option<Vec<u8>>, Ros2Error> {
        match self.subscriber.try_recv() {
            Ok(sample) => Ok(sample.map(|s| s.payload().to_bytes().into_owned())),
            Err(e) => Err(zenoh_error(&format!("receiving on {}", self.topic), e)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_laid_out_as_rmw_zenoh_does() {
        assert_eq!(JOINT_STATE.dds_name(), "sensor_msgs::msg::dds_::JointState_");
        assert_eq!(FLOAT64_MULTI_ARRAY.dds_name(), "std_msgs::msg::dds_::Float64MultiArray_");
        assert_eq!(mangle("/hand/joint_states"), "%hand%joint_states");
        assert_eq!(mangle(""), "%");
    }
}
