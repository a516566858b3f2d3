"""Actions of any array-like type step exactly as their numpy value, or are refused cleanly.

For the single env (``gym.make``) and the native vector env (``gym.make_vec``), on both models:
an action that is a numpy array of any float or int dtype, a Python list or tuple, a torch
tensor (float32 / float64 / float16 / int, with or without ``requires_grad``, a leaf or the
output of a computation), a jax array, an ndarray subclass (``np.matrix``, a masked array
without masked entries) or any object with ``__array__`` steps **bit-identically** to a
``copy.deepcopy`` twin stepped with ``np.asarray`` of the same values: observations, rewards,
flags, infos and the whole simulator state.

Decision on gradients: a torch tensor that requires grad **steps as its detached value**
(``tensor.numpy(force=True)``, i.e. ``.detach().cpu().numpy()``, what SB3 and most RL code
do), it is not refused. The simulator is not differentiable and returns numpy observations, so
no gradient could flow through it either way; refusing would only force ``.detach()``
boilerplate on the common "forgot ``torch.no_grad()``" policy call. The tensor, its graph and
its ``.grad`` are left untouched.

Refused, with the env's own error naming the action and the state unchanged (the env then
steps as if the bad call had not happened): a non-real value (a string, ``None``, a dict, an
object, a bool or complex value of any library, a ragged list, a torch ``bfloat16`` tensor,
which has no numpy dtype, an ``__array__`` that raises) with ``TypeError``; a wrong shape
(scalars and 0-d arrays or tensors included, as ``Box(-1, 1, (1,))`` does not contain them)
or a non-finite or masked (missing) value with ``ValueError``. A plain float ndarray never
goes through the conversion (the hot path is unchanged).
"""

from __future__ import annotations

import copy
import math

import gymnasium as gym
import numpy as np
import pytest
from bitwise import assert_same_bits

import seat_env  # noqa: F401  (registers the ids)

torch = pytest.importorskip("torch")
try:
    import jax.numpy as jnp
except ImportError:  # the jax cases are skipped
    jnp = None

pytestmark = pytest.mark.filterwarnings("ignore:the matrix subclass:PendingDeprecationWarning")

N = 3  # envs of the vector env
MODELS = ("SeatEnv/TruckSeat-v2", "SeatEnv/PaperSeat-v2")  # truck and seat-only
KINDS = ("single", "vector")
#: Per-step action values: inside [-1, 1], the bounds, and beyond them (clipped).
FLOAT_VALUES = (0.25, -0.5, 1.0, 3.0, -1.0, 0.0, -2.5)
INT_VALUES = (1, -1, 0, 3, -2)
UINT_VALUES = (1, 0, 2)
NUMPY_DTYPES = (np.float16, np.float32, np.float64, np.longdouble, np.int8, np.int16, np.int32, np.int64,
                np.uint8, np.uint16, np.uint32, np.uint64)
needs_jax = pytest.mark.skipif(jnp is None, reason="jax is not importable")


class ArrayLike:
    """A minimal foreign array-like: only ``__array__``."""

    def __init__(self, a):
        self.a = a

    def __array__(self, dtype=None, copy=None):
        return np.asarray(self.a, dtype=dtype)


class BadArray:
    """An array-like whose conversion raises an exception of its own."""

    def __array__(self, dtype=None, copy=None):
        raise RuntimeError("cannot export")


_BASE: dict = {}


def fresh(env_id: str, kind: str):
    """A reset env (a deep copy of one built once per module, so the kernels compile once)."""
    if (env_id, kind) not in _BASE:
        env = gym.make(env_id) if kind == "single" else gym.make_vec(env_id, num_envs=N)
        env.reset(seed=3)
        env.step(np.full((1,) if kind == "single" else (N, 1), 0.1, np.float32))  # past the first step's checks
        _BASE[env_id, kind] = env
    return copy.deepcopy(_BASE[env_id, kind])


