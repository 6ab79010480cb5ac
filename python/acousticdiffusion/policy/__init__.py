"""The diffusion policy (paper Sec. III-C).

Runtime-safe modules (numpy only): ``config``, ``schedule`` (noise schedule and DDIM sampler),
``sampler`` (the one sampling path of every backend), ``align`` (post-sampling heading alignment),
``normalize``, ``data``, ``onnx_runtime``, the offline evaluation (``evaluate``, ``diagnose``,
``report``). Training (the ``train`` extra: torch, diffusers) lives in ``policy.training``; importing
this package imports neither torch nor diffusers. The commands are in ``acousticdiffusion.pipeline``.
"""
