//! A bounded walk over an MCAP file's records that verifies every checksum
//! the file carries and keeps going past damage.
//!
//! MCAP records are length-delimited (`opcode: u8, length: u64, body`), so a
//! chunk whose contents are damaged (its CRC does not match, it does not
//! decompress, a record inside it is malformed) is skipped and reported, and
//! the walk continues with the next record. A length field that is itself
//! damaged leaves no way to the next record: the walk then searches forward
//! for the next chunk whose structure and CRC check out. No length read from
//! the file is trusted beyond what its enclosing record can hold, so a
//! damaged file never makes the reader allocate more than the file's size
//! (and one chunk's declared uncompressed size, bounded by
//! [`MAX_CHUNK_BYTES`] and [`MAX_CHUNK_RATIO`] times its compressed size).
//!
//! This is shared by feel's own reader ([`crate::Recording`]) and by the
//! rosbag2 importer, which reads MCAP files written by other tools.

use std::collections::BTreeMap;
use std::sync::Arc;

/// Largest uncompressed chunk the walk accepts (1 GiB).
pub const MAX_CHUNK_BYTES: u64 = 1 << 30;

/// How many times its compressed size a chunk may declare (beyond 1 MiB):
/// joint states compress a few times, a decompression bomb thousands.
pub const MAX_CHUNK_RATIO: u64 = 200;

/// The MCAP magic, at both ends of a file.
pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

mod op {
    pub const HEADER: u8 = 0x01;
    pub const FOOTER: u8 = 0x02;
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const STATISTICS: u8 = 0x0B;
    pub const METADATA: u8 = 0x0C;
    pub const DATA_END: u8 = 0x0F;
    /// Opcodes 0x01–0x0F are defined by the specification; 0x80 and above
    /// are private records.
    pub const LAST_DEFINED: u8 = 0x0F;
}

/// A channel and its schema, as declared in the file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelInfo {
    /// Channel id.
    pub id: u16,
    /// Topic.
    pub topic: String,
    /// Message encoding (`cdr` for ROS 2).
    pub message_encoding: String,
    /// Schema name (`sensor_msgs/msg/JointState`), empty if the channel has none.
    pub schema_name: String,
    /// Schema encoding (`ros2msg`, `ros2idl`, …).
    pub schema_encoding: String,
    /// Schema text.
    pub schema_data: Vec<u8>,
    /// Channel metadata (`offered_qos_profiles` under the ros2 profile).
    pub metadata: BTreeMap<String, String>,
}

/// One message, borrowed from the file or from its decompressed chunk.
#[derive(Debug, Clone, Copy)]
pub struct MessageRef<'a> {
    /// Its channel.
    pub channel: &'a ChannelInfo,
    /// Sequence number.
    pub sequence: u32,
    /// Log time, ns.
    pub log_time: u64,
    /// Publish time, ns.
    pub publish_time: u64,
    /// The encoded message.
    pub data: &'a [u8],
    /// How many messages the summary's statistics count on the channel, if
    /// the file has them: a hint for sizing buffers, checked against
    /// nothing.
    pub channel_messages: Option<u64>,
}

/// A metadata record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MetadataRecord {
    /// Offset of the record in the file.
    pub offset: u64,
    /// Its name.
    pub name: String,
    /// Its key–value pairs.
    pub map: BTreeMap<String, String>,
}

/// Part of a file that could not be read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Damage {
    /// Offset of the damaged record (or of where the damage starts).
    pub offset: u64,
    /// Bytes skipped because of it.
    pub skipped_bytes: u64,
    /// The log-time range a damaged chunk declared (first, last message), if
    /// its header could be read.
    pub log_times: Option<(u64, u64)>,
    /// What was wrong.
    pub reason: String,
}

/// How the file ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ending {
    /// Data end record, summary, footer and closing magic, in order.
    Finished,
    /// The file stops before its data end record (a recorder that was killed).
    Unfinished,
}

