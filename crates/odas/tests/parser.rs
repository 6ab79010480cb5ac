//! Stream parser: chunking invariance, tolerance, malformed input and bounded memory.
mod common;
use common::{read, SCENES};
use odas::{parse_all, Message, OdasError, ParseEvent, StreamKind, StreamParser};
use proptest::prelude::*;

fn feed_chunks(kind: StreamKind, data: &[u8], cuts: &[usize]) -> Vec<ParseEvent> {
    let mut p = StreamParser::new(kind);
    let mut out = Vec::new();
    let mut start = 0;
    for &c in cuts {
        let c = c.clamp(start, data.len());
        p.feed(&data[start..c], &mut out);
        start = c;
    }
    p.feed(&data[start..], &mut out);
    p.finish(&mut out);
    out
}

fn messages(events: &[ParseEvent]) -> Vec<Message> {
    events
        .iter()
        .filter_map(|e| e.as_ref().ok().cloned())
        .collect()
}

fn errors(events: &[ParseEvent]) -> Vec<&OdasError> {
    events.iter().filter_map(|e| e.as_ref().err()).collect()
}

fn ssl(ts: u64) -> String {
    format!(
        "{{\n    \"timeStamp\": {ts},\n    \"src\": [\n        {{ \"x\": 0.100, \"y\": -0.000, \"z\": 0.995, \"E\": 0.{ts:03} }},\n        {{ \"x\": -0.500, \"y\": 0.500, \"z\": 0.707, \"E\": 0.080 }}\n    ]\n}}\n"
    )
}

fn timestamps(events: &[ParseEvent]) -> Vec<u64> {
    messages(events).iter().map(|m| m.timestamp()).collect()
}

#[test]
fn whole_capture_files_parse_without_errors() {
    for name in SCENES {
        for (file, kind) in [("ssl.json", StreamKind::Ssl), ("sst.json", StreamKind::Sst)] {
            let ev = parse_all(kind, 64 * 1024, &read(name, file));
            assert!(errors(&ev).is_empty(), "{name}/{file}: {:?}", errors(&ev));
            assert_eq!(
                timestamps(&ev),
                (1..=1501).collect::<Vec<_>>(),
                "{name}/{file}"
            );
        }
    }
}

#[test]
fn values_match_the_text() {
    let ev = parse_all(StreamKind::Ssl, 1 << 16, ssl(7).as_bytes());
    let Ok(Message::Ssl(m)) = &ev[0] else {
        panic!("{ev:?}")
    };
    assert_eq!(m.timestamp, 7);
    assert_eq!(m.pots[0].x, 0.1);
    assert!(
        m.pots[0].y == 0.0 && m.pots[0].y.is_sign_negative(),
        "-0.000 keeps its sign"
    );
    assert_eq!(m.pots[0].energy, 0.007);
    assert_eq!(m.pots[1].z, 0.707);
}

#[test]
fn tolerates_whitespace_exponents_and_unknown_fields() {
    let text = concat!(
        "{\"timeStamp\":1,\"src\":[{\"x\":1e-3,\"y\":-2.5E+1,\"z\":0.5e0,\"E\":1}]}",
        "\r\n\t{ \"timeStamp\" : 2 , \"extra\" : {\"a\": [1, 2.0, \"s\\\"t\\u00e9\", true, null, {}]},",
        " \"src\" : [ { \"E\" : 0.25 , \"z\":0, \"y\" :0, \"note\": \"\\ud83d\\ude00\", \"x\": -0 } ] }",
        "{\"src\":[],\"timeStamp\":3.0}"
    );
    let ev = parse_all(StreamKind::Ssl, 1 << 16, text.as_bytes());
    assert!(errors(&ev).is_empty(), "{:?}", errors(&ev));
    let ms = messages(&ev);
    assert_eq!(ms.len(), 3);
    let Message::Ssl(a) = &ms[0] else { panic!() };
    assert_eq!(
        (a.pots[0].x, a.pots[0].y, a.pots[0].z, a.pots[0].energy),
        (0.001, -25.0, 0.5, 1.0)
    );
    let Message::Ssl(b) = &ms[1] else { panic!() };
    assert_eq!(b.pots[0].energy, 0.25);
    assert!(b.pots[0].x.is_sign_negative());
    let Message::Ssl(c) = &ms[2] else { panic!() };
    assert_eq!((c.timestamp, c.pots.len()), (3, 0));
}

