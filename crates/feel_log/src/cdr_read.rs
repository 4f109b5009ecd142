//! Bounded CDR decoding of the messages feel reads, without allocating per
//! message where it matters.
//!
//! A length inside a message (a string, a sequence) is never trusted beyond
//! the bytes the message still has, so a damaged length is an error, not an
//! allocation. Joint states are read as a borrowed view: names are compared
//! in place and positions read straight from the buffer.

use thiserror::Error;

use crate::msgs::{Contact, Decision, Header, Time};

/// Why a CDR message does not decode.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum CdrError {
    /// Fewer than the encapsulation header's 4 bytes.
    #[error("{0} bytes, too short for the CDR encapsulation header")]
    NoHeader(usize),
    /// An encapsulation other than plain CDR.
    #[error("encapsulation {0:02x}{1:02x} is not plain CDR")]
    Encapsulation(u8, u8),
    /// A field runs past the message's end.
    #[error("needs {need} more bytes at offset {offset}, the message has {left}")]
    Truncated {
        /// Bytes the field needs.
        need: usize,
        /// Where it starts, from the message's first byte.
        offset: usize,
        /// Bytes the message has left.
        left: usize,
    },
    /// A `bool` that is neither 0 nor 1.
    #[error("bool of value {0}")]
    Bool(u8),
    /// A string whose last byte is not NUL.
    #[error("string without its terminating NUL")]
    NoNul,
    /// A string that is not UTF-8.
    #[error("string is not UTF-8")]
    NotUtf8,
    /// A sequence longer than the message could hold.
    #[error("sequence of {count} elements at offset {offset}, the message has {left} bytes")]
    Sequence {
        /// Elements it declares.
        count: usize,
        /// Where its length is, in the body.
        offset: usize,
        /// Bytes the message has left.
        left: usize,
    },
}

/// A cursor over one CDR message (XCDR1, plain CDR, either byte order).
/// Alignment is relative to the end of the 4-byte encapsulation header.
/// The readers a joint state's fields go through are always inlined: a call
/// returns its result through memory in pieces, and reading it back whole
/// at once stalls, several times a message.
#[derive(Clone)]
pub struct CdrReader<'a> {
    body: &'a [u8],
    at: usize,
    little: bool,
}

impl<'a> CdrReader<'a> {
    /// Reads the encapsulation header.
    pub fn new(message: &'a [u8]) -> Result<Self, CdrError> {
        if message.len() < 4 {
            return Err(CdrError::NoHeader(message.len()));
        }
        let little = match (message[0], message[1]) {
            (0, 0) => false,
            (0, 1) => true,
            (a, b) => return Err(CdrError::Encapsulation(a, b)),
        };
        Ok(CdrReader { body: &message[4..], at: 0, little })
    }

    #[inline(always)]
    fn align(&mut self, to: usize) -> Result<(), CdrError> {
        let pad = (to - self.at % to) % to;
        self.take(pad).map(|_| ())
    }

    /// True once nothing but alignment padding is left.
    pub fn at_end(&self) -> bool {
        self.body.len() - self.at < 4
    }

