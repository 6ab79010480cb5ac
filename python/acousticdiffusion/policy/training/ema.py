"""EMA of weights as in Diffusion Policy: decay = clip(1 - (1 + step)^-power, 0, max_decay)."""

from __future__ import annotations

import copy

import torch
from torch import nn


def ema_decay(step: int, power: float = 0.75, max_decay: float = 0.9999) -> float:
    return min(max(1.0 - (1.0 + step) ** -power, 0.0), max_decay)


class Ema:
    def __init__(self, model: nn.Module, power: float = 0.75, max_decay: float = 0.9999) -> None:
        self.model = copy.deepcopy(model).eval().requires_grad_(False)
        self.power = power
        self.max_decay = max_decay
        self.step = 0

    @torch.no_grad()
    def update(self, model: nn.Module) -> float:
        d = ema_decay(self.step, self.power, self.max_decay)
        for e, p in zip(self.model.parameters(), model.parameters()):
            e.mul_(d).add_(p.detach(), alpha=1.0 - d)
        for e, b in zip(self.model.buffers(), model.buffers()):
            e.copy_(b)
        self.step += 1
        return d

    def state_dict(self) -> dict:
        return {"step": self.step, "power": self.power, "max_decay": self.max_decay}

    def load_state_dict(self, state: dict) -> None:
        self.step = int(state["step"])
        self.power = float(state["power"])
        self.max_decay = float(state["max_decay"])
