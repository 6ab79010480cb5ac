//! Bindings of `odas`: `read_odas_capture`, `parse_odas`, `OdasStreamParser`, `OdasListener`.
//!
//! Messages cross into Python as dicts of numpy arrays (one dict per event); the typed Python API
//! in `acousticdiffusion.odas` wraps them in dataclasses.
use std::time::{Duration, Instant};

use numpy::ndarray::{Array1, Array2, Array3};
use numpy::IntoPyArray;
use odas::{
    AudioHop, BaseFrame, CaptureOptions, Extrinsic, LinkEvent, Listener, ListenerConfig, Message,
    OdasConfig, ParseEvent, SampleFormat, SslMessage, SstMessage, Stream, StreamKind, StreamParser,
    StreamStatus, TrackAudio,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{odas_config_error, odas_err, register_odas, OdasError};

const CONFIG_KEYS: &str =
    "hop_size, sample_rate, max_message_bytes, extrinsic, near_vertical_elevation, min_activity, min_energy, max_timestamp_jump_s";

/// The core config from a dict of keyword values (missing keys keep the defaults).
fn odas_config(config: Option<&Bound<'_, PyDict>>) -> PyResult<OdasConfig> {
    let mut cfg = OdasConfig::default();
    let Some(d) = config else { return Ok(cfg) };
    for (k, v) in d.iter() {
        let key: String = k.extract()?;
        let bad = |e: PyErr| odas_config_error(format!("config key `{key}` = {v}: {e}"));
        match key.as_str() {
            "hop_size" => cfg.hop_size = v.extract().map_err(bad)?,
            "sample_rate" => cfg.sample_rate = v.extract().map_err(bad)?,
            "max_message_bytes" => cfg.max_message_bytes = v.extract().map_err(bad)?,
            "near_vertical_elevation" => cfg.near_vertical_elevation = v.extract().map_err(bad)?,
            "min_activity" => cfg.min_activity = v.extract().map_err(bad)?,
            "min_energy" => cfg.min_energy = v.extract().map_err(bad)?,
            "max_timestamp_jump_s" => cfg.max_timestamp_jump_s = v.extract().map_err(bad)?,
            "extrinsic" => {
                let (tx, ty, tz, roll, pitch, yaw): (f64, f64, f64, f64, f64, f64) =
                    v.extract().map_err(bad)?;
                cfg.extrinsic = Extrinsic {
                    translation: [tx, ty, tz],
                    roll,
                    pitch,
                    yaw,
                };
            }
            _ => {
                return Err(odas_config_error(format!(
                    "unknown config key `{key}` (known: {CONFIG_KEYS})"
                )))
            }
        }
    }
    cfg.validate().map_err(odas_err)?;
    Ok(cfg)
}

fn stream_kind(kind: &str) -> PyResult<StreamKind> {
    match kind {
        "ssl" => Ok(StreamKind::Ssl),
        "sst" => Ok(StreamKind::Sst),
        _ => Err(odas_config_error(format!(
            "kind = {kind:?}: must be \"ssl\" or \"sst\""
        ))),
    }
}

fn sample_format(bits: u32) -> PyResult<SampleFormat> {
    SampleFormat::from_bits(bits).map_err(odas_err)
}

/// Per-direction derived values: azimuth, elevation (NaN for a zero vector), near-vertical.
fn bearings(
    cfg: &OdasConfig,
    xyz: impl Iterator<Item = (f64, f64, f64)>,
) -> (Vec<f64>, Vec<f64>, Vec<bool>) {
    let (mut az, mut el, mut nv) = (Vec::new(), Vec::new(), Vec::new());
    let frame = cfg.base_frame();
    for (x, y, z) in xyz {
        match frame.bearing(x, y, z) {
            Some(b) => {
                az.push(b.azimuth);
                el.push(b.elevation);
                nv.push(b.near_vertical);
            }
            None => {
                az.push(f64::NAN);
                el.push(f64::NAN);
                nv.push(false);
            }
        }
    }
    (az, el, nv)
}

fn arr2<T: numpy::Element>(
    py: Python<'_>,
    rows: usize,
    cols: usize,
    v: Vec<T>,
) -> Bound<'_, PyAny> {
    Array2::from_shape_vec((rows, cols), v)
        .expect("rows x cols")
        .into_pyarray(py)
        .into_any()
}

