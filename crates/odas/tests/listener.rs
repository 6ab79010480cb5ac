//! The TCP listener with a minimal ODAS-like client (ODAS is the TCP client).
mod common;
use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

use common::read;
use odas::{LinkEvent, Listener, ListenerConfig, Stream};

fn ephemeral() -> ListenerConfig {
    ListenerConfig {
        ssl_port: Some(0),
        sst_port: Some(0),
        separated_port: Some(0),
        postfiltered_port: None,
        ..Default::default()
    }
}

/// Splits a capture file into its messages the way ODAS writes them (one write per message).
fn messages(data: &[u8]) -> Vec<&[u8]> {
    let mut out = Vec::new();
    let mut start = 0;
    for i in 0..data.len().saturating_sub(1) {
        if data[i] == b'}' && data[i + 1] == b'\n' && (i + 2 == data.len() || data[i + 2] == b'{') {
            out.push(&data[start..i + 2]);
            start = i + 2;
        }
    }
    out
}

fn collect(l: &Listener, until: impl Fn(&[LinkEvent]) -> bool) -> Vec<LinkEvent> {
    let mut evs = Vec::new();
    let t0 = Instant::now();
    while !until(&evs) {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "timed out; {} events",
            evs.len()
        );
        if let Some(e) = l.recv_timeout(Duration::from_millis(50)) {
            evs.push(e);
        }
    }
    evs
}

#[test]
fn loopback_every_message_once_in_order_across_a_reconnect() {
    // A join window longer than the capture: at full speed the audio reader may run far ahead of
    // the SST reader (the window's own behaviour is tested in tests/audio.rs).
    let l = Listener::start(ListenerConfig {
        join_window: 4096,
        ..ephemeral()
    })
    .unwrap();
    let sst = read("caller_vs_speaker", "sst.json");
    let raw = read("caller_vs_speaker", "separated.raw");
    let msgs: Vec<Vec<u8>> = messages(&sst).into_iter().map(|m| m.to_vec()).collect();
    assert_eq!(msgs.len(), 1501);
    let (sst_port, sep_port) = (
        l.port(Stream::Sst).unwrap(),
        l.port(Stream::Separated).unwrap(),
    );
    let client = std::thread::spawn(move || {
        // First run: 700 hops, then ODAS "restarts" and streams everything from the start.
        for n in [700usize, 1501] {
            let mut s = TcpStream::connect(("127.0.0.1", sst_port)).unwrap();
            let mut a = TcpStream::connect(("127.0.0.1", sep_port)).unwrap();
            for (i, m) in msgs.iter().take(n).enumerate() {
                s.write_all(m).unwrap();
                a.write_all(&raw[i * 1024..(i + 1) * 1024]).unwrap();
            }
            s.flush().unwrap();
            std::thread::sleep(Duration::from_millis(200));
        }
    });
    let evs = collect(&l, |e| {
        e.iter().filter(|e| matches!(e, LinkEvent::Sst(_))).count() == 2201
            && e.iter()
                .filter(|e| matches!(e, LinkEvent::Audio { .. }))
                .count()
                == 2201
    });
    client.join().unwrap();
    let ts: Vec<u64> = evs
        .iter()
        .filter_map(|e| {
            if let LinkEvent::Sst(m) = e {
                Some(m.timestamp)
            } else {
                None
            }
        })
        .collect();
    let expect: Vec<u64> = (1..=700).chain(1..=1501).collect();
    assert_eq!(ts, expect);
    assert!(!evs.iter().any(|e| matches!(e, LinkEvent::Error { .. })));
    // Audio carries the ids of the SST message of its own hop.
    let sst_ids: std::collections::HashMap<u64, Vec<u64>> = evs
        .iter()
        .filter_map(|e| {
            if let LinkEvent::Sst(m) = e {
                Some((m.timestamp, m.track_ids()))
            } else {
                None
            }
        })
        .collect();
    let audio: Vec<_> = evs
        .iter()
        .filter_map(|e| {
            if let LinkEvent::Audio { audio, .. } = e {
                Some(audio)
            } else {
                None
            }
        })
        .collect();
    let audio_ts: Vec<u64> = audio.iter().map(|a| a.hop.timestamp()).collect();
    assert_eq!(audio_ts, expect, "audio hops once each, in order");
    for a in &audio[700..] {
        assert_eq!(a.track_ids.as_ref(), sst_ids.get(&a.hop.timestamp()));
    }
    let connects = evs
        .iter()
        .filter(|e| {
            matches!(
                e,
                LinkEvent::Connected {
                    stream: Stream::Sst,
                    ..
                }
            )
        })
        .count();
    assert_eq!(connects, 2);
    let st = l.status();
    assert_eq!(st[1].connections, 2);
    assert_eq!(st[1].messages, 2201);
}