/// What a walk found besides the messages.
#[derive(Debug, Clone)]
pub struct Scan {
    /// The header record's profile (`ros2` for ROS 2 files).
    pub profile: String,
    /// The header record's library.
    pub library: String,
    /// Channels declared in the data section (and the summary), by id.
    pub channels: BTreeMap<u16, Arc<ChannelInfo>>,
    /// Metadata records, in file order.
    pub metadata: Vec<MetadataRecord>,
    /// Chunks read intact.
    pub chunks: usize,
    /// Messages visited.
    pub messages: u64,
    /// Chunk compression formats seen (`zstd`, `lz4`, or "" for none).
    pub compression: Vec<String>,
    /// Damaged parts, in file order.
    pub damage: Vec<Damage>,
    /// The data section's CRC: `Some(true)` verified, `Some(false)` it does
    /// not match, `None` the file has none (unfinished, or written without).
    pub data_crc_ok: Option<bool>,
    /// How the file ends.
    pub ending: Ending,
    /// Records of opcodes this reader does not know (private records), as
    /// (offset, opcode).
    pub unknown_records: Vec<(u64, u8)>,
    /// Messages on channels the file never declared (a damaged chunk may
    /// have held the declaration), per channel id.
    pub undeclared: BTreeMap<u16, u64>,
    /// A last record cut off by the end of the file (a writer that
    /// stopped mid-record), as (offset, bytes present).
    pub cut: Option<(u64, u64)>,
    /// Data end records inside the data section, read past (their offsets):
    /// the data section ends at the one the footer places before the
    /// summary, or, without a footer, at the one no data record follows.
    pub inner_data_ends: Vec<u64>,
}

impl Scan {
    /// True if nothing was damaged, and the data section's CRC (if any)
    /// matches.
    pub fn intact(&self) -> bool {
        self.damage.is_empty() && self.data_crc_ok != Some(false)
    }
}

/// Why a file could not be walked at all.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ScanError {
    /// It does not start like an MCAP file.
    NotMcap(String),
    /// The visitor refused a message.
    Visit(String),
}

/// A bounded little-endian cursor over one record's body.
struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Cursor<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        Cursor { bytes, at: 0 }
    }

    fn rest(&self) -> &'a [u8] {
        &self.bytes[self.at..]
    }

    #[inline(always)]
    fn take(&mut self, n: u64, what: &str) -> Result<&'a [u8], String> {
        let left = (self.bytes.len() - self.at) as u64;
        if n > left {
            return Err(format!("{what} needs {n} bytes, the record has {left} left"));
        }
        let n = n as usize;
        let out = &self.bytes[self.at..self.at + n];
        self.at += n;
        Ok(out)
    }

    #[inline(always)]
    fn array<const N: usize>(&mut self, what: &str) -> Result<[u8; N], String> {
        let mut out = [0u8; N];
        out.copy_from_slice(self.take(N as u64, what)?);
        Ok(out)
    }

    #[inline(always)]
    fn u16(&mut self, what: &str) -> Result<u16, String> {
        Ok(u16::from_le_bytes(self.array(what)?))
    }

    #[inline(always)]
    fn u32(&mut self, what: &str) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.array(what)?))
    }

    #[inline(always)]
    fn u64(&mut self, what: &str) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.array(what)?))
    }

    fn str(&mut self, what: &str) -> Result<&'a str, String> {
        let len = self.u32(what)?;
        let bytes = self.take(u64::from(len), what)?;
        std::str::from_utf8(bytes).map_err(|_| format!("{what} is not UTF-8"))
    }

    fn string(&mut self, what: &str) -> Result<String, String> {
        self.str(what).map(str::to_owned)
    }

    fn map(&mut self, what: &str) -> Result<BTreeMap<String, String>, String> {
        let len = self.u32(what)?;
        let mut inner = Cursor::new(self.take(u64::from(len), what)?);
        let mut map = BTreeMap::new();
        while inner.at < inner.bytes.len() {
            let key = inner.string(what)?;
            let value = inner.string(what)?;
            if map.insert(key.clone(), value).is_some() {
                return Err(format!("{what} has the key '{key}' twice"));
            }
        }
        Ok(map)
    }
}

/// One record's opcode, body and where it starts.
struct RawRecord<'a> {
    offset: u64,
    opcode: u8,
    body: &'a [u8],
}

/// The record at `at` in `bytes`, if its length fits.
#[inline(always)]
fn record_at(bytes: &[u8], at: usize) -> Result<RawRecord<'_>, String> {
    let left = bytes.len() - at;
    if left < 9 {
        return Err(format!("{left} bytes left, too few for a record's opcode and length"));
    }
    let opcode = bytes[at];
    let mut len = [0u8; 8];
    len.copy_from_slice(&bytes[at + 1..at + 9]);
    let len = u64::from_le_bytes(len);
    if len > (left - 9) as u64 {
        return Err(format!(
            "record of opcode 0x{opcode:02x} declares {len} bytes, {} are left in the file",
            left - 9
        ));
    }
    Ok(RawRecord { offset: at as u64, opcode, body: &bytes[at + 9..at + 9 + len as usize] })
}

