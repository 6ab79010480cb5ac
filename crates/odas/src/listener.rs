//! TCP listener for the ODAS socket sinks. ODAS is the TCP client: we listen first, accept its
//! connection, and never close first (ODAS dies of SIGPIPE when its peer closes). Everything
//! arrives as [`LinkEvent`]s on one bounded queue; when the queue is full, the readers stop reading
//! and TCP back-pressure makes ODAS wait (it is not closed).
//!
//! **Connection policy (every sink):** one connection per stream is read at a time, and the
//! connection that delivers keeps the stream. A connection that arrives while another is read
//! waits, unread (TCP holds its bytes, so nothing it sends is lost). The stream passes to the
//! oldest waiting connection that has sent bytes when the reading connection ends (ODAS died:
//! the kernel closes its socket), or when it has delivered nothing (no whole message or audio hop)
//! for `takeover_idle` (0.2 s) while a waiting one sends (a half-open socket of a dead ODAS, or a
//! client that connected first and sends nothing or garbage). A connection that loses the stream
//! this way waits again, with its decoder state, and takes the stream back on the same terms.
//! ODAS writes every hop (8 ms), so a client that connects and stays silent or sends garbage can
//! never take a stream from a live ODAS, and one that connected before ODAS loses it 0.2 s after
//! ODAS starts writing. What an old ODAS sent before it died is parsed before the new one's bytes.
//! Connections are never closed by the listener. Message `timeStamp`s are checked across
//! connections (see [`OdasConfig::max_timestamp_jump_s`]).
use std::collections::BTreeMap;
use std::io::{ErrorKind, Read};
use std::net::{IpAddr, SocketAddr, TcpListener, TcpStream, ToSocketAddrs};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::audio::{AudioDemux, SampleFormat, TrackAudio, TrackJoiner};
use crate::config::OdasConfig;
use crate::error::{OdasError, Result};
use crate::message::{Message, SslMessage, SstMessage, StreamKind};
use crate::parser::StreamParser;

/// The four ODAS socket sinks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Stream {
    Ssl,
    Sst,
    Separated,
    Postfiltered,
}