#[test]
fn never_closes_first_and_survives_a_malformed_message() {
    let l = Listener::start(ephemeral()).unwrap();
    let mut s = TcpStream::connect(("127.0.0.1", l.port(Stream::Ssl).unwrap())).unwrap();
    let ssl = read("caller_only", "ssl.json");
    let msgs = messages(&ssl);
    s.write_all(msgs[0]).unwrap();
    s.write_all(b"{\"timeStamp\": oops}\n").unwrap();
    s.write_all(msgs[1]).unwrap();
    let evs = collect(&l, |e| {
        e.iter().filter(|e| matches!(e, LinkEvent::Ssl(_))).count() == 2
    });
    assert!(evs.iter().any(|e| matches!(
        e,
        LinkEvent::Error {
            stream: Stream::Ssl,
            ..
        }
    )));
    assert!(l.status()[0].connected);
    // Idle for a while: the server must not close (a read would return 0 on EOF).
    s.set_read_timeout(Some(Duration::from_millis(300)))
        .unwrap();
    let mut b = [0u8; 1];
    match s.read(&mut b) {
        Err(e) => assert!(matches!(
            e.kind(),
            std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
        )),
        Ok(n) => panic!("server closed or wrote ({n} bytes)"),
    }
    s.write_all(msgs[2]).unwrap();
    drop(s);
    let evs = collect(&l, |e| {
        e.iter()
            .any(|e| matches!(e, LinkEvent::Disconnected { .. }))
    });
    assert!(matches!(evs[0], LinkEvent::Ssl(ref m) if m.timestamp == 3));
    assert!(!l.status()[0].connected);
}

fn sst_timestamps(evs: &[LinkEvent]) -> Vec<u64> {
    evs.iter()
        .filter_map(|e| match e {
            LinkEvent::Sst(m) => Some(m.timestamp),
            _ => None,
        })
        .collect()
}

#[test]
fn a_new_connection_that_sends_replaces_a_silent_old_one() {
    let l = Listener::start(ephemeral()).unwrap();
    let port = l.port(Stream::Sst).unwrap();
    let sst = read("caller_only", "sst.json");
    let msgs = messages(&sst);
    let mut old = TcpStream::connect(("127.0.0.1", port)).unwrap();
    old.write_all(msgs[0]).unwrap();
    collect(&l, |e| e.iter().any(|e| matches!(e, LinkEvent::Sst(_))));
    let mut new = TcpStream::connect(("127.0.0.1", port)).unwrap();
    let evs = collect(&l, |e| {
        e.iter()
            .any(|e| matches!(e, LinkEvent::Connected { connection: 2, .. }))
    });
    assert!(evs.iter().any(|e| matches!(
        e,
        LinkEvent::Connected {
            connection: 2,
            reading: Some(1),
            ..
        }
    )));
    // The silent old connection yields once the new one has sent something (reported first).
    new.write_all(msgs[5]).unwrap();
    let evs = collect(&l, |e| e.iter().any(|e| matches!(e, LinkEvent::Sst(_))));
    let kinds: Vec<String> = evs
        .iter()
        .map(|e| match e {
            LinkEvent::Error {
                connection, error, ..
            } => format!("error {connection} {}", error.kind()),
            LinkEvent::Handover { from, to, idle, .. } => format!("handover {from} {to} {idle}"),
            LinkEvent::Sst(m) => format!("sst {}", m.timestamp),
            e => format!("{e:?}"),
        })
        .collect();
    // (The new one's bytes may be reported as waiting first: both take the takeover time.)
    let kinds: Vec<&String> = kinds.iter().filter(|k| *k != "error 2 unread").collect();
    assert_eq!(kinds, ["handover 1 2 true", "sst 6"]);
    assert_eq!(l.status()[1].waiting, 1);
    // The old socket waits, unread and open; what it sends now is read if it takes the stream
    // back, which it does once the new one idles.
    old.write_all(msgs[1]).unwrap();
    let evs = collect(&l, |e| e.iter().any(|e| matches!(e, LinkEvent::Sst(_))));
    assert_eq!(sst_timestamps(&evs), vec![2]);
    assert!(evs
        .iter()
        .any(|e| matches!(e, LinkEvent::Handover { from: 2, to: 1, .. })));
    assert_eq!(l.status()[1].connections, 2);
}