fn arr3<T: numpy::Element>(
    py: Python<'_>,
    shape: (usize, usize, usize),
    v: Vec<T>,
) -> Bound<'_, PyAny> {
    Array3::from_shape_vec(shape, v)
        .expect("shape")
        .into_pyarray(py)
        .into_any()
}

/// Tag equality without a libc `memcmp` call (tags are a few bytes; the call, an AVX-512 one
/// on this machine, cost a third of the SST conversion).
#[inline]
fn same_tag(a: &str, b: &str) -> bool {
    a.len() == b.len() && a.bytes().zip(b.bytes()).all(|(x, y)| x == y)
}

/// Writes the derived values of one direction into slot `o` of the output arrays.
#[inline]
fn put_bearing(
    frame: &BaseFrame,
    (x, y, z): (f64, f64, f64),
    o: usize,
    az: &mut [f64],
    el: &mut [f64],
    nv: &mut [bool],
) {
    if let Some(b) = frame.bearing(x, y, z) {
        (az[o], el[o], nv[o]) = (b.azimuth, b.elevation, b.near_vertical);
    }
}

/// The `accepted` flag of each entry from its `inactive` and `near_vertical` flags, by the odas
/// crate's one rule ([`odas::accepted`]); a direction without a bearing has `near_vertical` false.
fn accepted_flags(inactive: &[bool], near_vertical: &[bool]) -> Vec<bool> {
    inactive
        .iter()
        .zip(near_vertical)
        .map(|(&i, &nv)| odas::accepted(i, nv))
        .collect()
}

/// The derived (N, K) arrays of whole-stream messages: azimuth, elevation, near_vertical, inactive
/// and the `accepted` flag of the one rule.
fn put_derived_arrays(
    d: &Bound<'_, PyDict>,
    (n, k): (usize, usize),
    az: Vec<f64>,
    el: Vec<f64>,
    nv: Vec<bool>,
    inactive: Vec<bool>,
) -> PyResult<()> {
    let py = d.py();
    let acc = accepted_flags(&inactive, &nv);
    d.set_item("azimuth", arr2(py, n, k, az))?;
    d.set_item("elevation", arr2(py, n, k, el))?;
    d.set_item("near_vertical", arr2(py, n, k, nv))?;
    d.set_item("inactive", arr2(py, n, k, inactive))?;
    d.set_item("accepted", arr2(py, n, k, acc))?;
    Ok(())
}

/// The columns every message array has: `t` (seconds), `timestamp` (hop index) and `count`
/// (entries per message), from (timestamp, count) pairs.
fn time_columns<'py>(
    py: Python<'py>,
    cfg: &OdasConfig,
    rows: impl Iterator<Item = (u64, usize)>,
) -> PyResult<Bound<'py, PyDict>> {
    let (stamps, counts): (Vec<u64>, Vec<usize>) = rows.unzip();
    let d = PyDict::new(py);
    let t: Vec<f64> = stamps.iter().map(|&ts| cfg.time_of(ts)).collect();
    let ts: Vec<i64> = stamps.iter().map(|&ts| ts as i64).collect();
    let c: Vec<i64> = counts.iter().map(|&c| c as i64).collect();
    d.set_item("t", t.into_pyarray(py))?;
    d.set_item("timestamp", ts.into_pyarray(py))?;
    d.set_item("count", c.into_pyarray(py))?;
    Ok(d)
}

