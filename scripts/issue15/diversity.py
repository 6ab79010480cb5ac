"""How different the K candidates of one plan are, per sampler (issue 15 note): mean pairwise distance of
their end points and the circular spread of their end-point bearings, over the val split's caller windows.

    python scripts/issue15/diversity.py runs/data/val [model]
"""

from __future__ import annotations

import json
import sys

import numpy as np

from acousticdiffusion.dataset.shards import load_dataset
from acousticdiffusion.policy.data import policy_inputs
from acousticdiffusion.policy.onnx_runtime import OnnxPolicy
from acousticdiffusion.policy.sampler import sample_candidates
from acousticdiffusion.resources import resolve_model


def main() -> None:
    val, model = sys.argv[1], sys.argv[2] if len(sys.argv) > 2 else "policy"
    _, w = load_dataset(val)
    ins = policy_inputs(w)
    idx = np.flatnonzero(w["has_caller"] > 0)
    out = {}
    for name in ("ddim16", "onestep"):
        pol = OnnxPolicy(resolve_model(model), threads=1, sampler=name)
        rng = np.random.default_rng(0)
        pair, spread = [], []
        for i in idx:
            sl = slice(i, i + 1)
            p, _ = sample_candidates(pol, pol.cfg, pol.stats, ins["bev"][sl], ins["doa"][sl], ins["ego"][sl],
                                     ins["latent"][sl], 4, rng, sampler=pol.sampler)
            e = p[:, -1].astype(np.float64)
            d = np.hypot(*(e[:, None] - e[None]).transpose(2, 0, 1))
            pair.append(d[np.triu_indices(4, 1)].mean())
            b = np.arctan2(e[:, 1], e[:, 0])
            spread.append(np.degrees(np.sqrt(-2 * np.log(max(1e-12, np.abs(np.exp(1j * b).mean()))))))
        out[name] = {"windows": int(idx.size), "endpoint_pairwise_m": float(np.mean(pair)),
                     "bearing_spread_deg": float(np.mean(spread))}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
