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
    /// A message whose `timeStamp` jumps forward further than ODAS can (it stamps every hop, one
    /// after the other): dropped, so that one bad message cannot move the time base ahead.
    #[error(
        "timeStamp {timestamp} of the message at byte {offset} jumps {} hops ahead of the last \
         accepted {previous} (more than {max_jump}); message dropped (an ODAS restart starts again \
         near 1)",
        .timestamp - .previous
    )]
    TimestampJump {
        offset: u64,
        timestamp: u64,
        previous: u64,
        max_jump: u64,
    },
    /// A connection that sends while another one has the stream: its bytes wait, unread (see the
    /// listener's connection policy).
    #[error(
        "connection {connection} sends while connection {reading} has the stream: not read (it \
         takes over only if connection {reading} ends or delivers nothing for {idle_ms} ms)"
    )]
    Unread {
        connection: u64,
        reading: u64,
        idle_ms: u64,
    },
    /// An invalid configuration value.
    #[error("invalid config {field} = {value}: {reason}")]
    Config {
        field: &'static str,
        value: String,
        reason: &'static str,
    },
    /// A listener port that cannot be bound (in use, not permitted, not a local address).
    #[error("invalid config {field} = {port}: cannot listen on {addr}: {source}")]
    Bind {
        field: &'static str,
        port: u16,
        addr: String,
        #[source]
        source: std::io::Error,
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
    /// An invalid configuration value, as an `Err`.
    pub(crate) fn config<T>(
        field: &'static str,
        value: impl ToString,
        reason: &'static str,
    ) -> Result<T> {
        Err(OdasError::Config {
            field,
            value: value.to_string(),
            reason,
        })
    }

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
            | OdasError::Audio { offset, .. }
            | OdasError::TimestampJump { offset, .. } => Some(*offset),
            _ => None,
        }
    }

    /// A short name of the variant ("parse", "too_large", ...), for counting and rate-limiting
    /// reports of bad input by kind.
    pub fn kind(&self) -> &'static str {
        match self {
            OdasError::Parse { .. } => "parse",
            OdasError::MessageTooLarge { .. } => "too_large",
            OdasError::Garbage { .. } => "garbage",
            OdasError::Truncated { .. } => "truncated",
            OdasError::Audio { .. } => "audio",
            OdasError::TimestampJump { .. } => "timestamp_jump",
            OdasError::Unread { .. } => "unread",
            OdasError::Config { .. } => "config",
            OdasError::Bind { .. } => "bind",
            OdasError::Io { .. } => "io",
        }
    }
}

pub type Result<T> = std::result::Result<T, OdasError>;