impl Stream {
    pub const ALL: [Stream; 4] = [
        Stream::Ssl,
        Stream::Sst,
        Stream::Separated,
        Stream::Postfiltered,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Stream::Ssl => "ssl",
            Stream::Sst => "sst",
            Stream::Separated => "separated",
            Stream::Postfiltered => "postfiltered",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// Where to listen and how to read what arrives.
#[derive(Debug, Clone)]
pub struct ListenerConfig {
    pub host: String,
    /// `None` disables a stream; port 0 picks a free port (see [`Listener::port`]).
    pub ssl_port: Option<u16>,
    pub sst_port: Option<u16>,
    pub separated_port: Option<u16>,
    pub postfiltered_port: Option<u16>,
    /// Channels of the audio streams (= SST slots).
    pub channels: usize,
    pub format: SampleFormat,
    /// Hop size and message cap come from here.
    pub odas: OdasConfig,
    /// Events held for the consumer before the readers pause.
    pub queue_capacity: usize,
    /// Audio hops held while waiting for the SST message of their hop.
    pub join_window: usize,
    /// A waiting connection that sends takes the stream from one that delivered nothing for this
    /// long (the connection policy in the module docs).
    pub takeover_idle: Duration,
}

impl Default for ListenerConfig {
    fn default() -> Self {
        ListenerConfig {
            host: "127.0.0.1".into(),
            ssl_port: Some(9001),
            sst_port: Some(9000),
            separated_port: Some(10000),
            postfiltered_port: Some(10010),
            channels: 4,
            format: SampleFormat::S16Le,
            odas: OdasConfig::default(),
            queue_capacity: 8192,
            join_window: 1024,
            takeover_idle: Duration::from_millis(200),
        }
    }
}

impl ListenerConfig {
    fn port(&self, s: Stream) -> Option<u16> {
        match s {
            Stream::Ssl => self.ssl_port,
            Stream::Sst => self.sst_port,
            Stream::Separated => self.separated_port,
            Stream::Postfiltered => self.postfiltered_port,
        }
    }

    /// Checks every setting without binding anything; the error names the field and the value.
    pub fn validate(&self) -> Result<()> {
        self.odas.validate()?;
        check_host(&self.host)?;
        // The audio layout (channels 1..=1024, hop size) as the readers will build it.
        AudioDemux::new(self.channels, self.odas.hop_size as usize, self.format)?;
        if !(1..=MAX_QUEUE).contains(&self.queue_capacity) {
            return OdasError::config(
                "queue_capacity",
                self.queue_capacity,
                "must be 1..=1048576 events",
            );
        }
        if !(1..=MAX_JOIN_WINDOW).contains(&self.join_window) {
            return OdasError::config("join_window", self.join_window, "must be 1..=65536 hops");
        }
        if !(Duration::from_millis(10)..=Duration::from_secs(60)).contains(&self.takeover_idle) {
            return OdasError::config(
                "takeover_idle_s",
                self.takeover_idle.as_secs_f64(),
                "must be 0.01..=60 seconds",
            );
        }
        if Stream::ALL.iter().all(|&s| self.port(s).is_none()) {
            return OdasError::config("ports", "none", "at least one stream must be enabled");
        }
        for (i, &a) in Stream::ALL.iter().enumerate() {
            for &b in &Stream::ALL[i + 1..] {
                if let (Some(pa), Some(pb)) = (self.port(a), self.port(b)) {
                    if pa != 0 && pa == pb {
                        let value = format!("{pb} (= {})", a.port_field());
                        return OdasError::config(b.port_field(), value, "two streams on one port");
                    }
                }
            }
        }
        Ok(())
    }
}

const MAX_QUEUE: usize = 1 << 20;
const MAX_JOIN_WINDOW: usize = 1 << 16;

/// A host to listen on: an IP address or a host name (RFC 1123 labels). Dotted numbers that are
/// not an IPv4 address (`999.1.1.1`) are rejected rather than looked up as a name.
pub fn check_host(host: &str) -> Result<()> {
    if host.parse::<IpAddr>().is_ok() {
        return Ok(());
    }
    let label_ok = |l: &str| {
        !l.is_empty()
            && l.len() <= 63
            && !l.starts_with('-')
            && !l.ends_with('-')
            && l.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-')
    };
    let reason = if host.bytes().all(|b| b.is_ascii_digit() || b == b'.') && !host.is_empty() {
        "is not a valid IPv4 address"
    } else if host.is_empty()
        || host.len() > 253
        || !host.trim_end_matches('.').split('.').all(label_ok)
    {
        "must be an IP address or a host name"
    } else {
        return Ok(());
    };
    OdasError::config("host", format!("{host:?}"), reason)
}

impl Stream {
    /// The config field of this stream's port.
    pub fn port_field(self) -> &'static str {
        match self {
            Stream::Ssl => "ssl_port",
            Stream::Sst => "sst_port",
            Stream::Separated => "separated_port",
            Stream::Postfiltered => "postfiltered_port",
        }
    }
}

/// What the listener reports.
#[derive(Debug)]
pub enum LinkEvent {
    Ssl(SslMessage),
    Sst(SstMessage),
    /// One hop of separated or postfiltered audio with the track id of each channel.
    Audio {
        stream: Stream,
        audio: TrackAudio,
    },
    /// A connection was accepted (connection numbers count up per stream from 1). `reading` is
    /// the connection that had the stream then (`None`: nobody, and this one reads at once);
    /// otherwise this one waits (the connection policy in the module docs).
    Connected {
        stream: Stream,
        connection: u64,
        peer: String,
        reading: Option<u64>,
    },
    /// A connection ended: its peer closed it, or a read error. `was_read`: it had the stream
    /// (false: it was waiting). The listener never closes a connection itself.
    Disconnected {
        stream: Stream,
        connection: u64,
        reason: String,
        was_read: bool,
    },
    /// The stream passed from connection `from` to `to`, with why: `from` ended, or (`idle`) it
    /// delivered nothing for `takeover_idle` while `to` was sending.
    Handover {
        stream: Stream,
        from: u64,
        to: u64,
        reason: String,
        idle: bool,
    },
    /// A malformed message, an implausible timeStamp, a partial hop, or bytes from a connection
    /// that waits; the stream goes on.
    Error {
        stream: Stream,
        connection: u64,
        error: OdasError,
    },
}

/// Connection state of one stream.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamStatus {
    pub stream: Stream,
    pub port: u16,
    /// A connection is being read.
    pub connected: bool,
    /// The peer of the connection being read.
    pub peer: Option<String>,
    /// Connections accepted so far.
    pub connections: u64,
    /// Connections open now that wait (not read).
    pub waiting: u64,
    pub bytes: u64,
    /// Messages (JSON streams) or hops (audio streams) delivered.
    pub messages: u64,
    pub errors: u64,
}

