"""The BEV field algorithm in plain, vectorized numpy: the test oracle and the benchmark reference.

It follows ``crates/bev_field`` step for step (odometry-aligned store scrolled by whole cells,
evidence fused per channel into one linear form, single bilinear render, softmax readouts) and
uses float32 where the Rust core does, so the two agree to about 1e-6 relative.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from acousticdiffusion.field import FieldConfig

F32 = np.float32


def cell_centers(n: int, res: float) -> npt.NDArray[np.float64]:
    """Robot-frame coordinate of each cell index along one axis: (i - n/2 + 0.5) * res."""
    return (np.arange(n, dtype=np.float64) - n / 2.0 + 0.5) * res


def store_size(size: int) -> int:
    m = math.ceil(size * math.sqrt(2.0)) + 4
    return m + (m & 1)


@dataclass
class NumpyReadout:
    centroid: tuple[float, float]
    covariance: tuple[tuple[float, float], tuple[float, float]]
    confidence: float
    entropy: float
    peak: float
    bearing: float
    range: float

    def vector(self) -> npt.NDArray[np.float64]:
        c, cov = self.centroid, self.covariance
        return np.array([c[0], c[1], cov[0][0], cov[0][1], cov[1][1], self.confidence,
                         self.entropy, self.peak, self.bearing, self.range])


def readout(grid: npt.NDArray[np.float32], res: float) -> NumpyReadout:
    """Softmax readout of one (N, N) log-odds grid."""
    n = grid.shape[0]
    g = grid.astype(np.float64)
    d = g - g.max()
    w = np.exp(d)
    z = w.sum()
    xs = cell_centers(n, res)
    px = w.sum(axis=0) / z  # marginal over x (columns)
    py = w.sum(axis=1) / z  # marginal over y (rows)
    cx, cy = float(px @ xs), float(py @ xs)
    vxx = max(float(px @ xs**2) - cx * cx, 0.0)
    vyy = max(float(py @ xs**2) - cy * cy, 0.0)
    vxy = float(xs @ (w / z) @ xs) - cx * cy  # sum_iy sum_ix p[iy, ix] y x
    entropy = max(math.log(z) - float((w * d).sum()) / z, 0.0)
    conf = min(max(1.0 - entropy / math.log(n * n), 0.0), 1.0)
    return NumpyReadout((cx, cy), ((vxx, vxy), (vxy, vyy)), conf, entropy, 1.0 / z,
                        math.atan2(cy, cx), math.hypot(cx, cy))


def posterior(grid: npt.NDArray[np.float32]) -> npt.NDArray[np.float64]:
    g = grid.astype(np.float64)
    w = np.exp(g - g.max())
    return w / w.sum()


def bilinear(grid: npt.NDArray[np.float32], fx: npt.NDArray[np.float64], fy: npt.NDArray[np.float64],
             fill: float) -> npt.NDArray[np.float32]:
    """Sample grid[j, i] at continuous indices (fx, fy); taps outside take ``fill``."""
    m = grid.shape[0]
    x0, y0 = np.floor(fx), np.floor(fy)
    tx, ty = (fx - x0).astype(F32), (fy - y0).astype(F32)
    i0, j0 = x0.astype(np.int64), y0.astype(np.int64)

    def tap(i: npt.NDArray[np.int64], j: npt.NDArray[np.int64]) -> npt.NDArray[np.float32]:
        ok = (i >= 0) & (j >= 0) & (i < m) & (j < m)
        out = np.full(i.shape, fill, dtype=F32)
        out[ok] = grid[j[ok], i[ok]]
        return out

    v00, v10, v01, v11 = tap(i0, j0), tap(i0 + 1, j0), tap(i0, j0 + 1), tap(i0 + 1, j0 + 1)
    top = v00 + tx * (v10 - v00)
    bot = v01 + tx * (v11 - v01)
    return (top + ty * (bot - top)).astype(F32)


def warp_grid(grid: npt.NDArray[np.float32], res: float, dx: float, dy: float, dyaw: float,
              fill: float = 0.0) -> npt.NDArray[np.float32]:
    """The plain bilinear SE(2) warp of a robot-centric grid (reference for ``_core.warp_grid``)."""
    n = grid.shape[0]
    half = n / 2.0 - 0.5
    idx = np.arange(n, dtype=np.float64) - half
    xr, yr = np.meshgrid(idx, idx)
    c, s = math.cos(dyaw), math.sin(dyaw)

    def snap(v: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        r = np.round(v)
        return np.where(np.abs(v - r) < 1e-9, r, v)

    fx = snap(c * xr - s * yr + dx / res + half)
    fy = snap(s * xr + c * yr + dy / res + half)
    return bilinear(grid.astype(F32), fx, fy, fill)


class NumpyBevField:
    """Same state machine as ``_core.BevField`` (predict / observe / view / readouts)."""

    def __init__(self, cfg: FieldConfig | None = None) -> None:
        self.cfg = cfg or FieldConfig()
        c = self.cfg
        self.n = c.size
        self.m = store_size(c.size)
        self.res = c.resolution
        self.pose = np.zeros(3)
        self.unobserved = np.full(3, c.prior)
        self.data = np.full((3, self.m, self.m), c.prior, dtype=F32)
        self.ox = self.oy = 0
        self._recenter(0.0, 0.0)
        xs = cell_centers(self.n, self.res)
        vx, vy = np.meshgrid(xs, xs)
        r = np.hypot(vx, vy)
        inside = (r >= c.min_range) & (r <= c.max_range) & (r > 0)
        rs = np.where(inside, r, 1.0)
        self.view_ux = np.where(inside, vx / rs, 0.0).astype(F32)
        self.view_uy = np.where(inside, vy / rs, 0.0).astype(F32)

    def _recenter(self, x: float, y: float) -> None:
        half = self.m // 2
        self.ox = math.floor(x / self.res) - half
        self.oy = math.floor(y / self.res) - half

    def predict(self, dx: float, dy: float, dyaw: float, dt: float) -> None:
        x, y, yaw = self.pose
        c, s = math.cos(yaw), math.sin(yaw)
        self.pose = np.array([x + c * dx - s * dy, y + s * dx + c * dy, yaw + dyaw])
        rho = self.cfg.decay(dt)
        if rho != 1.0:
            self.data *= F32(rho)
            self.unobserved *= rho
        self._follow()

    def _follow(self) -> None:
        half = self.m // 2
        di = math.floor(self.pose[0] / self.res) - half - self.ox
        dj = math.floor(self.pose[1] / self.res) - half - self.oy
        if di == 0 and dj == 0:
            return
        m = self.m
        new = np.empty_like(self.data)
        for ch in range(3):
            new[ch].fill(F32(self.unobserved[ch]))
        if abs(di) < m and abs(dj) < m:
            # new[j, i] = old[j + dj, i + di]
            src_i = slice(max(di, 0), m + min(di, 0))
            dst_i = slice(max(-di, 0), m + min(-di, 0))
            src_j = slice(max(dj, 0), m + min(dj, 0))
            dst_j = slice(max(-dj, 0), m + min(-dj, 0))
            new[:, dst_j, dst_i] = self.data[:, src_j, src_i]
        self.data = new
        self.ox += di
        self.oy += dj

    def _store_geometry(self) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
        c = self.cfg
        idx = np.arange(self.m)
        dxs = ((self.ox + idx) * self.res + 0.5 * self.res - self.pose[0]).astype(F32)
        dys = ((self.oy + idx) * self.res + 0.5 * self.res - self.pose[1]).astype(F32)
        dx, dy = np.meshgrid(dxs, dys)
        r2 = dx * dx + dy * dy
        inside = (r2 >= F32(c.min_range**2)) & (r2 <= F32(c.max_range**2)) & (r2 > 0)
        inv = np.where(inside, F32(1.0) / np.sqrt(np.where(inside, r2, F32(1.0))), F32(0.0)).astype(F32)
        return (dx * inv).astype(F32), (dy * inv).astype(F32)

    def observe(self, theta: npt.ArrayLike, kappa: npt.ArrayLike, channel: npt.ArrayLike) -> None:
        th = np.asarray(theta, dtype=np.float64)
        ka = np.asarray(kappa, dtype=np.float64)
        ch = np.asarray(channel, dtype=np.int64)
        if not (np.all(np.isfinite(th)) and np.all(np.isfinite(ka))):
            raise ValueError("non-finite bearing input")
        w = self.cfg.effective_sample_factor
        yaw = self.pose[2]
        ev = np.zeros((3, 3))
        for t, k, c in zip(th, ka, ch):
            if k == 0:
                continue
            kw = w * k
            ev[c] += (kw * math.cos(t + yaw), kw * math.sin(t + yaw), kw)
        lo, hi = self.cfg.clamp_min, self.cfg.clamp_max
        self.unobserved = np.clip(self.unobserved - ev[:, 2], lo, hi)
        if not ev[:, 2].any():
            return
        ux, uy = self._store_geometry()
        for c in range(3):
            a, b, k = (F32(v) for v in ev[c])
            if k == 0:
                continue
            self.data[c] = np.clip(self.data[c] + (a * ux + b * uy - k), F32(lo), F32(hi))

    def view(self) -> npt.NDArray[np.float32]:
        n, res = self.n, self.res
        x, y, yaw = self.pose
        c, s = math.cos(yaw), math.sin(yaw)
        base_x = x / res - self.ox - 0.5
        base_y = y / res - self.oy - 0.5
        idx = np.arange(n, dtype=np.float64) - n / 2.0 + 0.5
        xr, yr = np.meshgrid(idx, idx)
        fx = base_x + c * xr - s * yr
        fy = base_y + s * xr + c * yr
        return np.stack([bilinear(self.data[ch], fx, fy, float(self.unobserved[ch])) for ch in range(3)])

    def readouts(self) -> list[NumpyReadout]:
        v = self.view()
        return [readout(v[ch], self.res) for ch in range(3)]

    def ray_maps(self, theta: npt.ArrayLike, kappa: npt.ArrayLike, channel: npt.ArrayLike) -> npt.NDArray[np.float32]:
        out = np.zeros((3, self.n, self.n), dtype=F32)
        inside = (self.view_ux != 0) | (self.view_uy != 0)
        for t, k, ch in zip(np.asarray(theta, float), np.asarray(kappa, float), np.asarray(channel, int)):
            kc, ks, kk = F32(k * math.cos(t)), F32(k * math.sin(t)), F32(k)
            v = np.minimum(np.exp((kc * self.view_ux + ks * self.view_uy - kk).astype(np.float64)), 1.0).astype(F32)
            out[ch] = np.maximum(out[ch], np.where(inside, v, F32(0.0)))
        return out