#[test]
fn whitespace_variants_of_real_captures_parse_the_same() {
    for (file, kind) in [("ssl.json", StreamKind::Ssl), ("sst.json", StreamKind::Sst)] {
        let data = read("caller_vs_speaker", file);
        let expect = reference(kind, &data);
        let text = String::from_utf8(data).unwrap();
        let variants = [
            text.replace(", ", ",\t"),
            text.replace(": ", ":"),
            text.replace('\n', "\r\n"),
            text.replace("{ ", "{").replace(" }", "}"),
            text.replace("    ", ""),
            text.replace("}\n{", "}{"),
        ];
        for (k, v) in variants.iter().enumerate() {
            let ev = parse_all(kind, 64 * 1024, v.as_bytes());
            assert!(errors(&ev).is_empty(), "{file} variant {k}");
            assert_eq!(messages(&ev), expect, "{file} variant {k}");
        }
    }
}

#[test]
fn numbers_round_trip_exactly() {
    for v in [
        "0.123",
        "-0.999",
        "123456789.125",
        "1.7976931348623157e308",
        "5e-324",
        "0.1234567890123456789012",
        "12345678901234567890",
    ] {
        let text = format!("{{\"timeStamp\":1,\"src\":[{{\"x\":{v},\"y\":0,\"z\":0,\"E\":0}}]}}");
        let ev = parse_all(StreamKind::Ssl, 1 << 16, text.as_bytes());
        let Ok(Message::Ssl(m)) = &ev[0] else {
            panic!("{v}: {ev:?}")
        };
        assert_eq!(m.pots[0].x, v.parse::<f64>().unwrap(), "{v}");
    }
}

#[test]
fn sst_slots_parse_with_tags_and_ids() {
    let data = read("caller_vs_speaker", "sst.json");
    let ev = parse_all(StreamKind::Sst, 1 << 16, &data);
    let Ok(Message::Sst(m)) = &ev[700] else {
        panic!()
    };
    assert_eq!(m.timestamp, 701);
    assert_eq!(m.track_ids(), vec![6, 7, 9, 0]);
    assert_eq!(m.slots[0].tag, "dynamic");
    assert!(m.slots[3].is_empty() && m.slots[3].tag.is_empty());
}

#[test]
fn truncated_object_is_an_error_and_neighbours_survive() {
    let full = ssl(2);
    let cut = &full[..full.len() / 2];
    let text = format!("{}{}{}{}", ssl(1), cut, ssl(3), ssl(4));
    let ev = parse_all(StreamKind::Ssl, 1 << 16, text.as_bytes());
    assert_eq!(timestamps(&ev), vec![1, 3, 4]);
    let errs = errors(&ev);
    assert_eq!(errs.len(), 1, "{errs:?}");
    let off = ssl(1).len() as u64;
    assert!(errs[0].offset().unwrap() >= off, "{}", errs[0]);
    assert!(errs[0].to_string().contains("byte"), "{}", errs[0]);
}

#[test]
fn truncation_inside_a_string_resyncs() {
    let text = "{\"timeStamp\": 1, \"src\": [{\"id\": 3, \"tag\": \"dyn\n{\n    \"timeStamp\": 2,\n    \"src\": []\n}\n";
    let ev = parse_all(StreamKind::Sst, 1 << 16, text.as_bytes());
    assert_eq!(timestamps(&ev), vec![2]);
    assert_eq!(errors(&ev).len(), 1);
    assert!(
        errors(&ev)[0].to_string().contains("control byte 0x0a"),
        "{}",
        errors(&ev)[0]
    );
}

#[test]
fn stream_ending_inside_a_message_is_reported() {
    let text = format!("{}{}", ssl(1), &ssl(2)[..40]);
    let ev = parse_all(StreamKind::Ssl, 1 << 16, text.as_bytes());
    assert_eq!(timestamps(&ev), vec![1]);
    let errs = errors(&ev);
    assert!(
        matches!(errs[..], [OdasError::Truncated { offset, .. }] if *offset == ssl(1).len() as u64),
        "{errs:?}"
    );
}

