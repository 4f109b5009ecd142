//! feel writes each message's attachment in the layout its topic's
//! subscribers read, learnt from their processes' liveliness tokens, and
//! refuses a topic whose subscribers read both. The subscribers here are
//! plain Zenoh sessions that announce themselves as rmw_zenoh nodes of either
//! release do (tests/ros2/check_rclpy.py runs the real ones).
#![allow(clippy::unwrap_used)] // test: a failure here is a test failure

use std::time::{Duration, Instant};

use feel_ros2::node::{Attachment, AttachmentChoice, JOINT_STATE, Layout, Node, ZenohOptions};
use zenoh::Wait;

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

/// A Zenoh session announcing an rmw_zenoh node of `layout`'s release with a
/// subscription to /hand/joint_states; its received attachments.
struct FakeRosNode {
    _session: zenoh::Session,
    _tokens: Vec<zenoh::liveliness::LivelinessToken>,
    received: zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
}

fn ros_node(endpoint: &str, name: &str, layout: Layout) -> FakeRosNode {
    let mut config = zenoh::Config::default();
    for (key, value) in [
        ("mode", "\"peer\"".to_owned()),
        ("connect/endpoints", format!("[\"{endpoint}\"]")),
        ("listen/endpoints", "[\"tcp/127.0.0.1:0\"]".to_owned()),
        ("scouting/multicast/enabled", "false".to_owned()),
    ] {
        config.insert_json5(key, &value).unwrap();
    }
    let session = zenoh::open(config).wait().unwrap();
    let zid = session.zid().to_string();
    let received = session
        .declare_subscriber("0/hand/joint_states/sensor_msgs::msg::dds_::JointState_/*")
        .wait()
        .unwrap();
    // /rosout is transient local: 0.2.0–0.2.3 leave their default (transient
    // local) unwritten, later releases write it (1).
    let rosout_qos = match layout {
        Layout::Keyed => "::,1000:,:10,:,,",
        Layout::Compact => ":1:,1000:,:10,:,,",
    };
    let keys = [
        format!("@ros2_lv/0/{zid}/0/0/NN/%/%/{name}"),
        format!(
            "@ros2_lv/0/{zid}/0/1/MP/%/%/{name}/%rosout/rcl_interfaces::msg::dds_::Log_/RIHS01_0/{rosout_qos}"
        ),
        format!(
            "@ros2_lv/0/{zid}/0/2/MS/%/%/{name}/%hand%joint_states/sensor_msgs::msg::dds_::JointState_/RIHS01_0/::,10:,:,:,,"
        ),
    ];
    let tokens = keys.iter().map(|k| session.liveliness().declare_token(k).wait().unwrap()).collect();
    FakeRosNode { _session: session, _tokens: tokens, received }
}

fn feel_node(endpoint: &str, attachment: AttachmentChoice) -> Node {
    let options = ZenohOptions {
        connect: vec![],
        listen: vec![endpoint.to_owned()],
        attachment,
        ..ZenohOptions::default()
    };
    Node::open(&options, "feel").unwrap()
}

fn next_attachment(node: &FakeRosNode) -> (Attachment, Layout) {
    let sample = node.received.recv_timeout(Duration::from_secs(10)).unwrap().expect("a message within 10 s");
    Attachment::decode(&sample.attachment().expect("an attachment").to_bytes()).unwrap()
}

/// Waits until the publisher's layout is `want` (tokens travel on their own).
fn until_layout(publisher: &feel_ros2::node::Publisher, want: Layout) {
    let start = Instant::now();
    while publisher.layout().unwrap() != want {
        assert!(start.elapsed() < Duration::from_secs(10), "the layout never became {want:?}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn auto_writes_what_the_subscribers_read_with_the_gid_their_graph_gives() {
    for layout in [Layout::Keyed, Layout::Compact] {
        let endpoint = format!("tcp/127.0.0.1:{}", free_port());
        let mut feel = feel_node(&endpoint, AttachmentChoice::Auto);
        let publisher = feel.publisher("/hand/joint_states", &JOINT_STATE).unwrap();
        let ros = ros_node(&endpoint, "driver", layout);
        until_layout(&publisher, layout);
        publisher.wait_for_subscriber(Duration::from_secs(10)).unwrap();
        for sequence in 1..=3 {
            publisher.put(vec![0, 1, 0, 0]).unwrap();
            let (attachment, got) = next_attachment(&ros);
            assert_eq!(got, layout);
            assert_eq!(attachment.sequence, sequence);
            assert_eq!(attachment.gid, publisher.gid(layout));
        }
        // The two releases key the same endpoint differently.
        assert_ne!(publisher.gid(Layout::Keyed), publisher.gid(Layout::Compact));
    }
}

#[test]
fn subscribers_of_both_layouts_on_one_topic_are_refused_unless_the_rig_file_chooses() {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let mut feel = feel_node(&endpoint, AttachmentChoice::Auto);
    let publisher = feel.publisher("/hand/joint_states", &JOINT_STATE).unwrap();
    let _legacy = ros_node(&endpoint, "old_driver", Layout::Keyed);
    until_layout(&publisher, Layout::Keyed);
    let _current = ros_node(&endpoint, "new_driver", Layout::Compact);
    let start = Instant::now();
    let err = loop {
        match publisher.put(vec![0, 1, 0, 0]) {
            Err(e) => break e.to_string(),
            Ok(()) => assert!(start.elapsed() < Duration::from_secs(10), "never refused"),
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(
        err.contains("/hand/joint_states") && err.contains("old_driver") && err.contains("new_driver"),
        "{err}"
    );
    assert!(err.contains("zenoh.attachment"), "{err}");

    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let mut feel = feel_node(&endpoint, AttachmentChoice::Keyed);
    let publisher = feel.publisher("/hand/joint_states", &JOINT_STATE).unwrap();
    let legacy = ros_node(&endpoint, "old_driver", Layout::Keyed);
    let _current = ros_node(&endpoint, "new_driver", Layout::Compact);
    publisher.wait_for_subscriber(Duration::from_secs(10)).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    publisher.put(vec![0, 1, 0, 0]).unwrap();
    assert_eq!(next_attachment(&legacy).1, Layout::Keyed);
}
