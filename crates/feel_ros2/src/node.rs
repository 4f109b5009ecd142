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
//!   LEB128 varint before its bytes), in one of two [`Layout`]s: rmw_zenoh
//!   0.2.0–0.2.3 (Jazzy's first releases) put a string key before each field,
//!   later releases do not, and each aborts on the other's (see
//!   [`AttachmentChoice`]);
//! - the publisher GID: the XXH3-128 hash of the publisher's liveliness
//!   token, as the graph reports it;
//! - the ROS graph from liveliness tokens
//!   `@ros2_lv/<domain>/<zid>/<node id>/<entity id>/<NN|MP|MS>/<enclave>/<namespace>/<node>[/<topic>/<type>/<hash>/<qos>]`,
//!   every `/` inside a component written `%`, `%` for an empty one.
//!
//! Subscriptions match any type hash, so publishers that do not compute one
//! (`TypeHashNotSupported`) are heard too.

use std::collections::{BTreeSet, HashMap};
use std::sync::atomic::{AtomicBool, AtomicI64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use serde::Deserialize;
use zenoh::Wait;
use zenoh::bytes::ZBytes;
use zenoh::handlers::FifoChannelHandler;
use zenoh::liveliness::LivelinessToken;
use zenoh::qos::CongestionControl;
use zenoh::sample::{Sample, SampleKind};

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

/// `std_msgs/msg/String`: robot_state_publisher's `/robot_description`.
pub const STRING: RosType = RosType {
    name: "std_msgs/msg/String",
    hash: "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18",
};

/// `tf2_msgs/msg/TFMessage`: `/tf` and `/tf_static`.
pub const TF_MESSAGE: RosType = RosType {
    name: "tf2_msgs/msg/TFMessage",
    hash: "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
};

impl RosType {
    /// The DDS name rmw_zenoh uses in keys: `sensor_msgs::msg::dds_::JointState_`.
    pub fn dds_name(&self) -> String {
        let mut parts: Vec<&str> = self.name.split('/').collect();
        let last = parts.pop().unwrap_or_default();
        format!("{}::dds_::{last}_", parts.join("::"))
    }
}

/// How a sample's attachment is laid out on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Layout {
    /// A string key before each field (`"sequence_number"`, `"source_timestamp"`,
    /// `"source_gid"`): rmw_zenoh 0.2.0–0.2.3, Jazzy's first releases.
    Keyed,
    /// The three fields alone: rmw_zenoh 0.2.4 and later (Jazzy's later
    /// releases, Kilted, Rolling).
    Compact,
}

impl Layout {
    /// The rig file's word for it.
    pub fn name(self) -> &'static str {
        match self {
            Layout::Keyed => "keyed",
            Layout::Compact => "compact",
        }
    }
}

/// Which attachment layout feel writes (`zenoh.attachment` in the rig file).
/// An rmw_zenoh node aborts on a message whose attachment has the other
/// layout, so feel must write what the subscribers of each topic read; it
/// reads both.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AttachmentChoice {
    /// Follow the graph: each message takes the layout of its topic's
    /// subscribers, else of any node on the graph, else compact. A ROS 2
    /// node shows its layout in its `/rosout` and `/parameter_events`
    /// tokens (each rmw_zenoh release leaves its own default durability
    /// unwritten, and their defaults differ) and in the attachments it
    /// sends. Subscribers of both layouts on one topic is an error.
    #[default]
    Auto,
    /// Always keyed (rmw_zenoh 0.2.0–0.2.3).
    Keyed,
    /// Always compact (rmw_zenoh 0.2.4 and later).
    Compact,
}

const SEQUENCE_KEY: &str = "sequence_number";
const TIMESTAMP_KEY: &str = "source_timestamp";
const GID_KEY: &str = "source_gid";