    #[inline(always)]
    fn take(&mut self, n: usize) -> Result<&'a [u8], CdrError> {
        let left = self.body.len() - self.at;
        if n > left {
            return Err(CdrError::Truncated { need: n, offset: self.at + 4, left });
        }
        let out = &self.body[self.at..self.at + n];
        self.at += n;
        Ok(out)
    }

    #[inline(always)]
    fn fixed<const N: usize>(&mut self) -> Result<[u8; N], CdrError> {
        self.align(N)?;
        let mut out = [0u8; N];
        out.copy_from_slice(self.take(N)?);
        if !self.little {
            out.reverse();
        }
        Ok(out)
    }

    /// A `uint8` (or `bool`, `char`).
    pub fn u8(&mut self) -> Result<u8, CdrError> {
        Ok(self.take(1)?[0])
    }

    /// A `bool`.
    pub fn bool(&mut self) -> Result<bool, CdrError> {
        match self.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            other => Err(CdrError::Bool(other)),
        }
    }

    /// An `int16`.
    pub fn i16(&mut self) -> Result<i16, CdrError> {
        Ok(i16::from_le_bytes(self.fixed()?))
    }

    /// A `uint32`.
    #[inline(always)]
    pub fn u32(&mut self) -> Result<u32, CdrError> {
        Ok(u32::from_le_bytes(self.fixed()?))
    }

    /// An `int32`.
    #[inline(always)]
    pub fn i32(&mut self) -> Result<i32, CdrError> {
        Ok(i32::from_le_bytes(self.fixed()?))
    }

    /// A `float64`.
    pub fn f64(&mut self) -> Result<f64, CdrError> {
        Ok(f64::from_le_bytes(self.fixed()?))
    }

    /// A `string`, borrowed (its terminating NUL dropped).
    pub fn str(&mut self) -> Result<&'a str, CdrError> {
        let len = self.u32()? as usize;
        let bytes = self.take(len)?;
        let bytes = match bytes.split_last() {
            Some((0, text)) => text,
            Some(_) => return Err(CdrError::NoNul),
            None => bytes,
        };
        std::str::from_utf8(bytes).map_err(|_| CdrError::NotUtf8)
    }

    /// A sequence length whose elements take at least `min_bytes` each,
    /// checked against what is left.
    #[inline(always)]
    fn count(&mut self, min_bytes: usize) -> Result<usize, CdrError> {
        let n = self.u32()? as usize;
        let left = self.body.len() - self.at;
        if n.saturating_mul(min_bytes) > left {
            return Err(CdrError::Sequence { count: n, offset: self.at, left });
        }
        Ok(n)
    }

    /// A `float64[]`, borrowed.
    #[inline(always)]
    pub fn f64_seq(&mut self) -> Result<F64Seq<'a>, CdrError> {
        let n = self.count(8)?;
        if n > 0 {
            self.align(8)?;
        }
        Ok(F64Seq { bytes: self.take(n * 8)?, little: self.little })
    }

    /// A `float64[]`, copied.
    pub fn f64_vec(&mut self) -> Result<Vec<f64>, CdrError> {
        Ok(self.f64_seq()?.iter().collect())
    }

    /// A string's bytes (its terminating NUL dropped), not yet checked to be UTF-8.
    fn raw_str(&mut self) -> Result<&'a [u8], CdrError> {
        let len = self.u32()? as usize;
        let bytes = self.take(len)?;
        match bytes.split_last() {
            Some((0, text)) => Ok(text),
            Some(_) => Err(CdrError::NoNul),
            None => Ok(bytes),
        }
    }

    /// A `string[]`, borrowed; its lengths are checked now, its UTF-8 when
    /// it is read as text.
    pub fn str_seq(&mut self) -> Result<StrSeq<'a>, CdrError> {
        let n = self.count(4)?;
        let start = self.at;
        for _ in 0..n {
            self.raw_str()?;
        }
        Ok(StrSeq {
            reader: CdrReader { body: &self.body[..self.at], at: start, little: self.little },
            raw: &self.body[start..self.at],
            len: n,
        })
    }

    /// A `builtin_interfaces/Time`.
    #[inline(always)]
    pub fn time(&mut self) -> Result<Time, CdrError> {
        Ok(Time { sec: self.i32()?, nanosec: self.u32()? })
    }
}

/// A borrowed `float64[]`.
#[derive(Debug, Clone, Copy)]
pub struct F64Seq<'a> {
    bytes: &'a [u8],
    little: bool,
}

impl<'a> F64Seq<'a> {
    /// Number of values.
    pub fn len(&self) -> usize {
        self.bytes.len() / 8
    }

    /// True if empty.
    pub fn is_empty(&self) -> bool {
        self.bytes.is_empty()
    }

    /// Value `i` (panics if out of range, as slices do).
    pub fn get(&self, i: usize) -> f64 {
        let mut b = [0u8; 8];
        b.copy_from_slice(&self.bytes[i * 8..i * 8 + 8]);
        if self.little { f64::from_le_bytes(b) } else { f64::from_be_bytes(b) }
    }

    /// Every value in order.
    pub fn iter(&self) -> impl Iterator<Item = f64> + 'a {
        let little = self.little;
        self.bytes.chunks_exact(8).map(move |c| {
            let mut b = [0u8; 8];
            b.copy_from_slice(c);
            if little { f64::from_le_bytes(b) } else { f64::from_be_bytes(b) }
        })
    }
}

/// A borrowed `string[]`, its lengths already checked.
#[derive(Clone)]
pub struct StrSeq<'a> {
    reader: CdrReader<'a>,
    /// The encoded strings as in the message (padding included), for
    /// comparing two sequences without decoding either.
    raw: &'a [u8],
    len: usize,
}

