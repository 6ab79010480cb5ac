"""Recognizer backends: ``embedded`` (the default: Silero VAD + weight-free latent, numpy and
onnxruntime) and ``ast`` (the paper's Audio Spectrogram Transformer: ONNX at run time, torch only in
``ast.torch_backend`` and ``ast.export``). ``base`` is what every backend returns.
"""
