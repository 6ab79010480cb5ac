"""Training the policy (the ``train`` extra: torch, diffusers): observation encoders, the FiLM 1-D
U-Net, the ``PolicyNet``, EMA, the resumable (DDP) training loop, sampling validation, the torch
backend of the shared numpy sampler and the ONNX export. The only place torch is imported on the
policy side (an import-linter contract in pyproject.toml)."""