impl<'a> StrSeq<'a> {
    /// The sequence whose encoded strings are `raw`, as [`StrSeq::raw`]
    /// gave them, in the given byte order (`None` if they do not parse).
    pub fn from_raw(raw: &'a [u8], little: bool) -> Option<StrSeq<'a>> {
        let mut reader = CdrReader { body: raw, at: 0, little };
        let mut len = 0;
        // Each string takes at least its 4-byte length, and `raw` starts
        // 4-aligned in its message: the strings parse as they did there.
        while reader.at < raw.len() {
            reader.raw_str().ok()?;
            len += 1;
        }
        Some(StrSeq { reader: CdrReader { body: raw, at: 0, little }, raw, len })
    }

    /// Number of strings.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True if empty.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Every string in order (one that is not UTF-8 ends it early:
    /// [`StrSeq::all_utf8`] tells).
    pub fn iter(&self) -> impl Iterator<Item = &'a str> + 'a {
        let mut reader = self.reader.clone();
        (0..self.len).map_while(move |_| reader.str().ok())
    }

    /// True if every string is UTF-8.
    pub fn all_utf8(&self) -> bool {
        self.iter().count() == self.len
    }

    /// True if the message is little-endian.
    pub fn little_endian(&self) -> bool {
        self.reader.little
    }

    /// The encoded strings, byte for byte as in the message.
    pub fn raw(&self) -> &'a [u8] {
        self.raw
    }

    /// True if the strings are exactly `names`.
    pub fn equals<S: AsRef<str>>(&self, names: &[S]) -> bool {
        let mut reader = self.reader.clone();
        self.len == names.len()
            && names.iter().all(|name| reader.raw_str().is_ok_and(|s| s == name.as_ref().as_bytes()))
    }
}

/// A `sensor_msgs/msg/JointState`, borrowed from its message bytes.
#[derive(Clone)]
pub struct JointStateView<'a> {
    /// Header stamp.
    pub stamp: Time,
    /// Header frame.
    pub frame_id: &'a str,
    /// Joint names.
    pub names: StrSeq<'a>,
    /// Positions.
    pub position: F64Seq<'a>,
    /// Velocities (may be empty).
    pub velocity: F64Seq<'a>,
    /// Efforts (may be empty).
    pub effort: F64Seq<'a>,
}

/// The layout of a joint state: its names as encoded, and whether it
/// carries efforts. A topic's messages share one.
pub type Layout<'a> = (&'a [u8], bool);

/// The layout most of `views` share (the first seen among equally common
/// ones), or `None` if there are none: what a topic's messages are read by,
/// so one message with other names costs only itself.
pub fn common_layout<'a>(views: impl IntoIterator<Item = Layout<'a>>) -> Option<Layout<'a>> {
    let mut counts: Vec<(Layout<'a>, usize)> = Vec::new();
    for key in views {
        match counts.iter_mut().find(|(k, _)| *k == key) {
            Some((_, n)) => *n += 1,
            None => counts.push((key, 1)),
        }
    }
    let most = counts.iter().map(|(_, n)| *n).max()?;
    counts.into_iter().find(|(_, n)| *n == most).map(|(k, _)| k)
}

impl<'a> JointStateView<'a> {
    /// Its [`Layout`].
    pub fn layout(&self) -> Layout<'a> {
        (self.names.raw(), self.effort.is_empty())
    }

    /// Reads a joint state; every length is checked against the message.
    pub fn read(message: &'a [u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(message)?;
        let stamp = r.time()?;
        let frame_id = r.str()?;
        let names = r.str_seq()?;
        let position = r.f64_seq()?;
        let velocity = r.f64_seq()?;
        let effort = r.f64_seq()?;
        Ok(JointStateView { stamp, frame_id, names, position, velocity, effort })
    }
}

/// Reads one channel's joint states in turn, as [`JointStateView::read`]
/// does, without parsing again the frame id and names a message shares
/// byte for byte with the last one read (a channel's messages nearly always
/// do): their bytes are compared, and the reader goes on where the names
/// end. The view is the one a full read gives, errors included.
#[derive(Default)]
pub struct JointStateReader {
    last: Option<Shared>,
}

