"""Conditioning ablations (paper Table IV): inputs removed at inference time from a fixed checkpoint.

Each ablation maps window-layout arrays to new ones. "prior" replaces a removed input with what the
policy sees when nothing was observed (a flat belief, empty tokens, the readout of an empty field,
no latent); "zero" replaces it with zeros. Speech removal covers the token roles (attract, speech
logit, preference), the recognizer latent, the BEV role maps (ATTRACT log-odds and ray map) and the
field role readout; "occupancy" (policies that read it) empties the occupancy channel; ODAS removal covers the DoA tokens, every BEV map and every readout (paper Sec. IV-C).
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np

from acousticdiffusion.field import ATTRACT
from acousticdiffusion.windows import layout as L
from acousticdiffusion.windows.builder import WindowConfig

Arrays = dict[str, np.ndarray]
ROLE_FEATURES = [L.DOA_FEATURE_NAMES.index(n) for n in ("attract", "speech_logit", "preference")]
ROLE_MAPS = (ATTRACT, 3 + ATTRACT)  # normalized log-odds channel and ray-map channel of the attract role


@functools.lru_cache(maxsize=1)
def prior_readout() -> np.ndarray:
    """The (3, 10) readout of a (default window) field that has seen nothing (read-only, built once)."""
    f = WindowConfig().field_config().build()
    f.render()
    a = np.asarray(f.readout_array(), dtype=np.float32)
    a.flags.writeable = False
    return a


def _copy(w: Arrays) -> Arrays:
    return {k: v.copy() for k, v in w.items()}


def _bev_prior(bev: np.ndarray, channels: tuple[int, ...]) -> None:
    # a flat log-odds field normalizes to 0 everywhere; an unobserved ray map is 0
    bev[:, list(channels)] = 0.0


def no_speech(w: Arrays, mode: str) -> Arrays:
    o = _copy(w)
    o["doa"][..., ROLE_FEATURES] = 0.0
    o["latent"][:] = 0.0
    o["latent_mask"][:] = 0.0
    _bev_prior(o["bev"], ROLE_MAPS)
    o["readout"][:, ATTRACT] = prior_readout()[ATTRACT] if mode == "prior" else 0.0
    return o


def no_odas(w: Arrays, mode: str) -> Arrays:
    o = _copy(w)
    o["doa"][:] = 0.0
    _bev_prior(o["bev"], tuple(range(L.BEV_CHANNELS)))
    o["readout"][:] = prior_readout()[None] if mode == "prior" else 0.0
    return o


def past_motion_only(w: Arrays, mode: str) -> Arrays:
    return no_odas(no_speech(w, mode), mode)


def component(name: str) -> Callable[[Arrays], Arrays]:
    def apply(w: Arrays) -> Arrays:
        o = _copy(w)
        if name == "token_roles":
            o["doa"][..., ROLE_FEATURES] = 0.0
        elif name == "recognizer_latent":
            o["latent"][:] = 0.0
            o["latent_mask"][:] = 0.0
        elif name == "bev_role_maps":
            _bev_prior(o["bev"], ROLE_MAPS)
        elif name == "field_role_readout":
            o["readout"][:, ATTRACT] = prior_readout()[ATTRACT]
        elif name == "occupancy":
            o["occupancy"][:] = 0.0  # no grid: the window of a robot without a lidar
        else:
            raise ValueError(f"unknown component {name!r}")
        return o

    return apply


ABLATIONS: dict[str, Callable[[Arrays], Arrays]] = {
    "full": _copy,
    "no_speech_prior": lambda w: no_speech(w, "prior"),
    "no_speech_zero": lambda w: no_speech(w, "zero"),
    "no_odas_prior": lambda w: no_odas(w, "prior"),
    "no_odas_zero": lambda w: no_odas(w, "zero"),
    "past_motion_only": lambda w: past_motion_only(w, "prior"),
    "token_roles": component("token_roles"),
    "recognizer_latent": component("recognizer_latent"),
    "bev_role_maps": component("bev_role_maps"),
    "field_role_readout": component("field_role_readout"),
}
OCCUPANCY_ABLATION = ("occupancy", component("occupancy"))
"""For a policy that reads the occupancy channel: the channel emptied at inference time."""

PAPER_T4 = {  # bearing (deg), within 30 deg (%): mean, std
    "full": ((11.20, 0.33), (91.78, 1.67)), "no_speech_prior": ((20.03, 0.43), (79.84, 0.70)),
    "no_speech_zero": ((24.16, 0.76), (73.25, 1.66)), "no_odas_prior": ((46.76, 1.30), (32.58, 0.97)),
    "no_odas_zero": ((24.16, 0.85), (79.69, 2.09)), "past_motion_only": ((48.27, 1.04), (25.14, 2.16)),
    "token_roles": ((11.27, 0.28), (90.77, 1.67)), "recognizer_latent": ((10.55, 0.04), (92.23, 0.68)),
    "bev_role_maps": ((19.44, 0.45), (81.06, 1.21)), "field_role_readout": ((11.65, 0.40), (91.33, 1.86)),
}
