//! Incremental parser for ODAS SSL/SST streams: concatenated (pretty-printed) JSON objects with no
//! delimiter and no length prefix, split arbitrarily by TCP.
//!
//! Feed any chunks; the same messages come out for any chunking. A malformed message becomes an
//! error event naming its absolute byte offset and the reason; the parser then resynchronizes at
//! the next message start and carries on. Memory is bounded by the message cap plus one chunk.
//!
//! Resynchronization after an error looks for a `{` that starts a line (ODAS writes `}\n{\n`) or a
//! `{` whose first key is `"timeStamp"` (compact producers). Between messages, anything but
//! whitespace is reported once per run of garbage and skipped to the next `{`.
use crate::error::OdasError;
use crate::message::{Message, Pot, Slot, SslMessage, SstMessage, StreamKind};

/// Parser output: a message or an error event (the stream goes on after either).
pub type ParseEvent = Result<Message, OdasError>;

const MAX_DEPTH: usize = 64;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    /// Between messages: whitespace is skipped, `{` starts a message, anything else is garbage.
    Between,
    /// Inside a run of garbage (already reported): skip to the next `{`.
    Garbage,
    /// After a failed message: look for the next message start from `buf[from..]`.
    Resync { from: usize },
}

/// Incremental SSL or SST stream parser.
#[derive(Debug)]
pub struct StreamParser {
    kind: StreamKind,
    cap: usize,
    buf: Vec<u8>,
    /// Absolute stream offset of `buf[0]`.
    base: u64,
    state: State,
    /// A message start is buffered at `buf[0]` and was incomplete when `buf` had this many bytes:
    /// parse again only when a `}` arrives after that point.
    pending_scan: Option<usize>,
    messages: u64,
    errors: u64,
    /// Timestamp plausibility (off unless set): the largest forward jump accepted and the last
    /// accepted timestamp.
    max_jump: Option<u64>,
    last_timestamp: Option<u64>,
}

impl StreamParser {
    /// A parser for `kind` with the default 64 KiB message cap.
    pub fn new(kind: StreamKind) -> Self {
        Self::with_cap(kind, 64 * 1024)
    }

    /// A parser for `kind`; a message longer than `cap` bytes is an error.
    pub fn with_cap(kind: StreamKind, cap: usize) -> Self {
        StreamParser {
            kind,
            cap: cap.max(2),
            buf: Vec::new(),
            base: 0,
            state: State::Between,
            pending_scan: None,
            messages: 0,
            errors: 0,
            max_jump: None,
            last_timestamp: None,
        }
    }

    /// Drops (as a `TimestampJump` error) every message whose `timeStamp` is more than `max_jump`
    /// ahead of the last accepted one; `last` continues the stream from elsewhere (an earlier
    /// connection; None: the stream starts at 0, as ODAS does). Going back is always accepted
    /// (ODAS restarted), so one bad message can neither move the stream ahead nor lock it out.
    pub fn set_timestamp_guard(&mut self, max_jump: u64, last: Option<u64>) {
        self.max_jump = Some(max_jump);
        self.last_timestamp = last;
    }

    /// The `timeStamp` of the last message accepted (None before the first).
    pub fn last_timestamp(&self) -> Option<u64> {
        self.last_timestamp
    }

    /// A parsed message, or the error that drops it.
    fn accept(&mut self, msg: Message, offset: u64) -> ParseEvent {
        let ts = msg.timestamp();
        if let Some(max_jump) = self.max_jump {
            let previous = self.last_timestamp.unwrap_or(0);
            if ts > previous.saturating_add(max_jump) {
                self.errors += 1;
                return Err(OdasError::TimestampJump {
                    offset,
                    timestamp: ts,
                    previous,
                    max_jump,
                });
            }
        }
        self.last_timestamp = Some(ts);
        self.messages += 1;
        Ok(msg)
    }

    pub fn kind(&self) -> StreamKind {
        self.kind
    }

    /// Total bytes fed so far.
    pub fn bytes_fed(&self) -> u64 {
        self.base + self.buf.len() as u64
    }

    pub fn messages(&self) -> u64 {
        self.messages
    }

    pub fn errors(&self) -> u64 {
        self.errors
    }

    /// Bytes currently buffered (at most the cap plus the last chunk).
    pub fn buffered(&self) -> usize {
        self.buf.len()
    }