/// Where the frame id and names lie in the last message read in full.
struct Shared {
    /// Its encapsulation header (byte order).
    head: [u8; 4],
    /// Its bytes from the frame id to the end of the names (message
    /// offsets `12..end`).
    bytes: Vec<u8>,
    end: usize,
    /// The frame id's text, message offsets.
    frame: std::ops::Range<usize>,
    /// Start of the names' first string, message offset.
    names: usize,
    count: usize,
}

/// Bytes before the frame id: the encapsulation header and the stamp.
const BEFORE_FRAME: usize = 12;

impl JointStateReader {
    /// Reads a joint state; every length is checked against the message.
    pub fn read<'a>(&mut self, message: &'a [u8]) -> Result<JointStateView<'a>, CdrError> {
        self.read_noting_repeats(message).map(|(view, _)| view)
    }

    /// [`JointStateReader::read`], and true if the message's byte order,
    /// frame id and names are byte for byte those of the last message this
    /// reader read in full (its names are that message's, in its order).
    pub fn read_noting_repeats<'a>(
        &mut self,
        message: &'a [u8],
    ) -> Result<(JointStateView<'a>, bool), CdrError> {
        if let Some(shared) = &self.last
            && message.len() >= shared.end
            && message[..4] == shared.head
            && message[BEFORE_FRAME..shared.end] == shared.bytes[..]
        {
            let mut r = CdrReader::new(message)?;
            let stamp = r.time()?;
            // The same bytes at the same offsets: they parsed before.
            let frame_id =
                std::str::from_utf8(&message[shared.frame.clone()]).map_err(|_| CdrError::NotUtf8)?;
            let body_end = shared.end - 4;
            let names = StrSeq {
                reader: CdrReader { body: &r.body[..body_end], at: shared.names - 4, little: r.little },
                raw: &message[shared.names..shared.end],
                len: shared.count,
            };
            r.at = body_end;
            let position = r.f64_seq()?;
            let velocity = r.f64_seq()?;
            let effort = r.f64_seq()?;
            return Ok((JointStateView { stamp, frame_id, names, position, velocity, effort }, true));
        }
        let view = JointStateView::read(message)?;
        let offset = |part: &[u8]| part.as_ptr() as usize - message.as_ptr() as usize;
        let frame = offset(view.frame_id.as_bytes());
        let names = offset(view.names.raw);
        let end = names + view.names.raw.len();
        self.last = Some(Shared {
            head: [message[0], message[1], message[2], message[3]],
            bytes: message[BEFORE_FRAME..end].to_vec(),
            end,
            frame: frame..frame + view.frame_id.len(),
            names,
            count: view.names.len,
        });
        Ok((view, false))
    }
}

fn header(r: &mut CdrReader) -> Result<Header, CdrError> {
    Ok(Header { stamp: r.time()?, frame_id: r.str()?.to_owned() })
}

/// Reads a `feel_msgs/msg/Contact`.
pub fn read_contact(message: &[u8]) -> Result<Contact, CdrError> {
    let mut r = CdrReader::new(message)?;
    Ok(Contact {
        header: header(&mut r)?,
        contact_index: r.u32()?,
        location_index: r.u8()?,
        wrist_yaw_rad: r.f64()?,
        phase: r.u8()?,
        finger_stop: [r.u8()?, r.u8()?, r.u8()?],
    })
}