#[test]
fn a_silent_client_cannot_take_a_stream_from_a_live_sender() {
    // A takeover time far above any scheduling hiccup: the live sender below writes every 8 ms.
    let l = Listener::start(ListenerConfig {
        takeover_idle: Duration::from_secs(1),
        ..ephemeral()
    })
    .unwrap();
    let port = l.port(Stream::Sst).unwrap();
    let sst = read("caller_only", "sst.json");
    let msgs: Vec<Vec<u8>> = messages(&sst).into_iter().map(|m| m.to_vec()).collect();
    let mut live = TcpStream::connect(("127.0.0.1", port)).unwrap();
    live.write_all(&msgs[0]).unwrap();
    collect(&l, |e| e.iter().any(|e| matches!(e, LinkEvent::Sst(_))));
    // A client that connects and sends nothing, then one that sends garbage.
    let silent = TcpStream::connect(("127.0.0.1", port)).unwrap();
    let mut garbage = TcpStream::connect(("127.0.0.1", port)).unwrap();
    garbage.write_all(b"not odas at all\n").unwrap();
    // The live sender goes on for twice the takeover time.
    for m in &msgs[1..250] {
        live.write_all(m).unwrap();
        std::thread::sleep(Duration::from_millis(8));
    }
    let evs = collect(&l, |e| sst_timestamps(e).len() == 249);
    assert_eq!(sst_timestamps(&evs), (2..=250).collect::<Vec<_>>());
    assert!(!evs.iter().any(|e| matches!(
        e,
        LinkEvent::Handover { .. } | LinkEvent::Disconnected { .. }
    )));
    // The garbage sender is reported once (its bytes waited longer than the takeover time), the
    // silent one only by its connection event.
    let unread: Vec<u64> = evs
        .iter()
        .filter_map(|e| match e {
            LinkEvent::Error {
                connection, error, ..
            } if error.kind() == "unread" => Some(*connection),
            _ => None,
        })
        .collect();
    assert_eq!(unread, vec![3]);
    let st = l.status();
    assert_eq!((st[1].connections, st[1].waiting), (3, 2));
    // The live sender dies: the waiting client that sent bytes takes over, not the silent one.
    drop(live);
    let evs = collect(&l, |e| {
        e.iter()
            .any(|e| matches!(e, LinkEvent::Error { connection: 3, .. }))
    });
    assert!(evs.iter().any(|e| matches!(
        e,
        LinkEvent::Disconnected {
            connection: 1,
            was_read: true,
            ..
        }
    )));
    assert!(evs.iter().any(|e| matches!(
        e,
        LinkEvent::Handover {
            from: 1,
            to: 3,
            idle: false,
            ..
        }
    )));
    drop(silent);
    let evs = collect(&l, |e| {
        e.iter()
            .any(|e| matches!(e, LinkEvent::Disconnected { connection: 2, .. }))
    });
    assert!(evs.iter().any(|e| matches!(
        e,
        LinkEvent::Disconnected {
            connection: 2,
            was_read: false,
            ..
        }
    )));
}

