"""Parameters of the DoA simulator (TOML table ``[sim]``); defaults are the fit to the real captures.

Angles are degrees here (they are report-facing, fitted numbers); the simulator converts them.
``acousticdiffusion sim-fit`` re-derives the fitted values from ``../shared/odas-captures`` and
writes them to docs/simulator_fit.json; docs/simulator.md lists which are fitted and which are not.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from acousticdiffusion.tomlconfig import load


@dataclasses.dataclass(frozen=True)
class SimParams:
    hop_size: int = 128
    sample_rate: int = 16000
    slots: int = 4
    pots: int = 4
    # --- SSL (potential sources) ---
    ssl_detect_prob: float = 0.92
    """Per hop, probability that an active, detectable source yields a potential (fitted)."""
    ssl_multi_source_factor: float = 0.739
    """Factor on the detection probability in hops where two or more sources sound (they compete for
    the SRP-PHAT peaks; fitted: per-source detection in caller_vs_speaker / single-source captures)."""
    ssl_sigma_deg: float = 3.62
    """Azimuth noise of a source's potential (fitted, robust std of top-pot errors)."""
    ssl_elev_bias_deg: float = 0.0
    ssl_elev_sigma_deg: float = 8.0
    ssl_energy_quantiles: tuple[float, float, float, float, float, float, float, float, float, float, float] = (
        0.01, 0.256, 0.366, 0.428, 0.471, 0.511, 0.56, 0.618, 0.66, 0.725, 0.89)
    """Deciles (0, 10, ..., 100 %) of a sounding source's potential energy at reference level: the
    strongest potential within 10 deg of the source in each hop (fitted; sampled by inverse CDF)."""
    clutter_energy_mean: float = 0.055
    clutter_energy_std: float = 0.038
    """Energy of clutter potentials (fitted on hops with no source active)."""
    clutter_high_elev_frac: float = 0.228
    """Share of clutter potentials drawn at 50-90 deg elevation (the rest 5-50 deg; fitted)."""
    # --- SST (tracks) ---
    probation_hops: int = 16
    probation_frac: float = 0.6
    """A track is confirmed (appears in SST) once its source produced potentials in at least
    ``probation_frac`` of the last ``probation_hops`` hops since its previous track died (fitted on the
    birth delays); a hard-to-localize source (narrowband tone) never gets through probation."""
    id_jump_mean: float = 2.0
    """Mean number of ids burnt by probation candidates before each new track (fitted)."""
    id_start_max: int = 400
    """First id of a scene is 1 + uniform[0, id_start_max): a scene is a snippet of a long run."""
    inactivity_limit_s: tuple[float, float, float, float] = (1.2, 1.6, 2.0, 2.0)
    """Linger at activity 0 before death, by number of live tracks (ODAS sst.N_inactive = 150/200/250/250 hops)."""
    linger_jitter_s: float = 0.05
    track_alpha: float = 0.01
    track_beta: float = 5e-05
    """Alpha-beta tracker gains per hop on the array-frame azimuth (fitted on rotating_caller)."""
    coast_decay: float = 1.0
    """Per-hop factor on the learned azimuth rate while coasting (1: ODAS coasts at the rate it learned)."""
    track_bias_sigma_deg: float = 2.8
    """Per-track constant azimuth bias (fitted: spread of per-track median errors)."""
    track_jitter_deg: float = 0.75
    """Hop-to-hop azimuth jitter of a track (fitted: within-track std on static captures)."""
    track_jitter_corr: float = 0.98
    """Hop-to-hop correlation of that jitter (ODAS's Kalman output is smooth; prior)."""
    track_elev_bias_deg: float = 2.42
    track_elev_sigma_deg: float = 2.4
    activity_on_frac: float = 0.731
    """Share of a track's hops with its source sounding at which activity reads ~1 (fitted)."""
    dropout_rate_per_s: float = 0.0117
    """Spontaneous track loss per second of activity (not seen in 48 s of captures: prior)."""
    duplicate_prob: float = 0.2
    """Probability that a track spawns a duplicate (fitted: 1 duplicate among 5 true tracks)."""
    duplicate_delay_min_s: float = 1.0
    duplicate_delay_max_s: float = 4.0
    duplicate_elev_offset_deg: float = 32.4
    duplicate_az_sigma_deg: float = 4.5
    duplicate_activity_frac: float = 0.208
    phantom_rate_per_s: float = 0.0144
    """Near-vertical phantom tracks per second (0 in the captures; DESIGN.md says the robot sees them: prior)."""
    phantom_life_s: float = 1.0
    distractor_detectability: tuple[float, float, float, float, float] = (1.0, 1.0, 0.8, 0.9, 0.167)
    """Factor on ssl_detect_prob for domestic, laughter, music, instrument, telephone (prior: the pure
    dual-tone ring of caller_vs_phone was never tracked; broadband sounds localize like speech)."""
    # --- separated audio ---
    leakage_db: float = -30.0
    """Other sources leak into a slot at this level (paper: negligible inter-source leakage)."""
    dc_offset_lsb: int = 10

    @classmethod
    def from_toml(cls, path: str | Path, section: str = "sim") -> SimParams:
        return load(cls, path, section)

    def __post_init__(self) -> None:
        for name in ("ssl_detect_prob", "activity_on_frac", "duplicate_prob", "clutter_high_elev_frac",
                     "duplicate_activity_frac", "track_alpha", "probation_frac", "ssl_multi_source_factor", "track_jitter_corr"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"SimParams.{name} = {v!r}: must be in [0, 1]")
        if self.slots < 1 or self.pots < 1:
            raise ValueError(f"SimParams.slots = {self.slots}, pots = {self.pots}: must be >= 1")
        if self.probation_hops < 1:
            raise ValueError(f"SimParams.probation_hops = {self.probation_hops}: must be >= 1")

    @property
    def hop_s(self) -> float:
        return self.hop_size / self.sample_rate