/// SSL messages as arrays: timestamp (N,), t (N,), count (N,), pots (N, P, 4) = x, y, z, E
/// (NaN-padded to the largest P), azimuth/elevation (N, P), near_vertical/inactive/accepted (N, P).
fn ssl_arrays<'py>(
    py: Python<'py>,
    cfg: &OdasConfig,
    msgs: &[SslMessage],
    derive: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let n = msgs.len();
    let p = msgs.iter().map(|m| m.pots.len()).max().unwrap_or(0);
    let mut pots = vec![f64::NAN; n * p * 4];
    let mut inactive = vec![true; n * p];
    let (mut az, mut el, mut nv) = (
        vec![f64::NAN; n * p],
        vec![f64::NAN; n * p],
        vec![false; n * p],
    );
    let frame = cfg.base_frame();
    for (i, m) in msgs.iter().enumerate() {
        for (k, q) in m.pots.iter().enumerate() {
            let o = i * p + k;
            pots[o * 4..o * 4 + 4].copy_from_slice(&[q.x, q.y, q.z, q.energy]);
            inactive[o] = cfg.pot_inactive(q);
            if derive {
                put_bearing(&frame, (q.x, q.y, q.z), o, &mut az, &mut el, &mut nv);
            }
        }
    }
    let d = time_columns(py, cfg, msgs.iter().map(|m| (m.timestamp, m.pots.len())))?;
    d.set_item("pots", arr3(py, (n, p, 4), pots))?;
    if derive {
        put_derived_arrays(&d, (n, p), az, el, nv, inactive)?;
    }
    Ok(d)
}

/// SST messages as arrays: timestamp, t, count (N,), id (N, S) (0 = empty), tag_code (N, S) into
/// tag_names (the distinct tags, "" first),
/// xyz (N, S, 3), activity (N, S), azimuth/elevation (N, S), near_vertical/inactive/accepted (N, S).
fn sst_arrays<'py>(
    py: Python<'py>,
    cfg: &OdasConfig,
    msgs: &[SstMessage],
    derive: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let n = msgs.len();
    let s = msgs.iter().map(|m| m.slots.len()).max().unwrap_or(0);
    let mut ids = vec![0i64; n * s];
    let mut xyz = vec![f64::NAN; n * s * 3];
    let mut act = vec![f64::NAN; n * s];
    let mut inactive = vec![true; n * s];
    let (mut az, mut el, mut nv) = (
        vec![f64::NAN; n * s],
        vec![f64::NAN; n * s],
        vec![false; n * s],
    );
    let frame = cfg.base_frame();
    // Tags repeat ("" and "dynamic"): a code per slot into the list of distinct tags.
    let mut names: Vec<&str> = vec![""];
    let mut codes = vec![0i64; n * s];
    for (i, m) in msgs.iter().enumerate() {
        for (k, q) in m.slots.iter().enumerate() {
            let o = i * s + k;
            ids[o] = q.id as i64;
            xyz[o * 3..o * 3 + 3].copy_from_slice(&[q.x, q.y, q.z]);
            act[o] = q.activity;
            inactive[o] = cfg.slot_inactive(q);
            if derive {
                put_bearing(&frame, (q.x, q.y, q.z), o, &mut az, &mut el, &mut nv);
            }
            let tag = q.tag.as_str();
            codes[o] = match names.iter().position(|t| same_tag(t, tag)) {
                Some(c) => c as i64,
                None => {
                    names.push(tag);
                    (names.len() - 1) as i64
                }
            };
        }
    }
    let d = time_columns(py, cfg, msgs.iter().map(|m| (m.timestamp, m.slots.len())))?;
    d.set_item("id", arr2(py, n, s, ids))?;
    d.set_item("tag_code", arr2(py, n, s, codes))?;
    d.set_item("tag_names", names)?;
    d.set_item("xyz", arr3(py, (n, s, 3), xyz))?;
    d.set_item("activity", arr2(py, n, s, act))?;
    if derive {
        put_derived_arrays(&d, (n, s), az, el, nv, inactive)?;
    }
    Ok(d)
}

fn error_tuple(e: &odas::OdasError) -> (Option<u64>, String) {
    (e.offset(), e.to_string())
}

