"""The simulated robot's microphone array and the ``odaslive`` profile we write for it.

One ``ArrayGeometry`` serves the room renderer (where each microphone is in the room at a pose) and
the profile (ODAS's ``general.mics``), so the two can never disagree. The array sits on the robot
as the runtime's ``OdasConfig`` extrinsic says (the paper robot: centre 0.25 m behind and 0.30 m
above ``base_link``, turned 180 deg in yaw), so the runtime's default config reads ODAS's directions
correctly.

``OdasProfile.text()`` writes a complete libconfig profile in ODAS's documented format: raw input
from a TCP socket (ODAS connects to us), socket sinks for SSL, SST and separated audio, ``dgss``
separation (``dds`` was seen to segfault), and our own numbers for the geometry, the spatial filter
and the tracker's inactivity limits. Parameters we have no reason to change are ODAS's documented
defaults; every value is ours to change here, never a copied file.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import numpy.typing as npt

from acousticdiffusion.odas.link_config import OdasConfig

F64 = npt.NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class ArrayGeometry:
    """A ReSpeaker-style planar 4-mic array: a square of side ``side_m``, mic 1 on the array's +x
    axis and the others counter-clockwise (mic k is raw channel k)."""

    side_m: float = 0.0646
    """Square side (metres); the mics sit on a circle of radius side / sqrt(2)."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.side_m) and 0.005 <= self.side_m <= 0.5):
            raise ValueError(f"ArrayGeometry.side_m = {self.side_m!r}: must be within 0.005..0.5 m")

    @property
    def mics(self) -> F64:
        """(4, 3) positions in the array frame (x forward of the array, z up), metres."""
        r = self.side_m / math.sqrt(2.0)
        a = np.arange(4) * (math.pi / 2)
        return np.stack([r * np.cos(a), r * np.sin(a), np.zeros(4)], axis=1)

    def in_room(self, pose: tuple[float, float, float], base_height_m: float, extrinsic: OdasConfig) -> F64:
        """(4, 3) room positions of the mics with ``base_link`` at ``pose`` (x, y, yaw) and
        ``base_height_m`` above the floor."""
        if extrinsic.array_roll != 0.0 or extrinsic.array_pitch != 0.0:
            raise ValueError("the loop renders level arrays only: OdasConfig array_roll and array_pitch must be 0")
        centre, ay = array_pose(pose, base_height_m, extrinsic)
        ca, sa = math.cos(ay), math.sin(ay)
        m = self.mics
        return centre + np.stack([ca * m[:, 0] - sa * m[:, 1], sa * m[:, 0] + ca * m[:, 1], m[:, 2]], axis=1)


def array_pose(pose: tuple[float, float, float], base_height_m: float, extrinsic: OdasConfig) -> tuple[F64, float]:
    """(centre (3,), yaw) of the array in the room for ``base_link`` at ``pose``."""
    x, y, yaw = pose
    tx, ty, tz = extrinsic.array_translation
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([x + c * tx - s * ty, y + s * tx + c * ty, base_height_m + tz]), yaw + extrinsic.array_yaw


ENERGY_MU = (0.3, 0.15)
"""ODAS's ReSpeaker-profile SST energy model (active, inactive potential energy means)."""


PROBATION = (5, 0.8)
"""ODAS's ReSpeaker-profile SST probation: a new track is confirmed after this many hops if its mean
activity over them (the tracker's probability that the track is observed) reached the threshold,
else dropped."""


def check_probation(probation: tuple[int, float], name: str = "OdasProfile.probation") -> tuple[int, float]:
    """``probation`` as (hops, threshold) if ``1 <= hops <= 1000`` and ``0 < threshold < 1``, else a ValueError naming ``name``."""
    try:
        hops_f, theta = (float(v) for v in probation)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {probation!r}: want two numbers (hops, threshold)") from None
    if hops_f != int(hops_f) or not 1 <= hops_f <= 1000:
        raise ValueError(f"{name} = {probation!r}: hops must be a whole number in 1..1000")
    if not 0.0 < theta < 1.0:
        raise ValueError(f"{name} = {probation!r}: threshold must be in (0, 1)")
    return int(hops_f), theta


