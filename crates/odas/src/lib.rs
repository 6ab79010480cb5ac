//! ODAS link: everything AcousticDiffusion receives from ODAS.
//!
//! * [`StreamParser`]: incremental SSL/SST parser (bytes in any chunking -> typed messages or error
//!   events with byte offsets, bounded memory);
//! * [`OdasConfig`]: time base (t = timeStamp * hop / fs), array-to-base extrinsic, flags;
//! * [`AudioDemux`] and [`TrackJoiner`]: separated audio to per-slot float32 hops that follow the
//!   SST track id;
//! * [`Listener`]: the TCP server ODAS connects to (ODAS is the client);
//! * [`read_capture`]: a folder of ODAS file-sink output.
pub mod audio;
pub mod capture;
pub mod config;
pub mod error;
pub mod listener;
pub mod message;
pub mod parser;

pub use audio::{AudioDemux, AudioHop, SampleFormat, TrackAudio, TrackJoiner};
pub use capture::{read_capture, Capture, CaptureAudio, CaptureError, CaptureOptions};
pub use config::{Extrinsic, OdasConfig};
pub use error::{OdasError, Result};
pub use listener::{LinkEvent, Listener, ListenerConfig, Stream, StreamStatus};
pub use message::{
    accepted, BaseFrame, Bearing, Message, Pot, Slot, SslMessage, SstMessage, StreamKind,
};
pub use parser::{parse_all, ParseEvent, StreamParser};