/// Reads a capture folder (`ssl.json`, `sst.json`, `separated.raw`; any may be missing).
///
/// Returns {"ssl": dict | None, "sst": dict | None, "audio": dict | None, "errors": [(file, offset,
/// message)]}; audio = {"samples": float32 (H, C, hop), "track_ids": int64 (H, C), "timestamp": (H,)}.
#[pyfunction]
#[pyo3(signature = (path, *, channels=None, sample_bits=16, config=None))]
fn read_odas_capture<'py>(
    py: Python<'py>,
    path: std::path::PathBuf,
    channels: Option<usize>,
    sample_bits: u32,
    config: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let cfg = odas_config(config)?;
    let opts = CaptureOptions {
        config: cfg.clone(),
        channels,
        format: sample_format(sample_bits)?,
    };
    let cap = py
        .detach(|| odas::read_capture(&path, &opts))
        .map_err(odas_err)?;
    let d = PyDict::new(py);
    let has = |f: &str| path.join(f).is_file();
    d.set_item(
        "ssl",
        if has("ssl.json") {
            Some(ssl_arrays(py, &cfg, &cap.ssl, true)?)
        } else {
            None
        },
    )?;
    d.set_item(
        "sst",
        if has("sst.json") {
            Some(sst_arrays(py, &cfg, &cap.sst, true)?)
        } else {
            None
        },
    )?;
    match cap.audio {
        Some(a) => {
            let ad = PyDict::new(py);
            ad.set_item(
                "samples",
                arr3(py, (a.hops, a.channels, a.hop_size), a.samples),
            )?;
            ad.set_item(
                "track_ids",
                arr2(
                    py,
                    a.hops,
                    a.channels,
                    a.track_ids.into_iter().map(|v| v as i64).collect(),
                ),
            )?;
            ad.set_item(
                "timestamp",
                (1..=a.hops as i64).collect::<Vec<_>>().into_pyarray(py),
            )?;
            d.set_item("audio", ad)?;
        }
        None => d.set_item("audio", py.None())?,
    }
    let errors: Vec<(&str, Option<u64>, String)> = cap
        .errors
        .iter()
        .map(|e| {
            let (o, m) = error_tuple(&e.error);
            (e.file, o, m)
        })
        .collect();
    d.set_item("errors", errors)?;
    Ok(d)
}

/// Parses a whole byte buffer of one stream; returns {"messages": dict of arrays, "errors":
/// [(offset, message)]}. `derive=False` leaves out azimuth, elevation, near_vertical, inactive, accepted.
#[pyfunction]
#[pyo3(signature = (data, kind, *, derive=true, config=None))]
fn parse_odas<'py>(
    py: Python<'py>,
    data: &[u8],
    kind: &str,
    derive: bool,
    config: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let cfg = odas_config(config)?;
    let kind = stream_kind(kind)?;
    let cap = cfg.max_message_bytes;
    let events = py.detach(|| odas::parse_all(kind, cap, data));
    events_to_arrays(py, &cfg, kind, events, derive)
}

fn events_to_arrays<'py>(
    py: Python<'py>,
    cfg: &OdasConfig,
    kind: StreamKind,
    events: Vec<ParseEvent>,
    derive: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let (mut ssl, mut sst, mut errors) = (Vec::new(), Vec::new(), Vec::new());
    for ev in events {
        match ev {
            Ok(Message::Ssl(m)) => ssl.push(m),
            Ok(Message::Sst(m)) => sst.push(m),
            Err(e) => errors.push(error_tuple(&e)),
        }
    }
    let d = PyDict::new(py);
    match kind {
        StreamKind::Ssl => d.set_item("messages", ssl_arrays(py, cfg, &ssl, derive)?)?,
        StreamKind::Sst => d.set_item("messages", sst_arrays(py, cfg, &sst, derive)?)?,
    }
    d.set_item("errors", errors)?;
    Ok(d)
}

// --- events as dicts --------------------------------------------------------------------------

