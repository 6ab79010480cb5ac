//! TCP listener for the ODAS socket sinks. ODAS is the TCP client: we listen first, accept its
//! connection, and never close first (ODAS dies of SIGPIPE when its peer closes). A new connection
//! on a port replaces the old one (ODAS restarted); the old socket is still drained, unparsed,
//! until its peer closes it. Everything arrives as [`LinkEvent`]s on one bounded queue; when the
//! queue is full, the readers stop reading and TCP back-pressure makes ODAS wait (it is not closed).
use std::io::{ErrorKind, Read};
use std::net::{SocketAddr, TcpListener, TcpStream, ToSocketAddrs};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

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
    /// ODAS connected (connection numbers count up per stream from 1).
    Connected {
        stream: Stream,
        connection: u64,
        peer: String,
    },
    /// A connection ended (peer closed, error, or replaced by a newer one).
    Disconnected {
        stream: Stream,
        connection: u64,
        reason: String,
    },
    /// A malformed message or partial hop; the stream goes on.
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
    pub connected: bool,
    pub peer: Option<String>,
    /// Connections accepted so far.
    pub connections: u64,
    pub bytes: u64,
    /// Messages (JSON streams) or hops (audio streams) delivered.
    pub messages: u64,
    pub errors: u64,
}

struct Shared {
    cfg: ListenerConfig,
    shutdown: AtomicBool,
    latest: [AtomicU64; 4],
    current: [AtomicU64; 4],
    active: [AtomicBool; 4],
    status: Mutex<Vec<StreamStatus>>,
    joiners: [Mutex<TrackJoiner>; 2],
    threads: Mutex<Vec<JoinHandle<()>>>,
}

/// The running listener; dropping it stops the threads.
pub struct Listener {
    shared: Arc<Shared>,
    rx: Mutex<Option<Receiver<LinkEvent>>>,
    ports: [Option<u16>; 4],
}

const POLL: Duration = Duration::from_millis(20);
const READ_TIMEOUT: Duration = Duration::from_millis(100);