#[derive(Default, Clone)]
struct SchemaInfo {
    name: String,
    encoding: String,
    data: Vec<u8>,
}

/// Channel and schema declarations as they are read.
#[derive(Default, Clone)]
struct Declarations {
    schemas: BTreeMap<u16, SchemaInfo>,
    channels: BTreeMap<u16, Arc<ChannelInfo>>,
    /// The summary's messages per channel, by channel id (summary only).
    message_counts: Vec<Option<u64>>,
}

impl Declarations {
    fn schema(&mut self, body: &[u8]) -> Result<(), String> {
        let mut c = Cursor::new(body);
        let id = c.u16("schema id")?;
        let name = c.string("schema name")?;
        let encoding = c.string("schema encoding")?;
        let len = c.u32("schema data length")?;
        let data = c.take(u64::from(len), "schema data")?.to_vec();
        if id == 0 {
            return Err("schema id 0 is reserved".into());
        }
        if let Some(known) = self.schemas.get(&id) {
            if known.name != name || known.encoding != encoding || known.data != data {
                return Err(format!("schema {id} is declared twice with different contents"));
            }
            return Ok(());
        }
        self.schemas.insert(id, SchemaInfo { name, encoding, data });
        Ok(())
    }

    fn channel(&mut self, body: &[u8]) -> Result<(), String> {
        let mut c = Cursor::new(body);
        let id = c.u16("channel id")?;
        let schema_id = c.u16("channel schema id")?;
        let topic = c.string("channel topic")?;
        let message_encoding = c.string("channel message encoding")?;
        let metadata = c.map("channel metadata")?;
        let (schema_name, schema_encoding, schema_data) = match schema_id {
            0 => (String::new(), String::new(), Vec::new()),
            s => {
                let schema = self
                    .schemas
                    .get(&s)
                    .ok_or_else(|| format!("channel {id} ({topic}) names schema {s}, never declared"))?;
                (schema.name.clone(), schema.encoding.clone(), schema.data.clone())
            }
        };
        let info =
            ChannelInfo { id, topic, message_encoding, schema_name, schema_encoding, schema_data, metadata };
        if let Some(known) = self.channels.get(&id) {
            if **known != info {
                return Err(format!("channel {id} is declared twice with different contents"));
            }
            return Ok(());
        }
        self.channels.insert(id, Arc::new(info));
        Ok(())
    }

    /// A statistics record's messages per channel.
    fn statistics(&mut self, body: &[u8]) -> Result<(), String> {
        let mut c = Cursor::new(body);
        // Message count, schema, channel, attachment, metadata and chunk
        // counts, first and last message times.
        c.take(8 + 2 + 4 + 4 + 4 + 4 + 8 + 8, "statistics counts")?;
        let len = c.u32("channel message counts length")?;
        let mut entries = Cursor::new(c.take(u64::from(len), "channel message counts")?);
        while entries.at < entries.bytes.len() {
            let id = usize::from(entries.u16("channel id")?);
            let count = entries.u64("channel message count")?;
            if self.message_counts.len() <= id {
                self.message_counts.resize(id + 1, None);
            }
            self.message_counts[id] = Some(count);
        }
        Ok(())
    }
}

/// A message record's fields.
struct MessageFields<'a> {
    channel: u16,
    sequence: u32,
    log_time: u64,
    publish_time: u64,
    data: &'a [u8],
}

#[inline(always)]
fn message_fields(body: &[u8]) -> Result<MessageFields<'_>, String> {
    let mut c = Cursor::new(body);
    Ok(MessageFields {
        channel: c.u16("message channel id")?,
        sequence: c.u32("message sequence")?,
        log_time: c.u64("message log time")?,
        publish_time: c.u64("message publish time")?,
        data: c.rest(),
    })
}

struct ChunkHeader<'a> {
    start: u64,
    end: u64,
    uncompressed_size: u64,
    uncompressed_crc: u32,
    compression: &'a str,
    records: &'a [u8],
}

fn chunk_header(body: &[u8]) -> Result<ChunkHeader<'_>, String> {
    let mut c = Cursor::new(body);
    let start = c.u64("chunk start time")?;
    let end = c.u64("chunk end time")?;
    let uncompressed_size = c.u64("chunk uncompressed size")?;
    let uncompressed_crc = c.u32("chunk CRC")?;
    let compression = c.str("chunk compression")?;
    let len = c.u64("chunk records length")?;
    let records = c.take(len, "chunk records")?;
    Ok(ChunkHeader { start, end, uncompressed_size, uncompressed_crc, compression, records })
}