/// The keys every message event has: `type`, `timestamp` (hop index) and `t` (seconds).
fn message_dict<'py>(
    py: Python<'py>,
    kind: &str,
    cfg: &OdasConfig,
    timestamp: u64,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("type", kind)?;
    d.set_item("timestamp", timestamp)?;
    d.set_item("t", cfg.time_of(timestamp))?;
    Ok(d)
}

/// The derived keys of one message's directions: azimuth, elevation, near_vertical, inactive and
/// the `accepted` flag of the one rule.
fn put_derived(
    d: &Bound<'_, PyDict>,
    cfg: &OdasConfig,
    xyz: impl Iterator<Item = (f64, f64, f64)>,
    inactive: Vec<bool>,
) -> PyResult<()> {
    let py = d.py();
    let (az, el, nv) = bearings(cfg, xyz);
    d.set_item("accepted", accepted_flags(&inactive, &nv).into_pyarray(py))?;
    d.set_item("azimuth", az.into_pyarray(py))?;
    d.set_item("elevation", el.into_pyarray(py))?;
    d.set_item("near_vertical", nv.into_pyarray(py))?;
    d.set_item("inactive", inactive.into_pyarray(py))?;
    Ok(())
}

fn ssl_event<'py>(
    py: Python<'py>,
    cfg: &OdasConfig,
    m: &SslMessage,
) -> PyResult<Bound<'py, PyDict>> {
    let d = message_dict(py, "ssl", cfg, m.timestamp)?;
    let p = m.pots.len();
    let pots: Vec<f64> = m
        .pots
        .iter()
        .flat_map(|q| [q.x, q.y, q.z, q.energy])
        .collect();
    d.set_item("pots", arr2(py, p, 4, pots))?;
    let inactive = m.pots.iter().map(|q| cfg.pot_inactive(q)).collect();
    put_derived(&d, cfg, m.pots.iter().map(|q| (q.x, q.y, q.z)), inactive)?;
    Ok(d)
}

fn sst_event<'py>(
    py: Python<'py>,
    cfg: &OdasConfig,
    m: &SstMessage,
) -> PyResult<Bound<'py, PyDict>> {
    let d = message_dict(py, "sst", cfg, m.timestamp)?;
    let s = m.slots.len();
    d.set_item(
        "id",
        m.slots
            .iter()
            .map(|q| q.id as i64)
            .collect::<Vec<_>>()
            .into_pyarray(py),
    )?;
    d.set_item(
        "tag",
        m.slots.iter().map(|q| q.tag.as_str()).collect::<Vec<_>>(),
    )?;
    d.set_item(
        "xyz",
        arr2(
            py,
            s,
            3,
            m.slots.iter().flat_map(|q| [q.x, q.y, q.z]).collect(),
        ),
    )?;
    d.set_item(
        "activity",
        m.slots
            .iter()
            .map(|q| q.activity)
            .collect::<Vec<_>>()
            .into_pyarray(py),
    )?;
    let inactive = m.slots.iter().map(|q| cfg.slot_inactive(q)).collect();
    put_derived(&d, cfg, m.slots.iter().map(|q| (q.x, q.y, q.z)), inactive)?;
    Ok(d)
}

fn audio_event<'py>(
    py: Python<'py>,
    cfg: &OdasConfig,
    stream: Stream,
    a: TrackAudio,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let AudioHop {
        hop_index,
        channels,
        hop_size,
        samples,
    } = a.hop;
    d.set_item("type", "audio")?;
    d.set_item("stream", stream.name())?;
    d.set_item("hop_index", hop_index)?;
    d.set_item("timestamp", hop_index + 1)?;
    d.set_item("t", cfg.time_of(hop_index + 1))?;
    d.set_item("samples", arr2(py, channels, hop_size, samples))?;
    match a.track_ids {
        Some(ids) => d.set_item(
            "track_ids",
            Array1::from_vec(ids.into_iter().map(|v| v as i64).collect()).into_pyarray(py),
        )?,
        None => d.set_item("track_ids", py.None())?,
    }
    Ok(d)
}

