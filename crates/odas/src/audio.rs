//! Separated (or postfiltered) audio: headerless interleaved PCM, one channel per SST slot, one hop
//! per ODAS write. Demultiplexed into per-slot float32 hops stamped with their hop index, then
//! joined with the SST message of the same hop so that audio follows the track id, not the slot.
use std::collections::{BTreeMap, VecDeque};

use crate::error::{OdasError, Result};

/// PCM sample format of an ODAS audio sink (`nBits` 16 or 32, signed little-endian).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleFormat {
    S16Le,
    S32Le,
}

impl SampleFormat {
    pub fn bytes(self) -> usize {
        match self {
            SampleFormat::S16Le => 2,
            SampleFormat::S32Le => 4,
        }
    }

    /// From an ODAS `nBits` value.
    pub fn from_bits(bits: u32) -> Result<Self> {
        match bits {
            16 => Ok(SampleFormat::S16Le),
            32 => Ok(SampleFormat::S32Le),
            _ => Err(OdasError::Config {
                field: "sample_bits",
                value: bits.to_string(),
                reason: "must be 16 or 32",
            }),
        }
    }
}

/// One hop of demultiplexed audio: `samples[ch * hop_size + k]`, float32 in [-1, 1).
#[derive(Debug, Clone, PartialEq)]
pub struct AudioHop {
    /// 0-based hop index on this connection; ODAS `timeStamp` = hop_index + 1.
    pub hop_index: u64,
    pub channels: usize,
    pub hop_size: usize,
    pub samples: Vec<f32>,
}

impl AudioHop {
    /// The SST/SSL `timeStamp` this hop pairs with.
    pub fn timestamp(&self) -> u64 {
        self.hop_index + 1
    }

    /// The samples of one channel (= one SST slot).
    pub fn channel(&self, ch: usize) -> &[f32] {
        &self.samples[ch * self.hop_size..(ch + 1) * self.hop_size]
    }
}

/// Incremental demultiplexer: bytes in any chunking, whole hops out.
#[derive(Debug)]
pub struct AudioDemux {
    channels: usize,
    hop_size: usize,
    format: SampleFormat,
    pending: Vec<u8>,
    next_hop: u64,
    bytes: u64,
}

impl AudioDemux {
    pub fn new(channels: usize, hop_size: usize, format: SampleFormat) -> Result<Self> {
        if channels == 0 || channels > 1024 {
            return Err(OdasError::Config {
                field: "channels",
                value: channels.to_string(),
                reason: "must be 1..=1024",
            });
        }
        if hop_size == 0 || hop_size > 1 << 16 {
            return Err(OdasError::Config {
                field: "hop_size",
                value: hop_size.to_string(),
                reason: "must be 1..=65536",
            });
        }
        Ok(AudioDemux {
            channels,
            hop_size,
            format,
            pending: Vec::new(),
            next_hop: 0,
            bytes: 0,
        })
    }

    /// Bytes in one hop (all channels).
    pub fn hop_bytes(&self) -> usize {
        self.channels * self.hop_size * self.format.bytes()
    }

    pub fn hops(&self) -> u64 {
        self.next_hop
    }

    /// Feeds one chunk; every completed hop is appended to `out`.
    pub fn feed(&mut self, data: &[u8], out: &mut Vec<AudioHop>) {
        self.bytes += data.len() as u64;
        let hb = self.hop_bytes();
        let mut data = data;
        if !self.pending.is_empty() {
            let need = hb - self.pending.len();
            let take = need.min(data.len());
            self.pending.extend_from_slice(&data[..take]);
            data = &data[take..];
            if self.pending.len() < hb {
                return;
            }
            let hop = std::mem::take(&mut self.pending);
            out.push(self.decode(&hop));
        }
        let mut chunks = data.chunks_exact(hb);
        for c in &mut chunks {
            out.push(self.decode(c));
        }
        self.pending.extend_from_slice(chunks.remainder());
    }

    /// Ends the stream; a partial hop left over is an error (its bytes are dropped).
    pub fn finish(&mut self) -> Option<OdasError> {
        let left = self.pending.len();
        self.pending.clear();
        (left > 0).then(|| OdasError::Audio {
            offset: self.bytes - left as u64,
            reason: format!(
                "stream ended inside hop {} ({left} of {} bytes)",
                self.next_hop,
                self.hop_bytes()
            ),
        })
    }