/// Bytes of decompressed chunks all readers of the process hold at once, at
/// most ([`MAX_CHUNK_BYTES`]): readers on more threads wait for each other
/// rather than each holding its own, so memory does not grow with the
/// thread count.
pub static INFLATED: Budget = Budget::new(MAX_CHUNK_BYTES);

/// A number of bytes shared by threads: each takes what it needs and gives
/// it back; one that would go over waits until enough is given back.
pub struct Budget {
    limit: u64,
    used: std::sync::Mutex<u64>,
    freed: std::sync::Condvar,
}

impl Budget {
    /// A budget of `limit` bytes.
    pub const fn new(limit: u64) -> Budget {
        Budget { limit, used: std::sync::Mutex::new(0), freed: std::sync::Condvar::new() }
    }

    /// Takes `bytes` (at most the limit), waiting while others hold too much.
    pub(crate) fn take(&self, bytes: u64) {
        let bytes = bytes.min(self.limit);
        let mut used = self.used.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        while *used + bytes > self.limit {
            used = self.freed.wait(used).unwrap_or_else(std::sync::PoisonError::into_inner);
        }
        *used += bytes;
    }

    /// Gives back `bytes` taken before.
    pub(crate) fn give(&self, bytes: u64) {
        let bytes = bytes.min(self.limit);
        let mut used = self.used.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        *used = used.saturating_sub(bytes);
        self.freed.notify_all();
    }