def check_energy_mu(mu: tuple[float, float], name: str = "OdasProfile.energy_mu") -> tuple[float, float]:
    """``mu`` as (active, inactive) floats if ``0 < inactive < active < 1``, else a ValueError naming ``name``."""
    try:
        act, ina = (float(v) for v in mu)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {mu!r}: want two numbers (active, inactive)") from None
    if not 0.0 < ina < act < 1.0:
        raise ValueError(f"{name} = {mu!r}: need 0 < inactive ({ina}) < active ({act}) < 1")
    return act, ina


@dataclasses.dataclass(frozen=True)
class OdasProfile:
    """Everything that varies between our profiles; ``text()`` renders the libconfig file."""

    raw_port: int
    ssl_port: int
    sst_port: int
    separated_port: int
    host: str = "127.0.0.1"
    geometry: ArrayGeometry = ArrayGeometry()
    sample_rate: int = 16000
    hop_size: int = 128
    frame_size: int = 256
    separation: str = "dgss"
    spatial_filter_deg: tuple[float, float] = (90.0, 100.0)
    """Directions within the first angle of the array's +z axis pass, fading out to the second: ours
    passes everything above the array plane and fades out 10 deg below it, so a caller slightly below
    the array (or at a low elevation far away) is not lost (ODAS's ReSpeaker example cuts at 80 deg)."""
    n_inactive: tuple[int, int, int, int] = (150, 200, 250, 250)
    """Hops a track may stay inactive before it is dropped, per slot (1.2-2 s)."""
    energy_mu: tuple[float, float] = ENERGY_MU
    """SST's energy model: the mean SSL potential energy of an active source and of an inactive
    (noise) potential, both with variance 0.0025. A potential's energy decides how likely it is a
    source: lower means a quieter (farther) talker gets a track, and more noise does too."""
    probation: tuple[int, float] = PROBATION
    """SST's probation of a new track (``N_prob`` hops, ``theta_prob``): longer asks a new source to
    keep its direction for longer before it becomes a track."""

    def __post_init__(self) -> None:
        if self.separation not in ("dgss", "dds", "dmvdr"):
            raise ValueError(f"OdasProfile.separation = {self.separation!r}: must be dgss, dds or dmvdr")
        a, b = self.spatial_filter_deg
        if not 0.0 < a < b <= 180.0:
            raise ValueError(f"OdasProfile.spatial_filter_deg = {self.spatial_filter_deg!r}: need 0 < a < b <= 180")
        check_energy_mu(self.energy_mu)
        object.__setattr__(self, "probation", check_probation(self.probation))  # (40.0, 0.6) renders N_prob = 40
        for name in ("raw_port", "ssl_port", "sst_port", "separated_port"):
            p = getattr(self, name)
            if not 1 <= p <= 65535:
                raise ValueError(f"OdasProfile.{name} = {p!r}: must be a TCP port in 1..65535")

    def text(self) -> str:
        fa, fb = self.spatial_filter_deg
        mic_blocks = ",\n".join(
            f"        {{ mu = ({x:+.5f}, {y:+.5f}, {z:+.5f}); sigma2 = ({', '.join(['0.0'] * 9)});\n"
            f"          direction = (0.0, 0.0, 1.0); angle = ({fa:.1f}, {fb:.1f}); }}"
            for x, y, z in self.geometry.mics)
        sock = lambda port: f'interface: {{ type = "socket"; ip = "{self.host}"; port = {port}; }};'  # noqa: E731
        fs, hop = self.sample_rate, self.hop_size
        return f"""# odaslive profile written by acousticdiffusion.odasloop (our geometry and numbers).
# Raw audio comes from a TCP socket: odaslive connects to the loop, which streams s16le frames.
version = "2.1";

raw: {{
    fS = {fs}; hopSize = {hop}; nBits = 16; nChannels = 4;
    {sock(self.raw_port)}
}};

mapping: {{ map: (1, 2, 3, 4); }};

general: {{
    epsilon = 1E-20;
    size: {{ hopSize = {hop}; frameSize = {self.frame_size}; }};
    samplerate: {{ mu = {fs}; sigma2 = 0.01; }};
    speedofsound: {{ mu = 343.0; sigma2 = 25.0; }};
    # square of side {self.geometry.side_m:.4f} m, mic 1 on +x, counter-clockwise
    mics = (
{mic_blocks}
    );
    spatialfilters = ( {{ direction = (0.0, 0.0, 1.0); angle = ({fa:.1f}, {fb:.1f}); }} );
    nThetas = 181;
    gainMin = 0.25;
}};

sne: {{ b = 3; alphaS = 0.1; L = 150; delta = 3.0; alphaD = 0.1; }};

ssl: {{
    nPots = 4; nMatches = 10; probMin = 0.5; nRefinedLevels = 1; interpRate = 4;
    scans = ( {{ level = 2; delta = -1; }}, {{ level = 4; delta = -1; }} );
    potential: {{ format = "json"; {sock(self.ssl_port)} }};
}};

sst: {{
    mode = "kalman";
    add = "dynamic";
    active = ( {{ weight = 1.0; mu = {self.energy_mu[0]:g}; sigma2 = 0.0025; }} );
    inactive = ( {{ weight = 1.0; mu = {self.energy_mu[1]:g}; sigma2 = 0.0025; }} );
    sigmaR2_prob = 0.0025; sigmaR2_active = 0.0225; sigmaR2_target = 0.0025;
    Pfalse = 0.1; Pnew = 0.1; Ptrack = 0.8;
    theta_new = 0.9; N_prob = {self.probation[0]}; theta_prob = {self.probation[1]:g};
    N_inactive = ({', '.join(str(n) for n in self.n_inactive)});
    theta_inactive = 0.9;
    kalman: {{ sigmaQ = 0.001; }};
    particle: {{ nParticles = 1000; st_alpha = 2.0; st_beta = 0.04; st_ratio = 0.5; ve_alpha = 0.05;
                ve_beta = 0.2; ve_ratio = 0.3; ac_alpha = 0.5; ac_beta = 0.2; ac_ratio = 0.2; Nmin = 0.7; }};
    target: ();
    tracked: {{ format = "json"; {sock(self.sst_port)} }};
}};

sss: {{
    mode_sep = "{self.separation}";
    mode_pf = "ms";
    gain_sep = 1.0; gain_pf = 10.0;
    dds: {{ }};
    dgss: {{ mu = 0.01; lambda = 0.5; }};
    dmvdr: {{ }};
    ms: {{ alphaPmin = 0.07; eta = 0.5; alphaZ = 0.8; thetaWin = 0.3; alphaWin = 0.3; maxAbsenceProb = 0.9;
          Gmin = 0.01; winSizeLocal = 3; winSizeGlobal = 23; winSizeFrame = 256; }};
    ss: {{ Gmin = 0.01; Gmid = 0.9; Gslope = 10.0; }};
    # one hop of separated audio per SST message: same rate and hop as the processing
    separated: {{ fS = {fs}; hopSize = {hop}; nBits = 16; {sock(self.separated_port)} }};
    postfiltered: {{ fS = {fs}; hopSize = {hop}; nBits = 16; interface: {{ type = "blackhole"; }}; }};
}};

classify: {{
    frameSize = 1024; winSize = 3; tauMin = 32; tauMax = 200; deltaTauMax = 7;
    alpha = 0.3; gamma = 0.05; phiMin = 0.15; r0 = 0.2;
    category: {{ format = "undefined"; interface: {{ type = "blackhole"; }}; }};
}};
"""