def shaped(values, kind: str, step: int) -> list:
    """The (nested) Python values of one step: ``[v]`` for one env, ``[[v0], [v1], [v2]]`` for N."""
    if kind == "single":
        return [values[step % len(values)]]
    return [[values[(step + i) % len(values)]] for i in range(N)]


def sim_state(env) -> list[np.ndarray]:
    sim = env.unwrapped.sim
    return [a.copy() for a in (sim.W, sim.params, sim._noise, sim._E, sim._Z, sim.last_obs, sim._info)]


def numpy_value(action) -> np.ndarray:
    """What the twin steps with: ``np.asarray`` of the same values (a torch tensor detached first)."""
    if isinstance(action, torch.Tensor):
        return np.asarray(action.detach())
    return np.asarray(action)


def run_against_twin(env_id: str, kind: str, make, values, steps: int = 6) -> None:
    """Step an env with ``make(nested values)`` and its deep-copy twin with their numpy value."""
    env = fresh(env_id, kind)
    twin = copy.deepcopy(env)
    for s in range(steps):
        action = make(shaped(values, kind, s))
        ref = numpy_value(action)
        assert type(ref) is np.ndarray
        got = env.step(action)
        want = twin.step(ref)
        assert_same_bits(list(got), list(want), f"step {s}")
        for a, b in zip(sim_state(env), sim_state(twin)):
            assert a.tobytes() == b.tobytes()


# ---------------------------------------------------------------------------- accepted types
def _torch(dtype, grad=False, computed=False):
    def make(v):
        if computed:  # the output of a computation: a non-leaf tensor with a grad_fn
            w = torch.tensor(1.0, dtype=dtype, requires_grad=True)
            return torch.tensor(v, dtype=dtype) * w
        return torch.tensor(v, dtype=dtype, requires_grad=grad)
    return make


ACCEPTED = {
    **{f"numpy-{np.dtype(d).name}": (lambda d: lambda v: np.array(v, dtype=d))(d) for d in NUMPY_DTYPES},
    "numpy-big-endian-float64": lambda v: np.array(v, dtype=">f8"),
    "numpy-strided-view": lambda v: np.repeat(np.array(v, np.float32), 2, axis=-1)[..., ::2],
    "numpy-flat": lambda v: np.array(v, np.float64).reshape(-1),  # (N,) as well as (N, 1)
    "list": lambda v: v,
    "tuple": lambda v: tuple(tuple(r) if isinstance(r, list) else r for r in v),
    "list-of-numpy-scalars": lambda v: [np.float32(x) if not isinstance(x, list) else [np.float32(x[0])] for x in v],
    "torch-float32": _torch(torch.float32),
    "torch-float64": _torch(torch.float64),
    "torch-float16": _torch(torch.float16),
    "torch-int64": _torch(torch.int64),
    "torch-float32-requires-grad": _torch(torch.float32, grad=True),
    "torch-float64-requires-grad": _torch(torch.float64, grad=True),
    "torch-float32-grad-fn": _torch(torch.float32, computed=True),
    "torch-flat-requires-grad": lambda v: torch.tensor(v, requires_grad=True).reshape(-1),
    "torch-parameter": lambda v: torch.nn.Parameter(torch.tensor(v)),
    "np.matrix": lambda v: np.matrix(np.array(v, np.float32).reshape(-1, 1)),
    "masked-array-unmasked": lambda v: np.ma.array(v, dtype=np.float32, mask=False),
    "memoryview": lambda v: memoryview(np.array(v, np.float64)),
    "__array__": lambda v: ArrayLike(v),
}
JAX_ACCEPTED = {
    "jax-float32": lambda v: jnp.array(v, dtype=jnp.float32),
    "jax-float16": lambda v: jnp.array(v, dtype=jnp.float16),
    "jax-int32": lambda v: jnp.array(v, dtype=jnp.int32),
}


def _values_for(name: str):
    if "uint" in name:
        return UINT_VALUES
    if "int" in name:
        return INT_VALUES
    return FLOAT_VALUES