    /// Feeds one chunk; complete messages and error events are appended to `out`.
    pub fn feed(&mut self, data: &[u8], out: &mut Vec<ParseEvent>) {
        // Fast path: nothing buffered, the chunk is parsed in place and only its tail is copied.
        if self.buf.is_empty() && self.state == State::Between {
            let used = self.run(data, out);
            self.base += used as u64;
            self.buf.extend_from_slice(&data[used..]);
            self.fix_pending(data.len() - used);
            return;
        }
        let old_len = self.buf.len();
        self.buf.extend_from_slice(data);
        if let Some(scanned) = self.pending_scan {
            // Still waiting for the end of a message: retry only if a '}' came in, or the cap is hit.
            if !self.buf[scanned.max(old_len)..].contains(&b'}') && self.buf.len() <= self.cap {
                self.pending_scan = Some(self.buf.len());
                return;
            }
        }
        let buf = std::mem::take(&mut self.buf);
        let used = self.run(&buf, out);
        self.buf = buf;
        self.buf.drain(..used);
        self.base += used as u64;
        let len = self.buf.len();
        self.fix_pending(len);
    }

    fn fix_pending(&mut self, tail_len: usize) {
        if self.pending_scan.is_some() {
            self.pending_scan = Some(tail_len);
        }
    }

    /// Ends the stream: a message still open becomes a `Truncated` error. The parser is reset.
    pub fn finish(&mut self, out: &mut Vec<ParseEvent>) {
        if self.pending_scan.is_some() {
            // Parse what is buffered once more: a malformed message with no closing '}' yet is a
            // parse error (as in one piece), not a truncation.
            let buf = std::mem::take(&mut self.buf);
            let used = self.run(&buf, out);
            self.buf = buf;
            self.buf.drain(..used);
            self.base += used as u64;
        }
        if matches!(self.state, State::Between) && self.buf.iter().any(|b| !b.is_ascii_whitespace())
        {
            let start = self
                .buf
                .iter()
                .position(|b| !b.is_ascii_whitespace())
                .unwrap_or(0);
            self.errors += 1;
            out.push(Err(OdasError::Truncated {
                offset: self.base + start as u64,
                len: self.buf.len() - start,
            }));
        }
        self.base += self.buf.len() as u64;
        self.buf.clear();
        self.state = State::Between;
        self.pending_scan = None;
    }