#[test]
fn an_unclosed_bad_message_is_the_same_error_in_any_chunking() {
    let text = b"{\"timeStamp\": 1, \"src\": [ x";
    let cuts: Vec<usize> = (1..text.len()).collect();
    let a: Vec<String> = feed_chunks(StreamKind::Ssl, text, &cuts)
        .iter()
        .map(|e| e.as_ref().unwrap_err().to_string())
        .collect();
    let b: Vec<String> = feed_chunks(StreamKind::Ssl, text, &[])
        .iter()
        .map(|e| e.as_ref().unwrap_err().to_string())
        .collect();
    assert_eq!(a, b);
    assert!(a[0].contains("byte 26"), "{a:?}");
}

#[test]
fn garbage_between_objects_is_one_error_per_run() {
    let g1 = "garbage\u{0}\u{ff}}]";
    let text = format!("{}{g1}{}  xx  {}", ssl(1), ssl(2), ssl(3));
    let ev = parse_all(StreamKind::Ssl, 1 << 16, text.as_bytes());
    assert_eq!(timestamps(&ev), vec![1, 2, 3]);
    let errs = errors(&ev);
    assert_eq!(errs.len(), 2, "{errs:?}");
    assert!(
        matches!(errs[0], OdasError::Garbage { offset, byte: b'g' } if *offset == ssl(1).len() as u64)
    );
}

#[test]
fn a_one_mebibyte_object_is_capped_and_skipped() {
    let mut big = String::from("{\n    \"timeStamp\": 2,\n    \"src\": [\n");
    while big.len() < 1 << 20 {
        big.push_str("        { \"x\": 0.100, \"y\": 0.200, \"z\": 0.300, \"E\": 0.400 },\n");
    }
    big.push_str("        { \"x\": 0.100, \"y\": 0.200, \"z\": 0.300, \"E\": 0.400 }\n    ]\n}\n");
    let text = format!("{}{big}{}", ssl(1), ssl(3));
    // In 4 KiB chunks, the buffer never holds much more than the cap.
    let mut p = StreamParser::new(StreamKind::Ssl);
    let mut out = Vec::new();
    let mut peak = 0;
    for c in text.as_bytes().chunks(4096) {
        p.feed(c, &mut out);
        peak = peak.max(p.buffered());
    }
    p.finish(&mut out);
    assert!(peak <= 64 * 1024 + 4096, "buffered {peak} bytes");
    assert_eq!(timestamps(&out), vec![1, 3]);
    let errs = errors(&out);
    assert!(
        matches!(errs[..], [OdasError::MessageTooLarge { offset, cap: 65536 }] if *offset == ssl(1).len() as u64),
        "{errs:?}"
    );
    // In one piece, too.
    let ev = parse_all(StreamKind::Ssl, 64 * 1024, text.as_bytes());
    assert_eq!(timestamps(&ev), vec![1, 3]);
    assert_eq!(errors(&ev).len(), 1);
}

#[test]
fn non_numeric_fields_are_errors_naming_the_field() {
    for (bad, field) in [
        ("\"abc\"", "src[1].y"),
        ("nan", "src[1].y"),
        ("-nan", "src[1].y"),
        ("0.5x", "src[1].y"),
        ("true", "src[1].y"),
    ] {
        let msg = ssl(2).replace("\"y\": 0.500", &format!("\"y\": {bad}"));
        let text = format!("{}{msg}{}", ssl(1), ssl(3));
        let ev = parse_all(StreamKind::Ssl, 1 << 16, text.as_bytes());
        assert_eq!(timestamps(&ev), vec![1, 3], "{bad}");
        let errs = errors(&ev);
        assert_eq!(errs.len(), 1, "{bad}: {errs:?}");
        let s = errs[0].to_string();
        assert!(s.contains(field), "{bad}: {s}");
        // The offset points into the bad value (at its first byte, or at the byte that breaks it).
        let pos = (text.find(&format!("\"y\": {bad}")).unwrap() + 5) as u64;
        let off = errs[0].offset().unwrap();
        assert!((pos..pos + bad.len() as u64).contains(&off), "{bad}: {s}");
    }
    let text = format!(
        "{}{}{}",
        ssl(1),
        ssl(2).replace("\"timeStamp\": 2", "\"timeStamp\": -2"),
        ssl(3)
    );
    let ev = parse_all(StreamKind::Ssl, 1 << 16, text.as_bytes());
    assert_eq!(timestamps(&ev), vec![1, 3]);
    assert!(errors(&ev)[0].to_string().contains("timeStamp"));
}