    fn decode(&mut self, hop: &[u8]) -> AudioHop {
        let (c, n) = (self.channels, self.hop_size);
        let mut samples = vec![0f32; c * n];
        match self.format {
            SampleFormat::S16Le => {
                for (f, frame) in hop.chunks_exact(2 * c).enumerate() {
                    for ch in 0..c {
                        let v = i16::from_le_bytes([frame[2 * ch], frame[2 * ch + 1]]);
                        samples[ch * n + f] = v as f32 * (1.0 / 32768.0);
                    }
                }
            }
            SampleFormat::S32Le => {
                for (f, frame) in hop.chunks_exact(4 * c).enumerate() {
                    for ch in 0..c {
                        let b = &frame[4 * ch..4 * ch + 4];
                        let v = i32::from_le_bytes([b[0], b[1], b[2], b[3]]);
                        samples[ch * n + f] = (v as f64 * (1.0 / 2147483648.0)) as f32;
                    }
                }
            }
        }
        let hop = AudioHop {
            hop_index: self.next_hop,
            channels: c,
            hop_size: n,
            samples,
        };
        self.next_hop += 1;
        hop
    }
}

/// An audio hop with the track id of each channel, taken from the SST message of the same hop
/// (`None` when that SST message never arrived within the join window).
#[derive(Debug, Clone, PartialEq)]
pub struct TrackAudio {
    pub hop: AudioHop,
    pub track_ids: Option<Vec<u64>>,
}

impl TrackAudio {
    /// The samples of track `id` in this hop, wherever its slot is.
    pub fn track(&self, id: u64) -> Option<&[f32]> {
        let ids = self.track_ids.as_ref()?;
        let ch = ids.iter().position(|&t| t == id && id != 0)?;
        (ch < self.hop.channels).then(|| self.hop.channel(ch))
    }
}

/// Joins audio hops with SST slot ids by `timeStamp`. The two arrive on different sockets, in
/// either order; at most `window` audio hops wait for their SST message, and the slot ids of the
/// last `max(8 * window, 8192)` SST messages are kept for audio that lags behind.
///
/// Connections matter because hop indices restart on every audio connection: each audio
/// connection is paired with the newest SST connection (newer than the previous audio
/// connection's partner) whose first `timeStamp` is within 250 hops of the audio's first hop, and
/// takes ids only from that SST connection or later ones. So after an ODAS restart the new audio
/// never takes the old run's ids (it waits for the new SST connection), and audio that reconnects
/// without a restart (its hop count starts over while SST goes on) is released unmatched instead
/// of with another hop's ids.
#[derive(Debug)]
pub struct TrackJoiner {
    window: usize,
    /// timeStamp -> (SST connection, slot ids).
    ids: BTreeMap<u64, (u64, Vec<u64>)>,
    latest_sst: Option<u64>,
    /// First timeStamp of each SST connection seen.
    sst_first: BTreeMap<u64, u64>,
    /// Audio connection -> (its first timeStamp, its partner SST connection once known).
    partners: BTreeMap<u64, (u64, Option<u64>)>,
    last_partner: Option<u64>,
    last_audio_conn: Option<u64>,
    /// Waiting hops with the connection they came on.
    pending: VecDeque<(u64, AudioHop)>,
}

/// How far apart the first timeStamps of an audio and an SST connection of one ODAS run may be.
const PAIRING_GAP: u64 = 250;

impl TrackJoiner {
    pub fn new(window: usize) -> Self {
        TrackJoiner {
            window: window.max(1),
            ids: BTreeMap::new(),
            latest_sst: None,
            sst_first: BTreeMap::new(),
            partners: BTreeMap::new(),
            last_partner: None,
            last_audio_conn: None,
            pending: VecDeque::new(),
        }
    }

    /// Forget the stored SST ids (done by `push_sst` when timestamps go back: ODAS restarted).
    pub fn reset_sst(&mut self) {
        self.ids.clear();
        self.latest_sst = None;
    }

    /// Records the slot ids of one SST message (SST connection 0) and releases the audio it completes.
    pub fn push_sst(&mut self, timestamp: u64, ids: Vec<u64>, out: &mut Vec<TrackAudio>) {
        self.push_sst_from(0, timestamp, ids, out);
    }

    /// [`push_sst`](Self::push_sst) for a message that came on SST connection `conn`.
    pub fn push_sst_from(
        &mut self,
        conn: u64,
        timestamp: u64,
        ids: Vec<u64>,
        out: &mut Vec<TrackAudio>,
    ) {
        if self.latest_sst.is_some_and(|l| timestamp <= l) {
            // Timestamps went back: ODAS restarted, the stored ids belong to the previous run.
            self.reset_sst();
        }
        self.sst_first.entry(conn).or_insert(timestamp);
        while self.sst_first.len() > 64 {
            self.sst_first.pop_first();
        }
        self.ids.insert(timestamp, (conn, ids));
        while self.ids.len() > (8 * self.window).max(8192) {
            self.ids.pop_first();
        }
        self.latest_sst = Some(self.latest_sst.map_or(timestamp, |t| t.max(timestamp)));
        self.drain(out);
    }