/// Which connection of one stream is read, and which wait (the connection policy in the module
/// docs). Pure bookkeeping; the reader threads ask it whose turn it is.
#[derive(Debug, Default)]
struct Readers {
    reading: Option<u64>,
    /// Open connections that wait -> whether they have sent bytes not read yet.
    waiting: BTreeMap<u64, bool>,
    /// Peer address of every open connection.
    peers: BTreeMap<u64, String>,
    /// The reader has ended (peer closed) and is finishing its last hops: the ones that wait
    /// are about to get the stream, not kept out of it.
    ending: bool,
}

impl Readers {
    /// A new connection reads at once when nobody does, else it waits. Returns who was reading.
    fn accept(&mut self, conn: u64, peer: String) -> Option<u64> {
        let before = self.reading;
        match before {
            None => self.reading = Some(conn),
            Some(_) => {
                self.waiting.insert(conn, false);
            }
        }
        self.peers.insert(conn, peer);
        before
    }

    fn is_reading(&self, conn: u64) -> bool {
        self.reading == Some(conn)
    }

    /// Whether a waiting connection is known to have sent bytes (None: it does not wait).
    #[cfg(test)]
    fn has_data(&self, conn: u64) -> Option<bool> {
        self.waiting.get(&conn).copied()
    }

    /// A waiting connection has sent bytes; true the first time.
    fn mark_data(&mut self, conn: u64) -> bool {
        match self.waiting.get_mut(&conn) {
            Some(d) if !*d => {
                *d = true;
                true
            }
            _ => false,
        }
    }

    /// The oldest waiting connection that has sent bytes (it takes over from an idle reader).
    fn ready(&self) -> Option<u64> {
        self.waiting.iter().find(|(_, &d)| d).map(|(&c, _)| c)
    }

    /// The reader `conn` delivered nothing for a while: if a waiting connection has sent bytes,
    /// it reads now and `conn` waits. Returns the new reader.
    fn yield_to_ready(&mut self, conn: u64) -> Option<u64> {
        if self.reading != Some(conn) {
            return None;
        }
        let next = self.ready()?;
        self.waiting.remove(&next);
        self.waiting.insert(conn, false);
        self.reading = Some(next);
        Some(next)
    }

    /// Connection `conn` ended. If it was reading, the oldest waiting connection that has sent
    /// bytes reads next (else the oldest waiting one); returns that one.
    fn end(&mut self, conn: u64) -> Option<u64> {
        self.peers.remove(&conn);
        if self.waiting.remove(&conn).is_some() || self.reading != Some(conn) {
            return None;
        }
        let next = self.ready().or_else(|| self.waiting.keys().next().copied());
        if let Some(n) = next {
            self.waiting.remove(&n);
        }
        self.reading = next;
        self.ending = false;
        next
    }
}

struct Shared {
    cfg: ListenerConfig,
    shutdown: AtomicBool,
    readers: [Mutex<Readers>; 4],
    /// The last accepted timeStamp of each JSON stream, across its connections.
    last_timestamp: [Mutex<Option<u64>>; 4],
    status: Mutex<Vec<StreamStatus>>,
    joiners: [Mutex<TrackJoiner>; 2],
    threads: Mutex<Vec<JoinHandle<()>>>,
}

/// The event queue: every event with the time it was queued (read from its socket).
type Tx = SyncSender<(Instant, LinkEvent)>;

/// The running listener; dropping it stops the threads.
pub struct Listener {
    shared: Arc<Shared>,
    rx: Mutex<Option<Receiver<(Instant, LinkEvent)>>>,
    ports: [Option<u16>; 4],
}

const POLL: Duration = Duration::from_millis(20);
const READ_TIMEOUT: Duration = Duration::from_millis(50);
/// How long audio waits for the SST messages of its last hops after its connection ends.
const JOIN_GRACE: Duration = Duration::from_secs(1);

