"""The diffusion policy (paper Sec. III-C).

Runtime-safe modules (numpy only): ``config``, ``schedule`` (noise schedule and DDIM sampler),
``align`` (post-sampling heading alignment), ``normalize``, ``onnx_runtime``.
Training modules (the ``train`` extra: torch, diffusers): ``encoders``, ``unet1d``, ``network``,
``ema``, ``train``, ``export``. Importing this package imports neither torch nor diffusers.
"""
