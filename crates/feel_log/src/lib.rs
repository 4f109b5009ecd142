//! feel's log format: one MCAP file per session, ROS 2 messages in CDR, so
//! Foxglove, the Rerun viewer and ROS 2 tools open the files.
//!
//! | topic | type | content |
//! |---|---|---|
//! | `/hand/joint_states` | `sensor_msgs/msg/JointState` | the 8 hand joints at 50 Hz, efforts = finger strain |
//! | `/table/joint_states` | `sensor_msgs/msg/JointState` | `table_x/y/z` (m), `table_yaw` (rad) at 50 Hz |
//! | `/feel/contact` | `feel_msgs/msg/Contact` | start and end of every hold window |
//! | `/feel/decision` | `feel_msgs/msg/Decision` | live exploration only: the decision state after each contact |
//! | `/robot_description` | `std_msgs/msg/String` | once: the URDF of the BH8 on its table (and the object, where the rig knows it) |
//! | `/tf_static` | `tf2_msgs/msg/TFMessage` | once: the tree's fixed joints (and where the object sits) |
//! | `/tf` | `tf2_msgs/msg/TFMessage` | the moving joints' transforms, 10 Hz by default, so 3-D viewers draw the hand |
//!
//! The `feel.session` metadata record holds the ground truth (object,
//! session), the rig and its parameters, the seed and the protocol.
//!
//! ```no_run
//! use feel_log::Recording;
//! let recording = Recording::open("recordings/box1/session-07.mcap".as_ref()).unwrap();
//! for contact in &recording.contacts {
//!     assert_eq!(contact.matrix.samples(), 50); // the paper's 50 × 5 matrix
//! }
//! ```

pub mod cdr_read;
pub mod channels;
mod error;
mod meta;
mod msgs;
mod reader;
mod recover;
pub mod scan;
pub mod schema;
pub mod watch;
mod writer;

pub use channels::{CHANNEL_NAMES, ChannelSource, Channels, ChannelsError, HoldRows, JointValue, WRIST_NAME};
pub use error::LogError;
pub use feel_perception::Matrix;

pub use meta::{FORMAT_VERSION, MetaError, SESSION_METADATA, SessionMeta, valid_label};
pub use msgs::{
    Contact, Decision, Header, JointState, StringMessage, TfMessage, Time, encode, joint_states, tf_message,
    utc_text,
};
pub use reader::{ContactWindow, FileStats, JointSeries, Recording, SeriesError, TopicStats};
pub use recover::{RecoverReport, recover};
pub use watch::{NoWatch, Watch};
pub use writer::{KeptChannel, KeptMarker, KeptMessage, SessionWriter, WriterOptions, write_kept};

/// Feel's version (the `feel` command's), written into every file.
pub const FEEL_VERSION: &str = env!("CARGO_PKG_VERSION");

/// The revision of how the reader cuts contacts from a recording (hold
/// windows, rows, channels, what is dropped and why). A model keeps the
/// contacts it was trained and tested on with this revision and feel's
/// version, and a replay uses them in place of a file's only while both are
/// this reader's: raise it with any change that would cut any file's
/// contacts or problems otherwise.
pub const CONTACT_CUT_REVISION: u32 = 1;

/// The largest input file feel reads whole (16 GiB).
pub const MAX_INPUT_BYTES: u64 = 16 << 30;

/// Reads an input file whole: only a regular file (a FIFO would block, a
/// device like `/dev/zero` never end) of at most [`MAX_INPUT_BYTES`].
pub fn read_input(path: &std::path::Path) -> std::io::Result<Vec<u8>> {
    let mut bytes = Vec::new();
    read_input_into(path, &mut bytes)?;
    Ok(bytes)
}

/// [`read_input`] into `bytes` (emptied first), whose room is reused.
fn read_input_into(path: &std::path::Path, bytes: &mut Vec<u8>) -> std::io::Result<()> {
    use std::io::{Error, ErrorKind, Read};
    let regular = |meta: &std::fs::Metadata| -> std::io::Result<()> {
        if !meta.is_file() {
            return Err(Error::new(ErrorKind::InvalidInput, "not a regular file (a folder, FIFO or device)"));
        }
        if meta.len() > MAX_INPUT_BYTES {
            return Err(Error::new(
                ErrorKind::InvalidInput,
                format!("{} bytes, more than feel reads ({MAX_INPUT_BYTES})", meta.len()),
            ));
        }
        Ok(())
    };
    // Checked before opening (opening a FIFO blocks) and again after.
    regular(&std::fs::metadata(path)?)?;
    let file = std::fs::File::open(path)?;
    let meta = file.metadata()?;
    regular(&meta)?;
    bytes.clear();
    bytes.reserve_exact(meta.len() as usize);
    file.take(MAX_INPUT_BYTES + 1).read_to_end(bytes)?;
    if bytes.len() as u64 > MAX_INPUT_BYTES {
        return Err(Error::new(
            ErrorKind::InvalidInput,
            format!("more than feel reads ({MAX_INPUT_BYTES} bytes)"),
        ));
    }
    Ok(())
}

/// An error and its causes in one line, each said once: a cause whose text
/// the line already holds (`file: No such file…`) is not repeated.
pub fn error_chain(error: &dyn std::error::Error) -> String {
    let mut text = error.to_string();
    let mut cause = error.source();
    while let Some(c) = cause {
        let part = c.to_string();
        if !text.contains(&part) {
            text.push_str(": ");
            text.push_str(&part);
        }
        cause = c.source();
    }
    text
}

/// Bytes of input files that [`with_input`] holds at once, across threads
/// (1 GiB; a larger file is read alone): readers on more threads wait for
/// each other, so memory does not grow with the thread count.
pub static INPUTS: scan::Budget = scan::Budget::new(1 << 30);

