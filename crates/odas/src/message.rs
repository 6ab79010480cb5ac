//! Typed ODAS messages and the values derived from them.
use crate::config::OdasConfig;

/// Which ODAS JSON stream a parser reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StreamKind {
    /// Sound source localization: potential sources `{x, y, z, E}`.
    Ssl,
    /// Sound source tracking: slots `{id, tag, x, y, z, activity}`.
    Sst,
}

impl StreamKind {
    pub fn name(self) -> &'static str {
        match self {
            StreamKind::Ssl => "ssl",
            StreamKind::Sst => "sst",
        }
    }
}

/// One SSL potential source: a unit direction in the array frame and its SRP-PHAT energy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pot {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub energy: f64,
}

/// One SST slot. An empty slot has `id == 0`.
#[derive(Debug, Clone, PartialEq)]
pub struct Slot {
    pub id: u64,
    pub tag: String,
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub activity: f64,
}

impl Slot {
    pub fn is_empty(&self) -> bool {
        self.id == 0
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct SslMessage {
    pub timestamp: u64,
    pub pots: Vec<Pot>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct SstMessage {
    pub timestamp: u64,
    pub slots: Vec<Slot>,
}

impl SstMessage {
    /// Track id per slot (0 = empty), the slot-to-track association of this hop.
    pub fn track_ids(&self) -> Vec<u64> {
        self.slots.iter().map(|s| s.id).collect()
    }
}

/// A parsed message of either stream.
#[derive(Debug, Clone, PartialEq)]
pub enum Message {
    Ssl(SslMessage),
    Sst(SstMessage),
}

impl Message {
    pub fn timestamp(&self) -> u64 {
        match self {
            Message::Ssl(m) => m.timestamp,
            Message::Sst(m) => m.timestamp,
        }
    }
}

/// A direction seen from `base_link`: the array-frame vector rotated by the extrinsic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bearing {
    /// atan2(y, x) in the base frame, radians, counter-clockwise positive.
    pub azimuth: f64,
    /// asin(z / |v|) in the base frame, radians.
    pub elevation: f64,
    /// Elevation above `near_vertical_elevation`.
    pub near_vertical: bool,
}

/// The array-to-base rotation and the near-vertical threshold, computed once for many bearings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseFrame {
    rotation: [[f64; 3]; 3],
    near_vertical_elevation: f64,
}

impl BaseFrame {
    /// Bearing of an array-frame direction, or `None` for a zero vector (an empty slot).
    #[inline]
    pub fn bearing(&self, x: f64, y: f64, z: f64) -> Option<Bearing> {
        let n = (x * x + y * y + z * z).sqrt();
        if n.is_nan() || n <= 1e-9 {
            return None;
        }
        let r = &self.rotation;
        let bx = r[0][0] * x + r[0][1] * y + r[0][2] * z;
        let by = r[1][0] * x + r[1][1] * y + r[1][2] * z;
        let bz = r[2][0] * x + r[2][1] * y + r[2][2] * z;
        let elevation = (bz / n).clamp(-1.0, 1.0).asin();
        Some(Bearing {
            azimuth: by.atan2(bx),
            elevation,
            near_vertical: elevation > self.near_vertical_elevation,
        })
    }
}

impl OdasConfig {
    /// The frame in which bearings are reported (`base_link`).
    pub fn base_frame(&self) -> BaseFrame {
        BaseFrame {
            rotation: self.extrinsic.rotation(),
            near_vertical_elevation: self.near_vertical_elevation,
        }
    }

    /// Bearing of one array-frame direction (see [`BaseFrame::bearing`] for many).
    pub fn bearing(&self, x: f64, y: f64, z: f64) -> Option<Bearing> {
        self.base_frame().bearing(x, y, z)
    }

    /// A potential is inactive when its energy is below `min_energy`.
    pub fn pot_inactive(&self, pot: &Pot) -> bool {
        pot.energy.is_nan() || pot.energy < self.min_energy
    }

    /// A slot is inactive when it is empty or its activity is below `min_activity`.
    pub fn slot_inactive(&self, slot: &Slot) -> bool {
        slot.is_empty() || slot.activity.is_nan() || slot.activity < self.min_activity
    }

    /// Whether a potential is evidence for the belief field ([`accepted`] of its flags).
    pub fn pot_accepted(&self, pot: &Pot) -> bool {
        let up = self
            .bearing(pot.x, pot.y, pot.z)
            .is_some_and(|b| b.near_vertical);
        accepted(self.pot_inactive(pot), up)
    }

    /// Whether a slot is evidence for the belief field ([`accepted`] of its flags).
    pub fn slot_accepted(&self, slot: &Slot) -> bool {
        let up = self
            .bearing(slot.x, slot.y, slot.z)
            .is_some_and(|b| b.near_vertical);
        accepted(self.slot_inactive(slot), up)
    }
}

/// The one acceptance rule of the link: a potential or slot is evidence for the belief field when
/// it is active (not `inactive`: energy / activity at or above its threshold, and an SST slot not
/// empty) and its direction is not `near_vertical` ([`Bearing::near_vertical`]; a direction without
/// a bearing, a zero vector, is not). An empty slot is inactive, so it is never accepted. Every
/// consumer (the Python bindings' events and arrays) takes this flag instead of applying the rule.
#[inline]
pub fn accepted(inactive: bool, near_vertical: bool) -> bool {
    !inactive && !near_vertical
}