/// A sample's attachment: what rmw_zenoh sends beside each message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Attachment {
    /// The publisher's sequence number, from 1.
    pub sequence: i64,
    /// When it was published, ns since the Unix epoch.
    pub source_timestamp_ns: i64,
    /// The publisher's GID.
    pub gid: [u8; 16],
}

impl Attachment {
    /// The attachment's bytes in `layout`.
    pub fn encode(&self, layout: Layout) -> Vec<u8> {
        let mut out = Vec::with_capacity(80);
        let key = |out: &mut Vec<u8>, key: &str| {
            if layout == Layout::Keyed {
                out.push(key.len() as u8);
                out.extend_from_slice(key.as_bytes());
            }
        };
        key(&mut out, SEQUENCE_KEY);
        out.extend_from_slice(&self.sequence.to_le_bytes());
        key(&mut out, TIMESTAMP_KEY);
        out.extend_from_slice(&self.source_timestamp_ns.to_le_bytes());
        key(&mut out, GID_KEY);
        out.push(16);
        out.extend_from_slice(&self.gid);
        out
    }

    /// Reads an attachment of either layout.
    pub fn decode(bytes: &[u8]) -> Result<(Attachment, Layout), AttachmentError> {
        let layout = if bytes.first() == Some(&(SEQUENCE_KEY.len() as u8))
            && bytes.get(1..1 + SEQUENCE_KEY.len()) == Some(SEQUENCE_KEY.as_bytes())
        {
            Layout::Keyed
        } else {
            Layout::Compact
        };
        let mut cursor = Cursor { bytes, at: 0, layout };
        cursor.key(SEQUENCE_KEY)?;
        let sequence = i64::from_le_bytes(cursor.array()?);
        cursor.key(TIMESTAMP_KEY)?;
        let source_timestamp_ns = i64::from_le_bytes(cursor.array()?);
        cursor.key(GID_KEY)?;
        let [len] = cursor.array()?;
        if len != 16 {
            return Err(AttachmentError::GidLength { layout: layout.name(), len });
        }
        let gid = cursor.array()?;
        if cursor.at != bytes.len() {
            return Err(AttachmentError::Trailing { layout: layout.name(), extra: bytes.len() - cursor.at });
        }
        Ok((Attachment { sequence, source_timestamp_ns, gid }, layout))
    }
}

/// Why an rmw_zenoh attachment does not decode.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum AttachmentError {
    /// It ends before a field.
    #[error("a {layout} attachment of {len} bytes ends at byte {at}")]
    Ends {
        /// Its layout's name.
        layout: &'static str,
        /// Its length.
        len: usize,
        /// Where the missing field starts.
        at: usize,
    },
    /// A keyed attachment's key other than the one in its place.
    #[error("a keyed attachment has '{found}' where '{key}' belongs")]
    WrongKey {
        /// The key found.
        found: String,
        /// The key that belongs there.
        key: &'static str,
    },
    /// A GID of other than 16 bytes.
    #[error("a {layout} attachment's GID has {len} bytes, not 16")]
    GidLength {
        /// Its layout's name.
        layout: &'static str,
        /// The GID's length.
        len: u8,
    },
    /// Bytes after the GID.
    #[error("a {layout} attachment has {extra} bytes after its GID")]
    Trailing {
        /// Its layout's name.
        layout: &'static str,
        /// How many.
        extra: usize,
    },
}

/// Reads an attachment's fields in turn.
struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
    layout: Layout,
}

impl Cursor<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], AttachmentError> {
        let part = self.bytes.get(self.at..self.at + n).ok_or(AttachmentError::Ends {
            layout: self.layout.name(),
            len: self.bytes.len(),
            at: self.at,
        })?;
        self.at += n;
        Ok(part)
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], AttachmentError> {
        let part = self.take(N)?;
        let mut out = [0u8; N];
        out.copy_from_slice(part);
        Ok(out)
    }

    /// A keyed attachment's key before a field: `key`, or an error.
    fn key(&mut self, key: &'static str) -> Result<(), AttachmentError> {
        if self.layout == Layout::Compact {
            return Ok(());
        }
        let [len] = self.array()?;
        let name = self.take(usize::from(len))?;
        if name == key.as_bytes() {
            Ok(())
        } else {
            Err(AttachmentError::WrongKey { found: String::from_utf8_lossy(name).into_owned(), key })
        }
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
    /// The attachment layout to write.
    pub attachment: AttachmentChoice,
}

