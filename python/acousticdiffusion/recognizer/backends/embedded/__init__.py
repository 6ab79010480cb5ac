"""The embedded backend: Silero VAD speech gate (``silero``), weight-free features (``features``) and
the backend over a checkpoint (``backend``). numpy and onnxruntime only.
"""