    /// Bytes taken now.
    pub fn used(&self) -> u64 {
        *self.used.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

/// A chunk's decompressed records, and the decompressor reused for every
/// chunk. The buffer's bytes are taken from [`INFLATED`] and given back when
/// the inflater is dropped; the decompressor and the buffer (up to
/// [`crate::KEPT_BUFFER_BYTES`]) are kept for the thread's next file, whose
/// chunks are usually alike: fresh pages for every file cost more in page
/// faults than decompressing into them does.
struct Inflater {
    zstd: Option<zstd::bulk::Decompressor<'static>>,
    buffer: Vec<u8>,
    /// Bytes taken from [`INFLATED`].
    taken: u64,
}

std::thread_local! {
    static SPARE_INFLATER: std::cell::Cell<(Option<zstd::bulk::Decompressor<'static>>, Vec<u8>)> =
        const { std::cell::Cell::new((None, Vec::new())) };
}

impl Inflater {
    /// An inflater in what the thread's last one left.
    fn new() -> Inflater {
        let (zstd, buffer) = SPARE_INFLATER.take();
        Inflater { zstd, buffer, taken: 0 }
    }

    /// Makes room for a chunk of `size` bytes within the budget: a larger
    /// buffer is taken only after the one held is given back (so no reader
    /// waits while holding any), a smaller one reuses the buffer.
    fn room(&mut self, size: u64) {
        if size <= self.taken {
            return;
        }
        if (self.buffer.capacity() as u64) < size {
            self.buffer = Vec::new();
        }
        INFLATED.give(self.taken);
        INFLATED.take(size);
        self.taken = size;
    }
}

impl Drop for Inflater {
    fn drop(&mut self) {
        INFLATED.give(self.taken);
        let buffer = crate::emptied_for_the_next_file(std::mem::take(&mut self.buffer));
        SPARE_INFLATER.set((self.zstd.take(), buffer));
    }
}

/// Decompresses a chunk's records into `inflater.buffer` and checks its CRC.
fn inflate(chunk: &ChunkHeader, inflater: &mut Inflater) -> Result<(), String> {
    if chunk.uncompressed_size > MAX_CHUNK_BYTES {
        return Err(format!(
            "declares {} uncompressed bytes, more than this reader accepts ({MAX_CHUNK_BYTES})",
            chunk.uncompressed_size
        ));
    }
    let ratio_limit = (chunk.records.len() as u64).saturating_mul(MAX_CHUNK_RATIO).max(1 << 20);
    if !chunk.compression.is_empty() && chunk.uncompressed_size > ratio_limit {
        return Err(format!(
            "declares {} uncompressed bytes from {} compressed, over {MAX_CHUNK_RATIO} times: refused as a \
             decompression bomb",
            chunk.uncompressed_size,
            chunk.records.len()
        ));
    }
    inflater.room(chunk.uncompressed_size);
    let Inflater { zstd, buffer, .. } = inflater;
    let size = chunk.uncompressed_size as usize;
    buffer.clear();
    match chunk.compression {
        "" => {
            if chunk.records.len() != size {
                return Err(format!(
                    "uncompressed chunk holds {} bytes, its header says {size}",
                    chunk.records.len()
                ));
            }
            buffer.extend_from_slice(chunk.records);
        }
        "zstd" => {
            buffer.reserve_exact(size);
            let decompressor = match zstd {
                Some(d) => d,
                None => zstd.insert(
                    zstd::bulk::Decompressor::new().map_err(|e| format!("no zstd decompressor: {e}"))?,
                ),
            };
            let got = decompressor
                .decompress_to_buffer(chunk.records, buffer)
                .map_err(|e| format!("does not decompress (zstd: {e})"))?;
            if got != size {
                return Err(format!("decompresses to {got} bytes, its header says {size}"));
            }
        }
        "lz4" => {
            use std::io::Read;
            buffer.reserve_exact(size);
            let mut decoder = lz4_flex::frame::FrameDecoder::new(chunk.records);
            // One byte more than declared, to notice a chunk that is longer.
            (&mut decoder)
                .take(size as u64 + 1)
                .read_to_end(buffer)
                .map_err(|e| format!("does not decompress (lz4: {e})"))?;
            if buffer.len() != size {
                return Err(format!("decompresses to {} bytes, its header says {size}", buffer.len()));
            }
        }
        other => return Err(format!("uses compression '{other}', which this reader does not know")),
    }
    if chunk.uncompressed_crc != 0 {
        let crc = crc32fast::hash(buffer);
        if crc != chunk.uncompressed_crc {
            return Err(format!(
                "CRC mismatch: the header says {:08x}, the contents give {crc:08x}",
                chunk.uncompressed_crc
            ));
        }
    }
    Ok(())
}

/// The channel and schema records of the summary section, if the file ends
/// with a readable footer: a damaged chunk may have held the only copy in
/// the data section.
fn summary_declarations(bytes: &[u8]) -> Declarations {
    let mut declarations = Declarations::default();
    let n = bytes.len();
    // Footer record (1 + 8 + 20 bytes) then the magic.
    if n < 8 + 29 + 8 || &bytes[n - 8..] != MAGIC || bytes[n - 37] != op::FOOTER {
        return declarations;
    }
    let mut c = Cursor::new(&bytes[n - 28..n - 8]);
    let Ok(summary_start) = c.u64("summary start") else { return declarations };
    if summary_start == 0 || summary_start >= (n - 37) as u64 {
        return declarations;
    }
    let mut at = summary_start as usize;
    while at < n - 37 {
        let Ok(record) = record_at(&bytes[..n - 37], at) else { break };
        // Failures here are ignored: the data section's copies rule.
        let _ = match record.opcode {
            op::SCHEMA => declarations.schema(record.body),
            op::CHANNEL => declarations.channel(record.body),
            op::STATISTICS => declarations.statistics(record.body),
            _ => Ok(()),
        };
        at += 9 + record.body.len();
    }
    declarations
}

/// Where the data section's own data end record starts, as the footer
/// places it: just before the summary, or just before the footer if there
/// is no summary. `None` without a readable footer.
fn data_end_at(bytes: &[u8]) -> Option<usize> {
    const DATA_END_RECORD: usize = 1 + 8 + 4;
    let n = bytes.len();
    if n < 8 + 29 + 8 || &bytes[n - 8..] != MAGIC || bytes[n - 37] != op::FOOTER {
        return None;
    }
    let summary_start = Cursor::new(&bytes[n - 28..n - 8]).u64("summary start").ok()?;
    let end = if summary_start == 0 { (n - 37) as u64 } else { summary_start };
    usize::try_from(end).ok()?.checked_sub(DATA_END_RECORD)
}

/// The metadata records of a file whose every record is whole, found by
/// stepping from record to record without opening a chunk; `None` at the
/// first record that does not check out (the full [`scan`] says what).
pub fn metadata_only(bytes: &[u8]) -> Option<Vec<MetadataRecord>> {
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return None;
    }
    let mut at = MAGIC.len();
    let mut found = Vec::new();
    loop {
        let record = record_at(bytes, at).ok()?;
        match record.opcode {
            op::METADATA => {
                let mut c = Cursor::new(record.body);
                let name = c.string("metadata name").ok()?;
                let map = c.map("metadata").ok()?;
                found.push(MetadataRecord { offset: record.offset, name, map });
            }
            op::DATA_END => return Some(found),
            op::FOOTER => return None,
            _ => {}
        }
        at += 9 + record.body.len();
    }
}

/// Hands a message to `visit` if its channel is declared (in the data
/// section so far, or in the summary), else counts it as undeclared.
/// Inlined: a call would pass the fields through memory in pieces that the
/// next reads cannot take whole, stalling every message.
#[inline(always)]
fn deliver(
    from_summary: &Declarations,
    declarations: &Declarations,
    scan: &mut Scan,
    visit: &mut dyn FnMut(MessageRef<'_>) -> Result<(), String>,
    m: MessageFields,
) -> Result<(), ScanError> {
    match declarations.channels.get(&m.channel).or_else(|| from_summary.channels.get(&m.channel)) {
        Some(channel) => {
            scan.messages += 1;
            let (sequence, log_time, publish_time, data) = (m.sequence, m.log_time, m.publish_time, m.data);
            let channel_messages = from_summary.message_counts.get(usize::from(m.channel)).copied().flatten();
            visit(MessageRef { channel, sequence, log_time, publish_time, data, channel_messages })
                .map_err(ScanError::Visit)
        }
        None => {
            *scan.undeclared.entry(m.channel).or_default() += 1;
            Ok(())
        }
    }
}

/// Walks `bytes`, calling `visit` for every message of every intact chunk
/// (and every message outside chunks), in file order.
///
/// Long for a reason: one loop over the file's records whose state (the
/// offset, the declarations so far, the inflater's buffer, the summary's
/// declarations) every arm shares; each arm is a few lines.
pub fn scan(
    bytes: &[u8],
    visit: &mut dyn FnMut(MessageRef<'_>) -> Result<(), String>,
) -> Result<Scan, ScanError> {
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return Err(ScanError::NotMcap(if bytes.is_empty() {
            "the file is empty".into()
        } else {
            "it does not start with the MCAP magic bytes".into()
        }));
    }
    let mut at = MAGIC.len();
    let header = record_at(bytes, at).map_err(ScanError::NotMcap)?;
    if header.opcode != op::HEADER {
        return Err(ScanError::NotMcap(format!(
            "the first record has opcode 0x{:02x}, not a header",
            header.opcode
        )));
    }
    let mut c = Cursor::new(header.body);
    let profile = c.string("header profile").map_err(ScanError::NotMcap)?;
    let library = c.string("header library").map_err(ScanError::NotMcap)?;
    at += 9 + header.body.len();

    let mut from_summary = summary_declarations(bytes);
    let mut declarations = Declarations::default();
    let mut scan = Scan {
        profile,
        library,
        channels: BTreeMap::new(),
        metadata: Vec::new(),
        chunks: 0,
        messages: 0,
        compression: Vec::new(),
        damage: Vec::new(),
        data_crc_ok: None,
        ending: Ending::Unfinished,
        unknown_records: Vec::new(),
        undeclared: BTreeMap::new(),
        cut: None,
        inner_data_ends: Vec::new(),
    };
    let data_end = data_end_at(bytes);
    let mut inflater = Inflater::new();
    while at < bytes.len() {
        let record = match record_at(bytes, at) {
            Ok(r) => r,
            Err(reason) => {
                // The length cannot be trusted: look for the next chunk that checks out.
                match resync(bytes, at + 1, &mut inflater) {
                    Some(next) => {
                        scan.damage.push(Damage {
                            offset: at as u64,
                            skipped_bytes: (next - at) as u64,
                            log_times: None,
                            reason: format!("{reason}; skipped to the next intact chunk"),
                        });
                        at = next;
                        continue;
                    }
                    None => {
                        // A file cut off mid-record is a recorder that stopped;
                        // anything else is damage.
                        let tail = (bytes.len() - at) as u64;
                        let cut = bytes.len() - at < 9 || looks_like_a_cut_record(bytes, at);
                        if cut {
                            scan.cut = Some((at as u64, tail));
                        } else {
                            scan.damage.push(Damage {
                                offset: at as u64,
                                skipped_bytes: tail,
                                log_times: None,
                                reason: format!("{reason}; nothing readable follows"),
                            });
                        }
                        break;
                    }
                }
            }
        };
        let next = at + 9 + record.body.len();
        match record.opcode {
            op::SCHEMA => {
                if let Err(reason) = declarations.schema(record.body) {
                    scan.damage.push(Damage::record(&record, reason));
                }
            }
            op::CHANNEL => {
                if let Err(reason) = declarations.channel(record.body) {
                    scan.damage.push(Damage::record(&record, reason));
                }
            }
            op::MESSAGE => match message_fields(record.body) {
                Ok(fields) => deliver(&from_summary, &declarations, &mut scan, visit, fields)?,
                Err(reason) => scan.damage.push(Damage::record(&record, reason)),
            },
            op::CHUNK => match read_chunk(&record, &mut inflater, &mut declarations) {
                Ok(compression) => {
                    if !scan.compression.iter().any(|c| c == compression) {
                        scan.compression.push(compression.to_owned());
                    }
                    // Every record inside was checked by read_chunk.
                    let buffer = &inflater.buffer;
                    let mut inner = 0;
                    while inner < buffer.len() {
                        let Ok(r) = record_at(buffer, inner) else { break };
                        if r.opcode == op::MESSAGE
                            && let Ok(fields) = message_fields(r.body)
                        {
                            deliver(&from_summary, &declarations, &mut scan, visit, fields)?;
                        }
                        inner += 9 + r.body.len();
                    }
                    scan.chunks += 1;
                }
                Err(fault) => scan.damage.push(Damage {
                    offset: record.offset,
                    skipped_bytes: (next - at) as u64,
                    log_times: fault.log_times,
                    reason: format!("chunk {}", fault.reason),
                }),
            },
            op::METADATA => {
                let mut c = Cursor::new(record.body);
                match c.string("metadata name").and_then(|name| Ok((name, c.map("metadata")?))) {
                    Ok((name, map)) => {
                        scan.metadata.push(MetadataRecord { offset: record.offset, name, map })
                    }
                    Err(reason) => {
                        scan.damage.push(Damage::record(&record, format!("metadata record: {reason}")))
                    }
                }
            }
            op::DATA_END
                if match data_end {
                    Some(end) => at < end,
                    // No footer: data records after it say it did not end the data.
                    None => bytes.get(next).is_some_and(|&o| matches!(o, op::CHUNK | op::MESSAGE)),
                } =>
            {
                scan.inner_data_ends.push(at as u64);
            }
            op::DATA_END => {
                let saved = Cursor::new(record.body).u32("data section CRC").unwrap_or(0);
                if saved != 0 {
                    scan.data_crc_ok = Some(crc32fast::hash(&bytes[..at]) == saved);
                }
                scan.ending = summary_and_footer(bytes, next);
                break;
            }
            op::FOOTER => {
                scan.damage.push(Damage::record(&record, "a footer before the data end record".into()));
                break;
            }
            // Message indexes, attachments and their kin: nothing to read here.
            opcode if opcode <= op::LAST_DEFINED && opcode != 0 => {}
            opcode => scan.unknown_records.push((record.offset, opcode)),
        }
        at = next;
    }
    for (id, channel) in declarations.channels {
        scan.channels.insert(id, channel);
    }
    for (id, channel) in std::mem::take(&mut from_summary.channels) {
        scan.channels.entry(id).or_insert(channel);
    }
    Ok(scan)
}

impl Damage {
    fn record(record: &RawRecord, reason: String) -> Damage {
        Damage { offset: record.offset, skipped_bytes: 9 + record.body.len() as u64, log_times: None, reason }
    }
}

/// What was wrong with a chunk, and the log-time range its header declared.
struct ChunkFault {
    reason: String,
    log_times: Option<(u64, u64)>,
}

/// Reads a chunk record into `inflater`, checking its CRC and every record
/// inside; declarations inside are added. Returns the compression.
fn read_chunk<'a>(
    record: &RawRecord<'a>,
    inflater: &mut Inflater,
    declarations: &mut Declarations,
) -> Result<&'a str, ChunkFault> {
    let chunk = chunk_header(record.body)
        .map_err(|e| ChunkFault { reason: format!("header: {e}"), log_times: None })?;
    let log_times = Some((chunk.start, chunk.end));
    let fault = |reason: String| ChunkFault { reason, log_times };
    inflate(&chunk, inflater).map_err(fault)?;
    // Check the whole chunk before any of it is used: a chunk is read
    // entirely or not at all.
    let buffer = &inflater.buffer;
    let mut staged: Option<Declarations> = None;
    let mut at = 0;
    while at < buffer.len() {
        let r = record_at(buffer, at).map_err(|e| fault(format!("inner record at {at}: {e}")))?;
        let checked = match r.opcode {
            op::SCHEMA => staged.get_or_insert_with(|| declarations.clone()).schema(r.body),
            op::CHANNEL => staged.get_or_insert_with(|| declarations.clone()).channel(r.body),
            op::MESSAGE => message_fields(r.body).map(|_| ()),
            other => Err(format!("a record of opcode 0x{other:02x}, which a chunk may not hold")),
        };
        checked.map_err(|e| fault(format!("inner record at {at}: {e}")))?;
        at += 9 + r.body.len();
    }
    if let Some(staged) = staged {
        *declarations = staged;
    }
    Ok(chunk.compression)
}

/// After the data end record: summary records, then a footer, then the magic.
fn summary_and_footer(bytes: &[u8], mut at: usize) -> Ending {
    while at < bytes.len() {
        let Ok(record) = record_at(bytes, at) else { return Ending::Unfinished };
        at += 9 + record.body.len();
        if record.opcode == op::FOOTER {
            return if &bytes[at..] == MAGIC { Ending::Finished } else { Ending::Unfinished };
        }
    }
    Ending::Unfinished
}

/// A record whose length runs past the end of the file, and whose opcode is
/// one a writer emits: a recorder that stopped mid-write, not damage.
fn looks_like_a_cut_record(bytes: &[u8], at: usize) -> bool {
    matches!(bytes[at], op::CHUNK | op::MESSAGE | op::CHANNEL | op::SCHEMA | op::METADATA | 0x07..=0x0F)
}

/// The offset of the next chunk after `from` whose header, length and CRC
/// all check out.
fn resync(bytes: &[u8], from: usize, inflater: &mut Inflater) -> Option<usize> {
    let mut at = from;
    while at + 9 <= bytes.len() {
        let found = bytes[at..].iter().position(|&b| b == op::CHUNK)?;
        at += found;
        if let Ok(record) = record_at(bytes, at)
            && let Ok(chunk) = chunk_header(record.body)
            && chunk.uncompressed_crc != 0
            && inflate(&chunk, inflater).is_ok()
        {
            return Some(at);
        }
        at += 1;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_budget_makes_a_second_reader_wait_until_the_first_gives_back() {
        use std::sync::atomic::{AtomicBool, Ordering};
        static BUDGET: Budget = Budget::new(100);
        static TAKEN: AtomicBool = AtomicBool::new(false);
        BUDGET.take(80);
        let second = std::thread::spawn(|| {
            BUDGET.take(50);
            TAKEN.store(true, Ordering::SeqCst);
            BUDGET.give(50);
        });
        std::thread::sleep(std::time::Duration::from_millis(100));
        assert!(!TAKEN.load(Ordering::SeqCst), "80 + 50 bytes held at once of a budget of 100");
        BUDGET.give(80);
        second.join().unwrap();
        assert!(TAKEN.load(Ordering::SeqCst));
        assert_eq!(BUDGET.used(), 0);
        // More than the whole budget is taken as the whole budget.
        BUDGET.take(1000);
        assert_eq!(BUDGET.used(), 100);
        BUDGET.give(1000);
        assert_eq!(BUDGET.used(), 0);
    }

    #[test]
    fn cursor_never_reads_past_the_record() {
        // A string that claims 0xFFFFFFF0 bytes in a 20-byte record.
        let mut body = 0xFFFF_FFF0u32.to_le_bytes().to_vec();
        body.extend_from_slice(&[0; 16]);
        let err = Cursor::new(&body).str("name").unwrap_err();
        assert!(err.contains("4294967280 bytes") && err.contains("16 left"), "{err}");
    }

    #[test]
    fn a_record_longer_than_the_file_is_refused() {
        let mut bytes = vec![op::CHUNK];
        bytes.extend_from_slice(&u64::MAX.to_le_bytes());
        bytes.extend_from_slice(&[0; 10]);
        let err = record_at(&bytes, 0).err().unwrap();
        assert!(err.contains("declares 18446744073709551615 bytes, 10 are left"), "{err}");
    }

    #[test]
    fn not_mcap_is_said() {
        let err = scan(b"hello", &mut |_| Ok(())).unwrap_err();
        assert!(matches!(err, ScanError::NotMcap(r) if r.contains("magic")));
        assert!(
            matches!(scan(b"", &mut |_| Ok(())).unwrap_err(), ScanError::NotMcap(r) if r.contains("empty"))
        );
    }
}