fn parse_event<'py>(
    py: Python<'py>,
    cfg: &OdasConfig,
    ev: ParseEvent,
) -> PyResult<Bound<'py, PyDict>> {
    match ev {
        Ok(Message::Ssl(m)) => ssl_event(py, cfg, &m),
        Ok(Message::Sst(m)) => sst_event(py, cfg, &m),
        Err(e) => {
            let d = PyDict::new(py);
            d.set_item("type", "error")?;
            d.set_item("kind", e.kind())?;
            d.set_item("offset", e.offset())?;
            d.set_item("message", e.to_string())?;
            Ok(d)
        }
    }
}

fn connection_dict<'py>(
    py: Python<'py>,
    kind: &str,
    stream: Stream,
    connection: u64,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("type", kind)?;
    d.set_item("stream", stream.name())?;
    d.set_item("connection", connection)?;
    Ok(d)
}

fn link_event<'py>(
    py: Python<'py>,
    cfg: &OdasConfig,
    ev: LinkEvent,
) -> PyResult<Bound<'py, PyDict>> {
    let d = match ev {
        LinkEvent::Ssl(m) => return ssl_event(py, cfg, &m),
        LinkEvent::Sst(m) => return sst_event(py, cfg, &m),
        LinkEvent::Audio { stream, audio } => return audio_event(py, cfg, stream, audio),
        LinkEvent::Connected {
            stream,
            connection,
            peer,
            reading,
        } => {
            let d = connection_dict(py, "connected", stream, connection)?;
            d.set_item("peer", peer)?;
            d.set_item("reading", reading)?;
            d
        }
        LinkEvent::Disconnected {
            stream,
            connection,
            reason,
            was_read,
        } => {
            let d = connection_dict(py, "disconnected", stream, connection)?;
            d.set_item("reason", reason)?;
            d.set_item("was_read", was_read)?;
            d
        }
        LinkEvent::Handover {
            stream,
            from,
            to,
            reason,
            idle,
        } => {
            let d = connection_dict(py, "handover", stream, to)?;
            d.set_item("from", from)?;
            d.set_item("reason", reason)?;
            d.set_item("idle", idle)?;
            d
        }
        LinkEvent::Error {
            stream,
            connection,
            error,
        } => {
            let d = connection_dict(py, "error", stream, connection)?;
            d.set_item("kind", error.kind())?;
            d.set_item("offset", error.offset())?;
            d.set_item("message", error.to_string())?;
            d
        }
    };
    Ok(d)
}

/// Incremental parser for one ODAS JSON stream: `feed(bytes)` returns the event dicts completed.
#[pyclass(name = "OdasStreamParser", module = "acousticdiffusion._core")]
pub struct PyStreamParser {
    inner: StreamParser,
    cfg: OdasConfig,
}

#[pymethods]
impl PyStreamParser {
    #[new]
    #[pyo3(signature = (kind, *, config=None))]
    fn new(kind: &str, config: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let cfg = odas_config(config)?;
        Ok(PyStreamParser {
            inner: StreamParser::with_cap(stream_kind(kind)?, cfg.max_message_bytes),
            cfg,
        })
    }

    /// Feeds one chunk; returns the messages and error events it completed.
    fn feed<'py>(&mut self, py: Python<'py>, data: &[u8]) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let mut out = Vec::new();
        self.inner.feed(data, &mut out);
        out.into_iter()
            .map(|e| parse_event(py, &self.cfg, e))
            .collect()
    }

    /// Ends the stream (a message left open becomes an error event).
    fn finish<'py>(&mut self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let mut out = Vec::new();
        self.inner.finish(&mut out);
        out.into_iter()
            .map(|e| parse_event(py, &self.cfg, e))
            .collect()
    }

    #[getter]
    fn bytes_fed(&self) -> u64 {
        self.inner.bytes_fed()
    }

    #[getter]
    fn buffered(&self) -> usize {
        self.inner.buffered()
    }
}

fn monotonic(py: Python<'_>) -> PyResult<f64> {
    py.import("time")?.getattr("monotonic")?.call0()?.extract()
}

