//! A capture folder as `odaslive` writes it with file sinks: `ssl.json`, `sst.json` and
//! `separated.raw` (any of them may be missing).
use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::audio::{AudioDemux, AudioHop, SampleFormat};
use crate::config::OdasConfig;
use crate::error::{OdasError, Result};
use crate::message::{Message, SslMessage, SstMessage, StreamKind};
use crate::parser::parse_all;

/// Where a capture error came from.
#[derive(Debug)]
pub struct CaptureError {
    pub file: &'static str,
    pub error: OdasError,
}

/// Separated audio of a capture: `samples[(hop * channels + ch) * hop_size + k]`.
#[derive(Debug, Clone, Default)]
pub struct CaptureAudio {
    pub channels: usize,
    pub hop_size: usize,
    pub hops: usize,
    pub samples: Vec<f32>,
    /// Track id of each channel in each hop (from the SST message of the same timeStamp; 0 when
    /// the slot is empty or no SST message has that timeStamp): `track_ids[hop * channels + ch]`.
    pub track_ids: Vec<u64>,
}

impl CaptureAudio {
    pub fn frames(&self) -> usize {
        self.hops * self.hop_size
    }
}

#[derive(Debug, Default)]
pub struct Capture {
    pub ssl: Vec<SslMessage>,
    pub sst: Vec<SstMessage>,
    pub audio: Option<CaptureAudio>,
    /// Malformed messages and partial hops; the rest of each file is still read.
    pub errors: Vec<CaptureError>,
}

/// Options for reading a capture.
#[derive(Debug, Clone)]
pub struct CaptureOptions {
    pub config: OdasConfig,
    /// Channels of `separated.raw`; `None`: the number of SST slots.
    pub channels: Option<usize>,
    pub format: SampleFormat,
}

impl Default for CaptureOptions {
    fn default() -> Self {
        CaptureOptions {
            config: OdasConfig::default(),
            channels: None,
            format: SampleFormat::S16Le,
        }
    }
}

fn read_optional(path: &Path) -> Result<Option<Vec<u8>>> {
    match std::fs::read(path) {
        Ok(b) => Ok(Some(b)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(OdasError::io(format!("reading {}", path.display()), e)),
    }
}

/// Reads a capture folder. Fails only when the folder has none of the three files or a file
/// cannot be read; malformed content is reported in `Capture::errors`.
pub fn read_capture(dir: impl AsRef<Path>, opts: &CaptureOptions) -> Result<Capture> {
    let dir = dir.as_ref();
    opts.config.validate()?;
    let path = |name: &str| -> PathBuf { dir.join(name) };
    let ssl_bytes = read_optional(&path("ssl.json"))?;
    let sst_bytes = read_optional(&path("sst.json"))?;
    let raw = read_optional(&path("separated.raw"))?;
    if ssl_bytes.is_none() && sst_bytes.is_none() && raw.is_none() {
        return Err(OdasError::io(
            format!("reading capture {}", dir.display()),
            std::io::Error::new(
                std::io::ErrorKind::NotFound,
                "no ssl.json, sst.json or separated.raw",
            ),
        ));
    }
    let mut cap = Capture::default();
    let cap_bytes = opts.config.max_message_bytes;
    for (file, kind, bytes) in [
        ("ssl.json", StreamKind::Ssl, &ssl_bytes),
        ("sst.json", StreamKind::Sst, &sst_bytes),
    ] {
        let Some(bytes) = bytes else { continue };
        for ev in parse_all(kind, cap_bytes, bytes) {
            match ev {
                Ok(Message::Ssl(m)) => cap.ssl.push(m),
                Ok(Message::Sst(m)) => cap.sst.push(m),
                Err(error) => cap.errors.push(CaptureError { file, error }),
            }
        }
    }
    if let Some(raw) = raw {
        let channels = match opts
            .channels
            .or_else(|| cap.sst.first().map(|m| m.slots.len()))
        {
            Some(c) => c,
            None => {
                return Err(OdasError::Config {
                    field: "channels",
                    value: "None".into(),
                    reason: "separated.raw needs a channel count when sst.json has no message",
                })
            }
        };
        let hop_size = opts.config.hop_size as usize;
        let mut demux = AudioDemux::new(channels, hop_size, opts.format)?;
        let mut hops: Vec<AudioHop> = Vec::with_capacity(raw.len() / demux.hop_bytes() + 1);
        demux.feed(&raw, &mut hops);
        if let Some(error) = demux.finish() {
            cap.errors.push(CaptureError {
                file: "separated.raw",
                error,
            });
        }
        let by_ts: HashMap<u64, &SstMessage> = cap.sst.iter().map(|m| (m.timestamp, m)).collect();
        let mut audio = CaptureAudio {
            channels,
            hop_size,
            hops: hops.len(),
            ..Default::default()
        };
        audio.samples.reserve(hops.len() * channels * hop_size);
        audio.track_ids.reserve(hops.len() * channels);
        for hop in &hops {
            audio.samples.extend_from_slice(&hop.samples);
            let msg = by_ts.get(&hop.timestamp());
            for ch in 0..channels {
                audio
                    .track_ids
                    .push(msg.and_then(|m| m.slots.get(ch)).map_or(0, |s| s.id));
            }
        }
        cap.audio = Some(audio);
    }
    Ok(cap)
}