def _names(plain: dict, jax_only: dict) -> list:
    """The parameter names of a table and its jax cases (skipped where jax does not import)."""
    return [*plain, *(pytest.param(n, marks=needs_jax) for n in jax_only)]


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("env_id", MODELS)
@pytest.mark.parametrize("name", _names(ACCEPTED, JAX_ACCEPTED))
def test_array_like_steps_exactly_as_its_numpy_value(name, env_id, kind):
    run_against_twin(env_id, kind, {**ACCEPTED, **JAX_ACCEPTED}[name], _values_for(name))


def test_a_tensor_with_grad_is_left_untouched():
    env = fresh(MODELS[0], "single")
    w = torch.tensor([0.4], requires_grad=True)
    a = w * 2.0
    env.step(a)
    assert a.requires_grad and a.grad_fn is not None and w.grad is None
    a.sum().backward()  # its graph is intact
    assert w.grad.tolist() == [2.0]


def test_a_plain_float_ndarray_skips_the_conversion(monkeypatch):
    """The hot path is unchanged: the single env's lean path takes an in-range ``(1,)`` float
    ndarray without calling the checks at all, and a plain real-valued ndarray is checked as it
    is, not converted."""
    from seat_env._checks import action_array
    from seat_env.envs.core import SeatSimulation

    for a in (np.zeros((N, 1), np.float32), np.zeros(1), np.arange(3, dtype=np.int8)):
        assert action_array(a, N) is a
    env = fresh(MODELS[0], "single")

    def refuse(*args):
        raise AssertionError("checked")

    monkeypatch.setattr(SeatSimulation, "validate_actions", refuse)
    env.step(np.array([0.3], np.float32))
    env.step(np.array([-1.0]))
    env.step(np.array([1.5], np.float32))  # clipped on the lean path too
    for off_the_lean_path in (torch.tensor([0.3]), np.array([[0.3]], np.float32), [0.3]):
        with pytest.raises(AssertionError, match="checked"):
            env.step(off_the_lean_path)


# ---------------------------------------------------------------------------- refused values
def _rows(v, kind):
    """``v`` as one step's nested values: ``[v]`` or ``[[v], [v], [v]]``."""
    return [v] if kind == "single" else [[v] for _ in range(N)]


def _one_bad(v, kind, dtype=np.float64):
    """An otherwise fine action whose last env's value is ``v``."""
    a = np.full((1,) if kind == "single" else (N, 1), 0.2, dtype)
    a.reshape(-1)[-1] = v
    return a


def _masked_last(kind):
    """A masked array whose last env's entry is masked (missing)."""
    a = _one_bad(0.3, kind)
    mask = np.zeros(a.shape, bool)
    mask.reshape(-1)[-1] = True
    return np.ma.array(a, mask=mask)