#[test]
fn missing_fields_are_errors() {
    let no_src = "{\n    \"timeStamp\": 2\n}\n";
    let no_e = ssl(2).replace(", \"E\": 0.080", "");
    let no_id = "{\n    \"timeStamp\": 2,\n    \"src\": [\n        { \"tag\": \"\", \"x\": 0.0, \"y\": 0.0, \"z\": 0.0, \"activity\": 0.0 }\n    ]\n}\n";
    for (kind, bad, what) in [
        (StreamKind::Ssl, no_src.to_string(), "missing field `src`"),
        (StreamKind::Ssl, no_e, "src[1]: missing field `E`"),
        (
            StreamKind::Sst,
            no_id.to_string(),
            "src[0]: missing field `id`",
        ),
        (
            StreamKind::Ssl,
            "{\n    \"src\": []\n}\n".to_string(),
            "missing field `timeStamp`",
        ),
    ] {
        let ok = |ts: u64| match kind {
            StreamKind::Ssl => ssl(ts),
            StreamKind::Sst => format!("{{\n    \"timeStamp\": {ts},\n    \"src\": []\n}}\n"),
        };
        let text = format!("{}{bad}{}", ok(1), ok(3));
        let ev = parse_all(kind, 1 << 16, text.as_bytes());
        assert_eq!(timestamps(&ev), vec![1, 3], "{what}");
        let errs = errors(&ev);
        assert_eq!(errs.len(), 1, "{what}: {errs:?}");
        assert!(errs[0].to_string().contains(what), "{}", errs[0]);
        // Missing entry fields point at the entry's '{', missing message fields at the message.
        let entry = what
            .strip_prefix("src[")
            .map(|r| r[..1].parse::<usize>().unwrap());
        let within = entry.map_or(0, |k| bad.match_indices("        {").nth(k).unwrap().0 + 8);
        assert_eq!(
            errs[0].offset(),
            Some((ok(1).len() + within) as u64),
            "{}",
            errs[0]
        );
    }
}

#[test]
fn compact_stream_resyncs_on_the_timestamp_key() {
    let text = "{\"timeStamp\":1,\"src\":[]}{\"timeStamp\":2,\"src\":[{\"x\":1,{\"timeStamp\":3,\"src\":[]}{\"timeStamp\":4,\"src\":[]}";
    let ev = parse_all(StreamKind::Ssl, 1 << 16, text.as_bytes());
    assert_eq!(timestamps(&ev), vec![1, 3, 4]);
    assert_eq!(errors(&ev).len(), 1);
}

#[test]
fn byte_at_a_time_equals_one_piece() {
    let data = read("caller_vs_speaker", "sst.json");
    let data = &data[..40_000];
    let cuts: Vec<usize> = (1..data.len()).collect();
    let a = feed_chunks(StreamKind::Sst, data, &cuts);
    let b = feed_chunks(StreamKind::Sst, data, &[]);
    assert_eq!(messages(&a), messages(&b));
    assert_eq!(errors(&a).len(), 1); // the cut at 40 000 bytes leaves a truncated last message
}

#[test]
fn the_timestamp_guard_drops_forward_jumps_and_accepts_restarts() {
    // 1 and 2, a message 1e9 hops ahead (92 days at 8 ms), the stream going on, an ODAS restart.
    let text = [
        ssl(1),
        ssl(2),
        ssl(1_000_000_000),
        ssl(3),
        ssl(4),
        ssl(1),
        ssl(2),
    ]
    .concat();
    let mut p = StreamParser::new(StreamKind::Ssl);
    p.set_timestamp_guard(7500, None);
    let mut out = Vec::new();
    p.feed(text.as_bytes(), &mut out);
    p.finish(&mut out);
    assert_eq!(timestamps(&out), vec![1, 2, 3, 4, 1, 2]);
    let errs = errors(&out);
    assert_eq!(errs.len(), 1);
    let at = text.find("{\n    \"timeStamp\": 1000000000").unwrap() as u64;
    assert!(
        matches!(errs[0], OdasError::TimestampJump { offset, timestamp: 1_000_000_000, previous: 2, max_jump: 7500 } if *offset == at),
        "{:?}",
        errs[0]
    );
    assert_eq!(errs[0].kind(), "timestamp_jump");
    let msg = errs[0].to_string();
    assert!(
        msg.contains("timeStamp 1000000000") && msg.contains(&format!("byte {at}")),
        "{msg}"
    );
    assert_eq!(p.last_timestamp(), Some(2));
}