/// Reads an input file whole ([`read_input`]) within the [`INPUTS`] budget
/// and hands its bytes to `use_bytes`; the budget is given back when it
/// returns (the thread keeps the buffer, up to 4 MiB, for its next file).
pub fn with_input<T>(path: &std::path::Path, use_bytes: impl FnOnce(&[u8]) -> T) -> std::io::Result<T> {
    struct Held(u64);
    impl Drop for Held {
        fn drop(&mut self) {
            INPUTS.give(self.0);
        }
    }
    std::thread_local! {
        /// The buffer a thread's last input was read into, kept for its
        /// next: fresh pages for every file of a data set cost more in page
        /// faults than reading them does.
        static BUFFER: std::cell::Cell<Vec<u8>> = const { std::cell::Cell::new(Vec::new()) };
    }
    let size = std::fs::metadata(path)?.len();
    INPUTS.take(size);
    let _held = Held(size);
    let mut bytes = BUFFER.take();
    let read = read_input_into(path, &mut bytes).map(|()| use_bytes(&bytes));
    BUFFER.set(emptied_for_the_next_file(bytes));
    read
}

/// The most bytes a buffer a thread keeps between files may hold (the
/// input buffer, the decompression buffer): idle, it is outside the budgets
/// ([`INPUTS`], [`scan::INFLATED`]), so it is small and many threads keep
/// little.
const KEPT_BUFFER_BYTES: usize = 1 << 22;

/// `buffer` emptied for its thread's next file, or let go (an empty one in
/// its place) if it is larger than [`KEPT_BUFFER_BYTES`].
pub(crate) fn emptied_for_the_next_file(mut buffer: Vec<u8>) -> Vec<u8> {
    if buffer.capacity() > KEPT_BUFFER_BYTES {
        return Vec::new();
    }
    buffer.clear();
    buffer
}

/// The first `chars` characters of `text` (all of it if shorter): for
/// showing hashes and names read from files, which may hold any UTF-8, so
/// never cut by byte index.
pub fn prefix(text: &str, chars: usize) -> &str {
    text.char_indices().nth(chars).and_then(|(end, _)| text.get(..end)).unwrap_or(text)
}

/// Hand joint states.
pub const HAND_TOPIC: &str = "/hand/joint_states";
/// Positioning table joint states.
pub const TABLE_TOPIC: &str = "/table/joint_states";
/// Hold window markers.
pub const CONTACT_TOPIC: &str = "/feel/contact";
/// Live exploration decisions.
pub const DECISION_TOPIC: &str = "/feel/decision";
/// The URDF of the rig.
pub const ROBOT_DESCRIPTION_TOPIC: &str = "/robot_description";
/// Transforms of the rig's moving joints.
pub const TF_TOPIC: &str = "/tf";
/// Transforms of the rig's fixed joints.
pub const TF_STATIC_TOPIC: &str = "/tf_static";

/// ROS 2 type of the joint-state channels.
pub const JOINT_STATE_TYPE: &str = "sensor_msgs/msg/JointState";
/// ROS 2 type of the contact channel.
pub const CONTACT_TYPE: &str = "feel_msgs/msg/Contact";
/// ROS 2 type of the decision channel.
pub const DECISION_TYPE: &str = "feel_msgs/msg/Decision";
/// ROS 2 type of the robot description.
pub const STRING_TYPE: &str = "std_msgs/msg/String";
/// ROS 2 type of `/tf` and `/tf_static`.
pub const TF_TYPE: &str = "tf2_msgs/msg/TFMessage";

/// The BH8's hand joints, in message order: spread of fingers 1 and 2,
/// inner links of fingers 1–3, outer links of fingers 1–3 (another hand's
/// are its [`feel_rig::Hand::joints`]).
pub const HAND_JOINTS: [&str; 8] = feel_rig::bh8::JOINTS;

/// Table joints, in message order.
pub const TABLE_JOINTS: [&str; 4] = ["table_x", "table_y", "table_z", "table_yaw"];

/// The columns of a contact matrix (METHOD.md §1): finger 1, finger 2, finger 3,
/// spread (from `/hand/joint_states`), wrist yaw (from `/table/joint_states`).
pub const MATRIX_COLUMNS: [&str; 5] =
    ["bh_j12_joint", "bh_j22_joint", "bh_j32_joint", "bh_j11_joint", "table_yaw"];

#[cfg(test)]
mod tests {
    #[test]
    fn prefixes_cut_at_characters_not_bytes() {
        assert_eq!(super::prefix("0123456789abcdef", 12), "0123456789ab");
        assert_eq!(super::prefix("ab", 12), "ab");
        assert_eq!(super::prefix("ééééé", 2), "éé");
        assert_eq!(super::prefix("", 3), "");
    }

    #[test]
    fn each_input_is_read_whole_into_the_buffer_the_last_one_left() {
        let dir = tempfile::tempdir().unwrap();
        let sizes = [70_000usize, 3, 0, 70_001, 5_000_000, 12];
        for (n, &size) in sizes.iter().enumerate() {
            let path = dir.path().join(format!("{n}.bin"));
            let bytes: Vec<u8> = (0..size).map(|i| (i * 7 + n) as u8).collect();
            std::fs::write(&path, &bytes).unwrap();
            let read = super::with_input(&path, |read| read.to_vec()).unwrap();
            assert_eq!(read, bytes, "file {n} ({size} bytes)");
        }
        let missing = super::with_input(&dir.path().join("missing"), |read| read.len());
        assert!(missing.is_err());
        assert_eq!(super::INPUTS.used(), 0, "every file's budget given back");
    }
}