impl Default for ZenohOptions {
    fn default() -> Self {
        ZenohOptions {
            connect: vec!["tcp/localhost:7447".into()],
            listen: Vec::new(),
            router: false,
            domain_id: 0,
            attachment: AttachmentChoice::Auto,
        }
    }
}

/// `/` inside a liveliness component written `%`, `%` for an empty one.
fn mangle(text: &str) -> String {
    if text.is_empty() { "%".into() } else { text.replace('/', "%") }
}

/// What an endpoint keeps for subscribers that join later.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Durability {
    /// Nothing: a message reaches the subscribers there when it is sent.
    Volatile,
    /// Its last messages (as robot_state_publisher's `/robot_description`).
    TransientLocal,
}

/// An endpoint's QoS in rmw_zenoh's encoding: reliable, `durability`, keep
/// last `depth`. Each release leaves out what equals its own defaults, and
/// the releases' defaults differ only in durability (transient local for
/// 0.2.0–0.2.3, volatile later): `written_by: None` writes the durability
/// always, so that every release reads the same QoS; `Some(layout)` is the
/// form that layout's release writes itself, whose hash its graph takes as
/// the endpoint's GID.
fn qos_text(durability: Durability, depth: u32, written_by: Option<Layout>) -> String {
    let durability = match (durability, written_by) {
        (Durability::Volatile, Some(Layout::Compact)) | (Durability::TransientLocal, Some(Layout::Keyed)) => {
            ""
        }
        (Durability::Volatile, _) => "2",
        (Durability::TransientLocal, _) => "1",
    };
    format!(":{durability}:,{depth}:,:,:,,")
}

/// The publisher GID rmw_zenoh gives the endpoint of a liveliness token: the
/// XXH3-128 hash of the token's key (as the reader's release writes it), low
/// half first.
pub fn endpoint_gid(token: &str) -> [u8; 16] {
    xxhash_rust::xxh3::xxh3_128(token.as_bytes()).to_le_bytes()
}

/// The parts of a liveliness token feel reads.
#[derive(Debug, PartialEq, Eq)]
struct Token<'a> {
    zid: &'a str,
    kind: &'a str,
    node: &'a str,
    topic: Option<&'a str>,
    qos: Option<&'a str>,
}

impl Token<'_> {
    fn parse(key: &str) -> Option<Token<'_>> {
        let parts: Vec<&str> = key.split('/').collect();
        if parts.len() < 9 || parts[0] != "@ros2_lv" {
            return None;
        }
        Some(Token {
            zid: parts[2],
            kind: parts[5],
            node: parts[8],
            topic: parts.get(9).copied(),
            qos: parts.get(12).copied(),
        })
    }

    /// The layout this endpoint shows its process writes. Every rmw_zenoh
    /// node publishes `/rosout` (transient local) and `/parameter_events`
    /// (volatile), and each release leaves its own default durability
    /// unwritten: transient local for 0.2.0–0.2.3, volatile later.
    fn layout(&self) -> Option<Layout> {
        if self.kind != "MP" {
            return None;
        }
        let durability = self.qos?.split(':').nth(1)?;
        match (self.topic?, durability) {
            ("%rosout", "") | ("%parameter_events", "2") => Some(Layout::Keyed),
            ("%rosout", "1") | ("%parameter_events", "") => Some(Layout::Compact),
            _ => None,
        }
    }
}