    /// Processes `data` (whose first byte is at `self.base`); returns how many leading bytes are
    /// consumed. The unconsumed tail is an incomplete message or a possible message start.
    fn run(&mut self, data: &[u8], out: &mut Vec<ParseEvent>) -> usize {
        let mut pos = 0usize;
        self.pending_scan = None;
        loop {
            match self.state {
                State::Between => {
                    while pos < data.len() && is_ws(data[pos]) {
                        pos += 1;
                    }
                    if pos == data.len() {
                        return pos;
                    }
                    if data[pos] != b'{' {
                        self.errors += 1;
                        out.push(Err(OdasError::Garbage {
                            offset: self.base + pos as u64,
                            byte: data[pos],
                        }));
                        self.state = State::Garbage;
                        continue;
                    }
                    let slice = &data[pos..];
                    let window = &slice[..slice.len().min(self.cap)];
                    match parse_message(self.kind, window) {
                        Ok((msg, end)) => {
                            let ev = self.accept(msg, self.base + pos as u64);
                            out.push(ev);
                            pos += end;
                        }
                        Err(PErr::Incomplete) => {
                            if slice.len() >= self.cap {
                                self.errors += 1;
                                out.push(Err(OdasError::MessageTooLarge {
                                    offset: self.base + pos as u64,
                                    cap: self.cap,
                                }));
                                self.state = State::Resync { from: pos + 1 };
                            } else {
                                self.pending_scan = Some(slice.len());
                                return pos;
                            }
                        }
                        Err(PErr::Invalid { at, reason }) => {
                            self.errors += 1;
                            out.push(Err(OdasError::Parse {
                                offset: self.base + (pos + at) as u64,
                                reason,
                            }));
                            self.state = State::Resync { from: pos + 1 };
                        }
                    }
                }
                State::Garbage => match memchr(b'{', &data[pos..]) {
                    Some(i) => {
                        pos += i;
                        self.state = State::Between;
                    }
                    None => return data.len(),
                },
                State::Resync { from } => {
                    let mut i = from.max(pos);
                    loop {
                        match memchr(b'{', &data[i..]) {
                            None => {
                                // Keep the last byte: a '{' at the start of the next chunk may start a line.
                                let keep = data.len().saturating_sub(1).max(pos);
                                self.state = State::Resync {
                                    from: data.len() - keep,
                                };
                                return keep;
                            }
                            Some(k) => {
                                i += k;
                                match is_message_start(data, i, self.cap) {
                                    Some(true) => {
                                        pos = i;
                                        self.state = State::Between;
                                        break;
                                    }
                                    Some(false) => i += 1,
                                    None => {
                                        // Undecided until more bytes come: keep from the previous byte
                                        // (for the line-start test) onward.
                                        let keep = i.saturating_sub(1).max(pos);
                                        self.state = State::Resync { from: i - keep };
                                        return keep;
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
    }
}

#[inline]
fn is_ws(b: u8) -> bool {
    matches!(b, b' ' | b'\n' | b'\r' | b'\t')
}

#[inline]
fn memchr(needle: u8, hay: &[u8]) -> Option<usize> {
    hay.iter().position(|&b| b == needle)
}

/// Does the `{` at `data[i]` start a message? `None`: cannot tell until more bytes arrive.
fn is_message_start(data: &[u8], i: usize, cap: usize) -> Option<bool> {
    if i > 0 && data[i - 1] == b'\n' {
        return Some(true);
    }
    const KEY: &[u8] = b"\"timeStamp\"";
    let mut j = i + 1;
    while j < data.len() && is_ws(data[j]) {
        j += 1;
        if j - i > cap {
            return Some(false);
        }
    }
    let rest = &data[j..];
    if rest.len() >= KEY.len() {
        Some(&rest[..KEY.len()] == KEY)
    } else if KEY.starts_with(rest) {
        None
    } else {
        Some(false)
    }
}

// ------------------------------------------------------------------------------------------------
// One message: a hand-written JSON reader over a byte slice that knows the ODAS schema.

#[derive(Debug)]
enum PErr {
    /// The slice ended inside the message.
    Incomplete,
    /// Malformed at `at` (offset from the message start).
    Invalid { at: usize, reason: String },
}

type PResult<T> = Result<T, PErr>;

fn describe(b: u8) -> String {
    match b {
        b'"' => "a string".into(),
        b'{' => "an object".into(),
        b'[' => "an array".into(),
        b't' | b'f' => "a boolean".into(),
        b'n' => "'n' (null or nan)".into(),
        0x20..=0x7e => format!("'{}'", b as char),
        _ => format!("byte 0x{b:02x}"),
    }
}

struct Reader<'a> {
    s: &'a [u8],
    i: usize,
}

impl<'a> Reader<'a> {
    #[inline]
    fn invalid<T>(&self, at: usize, reason: impl Into<String>) -> PResult<T> {
        Err(PErr::Invalid {
            at,
            reason: reason.into(),
        })
    }

    #[inline]
    fn ws(&mut self) {
        let s = self.s;
        let mut i = self.i;
        // Pretty-printed indentation: skip runs of spaces eight at a time.
        while let Some(w) = s.get(i..i + 8) {
            if w != b"        " {
                break;
            }
            i += 8;
        }
        while let Some(&b) = s.get(i) {
            if !is_ws(b) {
                break;
            }
            i += 1;
        }
        self.i = i;
    }

    /// Next non-whitespace byte (not consumed).
    #[inline]
    fn peek(&mut self) -> PResult<u8> {
        self.ws();
        self.s.get(self.i).copied().ok_or(PErr::Incomplete)
    }

    #[inline]
    fn expect(&mut self, b: u8, what: &str) -> PResult<()> {
        let c = self.peek()?;
        if c != b {
            return self.invalid(
                self.i,
                format!("expected '{}' {what}, found {}", b as char, describe(c)),
            );
        }
        self.i += 1;
        Ok(())
    }

    /// After a member value: `,` (returns true: another member) or `close` (returns false).
    #[inline]
    fn next_member(&mut self, close: u8, ctx: &str) -> PResult<bool> {
        let c = self.peek()?;
        self.i += 1;
        if c == b',' {
            Ok(true)
        } else if c == close {
            Ok(false)
        } else {
            self.invalid(
                self.i - 1,
                format!(
                    "expected ',' or '{}' {ctx}, found {}",
                    close as char,
                    describe(c)
                ),
            )
        }
    }

    /// The raw bytes of a JSON string (between the quotes), its start, and whether it has escapes.
    #[inline]
    fn raw_string(&mut self, ctx: &dyn std::fmt::Display) -> PResult<(&'a [u8], usize, bool)> {
        let c = self.peek()?;
        if c != b'"' {
            return self.invalid(
                self.i,
                format!("expected a string {ctx}, found {}", describe(c)),
            );
        }
        let s = self.s;
        let start = self.i + 1;
        let mut j = start;
        let mut escaped = false;
        loop {
            let Some(&b) = s.get(j) else {
                return Err(PErr::Incomplete);
            };
            if b == b'"' {
                break;
            } else if b == b'\\' {
                escaped = true;
                j += 2;
            } else if b < 0x20 {
                return self.invalid(j, format!("control byte 0x{b:02x} inside a string {ctx}"));
            } else {
                j += 1;
            }
        }
        self.i = j + 1;
        Ok((&s[start..j], start, escaped))
    }

    /// A JSON string value.
    fn string(&mut self, ctx: &dyn std::fmt::Display) -> PResult<std::borrow::Cow<'a, str>> {
        let (raw, start, escaped) = self.raw_string(ctx)?;
        if !escaped {
            return match std::str::from_utf8(raw) {
                Ok(s) => Ok(std::borrow::Cow::Borrowed(s)),
                Err(e) => self.invalid(
                    start + e.valid_up_to(),
                    format!("invalid UTF-8 in a string {ctx}"),
                ),
            };
        }
        unescape(raw)
            .map(std::borrow::Cow::Owned)
            .map_err(|(k, r)| PErr::Invalid {
                at: start + k,
                reason: format!("{r} in a string {ctx}"),
            })
    }

    /// An object key as bytes (escapes decoded; UTF-8 is checked only where a key is unescaped).
    #[inline]
    fn key(&mut self, ctx: &dyn std::fmt::Display) -> PResult<std::borrow::Cow<'a, [u8]>> {
        let (raw, start, escaped) = self.raw_string(ctx)?;
        if !escaped {
            return Ok(std::borrow::Cow::Borrowed(raw));
        }
        unescape(raw)
            .map(|k| std::borrow::Cow::Owned(k.into_bytes()))
            .map_err(|(k, r)| PErr::Invalid {
                at: start + k,
                reason: format!("{r} in a string {ctx}"),
            })
    }

    /// A JSON number (also `-0.000` and exponent forms).
    fn number(&mut self, field: &dyn std::fmt::Display) -> PResult<f64> {
        let c = self.peek()?;
        let start = self.i;
        let s = self.s;
        let mut j = start + (c == b'-') as usize;
        let neg = c == b'-';
        // Up to 19 digits (integer and fraction) fit in a u64; longer ones take std's parser.
        let mut mant: u64 = 0;
        let mut nd = 0u32;
        let mut exp10: i32 = 0;
        let int0 = j;
        scan_digits(s, &mut j, &mut mant, &mut nd);
        if j == int0 {
            return match s.get(j) {
                None => Err(PErr::Incomplete),
                Some(&b) => self.invalid(
                    start,
                    format!("field `{field}`: expected a number, found {}", describe(b)),
                ),
            };
        }
        if s.get(j) == Some(&b'.') {
            j += 1;
            let f0 = j;
            scan_digits(s, &mut j, &mut mant, &mut nd);
            exp10 -= (j - f0) as i32;
            if j == f0 {
                return match s.get(j) {
                    None => Err(PErr::Incomplete),
                    Some(&b) => self.invalid(
                        j,
                        format!(
                            "field `{field}`: expected a digit after '.', found {}",
                            describe(b)
                        ),
                    ),
                };
            }
        }
        if matches!(s.get(j), Some(b'e' | b'E')) {
            j += 1;
            let mut eneg = false;
            if let Some(&b) = s.get(j) {
                if b == b'+' || b == b'-' {
                    eneg = b == b'-';
                    j += 1;
                }
            }
            let e0 = j;
            let mut e: i32 = 0;
            while let Some(&b) = s.get(j) {
                let d = b.wrapping_sub(b'0');
                if d > 9 {
                    break;
                }
                e = (e * 10 + d as i32).min(100_000);
                j += 1;
            }
            if j == e0 {
                return match s.get(j) {
                    None => Err(PErr::Incomplete),
                    Some(&b) => self.invalid(
                        j,
                        format!(
                            "field `{field}`: expected exponent digits, found {}",
                            describe(b)
                        ),
                    ),
                };
            }
            exp10 += if eneg { -e } else { e };
        }
        // The number must be followed by a delimiter; the end of the slice means "more to come".
        match s.get(j) {
            None => return Err(PErr::Incomplete),
            Some(&b) if is_ws(b) || b == b',' || b == b'}' || b == b']' => {}
            Some(&b) => {
                return self.invalid(
                    j,
                    format!("field `{field}`: unexpected {} after a number", describe(b)),
                )
            }
        }
        self.i = j;
        let v = if nd <= 19 && mant < (1u64 << 53) && (-22..=22).contains(&exp10) {
            // Clinger's fast path: both operands exact, one correctly rounded operation.
            let m = mant as f64;
            if exp10 >= 0 {
                m * POW10[exp10 as usize]
            } else {
                m / POW10[(-exp10) as usize]
            }
        } else {
            let text = std::str::from_utf8(&s[start + neg as usize..j]).expect("ascii number");
            match text.parse::<f64>() {
                Ok(v) => v,
                Err(_) => {
                    return self.invalid(
                        start,
                        format!("field `{field}`: unparsable number {text:?}"),
                    )
                }
            }
        };
        // Set the sign bit without a branch (signs are unpredictable; `-0.000` stays negative).
        Ok(f64::from_bits(v.to_bits() | ((neg as u64) << 63)))
    }

    /// A non-negative integer field (an ODAS `timeStamp` or track `id`).
    fn integer(&mut self, field: &dyn std::fmt::Display) -> PResult<u64> {
        self.ws();
        let at = self.i;
        let v = self.number(field)?;
        if v >= 0.0 && v.fract() == 0.0 && v <= 9.007_199_254_740_992e15 {
            Ok(v as u64)
        } else {
            self.invalid(
                at,
                format!("field `{field}`: expected a non-negative integer, found {v}"),
            )
        }
    }

    /// Skips any JSON value (unknown fields).
    fn skip_value(&mut self, depth: usize) -> PResult<()> {
        if depth > MAX_DEPTH {
            return self.invalid(self.i, format!("nesting deeper than {MAX_DEPTH}"));
        }
        let c = self.peek()?;
        match c {
            b'"' => self.string(&"(unknown field)").map(|_| ()),
            b'{' => {
                self.i += 1;
                if self.peek()? == b'}' {
                    self.i += 1;
                    return Ok(());
                }
                loop {
                    self.key(&"as an object key")?;
                    self.expect(b':', "after an object key")?;
                    self.skip_value(depth + 1)?;
                    if !self.next_member(b'}', "in an object")? {
                        return Ok(());
                    }
                }
            }
            b'[' => {
                self.i += 1;
                if self.peek()? == b']' {
                    self.i += 1;
                    return Ok(());
                }
                loop {
                    self.skip_value(depth + 1)?;
                    if !self.next_member(b']', "in an array")? {
                        return Ok(());
                    }
                }
            }
            b't' => self.literal(b"true"),
            b'f' => self.literal(b"false"),
            b'n' => self.literal(b"null"),
            _ => self.number(&"(unknown field)").map(|_| ()),
        }
    }

    fn literal(&mut self, word: &[u8]) -> PResult<()> {
        let rest = &self.s[self.i..];
        let n = rest.len().min(word.len());
        if rest[..n] != word[..n] {
            return self.invalid(
                self.i,
                format!(
                    "invalid literal, expected {:?}",
                    std::str::from_utf8(word).unwrap()
                ),
            );
        }
        if n < word.len() {
            return Err(PErr::Incomplete);
        }
        self.i += word.len();
        Ok(())
    }
}

/// Accumulates the decimal digits at `s[*j..]` into `mant` (wrapping past 19 digits: callers check
/// `nd`), counting them in `nd`.
#[inline(always)]
fn scan_digits(s: &[u8], j: &mut usize, mant: &mut u64, nd: &mut u32) {
    while let Some(&b) = s.get(*j) {
        let d = b.wrapping_sub(b'0');
        if d > 9 {
            break;
        }
        *mant = mant.wrapping_mul(10).wrapping_add(d as u64);
        *nd += 1;
        *j += 1;
    }
}

static POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

fn unescape(raw: &[u8]) -> Result<String, (usize, &'static str)> {
    let mut out: Vec<u8> = Vec::with_capacity(raw.len());
    let mut k = 0;
    let hex4 = |k: usize| -> Result<u32, (usize, &'static str)> {
        let h = raw.get(k..k + 4).ok_or((k, "short \\u escape"))?;
        let h = std::str::from_utf8(h).map_err(|_| (k, "bad \\u escape"))?;
        u32::from_str_radix(h, 16).map_err(|_| (k, "bad \\u escape"))
    };
    while k < raw.len() {
        let b = raw[k];
        if b != b'\\' {
            out.push(b);
            k += 1;
            continue;
        }
        let e = *raw.get(k + 1).ok_or((k, "dangling backslash"))?;
        k += 2;
        let ch = match e {
            b'"' => '"',
            b'\\' => '\\',
            b'/' => '/',
            b'b' => '\u{8}',
            b'f' => '\u{c}',
            b'n' => '\n',
            b'r' => '\r',
            b't' => '\t',
            b'u' => {
                let hi = hex4(k)?;
                k += 4;
                let cp = if (0xD800..0xDC00).contains(&hi) {
                    if raw.get(k..k + 2) != Some(b"\\u") {
                        return Err((k, "unpaired surrogate"));
                    }
                    let lo = hex4(k + 2)?;
                    k += 6;
                    if !(0xDC00..0xE000).contains(&lo) {
                        return Err((k, "unpaired surrogate"));
                    }
                    0x10000 + ((hi - 0xD800) << 10) + (lo - 0xDC00)
                } else {
                    hi
                };
                char::from_u32(cp).ok_or((k, "invalid code point"))?
            }
            _ => return Err((k - 1, "invalid escape")),
        };
        let mut tmp = [0u8; 4];
        out.extend_from_slice(ch.encode_utf8(&mut tmp).as_bytes());
    }
    String::from_utf8(out).map_err(|e| (e.utf8_error().valid_up_to(), "invalid UTF-8"))
}

/// Parses one message at the start of `s`; returns it and its length in bytes.
fn parse_message(kind: StreamKind, s: &[u8]) -> PResult<(Message, usize)> {
    let mut r = Reader { s, i: 0 };
    r.expect(b'{', "at the start of a message")?;
    let mut timestamp: Option<u64> = None;
    let mut ssl: Option<Vec<Pot>> = None;
    let mut sst: Option<Vec<Slot>> = None;
    if r.peek()? != b'}' {
        loop {
            let key = r.key(&"as a message key")?;
            r.expect(b':', "after a message key")?;
            match &*key {
                b"timeStamp" => timestamp = Some(r.integer(&"timeStamp")?),
                b"src" => match kind {
                    StreamKind::Ssl => ssl = Some(parse_src(&mut r, parse_pot)?),
                    StreamKind::Sst => sst = Some(parse_src(&mut r, parse_slot)?),
                },
                _ => r.skip_value(1)?,
            }
            if !r.next_member(b'}', "after a message member")? {
                break;
            }
        }
    } else {
        r.i += 1;
    }
    let end = r.i;
    let Some(timestamp) = timestamp else {
        return r.invalid(0, "missing field `timeStamp`");
    };
    let msg = match kind {
        StreamKind::Ssl => match ssl {
            Some(pots) => Message::Ssl(SslMessage { timestamp, pots }),
            None => return r.invalid(0, format!("missing field `src` (timeStamp {timestamp})")),
        },
        StreamKind::Sst => match sst {
            Some(slots) => Message::Sst(SstMessage { timestamp, slots }),
            None => return r.invalid(0, format!("missing field `src` (timeStamp {timestamp})")),
        },
    };
    Ok((msg, end))
}

fn parse_src<T>(
    r: &mut Reader<'_>,
    entry: fn(&mut Reader<'_>, usize) -> PResult<T>,
) -> PResult<Vec<T>> {
    r.expect(b'[', "for field `src`")?;
    let mut items = Vec::with_capacity(4);
    if r.peek()? == b']' {
        r.i += 1;
        return Ok(items);
    }
    loop {
        items.push(entry(r, items.len())?);
        if !r.next_member(b']', "in `src`")? {
            return Ok(items);
        }
    }
}

/// Reads the members of one `src` entry object, calling `member(reader, key)` for each key; it
/// returns false for keys it does not know (they are skipped).
fn parse_entry(
    r: &mut Reader<'_>,
    idx: usize,
    mut member: impl FnMut(&mut Reader<'_>, &[u8]) -> PResult<bool>,
) -> PResult<usize> {
    let c = r.peek()?;
    let at = r.i;
    if c != b'{' {
        return r.invalid(
            at,
            format!("src[{idx}]: expected an object, found {}", describe(c)),
        );
    }
    r.i += 1;
    if r.peek()? == b'}' {
        r.i += 1;
        return Ok(at);
    }
    loop {
        let key = r.key(&"as a key")?;
        r.expect(b':', "after a key")?;
        if &*key == b"timeStamp" {
            return r.invalid(
                at,
                format!("src[{idx}]: a message starts inside `src` (earlier message truncated?)"),
            );
        }
        if !member(r, &key)? {
            r.skip_value(2)?;
        }
        if !r.next_member(b'}', "in a `src` entry")? {
            return Ok(at);
        }
    }
}

/// `src[idx].key`, formatted only when an error names it.
struct FieldName<'k> {
    idx: usize,
    key: &'k [u8],
}

impl std::fmt::Display for FieldName<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "src[{}].{}", self.idx, String::from_utf8_lossy(self.key))
    }
}

/// `for field `src[idx].key``, for string errors.
struct ForField<'k>(FieldName<'k>);

impl std::fmt::Display for ForField<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "for field `{}`", self.0)
    }
}

