import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from zenzero.bus.codec import DecodeError, decode, encode

DTYPES = st.sampled_from(["bool", "int8", "uint8", "int32", "int64", "float16", "float32", "float64"])
arrays = DTYPES.flatmap(lambda d: hnp.arrays(dtype=d, shape=hnp.array_shapes(min_dims=0, max_dims=4, min_side=0,
                                                                             max_side=5)))
scalars = (st.none() | st.booleans() | st.integers(-2**63, 2**63 - 1) | st.floats(allow_nan=False) | st.text()
           | st.binary())
values = st.recursive(scalars | arrays, lambda inner: st.lists(inner, max_size=4)
                      | st.dictionaries(st.text(max_size=8), inner, max_size=4), max_leaves=12)


def _same(a, b) -> bool:
    if isinstance(a, np.ndarray):
        return (isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape
                and np.array_equal(a, b, equal_nan=a.dtype.kind == "f"))
    if isinstance(a, (list, tuple)):
        return isinstance(b, list) and len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    return a == b and type(a) is type(b)


@settings(max_examples=300, deadline=None)
@given(values)
def test_round_trip(value):
    assert _same(value, decode(encode(value)))


@given(hnp.arrays(dtype="float32", shape=hnp.array_shapes(max_dims=3)))
def test_non_contiguous_and_big_endian_arrays_round_trip(array):
    strided = array[..., ::-1] if array.ndim else array
    assert np.array_equal(decode(encode(strided)), strided, equal_nan=True)
    big = array.astype(">f4")
    out = decode(encode(big))
    assert out.dtype == np.float32 and np.array_equal(out, array, equal_nan=True)


def test_object_arrays_are_refused():
    with pytest.raises(TypeError):
        encode(np.array([object()], dtype=object))


@given(st.binary(max_size=64))
def test_garbage_raises_decode_error_only(payload):
    try:
        decode(payload)
    except DecodeError:
        pass


def test_array_with_wrong_byte_count_is_refused():
    import msgpack

    inner = msgpack.packb(("<f4", [4], b"\x00" * 15))
    with pytest.raises(DecodeError, match="needs 16 bytes"):
        decode(msgpack.packb(msgpack.ExtType(1, inner)))


def test_disallowed_dtype_is_refused():
    import msgpack

    inner = msgpack.packb(("|O", [1], b"\x00" * 8))
    with pytest.raises(DecodeError, match="not allowed"):
        decode(msgpack.packb(msgpack.ExtType(1, inner)))