/// What a node has learnt of the ROS graph from the liveliness tokens and
/// the attachments it received.
#[derive(Debug, Default)]
struct GraphState {
    /// The layout each Zenoh session (a ROS 2 process) showed.
    layouts: HashMap<String, Layout>,
    /// Live subscription tokens: key → (topic as in the token, session).
    subscribers: HashMap<String, (String, String)>,
    /// Publisher GIDs → their session.
    publishers: HashMap<[u8; 16], String>,
    /// A node name of each session, for messages.
    nodes: HashMap<String, String>,
}

/// The graph as a node sees it, shared with its publishers and subscribers.
#[derive(Debug)]
struct Graph {
    state: Mutex<GraphState>,
    own_zid: String,
    choice: AttachmentChoice,
}

impl Graph {
    fn state(&self) -> MutexGuard<'_, GraphState> {
        self.state.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// A liveliness token appeared or went.
    fn observe(&self, sample: &Sample) {
        let key = sample.key_expr().as_str();
        let Some(token) = Token::parse(key) else { return };
        if token.zid == self.own_zid {
            return;
        }
        let mut state = self.state();
        match sample.kind() {
            SampleKind::Put => {
                state.nodes.entry(token.zid.to_owned()).or_insert_with(|| token.node.replace('%', "/"));
                if let Some(layout) = token.layout() {
                    state.layouts.insert(token.zid.to_owned(), layout);
                }
                match (token.kind, token.topic) {
                    ("MS", Some(topic)) => {
                        state.subscribers.insert(key.to_owned(), (topic.to_owned(), token.zid.to_owned()));
                    }
                    ("MP", Some(_)) => {
                        state.publishers.insert(endpoint_gid(key), token.zid.to_owned());
                    }
                    _ => {}
                }
            }
            SampleKind::Delete => {
                state.subscribers.remove(key);
            }
        }
    }

    /// A message arrived with this attachment: its publisher writes that layout.
    fn heard(&self, attachment: Option<&ZBytes>) {
        let Some(bytes) = attachment else { return };
        let Ok((attachment, layout)) = Attachment::decode(&bytes.to_bytes()) else { return };
        let mut state = self.state();
        if let Some(zid) = state.publishers.get(&attachment.gid).cloned() {
            state.layouts.insert(zid, layout);
        }
    }

    /// The layout the subscribers of `topic` (as in a token) read, if any
    /// of them showed one; an error if they read both.
    fn subscribers_layout(&self, topic: &str) -> Result<Option<Layout>, String> {
        let state = self.state();
        let mut seen: HashMap<Layout, BTreeSet<String>> = HashMap::new();
        for (t, zid) in state.subscribers.values() {
            if let (true, Some(layout)) = (t == topic, state.layouts.get(zid)) {
                let node = state.nodes.get(zid).cloned().unwrap_or_else(|| zid.clone());
                seen.entry(*layout).or_default().insert(node);
            }
        }
        match (seen.get(&Layout::Keyed), seen.get(&Layout::Compact)) {
            (Some(keyed), Some(compact)) => Err(format!(
                "the subscribers of {} run rmw_zenoh releases of both attachment layouts (keyed, \
                 0.2.0–0.2.3: {}; compact, 0.2.4 and later: {}), and each aborts on the other's: \
                 set zenoh.attachment in the rig file to the one to serve",
                topic.replace('%', "/"),
                keyed.iter().cloned().collect::<Vec<_>>().join(", "),
                compact.iter().cloned().collect::<Vec<_>>().join(", ")
            )),
            (Some(_), None) => Ok(Some(Layout::Keyed)),
            (None, Some(_)) => Ok(Some(Layout::Compact)),
            (None, None) => Ok(None),
        }
    }