impl Listener {
    /// Validates the settings, binds every enabled port and starts accepting.
    pub fn start(cfg: ListenerConfig) -> Result<Listener> {
        cfg.validate()?;
        let mut bound = Vec::new();
        let mut ports = [None; 4];
        for s in Stream::ALL {
            let Some(port) = cfg.port(s) else { continue };
            let addr = resolve(&cfg.host, port)?;
            let l = TcpListener::bind(addr).map_err(|source| OdasError::Bind {
                field: s.port_field(),
                port,
                addr: addr.to_string(),
                source,
            })?;
            l.set_nonblocking(true)
                .map_err(|e| OdasError::io("set_nonblocking", e))?;
            let port = l
                .local_addr()
                .map_err(|e| OdasError::io("local_addr", e))?
                .port();
            ports[s.index()] = Some(port);
            bound.push((s, l));
        }
        let (tx, rx) = sync_channel(cfg.queue_capacity);
        let status = Stream::ALL
            .iter()
            .map(|&stream| StreamStatus {
                stream,
                port: ports[stream.index()].unwrap_or(0),
                connected: false,
                peer: None,
                connections: 0,
                waiting: 0,
                bytes: 0,
                messages: 0,
                errors: 0,
            })
            .collect();
        let window = cfg.join_window;
        let shared = Arc::new(Shared {
            cfg,
            shutdown: AtomicBool::new(false),
            readers: Default::default(),
            last_timestamp: Default::default(),
            status: Mutex::new(status),
            joiners: [
                Mutex::new(TrackJoiner::new(window)),
                Mutex::new(TrackJoiner::new(window)),
            ],
            threads: Mutex::new(Vec::new()),
        });
        for (s, l) in bound {
            let sh = shared.clone();
            let tx = tx.clone();
            let h = std::thread::Builder::new()
                .name(format!("odas-accept-{}", s.name()))
                .spawn(move || accept_loop(sh, s, l, tx))
                .map_err(|e| OdasError::io("spawning a listener thread", e))?;
            shared.threads.lock().unwrap().push(h);
        }
        Ok(Listener {
            shared,
            rx: Mutex::new(Some(rx)),
            ports,
        })
    }

    /// The bound port of a stream (useful with port 0), `None` if disabled.
    pub fn port(&self, s: Stream) -> Option<u16> {
        self.ports[s.index()]
    }

    /// The next event, waiting at most `timeout`; `None` on timeout or after shutdown.
    pub fn recv_timeout(&self, timeout: Duration) -> Option<LinkEvent> {
        self.recv_timeout_stamped(timeout).map(|(_, ev)| ev)
    }

    /// The next event with the time it was queued (its bytes had just been read), waiting at most
    /// `timeout`. A consumer that falls behind can still place events in time by their arrival.
    pub fn recv_timeout_stamped(&self, timeout: Duration) -> Option<(Instant, LinkEvent)> {
        let guard = self.rx.lock().unwrap();
        match guard.as_ref()?.recv_timeout(timeout) {
            Ok(ev) => Some(ev),
            Err(RecvTimeoutError::Timeout) | Err(RecvTimeoutError::Disconnected) => None,
        }
    }

    /// The next event if one is queued.
    pub fn try_recv(&self) -> Option<LinkEvent> {
        self.try_recv_stamped().map(|(_, ev)| ev)
    }

    /// The next event with the time it was queued, if one is queued.
    pub fn try_recv_stamped(&self) -> Option<(Instant, LinkEvent)> {
        self.rx.lock().unwrap().as_ref()?.try_recv().ok()
    }

    /// Connection state of every stream (disabled ones have port 0).
    pub fn status(&self) -> Vec<StreamStatus> {
        let mut st = self.shared.status.lock().unwrap().clone();
        for s in &mut st {
            let r = self.shared.readers[s.stream.index()].lock().unwrap();
            s.connected = r.reading.is_some();
            s.peer = r.reading.and_then(|c| r.peers.get(&c).cloned());
            s.waiting = r.waiting.len() as u64;
        }
        st
    }

    /// Stops accepting and reading, and joins the threads. Idempotent.
    pub fn shutdown(&self) {
        self.shared.shutdown.store(true, Ordering::SeqCst);
        // Dropping the receiver unblocks readers waiting on a full queue.
        drop(self.rx.lock().unwrap().take());
        loop {
            let h = self.shared.threads.lock().unwrap().pop();
            match h {
                Some(h) => {
                    let _ = h.join();
                }
                None => break,
            }
        }
    }
}

