"""msgpack encoding with numpy arrays packed as (dtype, shape, raw bytes); never pickles.

`encode` accepts nested dicts, lists, tuples (decoded as lists), str, bytes, bool, int, float, None
and numpy arrays or scalars of the dtypes in `ALLOWED_DTYPES`. `decode` raises `DecodeError` on
anything malformed; it never executes code from the payload.
"""

from __future__ import annotations

from typing import Any

import msgpack
import numpy as np


class DecodeError(ValueError):
    """A payload is not a valid zenzero message."""


_ARRAY_EXT = 1
ALLOWED_DTYPES = frozenset(
    np.dtype(name).str
    for name in ("bool", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64",
                 "float16", "float32", "float64")
)


def _default(obj: Any):
    if isinstance(obj, np.ndarray):
        dtype = obj.dtype.newbyteorder("<") if obj.dtype.byteorder == ">" else obj.dtype
        if dtype.str not in ALLOWED_DTYPES:
            raise TypeError(f"cannot encode an array of dtype {obj.dtype}")
        data = np.ascontiguousarray(obj, dtype=dtype)
        raw = memoryview(data.reshape(-1)).cast("B")  # packed without an extra copy
        return msgpack.ExtType(_ARRAY_EXT, msgpack.packb((dtype.str, list(obj.shape), raw)))
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"cannot encode {type(obj).__name__}")


def _ext_hook(code: int, data: bytes):
    if code != _ARRAY_EXT:
        raise DecodeError(f"unknown extension type {code}")
    try:
        dtype_str, shape, raw = msgpack.unpackb(data)
    except Exception as exc:  # malformed inner payload of any kind
        raise DecodeError(f"malformed array: {exc}") from None
    if not isinstance(dtype_str, str) or dtype_str not in ALLOWED_DTYPES:
        raise DecodeError(f"array dtype {dtype_str!r} is not allowed")
    if not isinstance(shape, list) or not all(isinstance(d, int) and not isinstance(d, bool) and d >= 0
                                              for d in shape):
        raise DecodeError(f"array shape {shape!r} is not a list of non-negative integers")
    if not isinstance(raw, bytes):
        raise DecodeError("array data is not bytes")
    dtype = np.dtype(dtype_str)
    count = int(np.prod(shape, dtype=np.int64)) if shape else 1
    if count * dtype.itemsize != len(raw):
        raise DecodeError(f"array of shape {shape} and dtype {dtype} needs {count * dtype.itemsize} bytes, "
                          f"got {len(raw)}")
    return np.frombuffer(raw, dtype=dtype).reshape(shape)


def encode(obj: Any) -> bytes:
    """Returns the msgpack bytes of `obj`; raises TypeError for what cannot be encoded."""
    return msgpack.packb(obj, default=_default, use_bin_type=True)


def decode(payload: bytes) -> Any:
    """Returns the object encoded in `payload` (arrays are read-only views); raises DecodeError."""
    try:
        return msgpack.unpackb(payload, ext_hook=_ext_hook, raw=False, strict_map_key=True)
    except DecodeError:
        raise
    except Exception as exc:  # msgpack raises several unrelated types on garbage
        raise DecodeError(f"not msgpack: {type(exc).__name__}: {exc}") from None