fn field_name(idx: usize, key: &[u8]) -> FieldName<'_> {
    FieldName { idx, key }
}

/// The four numeric fields of an entry, or an error naming the first one missing.
fn required(
    r: &Reader<'_>,
    at: usize,
    idx: usize,
    v: [Option<f64>; 4],
    names: [&str; 4],
) -> PResult<[f64; 4]> {
    let mut out = [0.0; 4];
    for k in 0..4 {
        match v[k] {
            Some(x) => out[k] = x,
            None => return r.invalid(at, format!("src[{idx}]: missing field `{}`", names[k])),
        }
    }
    Ok(out)
}

// --- Fast paths for the exact layout `odaslive` prints -------------------------------------------
//
// `{ "x": -0.425, "y": 0.862, "z": 0.276, "E": 0.126 }` and
// `{ "id": 4, "tag": "dynamic", "x": 0.474, "y": 0.834, "z": 0.282, "activity": 0.987 }`.
// Each accepts only a subset of what the general path accepts and computes the same values the
// same way; anything else (other spacing, exponents, extra fields, errors) falls back to the
// general path from the entry's start, so results never depend on which path ran.

/// Matches literal `lit` at `s[*i..]` (a fixed-size compare, inlined: no memcmp call).
#[inline(always)]
fn lit<const N: usize>(s: &[u8], i: &mut usize, lit: &[u8; N]) -> Option<()> {
    let w: &[u8; N] = s.get(*i..*i + N)?.try_into().ok()?;
    if w == lit {
        *i += N;
        Some(())
    } else {
        None
    }
}

