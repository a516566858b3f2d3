"""Native Gymnasium vector environment over the batched kernel."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .._views import IndependentCopy
from .config import make_config
from ._shell import R_REWARD, R_TERM, R_TRUNC
from .core import OBS_BOUND, SeatSimulation
from .schema import BOOL_KEYS, INFO_KEYS, STEP_KEYS, info_dict_builder

__all__ = ["SeatVectorEnv", "unbatch_info", "reset_seeds", "fresh_seeds"]

#: A step's info dict in the vector layout, from the step's info array (code generated from the
#: schema).
_step_info = info_dict_builder(vector=True)


def _mask(idx: np.ndarray, n: int) -> np.ndarray:
    m = np.zeros(n, dtype=bool)
    m[idx] = True
    return m


def _vector_info(values: Sequence[Any], idx: np.ndarray, n: int) -> Any:
    """Gymnasium's vector-info layout of the values of envs ``idx`` (one per env, or one for all).

    The layout ``gymnasium.vector.VectorEnv._add_info`` builds (what ``SyncVectorEnv`` returns):
    a dict becomes a dict of the same keys, each with its ``_key`` mask; numbers become an array
    of ``n`` of their type; anything else a length-``n`` object array (``None`` where masked off).
    """
    first = values[0]
    shared = all(v is first for v in values)
    if isinstance(first, dict):
        out: dict[str, Any] = {}
        for k in first:
            out[k] = _vector_info([first[k]] if shared else [v[k] for v in values], idx, n)
            out[f"_{k}"] = _mask(idx, n)
        return out
    if type(first) in (int, float, bool) or isinstance(first, np.number):
        arr = np.zeros(n, dtype=type(first))
    elif isinstance(first, np.ndarray):
        arr = np.zeros((n, *first.shape), dtype=first.dtype)
    else:
        arr = np.full(n, None, dtype=object)
        if shared:
            cell = np.empty((), dtype=object)
            cell[()] = first  # a 0-d cell broadcasts the object itself (a tuple or list must not spread)
            arr[idx] = cell
        else:
            for j, i in enumerate(idx):
                arr[i] = values[j]
        return arr
    arr[idx] = first if shared else values
    return arr


def fresh_seeds(num_envs: int) -> list[int]:
    """Per-env seeds from the OS's entropy, independent streams: a vector env's first
    ``reset()`` without a seed."""
    return [int(child.generate_state(1)[0]) for child in np.random.SeedSequence().spawn(num_envs)]


def reset_seeds(seed: Any, num_envs: int) -> list[int]:
    """Per-env seeds of a vector env's ``reset(seed=...)``: an int ``s >= 0`` (env ``i`` gets
    ``s + i``) or a sequence of ``num_envs`` ints ``>= 0``; anything else raises ``ValueError``
    naming it."""
    def is_int(v: Any) -> bool:
        return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) and v >= 0

    if is_int(seed):
        return [int(seed) + i for i in range(num_envs)]
    if isinstance(seed, (list, tuple)) or (isinstance(seed, np.ndarray) and seed.ndim == 1):
        if len(seed) != num_envs:
            raise ValueError(f"seed: a list of seeds must have num_envs = {num_envs} entries, "
                             f"got {len(seed)}: {seed!r:.200}")
        if all(is_int(v) for v in seed):
            return [int(v) for v in seed]
    raise ValueError(f"seed: must be None, an int >= 0 or a sequence of {num_envs} ints >= 0, "
                     f"got {seed!r:.200} ({type(seed).__name__})")


def unbatch_info(info: dict[str, Any], i: int) -> dict[str, Any]:
    """Env ``i``'s entries of a vector info, as the single :class:`SeatEnv` returns them.

    Keys whose ``_key`` mask is off for env ``i`` are left out; numpy scalars become Python
    ``float``/``int``/``bool``. ``unbatch_info(info, 0)["nominal_params"]`` is the dict a
    controller's ``reset`` takes (``gymnasium.wrappers.vector.DictInfoToList`` gives the same
    for every env at once).
    """
    out: dict[str, Any] = {}
    for k, v in info.items():
        if k.startswith("_"):
            continue
        mask = info.get(f"_{k}")
        if mask is not None and not mask[i]:
            continue
        if isinstance(v, dict):
            out[k] = unbatch_info(v, i)
        else:
            x = v[i]
            out[k] = x.item() if isinstance(x, np.generic) else x
    return out


class SeatVectorEnv(IndependentCopy, VectorEnv):
    """N seat tasks in one process, stepped by one compiled kernel call.

    ``gym.make_vec("SeatEnv/TruckSeat-v0", num_envs=4096)`` builds it. Autoreset is
    Gymnasium's ``NEXT_STEP`` by default (the step after an episode ends resets that env, returns
    its first observation with reward 0); ``autoreset_mode="same_step"`` resets in the same step
    and puts the last observation in ``info["final_obs"]`` (and ``info["final_info"]``).

    Env ``i`` seeded with ``reset(seed=s)`` uses seed ``s + i`` — the same episode as a single
    ``SeatEnv`` reset with seed ``s + i`` (a list of seeds is also accepted).

    Infos are in Gymnasium's vector layout (every key an array over envs with its ``_key`` mask,
    nested dicts likewise; what ``SyncVectorEnv`` over single ``SeatEnv`` s returns):
    ``reset`` gives ``nominal_params`` and ``true_params`` per env, ``step`` the per-step keys,
    plus ``nominal_params``/``true_params`` for the envs reset in that step. Env ``i``'s single-env
    view: :func:`unbatch_info` or ``gymnasium.wrappers.vector.DictInfoToList``.

    Copies and pickles (``copy.copy`` included) are independent and step bit-identically,
    autoresets included (docs/environments.md, "Guarantees").
    """

    def __init__(self, num_envs: int = 1, task: str = "TruckSeat", autoreset_mode: str | AutoresetMode = "next_step",
                 render_mode: str | None = None, **kwargs: Any):
        names = {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP}
        mode = names.get(autoreset_mode, autoreset_mode) if isinstance(autoreset_mode, str) else autoreset_mode
        if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
            raise ValueError(f"autoreset_mode must be 'next_step' or 'same_step', got {autoreset_mode!r}")
        if render_mode is not None:
            raise ValueError("the vector env does not render; render a single SeatEnv instead")
        self.metadata = {"autoreset_mode": mode, "render_modes": []}
        self.task = task
        self.config = make_config(task, **kwargs)
        self.sim = SeatSimulation(self.config, num_envs)
        self.num_envs = self.sim.n
        self.render_mode = None
        self.observation_table = self.sim.table
        self.single_observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, (self.sim.n_obs,), np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._seeded = False

    def nominal_params(self) -> dict[str, Any]:
        """Env 0's reset info ``nominal_params`` as one dict (the nominal values are the same in every env)."""
        return self.sim.nominal_params()

    def reset(self, *, seed: int | Sequence[int] | None = None, options: dict | None = None):
        if options:
            raise ValueError(f"reset options are not supported, got {sorted(options)}")
        if seed is not None:
            seeds = reset_seeds(seed, self.num_envs)
            for i, s in enumerate(seeds):
                self.sim.seed_env(i, s)
            self._seeded = True
        elif not self._seeded:
            for i, s in enumerate(fresh_seeds(self.num_envs)):
                self.sim.seed_env(i, s)
            self._seeded = True
        self.sim.reset_envs(np.arange(self.num_envs))
        self._autoreset[:] = False
        obs = self.sim.observe_reset()[0]
        info: dict[str, Any] = {}
        self._add_reset_info(info, np.arange(self.num_envs))
        return obs, info

    def _add_reset_info(self, info: dict[str, Any], idx: np.ndarray) -> None:
        """The single env's reset info of envs ``idx``, in the vector layout, into ``info``."""
        n = self.num_envs
        nominal = self.sim.nominal_params()
        as_dict: dict[int, dict] = {}  # envs that share one ModelParams share its dict
        true = []
        for i in idx:
            p = self.sim.true_params[i]
            if id(p) not in as_dict:
                as_dict[id(p)] = p.as_dict()
            true.append(as_dict[id(p)])
        info["nominal_params"] = _vector_info([nominal], idx, n)
        info["_nominal_params"] = _mask(idx, n)
        info["true_params"] = _vector_info(true, idx, n)
        info["_true_params"] = _mask(idx, n)

    def step(self, actions):
        sim = self.sim
        rows, clipped = sim.step_arrays(actions)
        # for N > 1 the info and observation arrays are fresh (allocated in that step): the info
        # entries are their rows; N = 1 reuses them from step to step
        if sim.n > 1:
            obs = sim.last_obs
        else:
            rows, obs = rows.copy(), sim.last_obs.copy()
        info: dict[str, Any] = _step_info(rows, clipped, np.ones((len(STEP_KEYS), self.num_envs), dtype=bool))
        reward, terminated, truncated = rows[R_REWARD], rows[R_TERM] != 0.0, rows[R_TRUNC] != 0.0
        done = terminated | truncated
        mode = self.metadata["autoreset_mode"]
        # np.count_nonzero, not .any(): a fraction of the cost on the small bool arrays of every step
        if mode == AutoresetMode.NEXT_STEP and np.count_nonzero(self._autoreset):
            idx = np.flatnonzero(self._autoreset)
            sim.reset_envs(idx)
            obs[idx], first = sim.observe_reset(idx)
            for k in INFO_KEYS:
                info[k][idx] = first[k]
            for k in BOOL_KEYS:
                info[k][idx] = False
            reward[idx] = 0.0
            terminated[idx] = False
            truncated[idx] = False
            done[idx] = False
            self._add_reset_info(info, idx)
        if np.count_nonzero(done):
            idx = np.flatnonzero(done)
            results = [sim.metrics.result(int(i)) for i in idx]
            keys = results[0].keys()
            em = {k: np.full(self.num_envs, np.nan) for k in keys}
            for j, i in enumerate(idx):
                for k in keys:
                    em[k][i] = results[j][k]
            info["episode_metrics"] = em
            info["_episode_metrics"] = done.copy()
            if mode == AutoresetMode.SAME_STEP:
                final_obs = np.full(self.num_envs, None, dtype=object)
                for i in idx:
                    final_obs[i] = obs[i].copy()
                final_info: dict[str, Any] = {}
                for k in (*STEP_KEYS, "episode_metrics"):
                    final_info[k] = info[k]
                    final_info[f"_{k}"] = done.copy()
                info["final_obs"] = final_obs
                info["_final_obs"] = done.copy()
                info["final_info"] = final_info
                info["_final_info"] = done.copy()
                sim.reset_envs(idx)
                obs[idx] = sim.observe_reset(idx)[0]
                self._add_reset_info(info, idx)
        if mode == AutoresetMode.NEXT_STEP:
            self._autoreset = done
        return obs, reward, terminated, truncated, info
