"""The AST backend: numpy features identical to transformers' extractor (``features``), AudioSet
labels (``labels``), the onnxruntime runner of the robot (``onnx_backend``); the torch model of the
paper path (``torch_backend``) and its ONNX export (``export``) need the ``train`` extra.
"""