/// A plain decimal `-?digits(.digits)?` of at most 19 digits, exactly as `Reader::number` computes it.
#[inline(always)]
fn plain_number(s: &[u8], i: &mut usize) -> Option<f64> {
    let neg = *s.get(*i)? == b'-';
    let mut j = *i + neg as usize;
    let (mut mant, mut nd) = (0u64, 0u32);
    let int0 = j;
    scan_digits(s, &mut j, &mut mant, &mut nd);
    if j == int0 {
        return None;
    }
    let mut frac = 0usize;
    if s.get(j) == Some(&b'.') {
        j += 1;
        let f0 = j;
        scan_digits(s, &mut j, &mut mant, &mut nd);
        frac = j - f0;
        if frac == 0 || frac > 22 {
            return None;
        }
    }
    if nd > 19 || mant >= 1u64 << 53 || matches!(s.get(j), Some(b'e' | b'E')) {
        return None;
    }
    *i = j;
    let v = mant as f64 / POW10[frac];
    Some(f64::from_bits(v.to_bits() | ((neg as u64) << 63)))
}

fn fast_pot(r: &mut Reader<'_>) -> Option<Pot> {
    let (s, mut i) = (r.s, r.i);
    lit(s, &mut i, b"{ \"x\": ")?;
    let x = plain_number(s, &mut i)?;
    lit(s, &mut i, b", \"y\": ")?;
    let y = plain_number(s, &mut i)?;
    lit(s, &mut i, b", \"z\": ")?;
    let z = plain_number(s, &mut i)?;
    lit(s, &mut i, b", \"E\": ")?;
    let energy = plain_number(s, &mut i)?;
    lit(s, &mut i, b" }")?;
    r.i = i;
    Some(Pot { x, y, z, energy })
}