#[test]
fn the_timestamp_guard_continues_across_parsers_and_checks_the_first_message() {
    // A new connection's parser starts from the stream's last accepted timestamp.
    let mut out = Vec::new();
    let mut p = StreamParser::new(StreamKind::Ssl);
    p.set_timestamp_guard(100, Some(500));
    p.feed([ssl(601), ssl(550)].concat().as_bytes(), &mut out);
    assert_eq!(timestamps(&out), vec![550]);
    // A fresh stream starts at 0: a first message far ahead is dropped too.
    let mut out = Vec::new();
    let mut p = StreamParser::new(StreamKind::Ssl);
    p.set_timestamp_guard(100, None);
    p.feed([ssl(101), ssl(100)].concat().as_bytes(), &mut out);
    assert_eq!(timestamps(&out), vec![100]);
    // Without the guard (captures, parse_all) every timestamp is accepted.
    let all = parse_all(
        StreamKind::Ssl,
        1 << 16,
        [ssl(1), ssl(1_000_000_000)].concat().as_bytes(),
    );
    assert_eq!(timestamps(&all), vec![1, 1_000_000_000]);
}

fn reference(kind: StreamKind, data: &[u8]) -> Vec<Message> {
    messages(&parse_all(kind, 64 * 1024, data))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Any chunking of each real capture gives the same messages.
    #[test]
    fn rechunking_captures_changes_nothing(scene in 0usize..4, sst in any::<bool>(), mut cuts in proptest::collection::vec(0usize..700_000, 0..400)) {
        let (file, kind) = if sst { ("sst.json", StreamKind::Sst) } else { ("ssl.json", StreamKind::Ssl) };
        let data = read(SCENES[scene], file);
        cuts.sort_unstable();
        let ev = feed_chunks(kind, &data, &cuts);
        prop_assert!(errors(&ev).is_empty());
        let got = messages(&ev);
        prop_assert_eq!(got.len(), 1501);
        prop_assert_eq!(got, reference(kind, &data));
    }

    /// Small random chunks over a malformed stream give the same events as one piece.
    #[test]
    fn rechunking_malformed_input_changes_nothing(sizes in proptest::collection::vec(1usize..64, 1..200)) {
        let text = format!(
            "{}xx{}{}{}{{\"timeStamp\": 9, \"src\": [ {{ \"x\": \"bad\" }} ]}}\n{}",
            ssl(1), &ssl(2)[..50], ssl(3), ssl(4), ssl(5)
        );
        let data = text.as_bytes();
        let mut cuts = Vec::new();
        let mut at = 0;
        for s in sizes { at += s; cuts.push(at); }
        let a = feed_chunks(StreamKind::Ssl, data, &cuts);
        let b = feed_chunks(StreamKind::Ssl, data, &[]);
        prop_assert_eq!(messages(&a), messages(&b));
        prop_assert_eq!(timestamps(&a), vec![1, 3, 4, 5]);
        let ea: Vec<String> = errors(&a).iter().map(|e| e.to_string()).collect();
        let eb: Vec<String> = errors(&b).iter().map(|e| e.to_string()).collect();
        prop_assert_eq!(ea, eb);
    }

    /// Arbitrary bytes never panic and never grow the buffer past the cap plus one chunk.
    #[test]
    fn arbitrary_bytes_are_bounded(chunks in proptest::collection::vec(proptest::collection::vec(any::<u8>(), 0..300), 0..50)) {
        let mut p = StreamParser::with_cap(StreamKind::Sst, 256);
        let mut out = Vec::new();
        for c in &chunks {
            p.feed(c, &mut out);
            prop_assert!(p.buffered() <= 256 + c.len() + 1);
        }
        p.finish(&mut out);
    }
}