#[test]
fn odas_takes_a_stream_from_a_silent_client_that_connected_first() {
    let l = Listener::start(ephemeral()).unwrap();
    let port = l.port(Stream::Ssl).unwrap();
    let ssl = read("caller_only", "ssl.json");
    let msgs = messages(&ssl);
    let squatter = TcpStream::connect(("127.0.0.1", port)).unwrap();
    collect(&l, |e| {
        e.iter()
            .any(|e| matches!(e, LinkEvent::Connected { reading: None, .. }))
    });
    let mut odas = TcpStream::connect(("127.0.0.1", port)).unwrap();
    for m in &msgs[..5] {
        odas.write_all(m).unwrap();
    }
    let evs = collect(&l, |e| {
        e.iter().filter(|e| matches!(e, LinkEvent::Ssl(_))).count() == 5
    });
    assert!(evs.iter().any(|e| matches!(
        e,
        LinkEvent::Handover {
            from: 1,
            to: 2,
            idle: true,
            ..
        }
    )));
    let st = l.status();
    assert!(st[0].connected && st[0].waiting == 1);
    drop(squatter);
}

#[test]
fn timestamps_far_ahead_are_dropped_across_connections_and_restarts_pass() {
    let l = Listener::start(ephemeral()).unwrap();
    let port = l.port(Stream::Ssl).unwrap();
    let msg = |ts: u64| {
        format!("{{\n    \"timeStamp\": {ts},\n    \"src\": [\n        {{ \"x\": 0.1, \"y\": 0.0, \"z\": 0.99, \"E\": 0.3 }}\n    ]\n}}\n")
    };
    let mut a = TcpStream::connect(("127.0.0.1", port)).unwrap();
    for ts in [1u64, 2, 1_000_000_000, 3] {
        a.write_all(msg(ts).as_bytes()).unwrap();
    }
    drop(a);
    let evs = collect(&l, |e| {
        e.iter()
            .any(|e| matches!(e, LinkEvent::Disconnected { .. }))
    });
    let ts: Vec<u64> = evs
        .iter()
        .filter_map(|e| match e {
            LinkEvent::Ssl(m) => Some(m.timestamp),
            _ => None,
        })
        .collect();
    assert_eq!(ts, vec![1, 2, 3]);
    let jumps: Vec<String> = evs
        .iter()
        .filter_map(|e| match e {
            LinkEvent::Error { error, .. } if error.kind() == "timestamp_jump" => {
                Some(error.to_string())
            }
            _ => None,
        })
        .collect();
    assert_eq!(jumps.len(), 1);
    assert!(jumps[0].contains("timeStamp 1000000000"), "{}", jumps[0]);
    // A new connection is checked against the stream's last timestamp (3), and may restart at 1.
    let mut b = TcpStream::connect(("127.0.0.1", port)).unwrap();
    for ts in [2_000_000_000u64, 1, 2] {
        b.write_all(msg(ts).as_bytes()).unwrap();
    }
    let evs = collect(&l, |e| {
        e.iter().filter(|e| matches!(e, LinkEvent::Ssl(_))).count() == 2
    });
    assert!(evs
        .iter()
        .any(|e| matches!(e, LinkEvent::Error { error, .. } if error.kind() == "timestamp_jump")));
}

