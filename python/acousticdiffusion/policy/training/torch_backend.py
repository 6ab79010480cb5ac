"""A ``PolicyNet`` behind the numpy backend interface of ``policy.sampler`` (training, validation,
parity tests): the torch path shares the numpy DDIM with the ONNX runtime."""

from __future__ import annotations

import torch


class TorchBackend:
    """A ``PolicyNet`` behind the numpy backend interface (training, validation, parity tests)."""

    def __init__(self, net) -> None:  # type: ignore[no-untyped-def]
        self.net = net.eval()
        self.torch = torch
        self.device = next(net.parameters()).device

    def _in(self, a):  # type: ignore[no-untyped-def]
        return self.torch.from_numpy(a).to(self.device)

    def condition(self, bev, doa, ego, latent):  # type: ignore[no-untyped-def]
        with self.torch.no_grad():
            cond = self.net.condition(self._in(bev), self._in(doa), self._in(ego), self._in(latent))
            return cond.cpu().numpy(), self.net.source(cond).cpu().numpy()

    def denoise(self, sample, timestep, cond):  # type: ignore[no-untyped-def]
        with self.torch.no_grad():
            return self.net.denoise(self._in(sample), self._in(timestep), self._in(cond)).cpu().numpy()
