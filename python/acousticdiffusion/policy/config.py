"""Policy configuration: input shapes, network sizes and diffusion settings (TOML ``[policy]``)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from acousticdiffusion.tomlconfig import ConfigError, load
from acousticdiffusion.windows import layout as L


@dataclasses.dataclass(frozen=True)
class PolicyConfig:
    # --- inputs (must equal the window layout the data was built with) ---
    bev_channels: int = L.BEV_CHANNELS
    bev_size: int = L.BEV_SIZE
    doa_history: int = L.DOA_HISTORY
    doa_slots: int = L.DOA_SLOTS
    doa_features: int = L.DOA_FEATURES
    ego_dim: int = L.EGO_HISTORY * L.EGO_POSE_FEATURES + L.READOUT_SHAPE[0] * L.READOUT_SHAPE[1]
    """Pose history (flattened) followed by the field readouts (flattened)."""
    latent_dim: int = L.LATENT_DIM
    occupancy: bool = False
    """Reads the window's ``occupancy`` array as one more BEV channel (then ``bev_channels`` is
    ``BEV_CHANNELS + 1``). False for the paper's blind policy (and every model made before it existed)."""
    horizon: int = L.TRAJ_STEPS
    action_dim: int = L.TRAJ_DIMS
    # --- encoders ---
    bev_width: int = 16
    """Channels of the first BEV conv; doubled at each of the 3 stride-2 stages."""
    doa_width: int = 64
    ego_width: int = 64
    cond_dim: int = 128
    # --- denoiser (conditional 1-D U-Net) ---
    down_dims: tuple[int, ...] = (32, 64, 128)
    kernel_size: int = 5
    n_groups: int = 8
    time_embed_dim: int = 64
    # --- diffusion ---
    train_timesteps: int = 100
    inference_steps: int = 16
    prediction: str = "epsilon"
    """'epsilon' (paper default) or 'sample' (x0 prediction, the ablation)."""
    clip_sample: bool = True
    beta_schedule: str = "squaredcos_cap_v2"
    aux_weight: float = 0.1
    """Weight of the auxiliary source-position loss."""

    def __post_init__(self) -> None:
        positive = ("bev_channels", "bev_size", "doa_history", "doa_slots", "doa_features", "ego_dim",
                    "latent_dim", "horizon", "action_dim", "bev_width", "doa_width", "ego_width",
                    "cond_dim", "kernel_size", "n_groups", "time_embed_dim", "train_timesteps",
                    "inference_steps")
        for name in positive:
            if getattr(self, name) <= 0:
                raise ConfigError(f"policy config: `{name}` = {getattr(self, name)} must be > 0")
        if self.prediction not in ("epsilon", "sample"):
            raise ConfigError(f"policy config: `prediction` = {self.prediction!r} must be 'epsilon' or 'sample'")
        if self.beta_schedule != "squaredcos_cap_v2":
            raise ConfigError(f"policy config: `beta_schedule` = {self.beta_schedule!r}: only 'squaredcos_cap_v2' is implemented")
        if self.inference_steps > self.train_timesteps:
            raise ConfigError(f"policy config: `inference_steps` = {self.inference_steps} exceeds train_timesteps")
        want = L.BEV_CHANNELS + (1 if self.occupancy else 0)
        if self.bev_channels != want:
            raise ConfigError(f"policy config: `bev_channels` = {self.bev_channels} must be {want} with "
                              f"`occupancy` = {str(self.occupancy).lower()}")
        if self.kernel_size % 2 == 0:
            raise ConfigError(f"policy config: `kernel_size` = {self.kernel_size} must be odd")
        if self.bev_size % 8:
            raise ConfigError(f"policy config: `bev_size` = {self.bev_size} must be a multiple of 8")
        factor = 2 ** (len(self.down_dims) - 1)
        if self.horizon % factor:
            raise ConfigError(f"policy config: `horizon` = {self.horizon} must be divisible by {factor}")
        for d in (*self.down_dims, self.bev_width, self.cond_dim):
            if d % self.n_groups:
                raise ConfigError(f"policy config: width {d} is not divisible by `n_groups` = {self.n_groups}")

    @classmethod
    def from_toml(cls, path: str | Path) -> PolicyConfig:
        return load(cls, path, "policy")

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["down_dims"] = list(self.down_dims)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> PolicyConfig:
        from acousticdiffusion.tomlconfig import from_mapping

        return from_mapping(cls, d, "policy config")