REFUSED = {
    # non-real kinds: TypeError
    "str": (TypeError, lambda k: "0.5"),
    "None": (TypeError, lambda k: None),
    "dict": (TypeError, lambda k: {"action": 0.5}),
    "object": (TypeError, lambda k: object()),
    "complex": (TypeError, lambda k: 0.5 + 1j),
    "list-of-complex": (TypeError, lambda k: _rows(0.5 + 0j, k)),
    "numpy-complex": (TypeError, lambda k: np.array(_rows(0.5, k), np.complex128)),
    "bool": (TypeError, lambda k: True),
    "numpy-bool": (TypeError, lambda k: np.array(_rows(True, k))),
    "numpy-str": (TypeError, lambda k: np.array(_rows("0.5", k))),
    "numpy-object": (TypeError, lambda k: np.array(_rows(0.5, k), dtype=object)),
    "list-of-None": (TypeError, lambda k: _rows(None, k)),
    "ragged-list": (TypeError, lambda k: [[0.1], [0.1, 0.2]]),
    "__array__-raises": (TypeError, lambda k: BadArray()),
    "torch-bool": (TypeError, lambda k: torch.tensor(_rows(True, k))),
    "torch-complex": (TypeError, lambda k: torch.tensor(_rows(0.5 + 0j, k))),
    "torch-bfloat16": (TypeError, lambda k: torch.tensor(_rows(0.5, k), dtype=torch.bfloat16)),
    "torch-bfloat16-requires-grad": (TypeError, lambda k: torch.tensor(_rows(0.5, k), dtype=torch.bfloat16,
                                                                       requires_grad=True)),
    # wrong shapes: ValueError
    "float-scalar": (ValueError, lambda k: 0.5),
    "int-scalar": (ValueError, lambda k: 1),
    "numpy-scalar": (ValueError, lambda k: np.float32(0.5)),
    "numpy-0d": (ValueError, lambda k: np.array(0.5)),
    "torch-0d": (ValueError, lambda k: torch.tensor(0.5)),
    "torch-0d-requires-grad": (ValueError, lambda k: torch.tensor(0.5, requires_grad=True)),
    "too-many": (ValueError, lambda k: np.zeros(N + 2)),
    "torch-too-many-requires-grad": (ValueError, lambda k: torch.zeros(N + 2, requires_grad=True)),
    "row-not-column": (ValueError, lambda k: np.zeros((1, N + 2))),
    "empty-list": (ValueError, lambda k: []),
    # non-finite or missing values: ValueError
    "nan": (ValueError, lambda k: _one_bad(np.nan, k)),
    "inf-float32": (ValueError, lambda k: _one_bad(np.inf, k, np.float32)),
    "list-with-nan": (ValueError, lambda k: _rows(math.nan, k)),
    "torch-nan-requires-grad": (ValueError, lambda k: torch.tensor(_one_bad(np.nan, k), requires_grad=True)),
    "torch-neg-inf-float64": (ValueError, lambda k: torch.tensor(_one_bad(-np.inf, k))),
    "masked-entry": (ValueError, lambda k: _masked_last(k)),
}
JAX_REFUSED = {
    "jax-bool": (TypeError, lambda k: jnp.array(_rows(True, k))),
    "jax-bfloat16": (TypeError, lambda k: jnp.array(_rows(0.5, k), dtype=jnp.bfloat16)),
    "jax-0d": (ValueError, lambda k: jnp.array(0.5)),
    "jax-nan": (ValueError, lambda k: jnp.array(_one_bad(np.nan, k, np.float32))),
}


def check_refused(env_id: str, kind: str, exc_type, make) -> None:
    env = fresh(env_id, kind)
    twin = copy.deepcopy(env)
    bad = make(kind)
    before = sim_state(env)
    with pytest.raises(exc_type) as info:
        env.step(bad)
    assert type(info.value) is exc_type  # the env's own error, not a subclass from a library
    msg = str(info.value)
    assert msg.startswith("action must"), msg
    if exc_type is TypeError:  # names the action as given and the expected shape
        assert type(bad).__name__ in msg and ("(1,)" if kind == "single" else f"({N}, 1)") in msg, msg
    for a, b in zip(before, sim_state(env)):
        assert a.tobytes() == b.tobytes()
    # nothing happened: the env goes on exactly as its twin, which never saw the bad action
    good = np.full((1,) if kind == "single" else (N, 1), -0.4, np.float32)
    assert_same_bits(list(env.step(good)), list(twin.step(good)))


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("env_id", MODELS)
@pytest.mark.parametrize("name", _names(REFUSED, JAX_REFUSED))
def test_bad_action_is_refused_by_the_env_and_keeps_the_state(name, env_id, kind):
    exc_type, make = {**REFUSED, **JAX_REFUSED}[name]
    check_refused(env_id, kind, exc_type, make)


@needs_jax
def test_a_jax_tracer_is_refused_with_a_type_error():
    import jax

    env = fresh(MODELS[0], "single")

    @jax.jit
    def policy_step(x):
        env.step(x)
        return x

    with pytest.raises(TypeError, match=r"action must be a real-valued array of shape \(1,\).*Tracer"):
        policy_step(jnp.array([0.5]))
