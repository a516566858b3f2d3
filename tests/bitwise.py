"""One check shared by the tests of copies and of action types: two step results are the same
values bit for bit."""

from __future__ import annotations

import numpy as np


def assert_same_bits(x, y, where="") -> None:
    """``x`` and ``y`` are the same values bit for bit (recursing into dicts, lists, object arrays)."""
    assert type(x) is type(y), (where, type(x), type(y))
    if isinstance(x, dict):
        assert list(x) == list(y), where
        for k in x:
            assert_same_bits(x[k], y[k], f"{where}[{k!r}]")
    elif isinstance(x, (list, tuple)):
        assert len(x) == len(y), where
        for i, (a, b) in enumerate(zip(x, y)):
            assert_same_bits(a, b, f"{where}[{i}]")
    elif isinstance(x, np.ndarray):
        assert x.dtype == y.dtype and x.shape == y.shape, (where, x.dtype, y.dtype, x.shape, y.shape)
        if x.dtype == object:
            for i, (a, b) in enumerate(zip(x.ravel(), y.ravel())):
                assert_same_bits(a, b, f"{where}.flat[{i}]")
        else:
            assert x.tobytes() == y.tobytes(), where
    elif isinstance(x, (float, np.floating)):
        assert np.asarray(x).tobytes() == np.asarray(y).tobytes(), (where, x, y)
    else:
        assert x == y, (where, x, y)