impl Drop for Listener {
    fn drop(&mut self) {
        self.shutdown();
    }
}

fn resolve(host: &str, port: u16) -> Result<SocketAddr> {
    let Ok(mut addrs) = (host, port).to_socket_addrs() else {
        return OdasError::config("host", format!("{host:?}"), "cannot be resolved");
    };
    match addrs.next() {
        Some(a) => Ok(a),
        None => OdasError::config("host", format!("{host:?}"), "resolves to no address"),
    }
}

fn send(tx: &Tx, shared: &Shared, ev: LinkEvent) -> bool {
    let mut item = (Instant::now(), ev);
    loop {
        match tx.try_send(item) {
            Ok(()) => return true,
            Err(TrySendError::Disconnected(_)) => return false,
            Err(TrySendError::Full(back)) => {
                if shared.shutdown.load(Ordering::SeqCst) {
                    return false;
                }
                item = back;
                std::thread::sleep(Duration::from_millis(2));
            }
        }
    }
}

fn is_timeout(e: &std::io::Error) -> bool {
    matches!(
        e.kind(),
        ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::Interrupted
    )
}

fn accept_loop(shared: Arc<Shared>, stream: Stream, l: TcpListener, tx: Tx) {
    let idx = stream.index();
    while !shared.shutdown.load(Ordering::SeqCst) {
        match l.accept() {
            Ok((sock, peer)) => {
                let _ = sock.set_nonblocking(false);
                let _ = sock.set_nodelay(true);
                let conn = {
                    let mut st = shared.status.lock().unwrap();
                    st[idx].connections += 1;
                    st[idx].connections
                };
                let peer = peer.to_string();
                // Whose turn it is is decided here, in accept order, before the reader runs; the
                // event is queued under the same lock, so it comes before this connection's data.
                {
                    let mut r = shared.readers[idx].lock().unwrap();
                    let reading = r.accept(conn, peer.clone());
                    let ev = LinkEvent::Connected {
                        stream,
                        connection: conn,
                        peer,
                        reading,
                    };
                    if !send(&tx, &shared, ev) {
                        return;
                    }
                }
                let sh = shared.clone();
                let tx2 = tx.clone();
                let spawned = std::thread::Builder::new()
                    .name(format!("odas-read-{}-{conn}", stream.name()))
                    .spawn(move || read_loop(sh, stream, conn, sock, tx2));
                if let Ok(h) = spawned {
                    let mut threads = shared.threads.lock().unwrap();
                    threads.retain(|t| !t.is_finished()); // readers of connections that ended
                    threads.push(h);
                }
            }
            // Nothing to accept, or a transient failure (out of file descriptors, an aborted
            // handshake): keep accepting.
            Err(_) => std::thread::sleep(POLL),
        }
    }
}

/// The joiner of an audio stream.
fn joiner_index(stream: Stream) -> Option<usize> {
    match stream {
        Stream::Separated => Some(0),
        Stream::Postfiltered => Some(1),
        Stream::Ssl | Stream::Sst => None,
    }
}

enum Decoder {
    Json(StreamParser),
    Audio(AudioDemux),
}

/// Waits, without reading, until `conn` has the stream; notes when it sends bytes meanwhile and
/// reports them once if they still wait after `takeover_idle` (a normal hand-over, an ODAS that
/// reconnects while its old socket drains, takes less). Returns why the wait ended: Ok(()) its
/// turn, Err(reason) it ended (peer closed, read error) or `None` on shutdown.
fn wait_turn(
    shared: &Shared,
    stream: Stream,
    conn: u64,
    sock: &TcpStream,
    tx: &Tx,
) -> Option<std::result::Result<(), String>> {
    let readers = &shared.readers[stream.index()];
    let _ = sock.set_read_timeout(Some(POLL));
    let mut probe = [0u8; 1];
    let mut data_since: Option<Instant> = None;
    let mut reported = false;
    loop {
        if shared.shutdown.load(Ordering::SeqCst) {
            return None;
        }
        let reading = {
            let r = readers.lock().unwrap();
            if r.is_reading(conn) {
                return Some(Ok(()));
            }
            r.reading.filter(|_| !r.ending)
        };
        if let Some(since) = data_since {
            // Its bytes wait in the socket; only its turn (or shutdown) ends the wait.
            if let (false, Some(reading)) = (reported, reading) {
                if since.elapsed() >= shared.cfg.takeover_idle {
                    reported = true;
                    let error = OdasError::Unread {
                        connection: conn,
                        reading,
                        idle_ms: shared.cfg.takeover_idle.as_millis() as u64,
                    };
                    shared.status.lock().unwrap()[stream.index()].errors += 1;
                    let ev = LinkEvent::Error {
                        stream,
                        connection: conn,
                        error,
                    };
                    if !send(tx, shared, ev) {
                        return None;
                    }
                }
            }
            std::thread::sleep(POLL);
            continue;
        }
        match sock.peek(&mut probe) {
            Ok(0) => return Some(Err("peer closed the connection while it waited".into())),
            Ok(_) => {
                readers.lock().unwrap().mark_data(conn);
                data_since = Some(Instant::now());
            }
            Err(e) if is_timeout(&e) => {}
            Err(e) => return Some(Err(format!("read error while it waited: {e}"))),
        }
    }
}