fn stream_by_name(name: &str) -> PyResult<Stream> {
    Stream::ALL
        .into_iter()
        .find(|s| s.name() == name)
        .ok_or_else(|| {
            odas_config_error(format!(
                "stream = {name:?}: must be ssl, sst, separated or postfiltered"
            ))
        })
}

fn status_dict<'py>(py: Python<'py>, s: &StreamStatus) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("stream", s.stream.name())?;
    d.set_item("port", s.port)?;
    d.set_item("connected", s.connected)?;
    d.set_item("peer", s.peer.clone())?;
    d.set_item("connections", s.connections)?;
    d.set_item("waiting", s.waiting)?;
    d.set_item("bytes", s.bytes)?;
    d.set_item("messages", s.messages)?;
    d.set_item("errors", s.errors)?;
    Ok(d)
}

/// Checks an ODAS config dict (the keys of `config=` elsewhere); raises `OdasConfigError` naming
/// the field and the value.
#[pyfunction]
fn check_odas_config(config: &Bound<'_, PyDict>) -> PyResult<()> {
    odas_config(Some(config)).map(|_| ())
}

/// Checks a host to listen on (an IP address or a host name) without a lookup; raises
/// `OdasConfigError` naming the value.
#[pyfunction]
fn check_host(host: &str) -> PyResult<()> {
    odas::listener::check_host(host).map_err(odas_err)
}

/// Where and how the listener listens, validated on construction (nothing is bound):
/// `OdasConfigError` names the field and the value. Ports: None disables a stream, 0 picks a free
/// one.
#[pyclass(
    name = "OdasListenerSettings",
    module = "acousticdiffusion._core",
    frozen
)]
pub struct PyListenerSettings {
    inner: ListenerConfig,
}

#[pymethods]
impl PyListenerSettings {
    #[new]
    #[pyo3(signature = (*, host="127.0.0.1".to_string(), ssl_port=Some(9001), sst_port=Some(9000), separated_port=Some(10000),
        postfiltered_port=Some(10010), channels=4, sample_bits=16, queue_capacity=8192, join_window=1024, takeover_idle_s=0.2,
        config=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        host: String,
        ssl_port: Option<u16>,
        sst_port: Option<u16>,
        separated_port: Option<u16>,
        postfiltered_port: Option<u16>,
        channels: usize,
        sample_bits: u32,
        queue_capacity: usize,
        join_window: usize,
        takeover_idle_s: f64,
        config: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        // (Only what a Duration cannot hold is refused here; `validate` checks the range.)
        if !(takeover_idle_s.is_finite() && (0.0..=1e6).contains(&takeover_idle_s)) {
            return Err(odas_config_error(format!(
                "invalid config takeover_idle_s = {takeover_idle_s}: must be 0.01..=60 seconds"
            )));
        }
        let inner = ListenerConfig {
            host,
            ssl_port,
            sst_port,
            separated_port,
            postfiltered_port,
            channels,
            format: sample_format(sample_bits)?,
            odas: odas_config(config)?,
            queue_capacity,
            join_window,
            takeover_idle: Duration::from_secs_f64(takeover_idle_s),
        };
        inner.validate().map_err(odas_err)?;
        Ok(PyListenerSettings { inner })
    }

    fn __repr__(&self) -> String {
        format!("OdasListenerSettings({:?})", self.inner)
    }
}

/// The TCP server ODAS connects to, with validated settings.
#[pyclass(name = "OdasListener", module = "acousticdiffusion._core")]
pub struct PyListener {
    inner: Option<Listener>,
    cfg: OdasConfig,
    /// An instant and Python's `time.monotonic()` read together: event arrival times become
    /// `time.monotonic()` seconds (both are CLOCK_MONOTONIC on Linux).
    epoch: (Instant, f64),
}