/// Reads a `feel_msgs/msg/Decision`.
pub fn read_decision(message: &[u8]) -> Result<Decision, CdrError> {
    let mut r = CdrReader::new(message)?;
    let mut d = Decision {
        header: header(&mut r)?,
        episode: r.u32()?,
        step: r.u32()?,
        contact_index: r.u32()?,
        location_index: r.u8()?,
        policy: r.str()?.to_owned(),
        threshold: r.f64()?,
        classes: r.str_seq()?.iter().map(str::to_owned).collect(),
        posterior: r.f64_vec()?,
        interestingness: r.f64_vec()?,
        done: r.bool()?,
        capped: r.bool()?,
        next_location: r.i16()?,
        decided_class: r.str()?.to_owned(),
        reading: String::new(),
        perception: String::new(),
        yaw_offset: 0,
    };
    // Fields added later: absent in older recordings.
    if r.at_end() {
        d.reading = "located".into();
        d.perception = "located".into();
    } else {
        d.reading = r.str()?.to_owned();
        d.perception = r.str()?.to_owned();
        d.yaw_offset = r.i16()?;
    }
    Ok(d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::{JointState, encode};

    fn joint_state() -> JointState {
        JointState {
            header: Header { stamp: Time { sec: 3, nanosec: 20 }, frame_id: "palm".into() },
            name: vec!["a".into(), "bee".into()],
            position: vec![1.5, -2.0],
            velocity: vec![],
            effort: vec![0.25, 4.0],
        }
    }

    #[test]
    fn joint_state_view_reads_what_serde_wrote() {
        let bytes = encode(&joint_state()).unwrap();
        let view = JointStateView::read(&bytes).unwrap();
        assert_eq!(view.stamp, Time { sec: 3, nanosec: 20 });
        assert_eq!(view.frame_id, "palm");
        assert!(view.names.equals(&["a", "bee"]));
        assert!(!view.names.equals(&["a", "be"]));
        assert_eq!(view.position.iter().collect::<Vec<_>>(), [1.5, -2.0]);
        assert!(view.velocity.is_empty());
        assert_eq!(view.effort.get(1), 4.0);
    }

    #[test]
    fn contact_and_decision_read_what_serde_wrote() {
        let contact = Contact {
            header: Header { stamp: Time::from_nanos(42), frame_id: String::new() },
            contact_index: 7,
            location_index: 29,
            wrist_yaw_rad: 1.25,
            phase: Contact::PHASE_END,
            finger_stop: [0, 1, 2],
        };
        assert_eq!(read_contact(&encode(&contact).unwrap()).unwrap(), contact);
        let decision = Decision {
            header: Header { stamp: Time::from_nanos(9), frame_id: String::new() },
            episode: 1,
            step: 2,
            contact_index: 3,
            location_index: 4,
            policy: "novelty".into(),
            threshold: 0.99,
            classes: vec!["box1".into(), "box2".into()],
            posterior: vec![0.25, 0.75],
            interestingness: vec![0.5; 30],
            done: true,
            capped: false,
            next_location: -1,
            decided_class: "box2".into(),
            reading: "joint-pair".into(),
            perception: "what-where".into(),
            yaw_offset: -1,
        };
        assert_eq!(read_decision(&encode(&decision).unwrap()).unwrap(), decision);
    }

    #[test]
    fn a_decision_recorded_before_the_reading_fields_reads_as_located() {
        #[derive(serde::Serialize)]
        struct Old {
            header: Header,
            episode: u32,
            step: u32,
            contact_index: u32,
            location_index: u8,
            policy: String,
            threshold: f64,
            classes: Vec<String>,
            posterior: Vec<f64>,
            interestingness: Vec<f64>,
            done: bool,
            capped: bool,
            next_location: i16,
            decided_class: String,
        }
        let old = Old {
            header: Header { stamp: Time { sec: 1, nanosec: 0 }, frame_id: String::new() },
            episode: 0,
            step: 1,
            contact_index: 0,
            location_index: 3,
            policy: "passive".into(),
            threshold: 0.5,
            classes: vec!["a".into()],
            posterior: vec![1.0],
            interestingness: vec![],
            done: true,
            capped: false,
            next_location: -1,
            decided_class: "a".into(),
        };
        let d = read_decision(&encode(&old).unwrap()).unwrap();
        assert_eq!((d.reading.as_str(), d.perception.as_str(), d.yaw_offset), ("located", "located", 0));
        assert_eq!(d.decided_class, "a");
    }

    #[test]
    fn a_damaged_length_is_an_error_not_an_allocation() {
        // A 20-byte message whose frame_id claims 0xFFFFFFF0 bytes.
        let mut bytes = vec![0, 1, 0, 0];
        bytes.extend_from_slice(&3i32.to_le_bytes());
        bytes.extend_from_slice(&0u32.to_le_bytes());
        bytes.extend_from_slice(&0xFFFF_FFF0u32.to_le_bytes());
        bytes.extend_from_slice(&[0; 4]);
        let err = JointStateView::read(&bytes).err().unwrap();
        assert!(matches!(err, CdrError::Truncated { need: 4_294_967_280, .. }), "{err}");
        assert!(err.to_string().contains("needs 4294967280 more bytes"), "{err}");
        // A sequence that claims more elements than the bytes left can hold.
        let mut good = encode(&joint_state()).unwrap();
        let at = 4 + 8 + 4 + 5 + 3; // stamp, frame_id "palm\0", padding to 4
        good[at..at + 4].copy_from_slice(&1_000_000u32.to_le_bytes());
        let err = JointStateView::read(&good).err().unwrap();
        assert!(matches!(err, CdrError::Sequence { count: 1_000_000, .. }), "{err}");
        assert!(err.to_string().contains("sequence of 1000000 elements"), "{err}");
    }

    #[test]
    fn big_endian_messages_read_too() {
        // Time(1, 2), "", [], [], [], [] in CDR_BE.
        let mut bytes = vec![0, 0, 0, 0];
        bytes.extend_from_slice(&1i32.to_be_bytes());
        bytes.extend_from_slice(&2u32.to_be_bytes());
        bytes.extend_from_slice(&1u32.to_be_bytes());
        bytes.extend_from_slice(&[0, 0, 0, 0]);
        bytes.extend_from_slice(&1u32.to_be_bytes());
        bytes.extend_from_slice(&2u32.to_be_bytes());
        bytes.extend_from_slice(b"j\0\0\0");
        bytes.extend_from_slice(&1u32.to_be_bytes());
        bytes.extend_from_slice(&0.5f64.to_be_bytes());
        bytes.extend_from_slice(&[0; 8]);
        let view = JointStateView::read(&bytes).unwrap();
        assert_eq!(view.stamp, Time { sec: 1, nanosec: 2 });
        assert!(view.names.equals(&["j"]));
        assert_eq!(view.position.get(0), 0.5);
    }

    /// Everything a view tells, to compare two readings of a message.
    fn seen(view: &Result<JointStateView<'_>, CdrError>) -> String {
        match view {
            Err(e) => format!("error {e:?}"),
            Ok(v) => {
                let names: Vec<&str> = v.names.iter().collect();
                let bits = |s: &F64Seq| s.iter().map(f64::to_bits).collect::<Vec<_>>();
                format!(
                    "{:?} {:?} {:?} {:?} {} {} {} {} {:?} {:?} {:?}",
                    v.stamp,
                    v.frame_id,
                    names,
                    v.names.raw(),
                    v.names.len(),
                    v.names.all_utf8(),
                    v.names.equals(&names),
                    v.names.little_endian(),
                    bits(&v.position),
                    bits(&v.velocity),
                    bits(&v.effort),
                )
            }
        }
    }

    #[test]
    fn joint_state_reader_reads_each_message_in_its_own_byte_order() {
        let little = encode(&joint_state()).unwrap();
        // The same bytes after a big-endian header: the names' bytes match,
        // their meaning does not.
        let mut big = little.clone();
        big[1] = 0;
        let mut reader = JointStateReader::default();
        assert_eq!(seen(&reader.read(&little)), seen(&JointStateView::read(&little)));
        assert!(reader.read(&big).is_err());
        assert_eq!(seen(&reader.read(&big)), seen(&JointStateView::read(&big)));
    }

    proptest::proptest! {
        /// The reader that skips repeated frames and names sees every
        /// message, whole, cut short or damaged, as a full read does.
        #[test]
        fn joint_state_reader_reads_as_a_full_read(
            messages in proptest::collection::vec(
                (0usize..3, 0usize..3, 0usize..4, proptest::bool::ANY, 0usize..80, proptest::option::of((0usize..32, 0u8..4))),
                1..40,
            )
        ) {
            let frames = ["palm", "", "base_link_x"];
            let names: [&[&str]; 3] = [&["j1", "j2", "j3"], &["a"], &[]];
            let mut reader = JointStateReader::default();
            for (i, (frame, name, values, efforts, cut, flip)) in messages.into_iter().enumerate() {
                let state = JointState {
                    header: Header { stamp: Time { sec: i as i32, nanosec: 7 }, frame_id: frames[frame].into() },
                    name: names[name].iter().map(|n| n.to_string()).collect(),
                    position: (0..values).map(|v| v as f64 * 0.5).collect(),
                    velocity: vec![],
                    effort: if efforts { vec![1.0; values] } else { vec![] },
                };
                let mut bytes = encode(&state).unwrap();
                if let Some((at, value)) = flip && at < bytes.len() {
                    bytes[at] = value;
                }
                // Cut a few messages short (a cut of 0..8 bytes keeps most whole).
                if cut < 8 {
                    bytes.truncate(bytes.len().saturating_sub(cut * 3));
                }
                proptest::prop_assert_eq!(seen(&reader.read(&bytes)), seen(&JointStateView::read(&bytes)));
            }
        }
    }
}