    /// The layout to write on `topic` now.
    fn layout_for(&self, topic: &str) -> Result<Layout, String> {
        match self.choice {
            AttachmentChoice::Keyed => Ok(Layout::Keyed),
            AttachmentChoice::Compact => Ok(Layout::Compact),
            AttachmentChoice::Auto => {
                if let Some(layout) = self.subscribers_layout(topic)? {
                    return Ok(layout);
                }
                let state = self.state();
                let mut layouts = state.layouts.values();
                let first = layouts.next().copied();
                Ok(match first {
                    Some(layout) if layouts.all(|l| *l == layout) => layout,
                    _ => Layout::Compact,
                })
            }
        }
    }
}

/// An open node: a Zenoh session and the node's liveliness token.
pub struct Node {
    session: zenoh::Session,
    name: String,
    domain_id: u32,
    zid: String,
    next_entity: u32,
    tokens: Vec<LivelinessToken>,
    graph: Arc<Graph>,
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
            // Latched topics' advanced publishers order their cache by timestamp.
            ("timestamping/enabled", "true".into()),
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
        let graph = Arc::new(Graph {
            state: Mutex::new(GraphState::default()),
            own_zid: zid.clone(),
            choice: options.attachment,
        });
        let watcher = Arc::clone(&graph);
        let graph_key = format!("@ros2_lv/{}/**", options.domain_id);
        session
            .liveliness()
            .declare_subscriber(&graph_key)
            .history(true)
            .callback(move |sample| watcher.observe(&sample))
            .background()
            .wait()
            .map_err(|e| zenoh_error(&format!("liveliness subscriber on {graph_key}"), e))?;
        let mut node = Node {
            session,
            name: name.to_owned(),
            domain_id: options.domain_id,
            zid,
            next_entity: 1,
            tokens: Vec::new(),
            graph,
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

    /// Announces an endpoint; its token's key without the QoS.
    fn endpoint(
        &mut self,
        kind: &str,
        topic: &str,
        ty: &RosType,
        durability: Durability,
        depth: u32,
    ) -> Result<String, Ros2Error> {
        let id = self.next_entity;
        self.next_entity += 1;
        let base = format!(
            "@ros2_lv/{}/{}/0/{id}/{kind}/%/%/{}/{}/{}/{}/",
            self.domain_id,
            self.zid,
            mangle(&self.name),
            mangle(topic),
            mangle(&ty.dds_name()),
            ty.hash
        );
        self.announce(&format!("{base}{}", qos_text(durability, depth, None)))?;
        Ok(base)
    }

    /// A publisher of `ty` on `topic` (volatile, keep last 10).
    pub fn publisher(&mut self, topic: &str, ty: &RosType) -> Result<Publisher, Ros2Error> {
        let key = self.data_key(topic, ty, ty.hash);
        let publisher = self
            .session
            .declare_publisher(key.clone())
            .congestion_control(CongestionControl::Block)
            .wait()
            .map_err(|e| zenoh_error(&format!("publisher on {key}"), e))?;
        self.finish_publisher(topic, ty, Durability::Volatile, 10, Outgoing::Plain(publisher))
    }

    /// A publisher of `ty` on `topic` whose last message subscribers that
    /// join later receive too (transient local, keep last 1), as
    /// robot_state_publisher's `/robot_description` and `/tf_static`: rmw_zenoh
    /// keeps it in a Zenoh advanced publisher's cache, which late
    /// subscribers query.
    pub fn latched_publisher(&mut self, topic: &str, ty: &RosType) -> Result<Publisher, Ros2Error> {
        use zenoh_ext::{AdvancedPublisherBuilderExt, CacheConfig};
        let key = self.data_key(topic, ty, ty.hash);
        let publisher = self
            .session
            .declare_publisher(key.clone())
            .congestion_control(CongestionControl::Block)
            .cache(CacheConfig::default().max_samples(1))
            .publisher_detection()
            .wait()
            .map_err(|e| zenoh_error(&format!("latched publisher on {key}"), e))?;
        self.finish_publisher(topic, ty, Durability::TransientLocal, 1, Outgoing::Cached(publisher))
    }

    fn finish_publisher(
        &mut self,
        topic: &str,
        ty: &RosType,
        durability: Durability,
        depth: u32,
        publisher: Outgoing,
    ) -> Result<Publisher, Ros2Error> {
        let base = self.endpoint("MP", topic, ty, durability, depth)?;
        let gid_of = |layout| endpoint_gid(&format!("{base}{}", qos_text(durability, depth, Some(layout))));
        Ok(Publisher {
            publisher,
            topic: topic.to_owned(),
            token_topic: mangle(topic),
            gids: [gid_of(Layout::Keyed), gid_of(Layout::Compact)],
            sequence: AtomicI64::new(1),
            graph: Arc::clone(&self.graph),
            waited: AtomicBool::new(false),
        })
    }

    /// A subscription to `ty` on `topic` (any type hash).
    pub fn subscriber(&mut self, topic: &str, ty: &RosType) -> Result<Subscriber, Ros2Error> {
        self.endpoint("MS", topic, ty, Durability::Volatile, 10)?;
        let key = self.data_key(topic, ty, "*");
        let subscriber = self
            .session
            .declare_subscriber(key.clone())
            .wait()
            .map_err(|e| zenoh_error(&format!("subscriber on {key}"), e))?;
        Ok(Subscriber { subscriber, topic: topic.to_owned(), graph: Arc::clone(&self.graph) })
    }
}

/// A Zenoh publisher, or one that keeps its last message for late subscribers.
enum Outgoing {
    Plain(zenoh::pubsub::Publisher<'static>),
    Cached(zenoh_ext::AdvancedPublisher<'static>),
}

/// Publishes CDR messages with rmw_zenoh's attachment.
pub struct Publisher {
    publisher: Outgoing,
    topic: String,
    /// The topic as tokens write it.
    token_topic: String,
    /// The GID readers of each layout give this publisher (keyed, compact).
    gids: [[u8; 16]; 2],
    sequence: AtomicI64,
    graph: Arc<Graph>,
    /// Whether the first message waited for its subscribers' layout.
    waited: AtomicBool,
}

/// How long the first message on a topic waits for a matched subscriber to
/// show its attachment layout (its tokens may trail its subscription).
const LAYOUT_WAIT: Duration = Duration::from_millis(500);

impl Publisher {
    /// The GID that the graph of a reader of `layout` gives this publisher,
    /// which every message in that layout carries.
    pub fn gid(&self, layout: Layout) -> [u8; 16] {
        self.gids[usize::from(layout == Layout::Compact)]
    }

    /// The attachment layout the next message takes.
    pub fn layout(&self) -> Result<Layout, Ros2Error> {
        let graph = &self.graph;
        if graph.choice == AttachmentChoice::Auto && !self.waited.swap(true, Ordering::Relaxed) {
            let start = Instant::now();
            while start.elapsed() < LAYOUT_WAIT
                && graph.subscribers_layout(&self.token_topic).map_err(Ros2Error::Zenoh)?.is_none()
                && self.matching().unwrap_or(false)
            {
                std::thread::sleep(Duration::from_millis(5));
            }
        }
        graph.layout_for(&self.token_topic).map_err(Ros2Error::Zenoh)
    }

    /// Publishes one message.
    pub fn put(&self, cdr: Vec<u8>) -> Result<(), Ros2Error> {
        let layout = self.layout()?;
        let sequence = self.sequence.fetch_add(1, Ordering::Relaxed);
        let now = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_nanos() as i64);
        let attachment =
            Attachment { sequence, source_timestamp_ns: now, gid: self.gid(layout) }.encode(layout);
        let attachment = ZBytes::from(attachment);
        match &self.publisher {
            Outgoing::Plain(p) => p.put(cdr).attachment(attachment).wait(),
            Outgoing::Cached(p) => p.put(cdr).attachment(attachment).wait(),
        }
        .map_err(|e| zenoh_error(&format!("publishing on {}", self.topic), e))
    }

    /// Whether some subscriber matches now.
    fn matching(&self) -> Result<bool, Ros2Error> {
        let status = match &self.publisher {
            Outgoing::Plain(p) => p.matching_status().wait(),
            Outgoing::Cached(p) => p.matching_status().wait(),
        };
        status
            .map(|s| s.matching())
            .map_err(|e| zenoh_error(&format!("matching status of {}", self.topic), e))
    }

    /// Waits until some subscriber matches, up to `timeout`; false if none did.
    pub fn wait_for_subscriber(&self, timeout: Duration) -> Result<bool, Ros2Error> {
        let start = Instant::now();
        loop {
            if self.matching()? {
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
    graph: Arc<Graph>,
}

impl Subscriber {
    /// The topic.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// A sample's CDR bytes; its attachment tells its publisher's layout.
    fn open(&self, sample: &Sample) -> Vec<u8> {
        self.graph.heard(sample.attachment());
        sample.payload().to_bytes().into_owned()
    }

    /// The next message's CDR bytes, or `None` after `timeout`.
    pub fn recv_timeout(&self, timeout: Duration) -> Result<Option<Vec<u8>>, Ros2Error> {
        match self.subscriber.recv_timeout(timeout) {
            Ok(Some(sample)) => Ok(Some(self.open(&sample))),
            Ok(None) => Ok(None),
            Err(e) => Err(zenoh_error(&format!("receiving on {}", self.topic), e)),
        }
    }

    /// The next message if one is waiting.
    pub fn try_recv(&self) -> Result<Option<Vec<u8>>, Ros2Error> {
        match self.subscriber.try_recv() {
            Ok(sample) => Ok(sample.map(|s| self.open(&s))),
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

    const ATTACHMENT: Attachment =
        Attachment { sequence: 7, source_timestamp_ns: 1_700_000_000_123_456_789, gid: [0xab; 16] };

    #[test]
    fn attachments_take_either_layout_and_read_back() {
        let compact = ATTACHMENT.encode(Layout::Compact);
        assert_eq!(compact.len(), 8 + 8 + 1 + 16);
        assert_eq!(&compact[..8], &7i64.to_le_bytes());
        assert_eq!(compact[16], 16);
        let keyed = ATTACHMENT.encode(Layout::Keyed);
        // Zenoh's serializer: a string is its length (a varint) and its bytes.
        let mut expected = b"\x0fsequence_number".to_vec();
        expected.extend_from_slice(&7i64.to_le_bytes());
        expected.extend_from_slice(b"\x10source_timestamp");
        expected.extend_from_slice(&ATTACHMENT.source_timestamp_ns.to_le_bytes());
        expected.extend_from_slice(b"\x0asource_gid\x10");
        expected.extend_from_slice(&[0xab; 16]);
        assert_eq!(keyed, expected);
        assert_eq!(Attachment::decode(&compact), Ok((ATTACHMENT, Layout::Compact)));
        assert_eq!(Attachment::decode(&keyed), Ok((ATTACHMENT, Layout::Keyed)));
    }

    #[test]
    fn damaged_attachments_are_refused_with_the_reason() {
        let compact = ATTACHMENT.encode(Layout::Compact);
        let err = Attachment::decode(&compact[..20]).unwrap_err();
        assert!(matches!(err, AttachmentError::Ends { layout: "compact", len: 20, .. }), "{err}");
        assert!(err.to_string().contains("compact attachment of 20 bytes ends"), "{err}");
        let mut long = compact.clone();
        long.push(0);
        assert!(Attachment::decode(&long).unwrap_err().to_string().contains("1 bytes after its GID"));
        let mut keyed = ATTACHMENT.encode(Layout::Keyed);
        keyed[25] = b'X'; // inside "source_timestamp"
        let err = Attachment::decode(&keyed).unwrap_err();
        assert!(err.to_string().contains("where 'source_timestamp' belongs"), "{err}");
        let mut short_gid = compact;
        short_gid[16] = 8;
        assert_eq!(
            Attachment::decode(&short_gid).unwrap_err(),
            AttachmentError::GidLength { layout: "compact", len: 8 }
        );
        assert!(Attachment::decode(&short_gid).unwrap_err().to_string().contains("GID has 8 bytes"));
    }

    #[test]
    fn the_gid_is_the_xxh3_128_hash_of_the_token_low_half_first() {
        // XXH3-128 of no bytes is 0x99aa06d3014798d86001c324468d497f.
        let gid = endpoint_gid("");
        assert_eq!(&gid[..8], &0x6001c324468d497fu64.to_le_bytes());
        assert_eq!(&gid[8..], &0x99aa06d3014798d8u64.to_le_bytes());
    }

    #[test]
    fn rosout_and_parameter_events_tokens_show_the_layout() {
        let token = |topic: &str, qos: &str| {
            format!(
                "@ros2_lv/0/1f2e/0/3/MP/%/%/driver/{topic}/rcl_interfaces::msg::dds_::Log_/RIHS01_0/{qos}"
            )
        };
        let layout = |topic: &str, qos: &str| Token::parse(&token(topic, qos)).and_then(|t| t.layout());
        // Current releases write transient local (1), leaving volatile out;
        // 0.2.0–0.2.3 write volatile (2), leaving transient local out.
        assert_eq!(layout("%rosout", ":1:,1000:,:10,:,,"), Some(Layout::Compact));
        assert_eq!(layout("%rosout", "::,1000:,:10,:,,"), Some(Layout::Keyed));
        assert_eq!(layout("%parameter_events", "::,1000:,:,:,,"), Some(Layout::Compact));
        assert_eq!(layout("%parameter_events", ":2:,1000:,:,:,,"), Some(Layout::Keyed));
        assert_eq!(layout("%hand%joint_states", ":2:,10:,:,:,,"), None);
        let key = token("%rosout", "::,:,:,:,,");
        let parsed = Token::parse(&key).unwrap();
        assert_eq!((parsed.zid, parsed.kind, parsed.node), ("1f2e", "MP", "driver"));
        assert_eq!(Token::parse("@ros2_lv/0/1f2e/0/0/NN/%/%/driver").unwrap().topic, None);
        assert_eq!(Token::parse("0/hand/joint_states"), None);
    }

    #[test]
    fn auto_follows_the_subscribers_and_refuses_a_mixed_topic() {
        let graph = Graph {
            state: Mutex::new(GraphState::default()),
            own_zid: "self".into(),
            choice: AttachmentChoice::Auto,
        };
        let topic = "%hand_controller%commands";
        assert_eq!(graph.layout_for(topic), Ok(Layout::Compact));
        {
            let mut state = graph.state();
            state.layouts.insert("a".into(), Layout::Keyed);
            state.nodes.insert("a".into(), "legacy_driver".into());
        }
        // Nothing on the topic: the graph's only layout.
        assert_eq!(graph.layout_for(topic), Ok(Layout::Keyed));
        {
            let mut state = graph.state();
            state.layouts.insert("b".into(), Layout::Compact);
            state.nodes.insert("b".into(), "driver".into());
        }
        assert_eq!(graph.layout_for(topic), Ok(Layout::Compact));
        graph.state().subscribers.insert("k1".into(), (topic.into(), "a".into()));
        assert_eq!(graph.layout_for(topic), Ok(Layout::Keyed));
        graph.state().subscribers.insert("k2".into(), (topic.into(), "b".into()));
        let err = graph.layout_for(topic).unwrap_err();
        assert!(err.contains("/hand_controller/commands") && err.contains("legacy_driver"), "{err}");
        let chosen = Graph { choice: AttachmentChoice::Compact, ..graph };
        assert_eq!(chosen.layout_for(topic), Ok(Layout::Compact));
    }
}