impl PyListener {
    /// An event dict with "received": when it was queued, in `time.monotonic()` seconds.
    fn event<'py>(
        &self,
        py: Python<'py>,
        (at, ev): (Instant, LinkEvent),
    ) -> PyResult<Bound<'py, PyDict>> {
        let (base, base_s) = self.epoch;
        let received = if at >= base {
            base_s + (at - base).as_secs_f64()
        } else {
            base_s - (base - at).as_secs_f64()
        };
        let d = link_event(py, &self.cfg, ev)?;
        d.set_item("received", received)?;
        Ok(d)
    }

    fn get(&self) -> PyResult<&Listener> {
        self.inner
            .as_ref()
            .ok_or_else(|| OdasError::new_err("the listener is closed"))
    }
}

#[pymethods]
impl PyListener {
    #[new]
    fn new(py: Python<'_>, settings: &PyListenerSettings) -> PyResult<Self> {
        let lc = settings.inner.clone();
        let cfg = lc.odas.clone();
        let inner = py.detach(|| Listener::start(lc)).map_err(odas_err)?;
        Ok(PyListener {
            inner: Some(inner),
            cfg,
            epoch: (Instant::now(), monotonic(py)?),
        })
    }

    /// The bound port of a stream ("ssl", "sst", "separated", "postfiltered"); None if disabled.
    fn port(&self, stream: &str) -> PyResult<Option<u16>> {
        Ok(self.get()?.port(stream_by_name(stream)?))
    }

    /// The next event dict, waiting up to `timeout` seconds (None: until one comes). The GIL is
    /// released while waiting and Ctrl-C is honoured. Returns None on timeout.
    #[pyo3(signature = (timeout=None))]
    fn next_event<'py>(
        &self,
        py: Python<'py>,
        timeout: Option<f64>,
    ) -> PyResult<Option<Bound<'py, PyDict>>> {
        let l = self.get()?;
        let deadline = match timeout {
            Some(t) if !(t.is_finite() && t >= 0.0) => {
                return Err(odas_config_error(format!(
                    "timeout = {t}: must be a non-negative number of seconds"
                )))
            }
            Some(t) => Some(Instant::now() + Duration::from_secs_f64(t)),
            None => None,
        };
        loop {
            let slice = match deadline {
                Some(d) => d
                    .saturating_duration_since(Instant::now())
                    .min(Duration::from_millis(50)),
                None => Duration::from_millis(50),
            };
            if let Some(ev) = py.detach(|| l.recv_timeout_stamped(slice)) {
                return self.event(py, ev).map(Some);
            }
            py.check_signals()?;
            if deadline.is_some_and(|d| Instant::now() >= d) {
                return Ok(None);
            }
        }
    }

    /// Every event queued now (at most `max_events`), without waiting.
    #[pyo3(signature = (max_events=4096))]
    fn poll<'py>(&self, py: Python<'py>, max_events: usize) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let l = self.get()?;
        let mut out = Vec::new();
        while out.len() < max_events {
            match l.try_recv_stamped() {
                Some(ev) => out.push(self.event(py, ev)?),
                None => break,
            }
        }
        Ok(out)
    }

    /// Connection state of every stream, as dicts.
    fn status<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.get()?
            .status()
            .iter()
            .map(|s| status_dict(py, s))
            .collect()
    }

    /// Stops the listener (joins its threads). Idempotent.
    fn close(&mut self, py: Python<'_>) {
        if let Some(l) = self.inner.take() {
            py.detach(move || drop(l));
        }
    }

    #[getter]
    fn closed(&self) -> bool {
        self.inner.is_none()
    }

    fn __enter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    #[pyo3(signature = (*_args))]
    fn __exit__(&mut self, py: Python<'_>, _args: &Bound<'_, pyo3::types::PyTuple>) {
        self.close(py);
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    register_odas(m)?;
    m.add_function(wrap_pyfunction!(check_odas_config, m)?)?;
    m.add_function(wrap_pyfunction!(check_host, m)?)?;
    m.add_class::<PyListenerSettings>()?;
    m.add_function(wrap_pyfunction!(read_odas_capture, m)?)?;
    m.add_function(wrap_pyfunction!(parse_odas, m)?)?;
    m.add_class::<PyStreamParser>()?;
    m.add_class::<PyListener>()?;
    Ok(())
}