fn read_loop(shared: Arc<Shared>, stream: Stream, conn: u64, mut sock: TcpStream, tx: Tx) {
    let idx = stream.index();
    let cfg = &shared.cfg;
    let mut buf = vec![0u8; 64 * 1024];
    // (After an ODAS restart, SST timestamps start over; the joiner notices that by itself.)
    let mut dec = match stream {
        Stream::Ssl => Decoder::Json(StreamParser::with_cap(
            StreamKind::Ssl,
            cfg.odas.max_message_bytes,
        )),
        Stream::Sst => Decoder::Json(StreamParser::with_cap(
            StreamKind::Sst,
            cfg.odas.max_message_bytes,
        )),
        Stream::Separated | Stream::Postfiltered => Decoder::Audio(
            AudioDemux::new(cfg.channels, cfg.odas.hop_size as usize, cfg.format)
                .expect("validated at start"),
        ),
    };
    let (reason, was_read) = 'conn: loop {
        // Wait for the stream (at once for the first connection).
        match wait_turn(&shared, stream, conn, &sock, &tx) {
            None => return,
            Some(Err(reason)) => break 'conn (reason, false),
            Some(Ok(())) => {}
        }
        if let Decoder::Json(p) = &mut dec {
            let last = *shared.last_timestamp[idx].lock().unwrap();
            p.set_timestamp_guard(cfg.odas.max_timestamp_jump(), last);
        }
        let _ = sock.set_read_timeout(Some(READ_TIMEOUT));
        let mut delivered_at = Instant::now();
        loop {
            if shared.shutdown.load(Ordering::SeqCst) {
                return;
            }
            let delivered = match sock.read(&mut buf) {
                Ok(0) => break 'conn ("peer closed the connection".to_string(), true),
                Ok(n) => match decode(&shared, &tx, stream, conn, &mut dec, &buf[..n], false) {
                    None => return,
                    Some(d) => d,
                },
                Err(e) if is_timeout(&e) => 0,
                Err(e) => break 'conn (format!("read error: {e}"), true),
            };
            if delivered > 0 {
                delivered_at = Instant::now();
                continue;
            }
            // Nothing delivered by this read: a waiting connection that sends may take over.
            if delivered_at.elapsed() >= cfg.takeover_idle {
                let mut r = shared.readers[idx].lock().unwrap();
                if let Some(next) = r.yield_to_ready(conn) {
                    let reason = format!(
                        "connection {conn} delivered nothing for {} ms while connection {next} \
                         was sending",
                        delivered_at.elapsed().as_millis()
                    );
                    let ev = LinkEvent::Handover {
                        stream,
                        from: conn,
                        to: next,
                        reason,
                        idle: true,
                    };
                    if !send(&tx, &shared, ev) {
                        return;
                    }
                    continue 'conn;
                }
            }
        }
    };
    if was_read {
        shared.readers[idx].lock().unwrap().ending = true;
        if let Some(j) = joiner_index(stream) {
            // Audio can end before the SST messages of its last hops arrive on the other socket:
            // give them a moment before releasing those hops unmatched.
            let t0 = Instant::now();
            while shared.joiners[j].lock().unwrap().pending_from(conn) > 0
                && t0.elapsed() < JOIN_GRACE
                && !shared.shutdown.load(Ordering::SeqCst)
            {
                std::thread::sleep(Duration::from_millis(5));
            }
        }
        if decode(&shared, &tx, stream, conn, &mut dec, &[], true).is_none() {
            return;
        }
    }
    // The end and the hand-over are queued under the lock, before the next reader's data.
    let mut r = shared.readers[idx].lock().unwrap();
    let next = r.end(conn);
    let ended = LinkEvent::Disconnected {
        stream,
        connection: conn,
        reason,
        was_read,
    };
    if !send(&tx, &shared, ended) {
        return;
    }
    if let Some(to) = next {
        let reason = format!("connection {conn} ended");
        send(
            &tx,
            &shared,
            LinkEvent::Handover {
                stream,
                from: conn,
                to,
                reason,
                idle: false,
            },
        );
    }
}

