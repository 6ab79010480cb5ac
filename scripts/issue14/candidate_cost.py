import time, numpy as np, json, sys
from acousticdiffusion.policy.onnx_runtime import OnnxPolicy
from acousticdiffusion.policy.sampler import sample_candidates
from acousticdiffusion.resources import resolve_model
pol = OnnxPolicy(resolve_model(sys.argv[1] if len(sys.argv) > 1 else "policy"), threads=2)
c = pol.cfg
ins = [np.zeros((1, c.bev_channels, 64, 64), np.float32), np.zeros((1, 10, 4, 8), np.float32), np.zeros((1, 60), np.float32), np.zeros((1, 128), np.float32)]
res = {}
for rep in range(3):
    for k in (1, 2, 4, 8, 16):
        t0 = time.perf_counter()
        for _ in range(5):
            sample_candidates(pol, c, pol.stats, *ins, k=k, rng=np.random.default_rng(0))
        res.setdefault(k, []).append((time.perf_counter() - t0) / 5 * 1e3)
med = {k: float(np.median(v)) for k, v in res.items()}
print(json.dumps({"ms": med, "ratio_vs_k1": {k: round(v / med[1], 2) for k, v in med.items()}}))
