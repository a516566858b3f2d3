"""VecEnv wrappers for training (residual learning, decimation) and the matching deployable policy.

* :class:`ResidualVecEnv` — the agent's action ``a ∈ [-1, 1]`` is a bounded correction of a
  reference controller (``smc_qft`` by default)::

      u = clip(u_baseline(obs) + residual_scale · clip(a, -1, 1), -1, 1)

  The baseline is reset with the env's ``nominal_params`` (what a real controller may know) and
  sees every physics step's raw observation, with the done mask of the previous step as
  ``episode_start`` (the adapter resets finished envs in the same step, so the observation
  after a done is the new episode's first). With ``obs_baseline_action=True`` the baseline's
  action for the current observation is appended to the agent's observation (one more entry,
  in [-1, 1]), so the agent sees what it corrects. With ``lowpass_hz=f > 0`` the correction is
  smoothed inside the policy: the agent's action sets the target of a first-order low-pass at
  ``f`` Hz, run at the physics rate (``c ← c + β (clip(a, -1, 1) − c)``, ``β = 1 − e^(−2π f dt)``:
  the exact discretisation of ``τ ċ = a − c``, ``τ = 1/(2π f)``, for an input held over each
  step), ``u = clip(u_baseline + residual_scale · c, -1, 1)``; ``c`` starts at 0 each episode and
  is appended to the agent's observation (after the baseline action), so the agent sees the
  state it moves and its problem stays Markov.
* :class:`DecimationVecEnv` — the agent acts every ``k`` physics steps: its action is held
  (repeated) ``k`` times and the ``k`` rewards are summed. An env whose episode ends inside a
  window reports the end (``done``, ``terminal_observation``, ``episode_metrics``) at the end of
  the window; its reward counts only up to the done, and the remaining physics steps of the
  window already run its next episode with the held action.
* :class:`LearnedPolicy` — an SB3 model plus its observation normalisation, decimation,
  residual combination or force interface (:func:`check_interface`) as a policy with the
  benchmark's protocol (``reset(nominal_params, n_envs)``, ``predict(obs) -> (actions, None)``),
  usable by :func:`train.evaluate.evaluate`.

Wrapper order used by :mod:`train.training` (inner → outer)::

    SeatSB3VecEnv → ResidualVecEnv → DecimationVecEnv → VecFrameStack → VecMonitor → VecNormalize

(``VecFrameStack`` only with ``frame_stack: k > 1``; :class:`LearnedPolicy` keeps the same
per-env history of the agent's observations. With the force interface the adapter steps
``seat_env.wrappers.ForceCommandVector``, which holds the command itself: no residual, no
``DecimationVecEnv``.)

so the baseline always reads raw observations at the physics rate and the logged episode
returns are the env's own (un-normalised) rewards summed over physics steps.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

import baselines
from seat_env.wrappers import PRESSURE_BANDWIDTH, SPOOL_BANDWIDTH, ForceInterface

__all__ = ["ResidualVecEnv", "DecimationVecEnv", "LearnedPolicy", "combine", "augment_obs", "nominal_params_of",
           "zero_init_policy", "stack_frames", "agent_obs", "smooth_correction", "highpass_coef", "lowpass_coef",
           "check_interface", "INTERFACES"]

#: The agent's action interfaces: ``native`` (the task's own action) and ``force`` (a normalised force
#: command through the nominal inner loop, ``seat_env.wrappers.ForceCommandVector``).
INTERFACES = ("native", "force")


def check_interface(interface: Mapping[str, Any] | None) -> dict[str, Any] | None:
    """The force interface's settings, checked and completed (``None`` for the native interface).

    ``interface``: ``None``, ``{"type": "native"}`` or ``{"type": "force", "force_range": F N or
    None (the actuator's max_force), "pressure_bandwidth": ω_p, "spool_bandwidth": ω_v}`` (rad/s,
    defaults those of ``seat_env.wrappers``); a bad type or value raises ``ValueError`` naming it."""
    if interface is None:
        return None
    if not isinstance(interface, Mapping):
        raise ValueError(f"interface must be a mapping with a 'type' of {list(INTERFACES)}, got {interface!r}")
    kind = interface.get("type", "native")
    if kind not in INTERFACES:
        raise ValueError(f"interface.type must be one of {list(INTERFACES)}, got {kind!r}")
    if kind == "native":
        return None
    out = {"type": "force", "force_range": interface.get("force_range"),
           "pressure_bandwidth": interface.get("pressure_bandwidth", PRESSURE_BANDWIDTH),
           "spool_bandwidth": interface.get("spool_bandwidth", SPOOL_BANDWIDTH)}
    unknown = sorted(set(interface) - set(out))
    if unknown:
        raise ValueError(f"interface: unknown key(s) {unknown}; known: {sorted(out)}")
    fr = out["force_range"]
    if fr is not None and (isinstance(fr, bool) or not isinstance(fr, (int, float)) or not np.isfinite(fr) or fr <= 0):
        raise ValueError(f"interface.force_range must be a force > 0 N or null (the actuator's max_force), got {fr!r}")
    for key in ("pressure_bandwidth", "spool_bandwidth"):
        v = out[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v <= 0:
            raise ValueError(f"interface.{key} must be a finite bandwidth > 0 rad/s, got {v!r}")
        out[key] = float(v)
    if fr is not None:
        out["force_range"] = float(fr)
    return out


def combine(base_action: np.ndarray, agent_action: np.ndarray, scale: float) -> np.ndarray:
    """``clip(base + scale · clip(agent, -1, 1), -1, 1)`` as float32 ``(N, 1)``."""
    a = np.clip(np.asarray(agent_action, dtype=np.float64).reshape(-1, 1), -1.0, 1.0)
    b = np.asarray(base_action, dtype=np.float64).reshape(-1, 1)
    return np.clip(b + float(scale) * a, -1.0, 1.0).astype(np.float32)


def augment_obs(obs: np.ndarray, base_action: np.ndarray) -> np.ndarray:
    """``obs`` (N, d) with the baseline action appended as a last column (N, d + 1), float32."""
    obs = np.asarray(obs, dtype=np.float32)
    return np.concatenate([obs, np.asarray(base_action, dtype=np.float32).reshape(obs.shape[0], 1)], axis=1)


def agent_obs(obs: np.ndarray, base_action: np.ndarray | None, corr: np.ndarray | None) -> np.ndarray:
    """The residual agent's observation: ``obs``, then the baseline's action (if given), then the
    smoothed correction (if given) as last columns — the one layout training and deployment share."""
    if base_action is not None:
        obs = augment_obs(obs, base_action)
    return augment_obs(obs, corr) if corr is not None else obs


def smooth_correction(corr: np.ndarray, agent_action: np.ndarray, beta: float) -> np.ndarray:
    """One physics step of the correction's low-pass: ``c + β (clip(a, -1, 1) − c)``, float64 (N,)."""
    a = np.clip(np.asarray(agent_action, dtype=np.float64).reshape(-1), -1.0, 1.0)
    return corr + beta * (a - corr)


def stack_frames(stack: np.ndarray, obs: np.ndarray, start: np.ndarray) -> np.ndarray:
    """One step of SB3's ``VecFrameStack`` (1-D observations) on ``stack`` (N, k·d), in place.

    Rows with ``start`` are zeroed (a new episode: no history), then every row is shifted by one
    frame (oldest dropped) and ``obs`` (N, d) becomes the newest (last) frame. Returns ``stack``.
    """
    d = obs.shape[1]
    stack[np.asarray(start, dtype=bool)] = 0.0
    stack[:, :-d] = stack[:, d:].copy()
    stack[:, -d:] = obs
    return stack


def lowpass_coef(cutoff_hz: float, dt: float) -> float:
    """``β = 1 − exp(−2π f dt)`` of the first-order low-pass ``c[n] = c[n-1] + β (a[n] − c[n-1])``:
    the exact step of ``τ ċ = a − c`` (``τ = 1/(2π f)``) over ``dt`` with ``a`` held (zero-order hold)."""
    return float(-np.expm1(-2.0 * np.pi * float(cutoff_hz) * float(dt)))


def _check_lowpass(lowpass_hz: float) -> float:
    if not (isinstance(lowpass_hz, (int, float, np.floating, np.integer)) and np.isfinite(lowpass_hz)
            and lowpass_hz >= 0):
        raise ValueError(f"residual lowpass_hz must be a finite number >= 0 (0: off), got {lowpass_hz!r}")
    return float(lowpass_hz)


def highpass_coef(cutoff_hz: float, dt: float) -> float:
    """``α = RC / (RC + dt)`` of the first-order high-pass ``y[n] = α (y[n-1] + u[n] - u[n-1])``."""
    rc = 1.0 / (2.0 * np.pi * float(cutoff_hz))
    return rc / (rc + float(dt))


def nominal_params_of(venv: VecEnv) -> dict[str, Any]:
    """The ``nominal_params`` of the native batched env under (any stack of) SB3 wrappers."""
    v: Any = venv
    while not hasattr(v, "venv") or not hasattr(getattr(v, "venv"), "sim"):
        if not hasattr(v, "venv"):
            raise TypeError(f"{type(venv).__name__} does not wrap a seat_env SB3 adapter")
        v = v.venv
    return v.venv.sim.nominal_params()


class ResidualVecEnv(VecEnvWrapper):
    """Agent action = bounded residual added to a reference controller's action (see module doc)."""

    def __init__(self, venv: VecEnv, residual_scale: float = 0.2, baseline: str = "smc_qft",
                 baseline_kwargs: Mapping[str, Any] | None = None, obs_baseline_action: bool = False,
                 hp_penalty: float = 0.0, hp_cutoff_hz: float = 20.0, dt: float = 1e-3, lowpass_hz: float = 0.0):
        self.obs_baseline_action = bool(obs_baseline_action)
        self.lowpass_hz = _check_lowpass(lowpass_hz)
        self._beta = lowpass_coef(self.lowpass_hz, dt) if self.lowpass_hz > 0 else 1.0
        self._corr: np.ndarray | None = None  # the smoothed correction c (lowpass_hz > 0)
        if not (np.isfinite(hp_penalty) and hp_penalty >= 0):
            raise ValueError(f"hp_penalty must be a finite number >= 0, got {hp_penalty!r}")
        self.hp_penalty = float(hp_penalty)
        self._hp_alpha = highpass_coef(hp_cutoff_hz, dt)
        self._hp_y: np.ndarray | None = None
        self._hp_prev: np.ndarray | None = None
        self._hp_fresh: np.ndarray | None = None
        space = venv.observation_space
        extra = int(self.obs_baseline_action) + int(self.lowpass_hz > 0)
        if extra:
            from gymnasium import spaces

            space = spaces.Box(np.append(space.low, [-1.0] * extra).astype(np.float32),
                               np.append(space.high, [1.0] * extra).astype(np.float32), dtype=np.float32)
        super().__init__(venv, observation_space=space)
        if not (np.isfinite(residual_scale) and residual_scale >= 0):
            raise ValueError(f"residual_scale must be a finite number >= 0, got {residual_scale!r}")
        self.residual_scale = float(residual_scale)
        self.baseline_name = baseline
        self.baseline = baselines.make(baseline, **dict(baseline_kwargs or {}))
        self._base: np.ndarray | None = None
        self.last_baseline_action: np.ndarray | None = None
        self.last_action: np.ndarray | None = None

    def _observe(self, obs: np.ndarray, start: np.ndarray) -> np.ndarray:
        """Run the baseline on the new raw observation; the agent's observation (:func:`agent_obs`)."""
        base, _ = self.baseline.predict(obs, episode_start=start)
        self._base = np.asarray(base, dtype=np.float32).reshape(self.num_envs, 1)
        return agent_obs(obs, self._base if self.obs_baseline_action else None, self._corr)

    def reset(self) -> np.ndarray:
        obs = self.venv.reset()
        self.baseline.reset(nominal_params_of(self.venv), self.num_envs)
        self._corr = np.zeros(self.num_envs) if self.lowpass_hz > 0 else None
        self._hp_y = np.zeros(self.num_envs)
        self._hp_prev = np.zeros(self.num_envs)
        self._hp_fresh = np.ones(self.num_envs, dtype=bool)
        return self._observe(obs, np.ones(self.num_envs, dtype=bool))

    def step_async(self, actions: np.ndarray) -> None:
        if self._base is None:
            raise RuntimeError("ResidualVecEnv.reset() must be called before step()")
        self.last_baseline_action = self._base
        if self._corr is not None:
            self._corr = smooth_correction(self._corr, actions, self._beta)
            actions = self._corr
        self.last_action = combine(self._base, actions, self.residual_scale)
        self.venv.step_async(self.last_action)

    def step_wait(self):
        obs, rew, done, infos = self.venv.step_wait()
        done_mask = np.asarray(done, dtype=bool)
        if self.hp_penalty > 0 and self.last_action is not None:
            # training-only shaping: -w·y² with y the first-order high-pass (hp_cutoff_hz) of the
            # applied action, restarted at rest at every episode start
            u = self.last_action[:, 0].astype(np.float64)
            assert self._hp_y is not None and self._hp_prev is not None and self._hp_fresh is not None
            du = np.where(self._hp_fresh, 0.0, u - self._hp_prev)
            self._hp_y = np.where(self._hp_fresh, 0.0, self._hp_alpha * (self._hp_y + du))
            self._hp_prev = u
            rew = (np.asarray(rew, dtype=np.float32) - np.float32(self.hp_penalty) * (self._hp_y ** 2).astype(np.float32))
            self._hp_fresh = done_mask.copy()
        if self.obs_baseline_action or self._corr is not None:
            # terminal observations get the agent's extra entries too (for bootstrapping), without
            # touching the baseline's state: the last base action and correction of the ended episode
            for i in np.flatnonzero(done_mask):
                if "terminal_observation" in infos[i]:
                    corr = None if self._corr is None else self._corr[i:i + 1]
                    base = self._base[i:i + 1] if self.obs_baseline_action else None
                    infos[i]["terminal_observation"] = agent_obs(infos[i]["terminal_observation"][None], base, corr)[0]
        if self._corr is not None:
            self._corr[done_mask] = 0.0  # a new episode starts at rest
        return self._observe(obs, done_mask.copy()), rew, done, infos


class DecimationVecEnv(VecEnvWrapper):
    """Hold each agent action for ``k`` physics steps and sum the rewards (see module doc)."""

    def __init__(self, venv: VecEnv, k: int):
        super().__init__(venv)
        if not isinstance(k, (int, np.integer)) or k < 1:
            raise ValueError(f"decimation must be a positive int, got {k!r}")
        self.k = int(k)
        self._actions: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        return self.venv.reset()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        n = self.num_envs
        total = np.zeros(n, dtype=np.float32)
        ended = np.zeros(n, dtype=bool)
        out_infos: list[dict[str, Any]] = [{} for _ in range(n)]
        obs = None
        for _ in range(self.k):
            obs, rew, done, infos = self.venv.step(self._actions)
            live = ~ended
            total[live] += np.asarray(rew, dtype=np.float32)[live]
            for i in np.flatnonzero(np.asarray(done, dtype=bool) & live):
                out_infos[i] = dict(infos[i])
            for i in np.flatnonzero(live & ~np.asarray(done, dtype=bool)):
                out_infos[i] = dict(infos[i])
            ended |= np.asarray(done, dtype=bool)
        return obs, total, ended, out_infos


class LearnedPolicy:
    """An SB3 model as a benchmark policy: obs normalisation → agent → decimation → residual.

    Parameters
    ----------
    model : a loaded SB3 model (``predict`` on normalised observations).
    obs_normalizer : a ``VecNormalize`` (``training=False``) or ``None``.
    decimation : the agent acts every ``decimation`` steps (per env, counted from its episode
        start); between, its last action is held.
    residual : ``None`` or ``{"baseline": "smc_qft", "scale": 0.2, "baseline_kwargs": {},
        "obs_baseline_action": False, "lowpass_hz": 0}`` (``obs_baseline_action``: the baseline
        action is appended to the agent's observation; ``lowpass_hz > 0``: the correction is
        smoothed and its state appended after it — both as :class:`ResidualVecEnv` does in
        training; the filter's step is the env's ``dt`` from ``nominal_params``).
    frame_stack : the agent sees its last ``frame_stack`` (normalised-before: raw) observations,
        oldest first, zero-padded at episode start — what ``VecFrameStack`` gives in training;
        a per-env history, updated whenever the agent acts.
    interface : ``None`` (the agent's action is the task's own) or ``{"type": "force",
        "force_range": F or None, "pressure_bandwidth": ω_p, "spool_bandwidth": ω_v}`` (N, rad/s):
        the agent's action is a normalised force command, held for ``decimation`` periods and
        turned into the task's action at every period by ``seat_env.wrappers.ForceInterface``
        (the nominal inner loop, built from the env's ``nominal_params`` at ``reset``) — what
        ``seat_env.wrappers.ForceCommandVector`` does in training.

    A recurrent model (RecurrentPPO) keeps its state per env (``train.loading.ModelCall``),
    advanced only where the agent acts and restarted at each env's episode start.
    """

    #: The env id the model was trained on (from its sidecar; ``None`` when not recorded).
    trained_on: str | None = None

    def __init__(self, model: Any, obs_normalizer: Any = None, decimation: int = 1,
                 residual: Mapping[str, Any] | None = None, name: str = "learned", frame_stack: int = 1,
                 interface: Mapping[str, Any] | None = None):
        from .loading import ModelCall

        self.model = model
        self._call = ModelCall(model)
        self.interface = check_interface(interface)
        if self.interface is not None and residual:
            raise ValueError("a residual agent corrects its baseline's spool command; it cannot also use the "
                             "force interface")
        self._force: ForceInterface | None = None
        self.frame_stack = int(frame_stack)
        if self.frame_stack < 1:
            raise ValueError(f"frame_stack must be a positive int, got {frame_stack!r}")
        self._stack: np.ndarray | None = None
        self.obs_normalizer = obs_normalizer
        self.decimation = int(decimation)
        self.residual = dict(residual) if residual else None
        self.name = name
        self.baseline = (baselines.make(self.residual.get("baseline", "smc_qft"),
                                        **dict(self.residual.get("baseline_kwargs") or {}))
                         if self.residual else None)
        self.lowpass_hz = _check_lowpass(self.residual.get("lowpass_hz", 0.0) or 0.0) if self.residual else 0.0
        self._beta = 1.0
        self._held: np.ndarray | None = None
        self._count: np.ndarray | None = None
        self._corr: np.ndarray | None = None

    def reset(self, nominal_params: Mapping[str, Any], n_envs: int = 1) -> None:
        if self.baseline is not None:
            self.baseline.reset(nominal_params, n_envs)
        if self.interface is not None:
            self._force = ForceInterface(nominal_params, self.interface["force_range"],
                                         self.interface["pressure_bandwidth"], self.interface["spool_bandwidth"])
        self._call.reset()
        if self.lowpass_hz > 0:
            self._beta = lowpass_coef(self.lowpass_hz, float(nominal_params["dt"]))
        self._held = None
        self._count = None
        self._stack = None
        self._corr = None

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        if single:
            obs = obs[None, :]
        n = obs.shape[0]
        if self._held is None or self._held.shape[0] != n:
            self._held = np.zeros((n, 1), dtype=np.float32)
            self._count = np.zeros(n, dtype=np.int64)
            self._corr = np.zeros(n) if self.lowpass_hz > 0 else None
            start = np.ones(n, dtype=bool)
        else:
            start = (np.zeros(n, dtype=bool) if episode_start is None
                     else np.asarray(episode_start, dtype=bool).reshape(n))
        assert self._count is not None
        self._count[start] = 0
        if self._corr is not None:
            self._corr[start] = 0.0
        act_now = (self._count % self.decimation) == 0
        base = None
        if self.baseline is not None:
            base, _ = self.baseline.predict(obs, episode_start=start)
        if act_now.any():
            shown = base if (base is not None and self.residual.get("obs_baseline_action")) else None  # type: ignore[union-attr]
            aobs = agent_obs(obs, shown, self._corr)
            if self.frame_stack > 1:
                d = aobs.shape[1]
                if self._stack is None or self._stack.shape != (n, d * self.frame_stack):
                    self._stack = np.zeros((n, d * self.frame_stack), dtype=np.float32)
                    start = np.ones(n, dtype=bool)
                rows = np.flatnonzero(act_now)
                sub = self._stack[rows]
                self._stack[rows] = stack_frames(sub, aobs[rows], start[rows])
                aobs = self._stack.copy()
            nobs = self.obs_normalizer.normalize_obs(aobs) if self.obs_normalizer is not None else aobs
            a = self._call(nobs, start, rows=None if act_now.all() else np.flatnonzero(act_now),
                           deterministic=deterministic)
            a = np.asarray(a, dtype=np.float32).reshape(n, 1)
            self._held[act_now] = a[act_now]
        self._count += 1
        if base is not None:
            agent = self._held
            if self._corr is not None:
                self._corr = smooth_correction(self._corr, self._held, self._beta)
                agent = self._corr
            action = combine(base, agent, float(self.residual.get("scale", 0.2)))  # type: ignore[union-attr]
        elif self.interface is not None:
            if self._force is None:
                raise RuntimeError("LearnedPolicy with the force interface: call reset(nominal_params) first")
            force, _ = self._force.force(self._held, n, "the agent's force command")
            action = self._force.action(force, obs).reshape(n, 1)
        else:
            action = np.clip(self._held, -1.0, 1.0).astype(np.float32)
        return (action[0] if single else action.copy()), state


def _zero_init_flax(model: Any) -> None:
    """:func:`zero_init_policy` of an SBX (JAX) actor: its action-mean ``Dense`` layer's kernel and
    bias zeroed in the actor's train state (and its target parameters, TD3's). The mean layer is
    the first of the actor's trailing layers of ``action_dim`` outputs: SAC's mean then log-std
    (sbx.common.policies.SquashedGaussianActor), TD3's mean alone (sbx.td3.policies.Actor)."""
    import jax

    state = model.policy.actor_state
    layers = state.params["params"]
    dense = sorted((k for k in layers if k.startswith("Dense_")), key=lambda k: int(k.split("_")[1]))
    n_act = int(np.prod(model.action_space.shape))
    trailing = []
    for name in reversed(dense):
        if layers[name]["kernel"].shape[-1] != n_act:
            break
        trailing.insert(0, name)
    if not trailing:
        raise TypeError(f"zero_init: no action layer of {n_act} outputs on {type(model.policy).__name__}'s actor")
    mean = trailing[0]

    def zeroed(params: Any) -> Any:
        inner = dict(params["params"])
        inner[mean] = jax.tree_util.tree_map(jax.numpy.zeros_like, inner[mean])
        return {**params, "params": inner}

    fields = {"params": zeroed(state.params)}
    if hasattr(state, "target_params"):
        fields["target_params"] = zeroed(state.target_params)
    model.policy.actor_state = state.replace(**fields)


def zero_init_policy(model: Any) -> None:
    """Zero the last layer of an SB3 or SBX actor's action mean, so its deterministic action is 0.

    PPO: ``policy.action_net``; SAC: ``actor.mu``; TD3: the last ``Linear`` of ``actor.mu`` (and
    of the target actor); SBX's SAC and TD3: their mean ``Dense`` layer (:func:`_zero_init_flax`).
    A residual agent so initialised starts exactly at its baseline.
    """
    if hasattr(model.policy, "actor_state"):  # SBX: flax parameters in a train state
        _zero_init_flax(model)
        return
    import torch

    pol = model.policy
    layers = []
    if hasattr(pol, "action_net"):
        layers.append(pol.action_net)
    for actor in (getattr(pol, "actor", None), getattr(pol, "actor_target", None)):
        if actor is None:
            continue
        mu = getattr(actor, "mu", None)
        if isinstance(mu, torch.nn.Linear):
            layers.append(mu)
        elif mu is not None:
            lins = [m for m in mu.modules() if isinstance(m, torch.nn.Linear)]
            if lins:
                layers.append(lins[-1])
    if not layers:
        raise TypeError(f"zero_init: no action layer found on {type(pol).__name__}")
    with torch.no_grad():
        for layer in layers:
            layer.weight.zero_()
            if layer.bias is not None:
                layer.bias.zero_()
