//! The one error type of the crate.

/// Everything that can go wrong on the ODAS link. Parse errors are reported as events by the
/// stream parser (the stream goes on); the other variants are returned by fallible calls.
#[derive(Debug, thiserror::Error)]
pub enum OdasError {
    /// A malformed message. `offset` is the absolute byte offset in the stream.
    #[error("malformed message at byte {offset}: {reason}")]
    Parse { offset: u64, reason: String },
    /// A message that grew past the configured cap without closing.
    #[error(
        "message starting at byte {offset} exceeds the {cap}-byte cap; skipped to the next message"
    )]
    MessageTooLarge { offset: u64, cap: usize },
    /// Bytes that are not part of any message.
    #[error(
        "unexpected byte 0x{byte:02x} between messages at byte {offset}; skipped to the next '{{'"
    )]
    Garbage { offset: u64, byte: u8 },
    /// The stream ended inside a message.
    #[error("stream ended inside the message starting at byte {offset} ({len} bytes buffered)")]
    Truncated { offset: u64, len: usize },
    /// An audio stream that is not a whole number of hops, or a bad layout.
    #[error("audio: {reason} (at byte {offset})")]
    Audio { offset: u64, reason: String },
    /// An invalid configuration value.
    #[error("invalid config {field} = {value}: {reason}")]
    Config {
        field: &'static str,
        value: String,
        reason: &'static str,
    },
    /// A file or socket error, with what was being done.
    #[error("{context}: {source}")]
    Io {
        context: String,
        #[source]
        source: std::io::Error,
    },
}

impl OdasError {
    pub(crate) fn io(context: impl Into<String>, source: std::io::Error) -> Self {
        OdasError::Io {
            context: context.into(),
            source,
        }
    }

    /// The stream byte offset this error refers to, where it has one.
    pub fn offset(&self) -> Option<u64> {
        match self {
            OdasError::Parse { offset, .. }
            | OdasError::MessageTooLarge { offset, .. }
            | OdasError::Garbage { offset, .. }
            | OdasError::Truncated { offset, .. }
            | OdasError::Audio { offset, .. } => Some(*offset),
            _ => None,
        }
    }
}

pub type Result<T> = std::result::Result<T, OdasError>;
