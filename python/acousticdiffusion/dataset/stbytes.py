"""Deterministic safetensors bytes (same tensors and metadata -> same bytes).

The ``safetensors`` writer serializes its header from a hash map, so key order (and the file's
bytes) changes from run to run; the dataset promises same seed, same bytes. This writes the same
format (8-byte little-endian header length, JSON header padded with spaces to 8 bytes, then the
tensors' little-endian data back to back) with sorted keys. Files load with ``safetensors``.
"""

from __future__ import annotations

import json

import numpy as np

_DTYPES = {np.dtype("float32"): "F32", np.dtype("float64"): "F64", np.dtype("int32"): "I32", np.dtype("int64"): "I64",
           np.dtype("int16"): "I16", np.dtype("uint8"): "U8", np.dtype("int8"): "I8", np.dtype("bool"): "BOOL"}


def save_bytes(tensors: dict[str, np.ndarray], metadata: dict[str, str] | None = None) -> bytes:
    header: dict[str, object] = {}
    if metadata:
        header["__metadata__"] = {str(k): str(v) for k, v in sorted(metadata.items())}
    blobs = []
    offset = 0
    for name in sorted(tensors):
        a = np.ascontiguousarray(tensors[name])
        if a.dtype not in _DTYPES:
            raise TypeError(f"tensor {name!r}: dtype {a.dtype} is not supported")
        data = a.astype(a.dtype.newbyteorder("<"), copy=False).tobytes()
        header[name] = {"dtype": _DTYPES[a.dtype], "shape": list(a.shape), "data_offsets": [offset, offset + len(data)]}
        blobs.append(data)
        offset += len(data)
    h = json.dumps(header, sort_keys=True, separators=(",", ":")).encode()
    h += b" " * (-len(h) % 8)
    return len(h).to_bytes(8, "little") + h + b"".join(blobs)