fn fast_slot(r: &mut Reader<'_>) -> Option<Slot> {
    let (s, mut i) = (r.s, r.i);
    lit(s, &mut i, b"{ \"id\": ")?;
    let id0 = i;
    let id = plain_number(s, &mut i)?;
    if s[id0] == b'-' || s[id0..i].contains(&b'.') || id > 9.007_199_254_740_992e15 {
        return None;
    }
    lit(s, &mut i, b", \"tag\": \"")?;
    let t0 = i;
    while let Some(&b) = s.get(i) {
        if b == b'"' {
            break;
        }
        if b == b'\\' || b < 0x20 {
            return None;
        }
        i += 1;
    }
    let tag = std::str::from_utf8(s.get(t0..i)?).ok()?;
    i += 1;
    lit(s, &mut i, b", \"x\": ")?;
    let x = plain_number(s, &mut i)?;
    lit(s, &mut i, b", \"y\": ")?;
    let y = plain_number(s, &mut i)?;
    lit(s, &mut i, b", \"z\": ")?;
    let z = plain_number(s, &mut i)?;
    lit(s, &mut i, b", \"activity\": ")?;
    let activity = plain_number(s, &mut i)?;
    lit(s, &mut i, b" }")?;
    r.i = i;
    Some(Slot {
        id: id as u64,
        tag: tag.to_owned(),
        x,
        y,
        z,
        activity,
    })
}