impl Listener {
    /// Binds every enabled port and starts accepting.
    pub fn start(cfg: ListenerConfig) -> Result<Listener> {
        cfg.odas.validate()?;
        // Validate the audio layout up front (the readers create their demuxers later).
        AudioDemux::new(cfg.channels, cfg.odas.hop_size as usize, cfg.format)?;
        if cfg.queue_capacity == 0 {
            return Err(OdasError::Config {
                field: "queue_capacity",
                value: "0".into(),
                reason: "must be positive",
            });
        }
        let mut bound = Vec::new();
        let mut ports = [None; 4];
        for s in Stream::ALL {
            let Some(port) = cfg.port(s) else { continue };
            let addr = resolve(&cfg.host, port)?;
            let l = TcpListener::bind(addr)
                .map_err(|e| OdasError::io(format!("binding the {} port {addr}", s.name()), e))?;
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
                bytes: 0,
                messages: 0,
                errors: 0,
            })
            .collect();
        let window = cfg.join_window;
        let shared = Arc::new(Shared {
            cfg,
            shutdown: AtomicBool::new(false),
            latest: Default::default(),
            current: Default::default(),
            active: Default::default(),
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
        let guard = self.rx.lock().unwrap();
        match guard.as_ref()?.recv_timeout(timeout) {
            Ok(ev) => Some(ev),
            Err(RecvTimeoutError::Timeout) | Err(RecvTimeoutError::Disconnected) => None,
        }
    }

    /// The next event if one is queued.
    pub fn try_recv(&self) -> Option<LinkEvent> {
        self.rx.lock().unwrap().as_ref()?.try_recv().ok()
    }

    /// Connection state of every stream (disabled ones have port 0).
    pub fn status(&self) -> Vec<StreamStatus> {
        self.shared.status.lock().unwrap().clone()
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
    (host, port)
        .to_socket_addrs()
        .map_err(|e| OdasError::io(format!("resolving host {host:?}"), e))?
        .next()
        .ok_or_else(|| OdasError::Config {
            field: "host",
            value: host.into(),
            reason: "resolves to no address",
        })
}

fn send(tx: &SyncSender<LinkEvent>, shared: &Shared, ev: LinkEvent) -> bool {
    let mut ev = ev;
    loop {
        match tx.try_send(ev) {
            Ok(()) => return true,
            Err(TrySendError::Disconnected(_)) => return false,
            Err(TrySendError::Full(back)) => {
                if shared.shutdown.load(Ordering::SeqCst) {
                    return false;
                }
                ev = back;
                std::thread::sleep(Duration::from_millis(2));
            }
        }
    }
}

// Connection hand-over. `latest[i]` is the newest accepted connection of stream i, `current[i]` the
// one whose bytes are parsed, `active[i]` whether current's reader is parsing. A new connection
// waits (unread: TCP holds its bytes) until the old reader yields: at the old connection's end, when
// it has been idle for a read timeout, or `HANDOVER` after the new one arrived. So the messages an
// old ODAS sent before it died are all parsed, in order, before the new ones, and a zombie
// connection cannot hold the stream. A yielded connection is drained unparsed until its peer closes.

const HANDOVER: Duration = Duration::from_secs(1);

fn accept_loop(shared: Arc<Shared>, stream: Stream, l: TcpListener, tx: SyncSender<LinkEvent>) {
    let idx = stream.index();
    while !shared.shutdown.load(Ordering::SeqCst) {
        match l.accept() {
            Ok((sock, peer)) => {
                let _ = sock.set_nonblocking(false);
                let _ = sock.set_read_timeout(Some(READ_TIMEOUT));
                let _ = sock.set_nodelay(true);
                let conn = shared.latest[idx].fetch_add(1, Ordering::SeqCst) + 1;
                {
                    let mut st = shared.status.lock().unwrap();
                    let s = &mut st[idx];
                    s.connected = true;
                    s.peer = Some(peer.to_string());
                    s.connections = conn;
                }
                // Nobody parsing: this connection takes the stream now (claimed here, before its
                // reader thread runs, so that a quick next connection cannot skip it).
                if shared.active[idx]
                    .compare_exchange(false, true, Ordering::SeqCst, Ordering::SeqCst)
                    .is_ok()
                {
                    shared.current[idx].store(conn, Ordering::SeqCst);
                }
                if !send(
                    &tx,
                    &shared,
                    LinkEvent::Connected {
                        stream,
                        connection: conn,
                        peer: peer.to_string(),
                    },
                ) {
                    return;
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
            Err(e) if e.kind() == ErrorKind::WouldBlock || e.kind() == ErrorKind::Interrupted => {
                std::thread::sleep(POLL)
            }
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

/// Gives the stream to the newest connection (called by the reader of `conn` when it stops parsing).
fn hand_over(shared: &Shared, idx: usize, conn: u64) {
    let latest = shared.latest[idx].load(Ordering::SeqCst);
    if latest > conn {
        // The newest connection is waiting: it takes the stream (still marked active).
        let _ =
            shared.current[idx].compare_exchange(conn, latest, Ordering::SeqCst, Ordering::SeqCst);
    } else {
        shared.active[idx].store(false, Ordering::SeqCst);
        // A connection accepted between the load and the store saw `active` still set: give it the
        // stream now.
        let latest = shared.latest[idx].load(Ordering::SeqCst);
        if latest > conn
            && shared.active[idx]
                .compare_exchange(false, true, Ordering::SeqCst, Ordering::SeqCst)
                .is_ok()
        {
            shared.current[idx].store(latest, Ordering::SeqCst);
        }
    }
}

fn read_loop(
    shared: Arc<Shared>,
    stream: Stream,
    conn: u64,
    mut sock: TcpStream,
    tx: SyncSender<LinkEvent>,
) {
    let idx = stream.index();
    let cfg = &shared.cfg;
    let mut buf = vec![0u8; 64 * 1024];
    // Wait for our turn; a newer connection may skip us (then we only drain).
    let parse = loop {
        if shared.shutdown.load(Ordering::SeqCst) {
            return;
        }
        let cur = shared.current[idx].load(Ordering::SeqCst);
        if cur == conn {
            break true;
        }
        if cur > conn {
            break false;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    if parse {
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
        let mut newer_since: Option<std::time::Instant> = None;
        let (reason, eof) = loop {
            if shared.shutdown.load(Ordering::SeqCst) {
                return;
            }
            let newer = shared.latest[idx].load(Ordering::SeqCst) > conn;
            if newer
                && newer_since
                    .get_or_insert_with(std::time::Instant::now)
                    .elapsed()
                    >= HANDOVER
            {
                break (
                    format!(
                        "replaced by connection {}",
                        shared.latest[idx].load(Ordering::SeqCst)
                    ),
                    false,
                );
            }
            match sock.read(&mut buf) {
                Ok(0) => break ("peer closed the connection".to_string(), true),
                Ok(n) => {
                    if !decode(&shared, &tx, stream, conn, &mut dec, &buf[..n], false) {
                        return;
                    }
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::Interrupted
                    ) =>
                {
                    if newer {
                        break (
                            format!(
                                "replaced by connection {}",
                                shared.latest[idx].load(Ordering::SeqCst)
                            ),
                            false,
                        );
                    }
                }
                Err(e) => break (format!("read error: {e}"), true),
            }
        };
        if let Some(j) = joiner_index(stream) {
            // Audio can end before the SST messages of its last hops arrive on the other socket:
            // give them a moment before releasing those hops unmatched.
            let t0 = std::time::Instant::now();
            while shared.joiners[j].lock().unwrap().pending_from(conn) > 0
                && t0.elapsed() < HANDOVER
                && !shared.shutdown.load(Ordering::SeqCst)
            {
                std::thread::sleep(Duration::from_millis(5));
            }
        }
        if !decode(&shared, &tx, stream, conn, &mut dec, &[], true) {
            return;
        }
        let newest = shared.latest[idx].load(Ordering::SeqCst) == conn;
        if newest {
            shared.status.lock().unwrap()[idx].connected = false;
        }
        if !send(
            &tx,
            &shared,
            LinkEvent::Disconnected {
                stream,
                connection: conn,
                reason,
            },
        ) {
            return;
        }
        hand_over(&shared, idx, conn);
        if eof {
            return;
        }
    }
    // Superseded: keep reading (never close first) until the peer closes.
    while !shared.shutdown.load(Ordering::SeqCst) {
        match sock.read(&mut buf) {
            Ok(0) => return,
            Ok(_) => {}
            Err(e)
                if matches!(
                    e.kind(),
                    ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::Interrupted
                ) => {}
            Err(_) => return,
        }
    }
}

/// Decodes one chunk (or the end of the stream) and sends the events. Audio events are sent while
/// the joiner is locked, so that hops reach the queue in the order the joiner releases them even
/// though two readers (SST and audio) release them. Returns false once the consumer is gone.
fn decode(
    shared: &Shared,
    tx: &SyncSender<LinkEvent>,
    stream: Stream,
    conn: u64,
    dec: &mut Decoder,
    data: &[u8],
    end: bool,
) -> bool {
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
    ok
}