#[test]
fn an_old_connections_last_messages_come_before_the_new_ones() {
    let l = Listener::start(ephemeral()).unwrap();
    let port = l.port(Stream::Sst).unwrap();
    let sst = read("caller_only", "sst.json");
    let msgs = messages(&sst);
    // The old ODAS writes 300 messages and dies; the new one connects at once and writes 10.
    let mut old = TcpStream::connect(("127.0.0.1", port)).unwrap();
    for m in &msgs[..300] {
        old.write_all(m).unwrap();
    }
    drop(old);
    let mut new = TcpStream::connect(("127.0.0.1", port)).unwrap();
    for m in &msgs[..10] {
        new.write_all(m).unwrap();
    }
    let evs = collect(&l, |e| {
        e.iter().filter(|e| matches!(e, LinkEvent::Sst(_))).count() == 310
    });
    let ts: Vec<u64> = evs
        .iter()
        .filter_map(|e| {
            if let LinkEvent::Sst(m) = e {
                Some(m.timestamp)
            } else {
                None
            }
        })
        .collect();
    assert_eq!(ts, (1..=300).chain(1..=10).collect::<Vec<_>>());
}

#[test]
fn postfiltered_audio_is_joined_with_sst_too() {
    let cfg = ListenerConfig {
        postfiltered_port: Some(0),
        separated_port: None,
        ssl_port: None,
        ..ephemeral()
    };
    let l = Listener::start(cfg).unwrap();
    assert_eq!(l.port(Stream::Separated), None);
    let sst = read("caller_vs_speaker", "sst.json");
    let raw = read("caller_vs_speaker", "separated.raw");
    let msgs = messages(&sst);
    let mut s = TcpStream::connect(("127.0.0.1", l.port(Stream::Sst).unwrap())).unwrap();
    let mut a = TcpStream::connect(("127.0.0.1", l.port(Stream::Postfiltered).unwrap())).unwrap();
    for i in 0..300 {
        a.write_all(&raw[i * 1024..(i + 1) * 1024]).unwrap();
        s.write_all(msgs[i]).unwrap();
    }
    let evs = collect(&l, |e| {
        e.iter()
            .filter(|e| matches!(e, LinkEvent::Audio { .. }))
            .count()
            == 300
    });
    let ids: std::collections::HashMap<u64, Vec<u64>> = evs
        .iter()
        .filter_map(|e| {
            if let LinkEvent::Sst(m) = e {
                Some((m.timestamp, m.track_ids()))
            } else {
                None
            }
        })
        .collect();
    for e in &evs {
        if let LinkEvent::Audio { stream, audio } = e {
            assert_eq!(*stream, Stream::Postfiltered);
            assert_eq!(audio.track_ids.as_ref(), ids.get(&audio.hop.timestamp()));
        }
    }
    let st = l.status();
    assert_eq!((st[3].messages, st[3].bytes), (300, 300 * 1024));
}

#[test]
fn a_taken_port_is_an_error_naming_it() {
    let a = Listener::start(ephemeral()).unwrap();
    let cfg = ListenerConfig {
        ssl_port: a.port(Stream::Ssl),
        sst_port: None,
        separated_port: None,
        postfiltered_port: None,
        ..Default::default()
    };
    let err = Listener::start(cfg).err().unwrap();
    assert_eq!(err.kind(), "bind");
    let msg = err.to_string();
    let port = a.port(Stream::Ssl).unwrap();
    assert!(msg.contains(&format!("ssl_port = {port}")), "{msg}");
}

#[test]
fn events_carry_the_time_they_were_queued() {
    let l = Listener::start(ephemeral()).unwrap();
    let ssl = read("caller_only", "ssl.json");
    let msgs = messages(&ssl);
    let t0 = Instant::now();
    let mut s = TcpStream::connect(("127.0.0.1", l.port(Stream::Ssl).unwrap())).unwrap();
    for m in &msgs[..20] {
        s.write_all(m).unwrap();
    }
    let mut stamps = Vec::new();
    while stamps.len() < 21 {
        assert!(t0.elapsed() < Duration::from_secs(20));
        if let Some((at, _)) = l.recv_timeout_stamped(Duration::from_millis(50)) {
            stamps.push(at);
        }
    }
    let now = Instant::now();
    assert!(stamps.windows(2).all(|w| w[0] <= w[1]), "queued in order");
    assert!(stamps.iter().all(|&at| t0 <= at && at <= now));
}