/// Decodes one chunk (or the end of the stream) and sends the events. Audio events are sent while
/// the joiner is locked, so that hops reach the queue in the order the joiner releases them even
/// though two readers (SST and audio) release them. Returns how many messages (or audio hops) the
/// chunk completed, or None once the consumer is gone.
fn decode(
    shared: &Shared,
    tx: &Tx,
    stream: Stream,
    conn: u64,
    dec: &mut Decoder,
    data: &[u8],
    end: bool,
) -> Option<u64> {
    let (mut msgs, mut errs) = (0u64, 0u64);
    let mut ok = true;
    let mut released = Vec::new();
    match dec {
        Decoder::Json(p) => {
            let mut out = Vec::new();
            if end {
                p.finish(&mut out);
            } else {
                p.feed(data, &mut out);
            }
            *shared.last_timestamp[stream.index()].lock().unwrap() = p.last_timestamp();
            for ev in out {
                match ev {
                    Ok(Message::Ssl(m)) => {
                        msgs += 1;
                        ok = ok && send(tx, shared, LinkEvent::Ssl(m));
                    }
                    Ok(Message::Sst(m)) => {
                        msgs += 1;
                        let ids = m.track_ids();
                        let ts = m.timestamp;
                        ok = ok && send(tx, shared, LinkEvent::Sst(m));
                        for (j, audio_stream) in [(0, Stream::Separated), (1, Stream::Postfiltered)]
                        {
                            let mut jn = shared.joiners[j].lock().unwrap();
                            jn.push_sst_from(conn, ts, ids.clone(), &mut released);
                            for audio in released.drain(..) {
                                ok = ok
                                    && send(
                                        tx,
                                        shared,
                                        LinkEvent::Audio {
                                            stream: audio_stream,
                                            audio,
                                        },
                                    );
                            }
                        }
                    }
                    Err(error) => {
                        errs += 1;
                        ok = ok
                            && send(
                                tx,
                                shared,
                                LinkEvent::Error {
                                    stream,
                                    connection: conn,
                                    error,
                                },
                            );
                    }
                }
            }
        }
        Decoder::Audio(d) => {
            let j = joiner_index(stream).expect("an audio stream");
            if end {
                if let Some(error) = d.finish() {
                    errs += 1;
                    ok = ok
                        && send(
                            tx,
                            shared,
                            LinkEvent::Error {
                                stream,
                                connection: conn,
                                error,
                            },
                        );
                }
            }
            let mut hops = Vec::new();
            d.feed(data, &mut hops);
            msgs += hops.len() as u64;
            let mut jn = shared.joiners[j].lock().unwrap();
            for h in hops {
                jn.push_audio_from(conn, h, &mut released);
            }
            if end {
                jn.flush_from(conn, &mut released);
            }
            for audio in released.drain(..) {
                ok = ok && send(tx, shared, LinkEvent::Audio { stream, audio });
            }
        }
    }
    let mut st = shared.status.lock().unwrap();
    let s = &mut st[stream.index()];
    s.bytes += data.len() as u64;
    s.messages += msgs;
    s.errors += errs;
    ok.then_some(msgs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_connection_reads_and_later_ones_wait_in_order() {
        let mut r = Readers::default();
        assert_eq!(r.accept(1, "a".into()), None);
        assert_eq!(r.accept(2, "b".into()), Some(1));
        assert_eq!(r.accept(3, "c".into()), Some(1));
        assert!(r.is_reading(1));
        assert_eq!((r.has_data(2), r.has_data(3)), (Some(false), Some(false)));
        // Nobody sent anything: an idle reader keeps the stream.
        assert_eq!(r.ready(), None);
        assert_eq!(r.yield_to_ready(1), None);
        // The reader ends: the oldest waiting connection is next.
        assert_eq!(r.end(1), Some(2));
        assert!(r.is_reading(2) && r.has_data(3) == Some(false));
        assert_eq!(r.peers.keys().copied().collect::<Vec<_>>(), vec![2, 3]);
    }

    #[test]
    fn a_waiting_connection_that_sends_takes_over_and_the_idle_one_waits_again() {
        let mut r = Readers::default();
        r.accept(1, "odas".into());
        r.accept(2, "silent".into());
        r.accept(3, "sender".into());
        assert!(r.mark_data(3));
        assert!(!r.mark_data(3)); // reported once
        assert_eq!(r.ready(), Some(3));
        // Only the reader can yield.
        assert_eq!(r.yield_to_ready(2), None);
        assert_eq!(r.yield_to_ready(1), Some(3));
        assert!(r.is_reading(3));
        assert_eq!(r.has_data(1), Some(false));
        // The first reader sends again while 3 idles: it takes the stream back (oldest first).
        r.mark_data(1);
        assert_eq!(r.yield_to_ready(3), Some(1));
        // A waiting connection that ends changes nothing; the reader that ends hands over.
        assert_eq!(r.end(2), None);
        assert!(r.is_reading(1));
        assert_eq!(r.end(1), Some(3));
        assert_eq!(r.end(3), None);
        assert_eq!(r.reading, None);
        assert_eq!(r.accept(4, "next".into()), None);
        assert!(r.is_reading(4));
    }

    #[test]
    fn hosts_are_checked_without_lookups() {
        for ok in [
            "127.0.0.1",
            "0.0.0.0",
            "::1",
            "localhost",
            "robot-1.local",
            "a.b.c.",
        ] {
            assert!(check_host(ok).is_ok(), "{ok}");
        }
        for bad in [
            "",
            "999.1.1.1",
            "1.2.3",
            "-robot",
            "a..b",
            "robot_1",
            "bad host",
        ] {
            let e = check_host(bad).unwrap_err().to_string();
            assert!(e.contains("host") && e.contains(&format!("{bad:?}")), "{e}");
        }
    }

    #[test]
    fn validate_names_the_field_and_value() {
        let ok = ListenerConfig::default();
        assert!(ok.validate().is_ok());
        let cases: Vec<(ListenerConfig, &str)> = vec![
            (
                ListenerConfig {
                    channels: 0,
                    ..ok.clone()
                },
                "channels = 0",
            ),
            (
                ListenerConfig {
                    queue_capacity: 0,
                    ..ok.clone()
                },
                "queue_capacity = 0",
            ),
            (
                ListenerConfig {
                    join_window: 0,
                    ..ok.clone()
                },
                "join_window = 0",
            ),
            (
                ListenerConfig {
                    host: "999.1.1.1".into(),
                    ..ok.clone()
                },
                "host = \"999.1.1.1\"",
            ),
            (
                ListenerConfig {
                    sst_port: Some(9001),
                    ..ok.clone()
                },
                "sst_port = 9001 (= ssl_port)",
            ),
            (
                ListenerConfig {
                    ssl_port: None,
                    sst_port: None,
                    separated_port: None,
                    postfiltered_port: None,
                    ..ok.clone()
                },
                "ports = none",
            ),
            (
                ListenerConfig {
                    odas: OdasConfig {
                        hop_size: 0,
                        ..Default::default()
                    },
                    ..ok.clone()
                },
                "hop_size = 0",
            ),
            (
                ListenerConfig {
                    odas: OdasConfig {
                        max_message_bytes: 0,
                        ..Default::default()
                    },
                    ..ok.clone()
                },
                "max_message_bytes = 0",
            ),
        ];
        for (cfg, want) in cases {
            let e = cfg.validate().unwrap_err();
            assert!(matches!(e, OdasError::Config { .. }), "{e:?}");
            assert!(e.to_string().contains(want), "{e} (want {want})");
            // start() refuses the same settings before binding anything
            let e = Listener::start(cfg).err().unwrap().to_string();
            assert!(e.contains(want), "{e}");
        }
        // Several streams on port 0 are fine: each gets its own free port.
        let zeros = ListenerConfig {
            ssl_port: Some(0),
            sst_port: Some(0),
            ..ok
        };
        assert!(zeros.validate().is_ok());
    }
}