    /// Adds one audio hop (audio connection 0): released as soon as its SST message is known (in
    /// hop order); held otherwise, and released unmatched once a later SST message shows its own
    /// will not come, or when more than `window` hops wait.
    pub fn push_audio(&mut self, hop: AudioHop, out: &mut Vec<TrackAudio>) {
        self.push_audio_from(0, hop, out);
    }

    /// [`push_audio`](Self::push_audio) for a hop that came on audio connection `conn`.
    pub fn push_audio_from(&mut self, conn: u64, hop: AudioHop, out: &mut Vec<TrackAudio>) {
        if self.last_audio_conn != Some(conn) {
            self.last_audio_conn = Some(conn);
            self.partners.entry(conn).or_insert((hop.timestamp(), None));
        }
        self.pending.push_back((conn, hop));
        self.drain(out);
        while self.pending.len() > self.window {
            let (c, hop) = self.pending.pop_front().unwrap();
            let track_ids = self.lookup(c, hop.timestamp());
            out.push(TrackAudio { track_ids, hop });
        }
        self.prune();
    }

    /// How many hops of connection `conn` are waiting for their SST message.
    pub fn pending_from(&self, conn: u64) -> usize {
        self.pending.iter().filter(|(c, _)| *c == conn).count()
    }

    /// Releases the waiting hops of connection `conn` (it ended), matched where possible.
    pub fn flush_from(&mut self, conn: u64, out: &mut Vec<TrackAudio>) {
        let (mine, rest): (VecDeque<_>, VecDeque<_>) =
            self.pending.drain(..).partition(|(c, _)| *c == conn);
        self.pending = rest;
        for (c, hop) in mine {
            let track_ids = self.lookup(c, hop.timestamp());
            out.push(TrackAudio { hop, track_ids });
        }
        self.prune();
    }

    /// Releases everything held (end of stream).
    pub fn flush(&mut self, out: &mut Vec<TrackAudio>) {
        while let Some((c, hop)) = self.pending.pop_front() {
            let track_ids = self.lookup(c, hop.timestamp());
            out.push(TrackAudio { hop, track_ids });
        }
        self.prune();
    }

    /// The partner SST connection of audio connection `conn`, pairing it if possible now.
    fn partner(&mut self, conn: u64) -> Option<u64> {
        let (first, partner) = *self.partners.get(&conn)?;
        if partner.is_some() {
            return partner;
        }
        let found = self
            .sst_first
            .iter()
            .rev()
            .find(|(s, f)| {
                self.last_partner.map_or(true, |p| **s > p) && f.abs_diff(first) <= PAIRING_GAP
            })
            .map(|(s, _)| *s);
        if let Some(s) = found {
            self.partners.insert(conn, (first, Some(s)));
            self.last_partner = Some(s);
        }
        found
    }

    /// The slot ids for a hop of audio connection `conn` at `ts`, if known and from its partner.
    fn lookup(&mut self, conn: u64, ts: u64) -> Option<Vec<u64>> {
        let p = self.partner(conn)?;
        self.ids
            .get(&ts)
            .filter(|(s, _)| *s >= p)
            .map(|(_, ids)| ids.clone())
    }

    fn drain(&mut self, out: &mut Vec<TrackAudio>) {
        while let Some(&(conn, ref front)) = self.pending.front() {
            let ts = front.timestamp();
            let Some(p) = self.partner(conn) else { break };
            let ids = self
                .ids
                .get(&ts)
                .filter(|(s, _)| *s >= p)
                .map(|(_, ids)| ids.clone());
            // Unmatched, it waits unless the SST side has already passed its hop with a gap. A hop
            // older than every stored SST message waits too.
            let first = self.ids.first_key_value().map(|(k, _)| *k);
            if ids.is_none()
                && (self.latest_sst.map_or(true, |l| ts > l) || first.map_or(true, |f| ts < f))
            {
                break;
            }
            let (_, hop) = self.pending.pop_front().unwrap();
            out.push(TrackAudio {
                hop,
                track_ids: ids,
            });
        }
    }

    /// Forgets audio connections that have nothing waiting and are not the current one.
    fn prune(&mut self) {
        if self.partners.len() > 8 {
            let keep: Vec<u64> = self
                .pending
                .iter()
                .map(|(c, _)| *c)
                .chain(self.last_audio_conn)
                .collect();
            self.partners.retain(|c, _| keep.contains(c));
        }
    }
}
