"""Train the occupancy policy on the first N complete shards of a split (windows 0..N*64-1, which
`acousticdiffusion synth --windows N*64 --seed 1 --split train` reproduces byte for byte)."""
import sys, logging
from pathlib import Path
import numpy as np
from acousticdiffusion.dataset.shards import read_shard
from acousticdiffusion.policy.config import PolicyConfig
from acousticdiffusion.policy.data import policy_inputs
from acousticdiffusion.policy.training.train import TrainConfig, train
from acousticdiffusion.policy.training.validate import sampling_validator
from acousticdiffusion.dataset.shards import load_dataset
from acousticdiffusion.windows import layout as L

logging.basicConfig(level=logging.INFO)
folder, n, out, cfgp = Path(sys.argv[1]), int(sys.argv[2]), sys.argv[3], sys.argv[4]
files = sorted(folder.glob("train-*.safetensors"))[:n]
assert [int(f.name.split("-")[1]) for f in files] == list(range(n)), "shards must be a contiguous prefix"
parts = [read_shard(f) for f in files]
meta0 = parts[0][1]
windows = {k: np.concatenate([p[0][k] for p in parts]) for k in L.ARRAYS}
pcfg, tcfg = PolicyConfig.from_toml(cfgp), TrainConfig.from_toml(cfgp)
if len(sys.argv) > 5:
    import dataclasses
    tcfg = dataclasses.replace(tcfg, steps=int(sys.argv[5]), threads=int(sys.argv[6]) if len(sys.argv) > 6 else tcfg.threads)
_, vwin = load_dataset("runs/data/val")
val_arrays = policy_inputs(vwin, pcfg.occupancy)
validate = sampling_validator(val_arrays, vwin["has_caller"], tcfg.val_windows)
meta = {"recognizer_backend": "embedded", "layout_version": meta0["layout_version"],
        "train_data": {"windows": int(windows["bev"].shape[0]), "seed": int(meta0["seed"]), "config_hash": meta0["config_hash"],
                       "note": f"first {n} shards of `synth --seed 1 --split train` (= synth --windows {n * 64})"}}
train(policy_inputs(windows, pcfg.occupancy), val_arrays, out, pcfg, tcfg, resume=True,
      validate=None if "--no-monitor" in sys.argv else validate, extra_meta=meta, progress=False)
print("TRAIN-DONE")