fn parse_pot(r: &mut Reader<'_>, idx: usize) -> PResult<Pot> {
    r.ws();
    if let Some(p) = fast_pot(r) {
        return Ok(p);
    }
    let mut v = [None::<f64>; 4];
    let at = parse_entry(r, idx, |r, key| {
        let k = match key {
            b"x" => 0,
            b"y" => 1,
            b"z" => 2,
            b"E" => 3,
            _ => return Ok(false),
        };
        v[k] = Some(r.number(&field_name(idx, key))?);
        Ok(true)
    })?;
    let [x, y, z, energy] = required(r, at, idx, v, ["x", "y", "z", "E"])?;
    Ok(Pot { x, y, z, energy })
}

fn parse_slot(r: &mut Reader<'_>, idx: usize) -> PResult<Slot> {
    r.ws();
    if let Some(q) = fast_slot(r) {
        return Ok(q);
    }
    let mut v = [None::<f64>; 4];
    let mut id = None;
    let mut tag = None;
    let at = parse_entry(r, idx, |r, key| {
        match key {
            b"id" => id = Some(r.integer(&field_name(idx, key))?),
            b"tag" => tag = Some(r.string(&ForField(field_name(idx, key)))?.into_owned()),
            b"x" => v[0] = Some(r.number(&field_name(idx, key))?),
            b"y" => v[1] = Some(r.number(&field_name(idx, key))?),
            b"z" => v[2] = Some(r.number(&field_name(idx, key))?),
            b"activity" => v[3] = Some(r.number(&field_name(idx, key))?),
            _ => return Ok(false),
        }
        Ok(true)
    })?;
    let Some(id) = id else {
        return r.invalid(at, format!("src[{idx}]: missing field `id`"));
    };
    let [x, y, z, activity] = required(r, at, idx, v, ["x", "y", "z", "activity"])?;
    Ok(Slot {
        id,
        tag: tag.unwrap_or_default(),
        x,
        y,
        z,
        activity,
    })
}

/// Parses a whole byte buffer (a capture file) with one parser.
pub fn parse_all(kind: StreamKind, cap: usize, data: &[u8]) -> Vec<ParseEvent> {
    let mut p = StreamParser::with_cap(kind, cap);
    let mut out = Vec::with_capacity(data.len() / 256 + 4);
    p.feed(data, &mut out);
    p.finish(&mut out);
    out
}
