"""Gymnasium environments of safeswim's simulators.

- :class:`TowingTankEnv` (``safeswim/TowingTank-v0``): the single-limb CMDP, Gymnasium's API,
  the cost in ``info["cost"]``;
- :class:`TowingTankSafeEnv` (``safeswim/TowingTankSafe-v0``): the same with Safety-Gymnasium's
  ``step -> (obs, reward, cost, terminated, truncated, info)``;
- :class:`QuadrupedSwimEnv` (``safeswim/QuadrupedSwim-v0``): the free-swimming quadruped.

Every step computes every cost signal the env knows: ``info["costs"]`` is a float64 vector in
the fixed order of ``env.cost_names``. The constructor's ``cost=`` picks the one that is *the*
cost (``info["cost"]``, and the Safety-Gymnasium env's returned cost); it defaults to
``"lift"``, the half-cycle lift cost. An unknown name raises ``ValueError`` listing the valid
ones.

Every simulator parameter can be set from ``gymnasium.make``: ``params={"carriage.speed": 0.2}``
takes the dotted keys of the parameter file (``crates/sim/params/towing_tank.toml``), and
``params_file=PATH`` replaces the embedded default file. The per-step cost is estimated causally
(see :mod:`safeswim` and ``safeswim_core::online_cycle``).
"""

from __future__ import annotations

import json
import math
from typing import Any, Mapping, Optional, Sequence, Tuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _native

_F64 = np.float64


def _toml_literal(key: str, value: Any) -> str:
    """A Python value as a TOML literal for the native override parser."""
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_literal(key, v) for v in value) + "]"
    if isinstance(value, Mapping):
        inner = ", ".join(f"{k} = {_toml_literal(key, v)}" for k, v in value.items())
        return "{ " + inner + " }"
    raise TypeError(f"parameter {key}: cannot pass a {type(value).__name__} to the simulator")


def _overrides(params: Optional[Mapping[str, Any]], extra: Mapping[str, Any]) -> list:
    merged = dict(params or {})
    merged.update({k: v for k, v in extra.items() if v is not None})
    return [(k, _toml_literal(k, v)) for k, v in merged.items()]


def _randomize_toml(randomize: Optional[Mapping[str, Mapping[str, Any]]]) -> Optional[str]:
    """Domain randomisation as the TOML table the native side reads: one distribution per key."""
    if not randomize:
        return None
    return "\n".join(f"{json.dumps(k)} = {_toml_literal(k, d)}" for k, d in randomize.items()) + "\n"


def _check_render_mode(mode: Optional[str], metadata: Mapping[str, Any]) -> Optional[str]:
    if mode is not None and mode not in metadata["render_modes"]:
        raise ValueError(f"render_mode must be one of {metadata['render_modes']} or None, got {mode!r}")
    return mode


def _read(path: Optional[str]) -> Optional[str]:
    if path is None:
        return None
    with open(path, encoding="utf-8") as f:
        return f.read()


def _vec(buf: bytes) -> np.ndarray:
    return np.frombuffer(buf, dtype=_F64)


def _check_action(action: Any, dim: int) -> np.ndarray:
    """The action as float64 of shape ``(dim,)``, or a ``ValueError`` that says what is wrong."""
    try:
        a = np.asarray(action, dtype=_F64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"action must be {dim} numbers, got {action!r}") from e
    if a.shape != (dim,):
        raise ValueError(f"action must have shape ({dim},), got shape {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"action must be finite, got {a.tolist()}")
    return a


def _seed_from(env: gym.Env, seed: Optional[int]) -> int:
    """The native seed: ``seed`` itself, or a draw from the env's seeded generator."""
    if seed is not None:
        return int(seed) & 0xFFFF_FFFF_FFFF_FFFF
    return int(env.np_random.integers(0, 2**63 - 1))


def _box(bounds: Tuple[bytes, bytes], dtype: Any = np.float32) -> spaces.Box:
    lo, hi = (_vec(b).astype(dtype) for b in bounds)
    return spaces.Box(low=lo, high=hi, dtype=dtype)


def _obs_dtype(dtype: Any) -> Any:
    d = np.dtype(dtype)
    if d not in (np.float32, np.float64):
        raise ValueError(f"dtype must be float32 or float64, got {d}")
    return d.type


class TowingTankEnv(gym.Env):
    """The paper's single limb on the towing carriage, one control step (50 ms) per ``step``.

    **Observation** (float32, 9; float64 with ``dtype=np.float64``): hip and knee servo angles
    (rad), their rates (rad/s), the phase clock (sin, cos), filtered Fx, Fz (N) and My (N·m), the
    order of ``safeswim_core::Observation::to_array``. Bounds: the joint limits widened by the
    servo's largest overshoot, ±``max_rate`` for the rates, ±1 for the clock, ±inf for the loads
    (no physical hard bound; the sensor adds Gaussian noise).

    **Action** (float32, 2) in [-1, 1]: per-step change of the hip and knee set-points, scaled by
    ``action.max_step`` (20° by default); joint limits are applied after the change.

    **Reward**: ``k_r · Fx`` (filtered thrust). **Cost** (``info["cost"]``): by default the
    online half-cycle cost ``|Fz_t + Fz(t - P/2)|`` with the gait's period ``P`` estimated causally
    and the lagged lift interpolated between samples
    (``info["cycle_steps"]``, ``info["cycle_detected"]``). **Costs** (``info["costs"]``,
    float64, in the order of :attr:`cost_names`):

    - ``lift``: ``|Fz_t + Fz(t - P/2)|`` as above (N);
    - ``torque_rms``: RMS motor torque over the step over the stall torque, the more loaded
      joint (fraction of stall; ROBOTIS rates continuous load at 0.2);
    - ``torque_peak``: the largest |motor torque| over the step over the stall torque, the more
      loaded joint (fraction of stall);
    - ``power``: mean electrical power of both motors over the step, copper loss plus
      mechanical (W).

    ``cost=`` picks which of them ``info["cost"]`` is. **Episode**: ``timing.episode_steps``
    (360 = 18 s) steps, then ``truncated=True``; a simulator blow-up gives ``terminated=True``
    and ``info["error"]``.

    ``info`` also holds ``fx``, ``fz``, ``my`` (filtered), ``filtered`` / ``raw`` / ``truth``
    (6-vectors Fx, Fy, Fz, Mx, My, Mz: Kalman-filtered, last raw sample, true hydrodynamic load)
    and ``command`` (set-points sent).

    Args:
        params: dotted-key overrides of the parameter file, e.g. ``{"carriage.speed": 0.2}``.
        params_file: a parameter TOML file replacing the embedded default.
        params_toml: the same as TOML text (at most one of ``params_file`` and ``params_toml``).
        episode_steps, phase_clock_hz, reset_pose: shortcuts for ``timing.episode_steps``,
            ``observation.phase_clock_hz`` and ``reset.hip`` / ``reset.knee``.
        cost_window, cost_warmup, cost_update_every: the online cycle estimator (samples
            analysed, samples before the first detection, steps between detections).
        cost: the signal ``info["cost"]`` (and the Safety-Gymnasium cost) carries, one of
            :attr:`cost_names`; default ``"lift"``.
        randomize: domain randomisation: simulator parameters by dotted key, each with a
            distribution drawn afresh at every reset from the reset's seed, e.g.
            ``{"carriage.speed": {"dist": "uniform", "low": 0.12, "high": 0.18}}`` (``dist`` is
            ``uniform``, ``log_uniform`` or ``normal`` with ``mean``, ``std``, ``low``, ``high``);
            the reset's ``info["randomized"]`` holds the values drawn. Flow disturbances are
            ordinary parameters (``params={"flow.turbulence.enabled": True, ...}``).
        dtype: the observation's dtype, ``float32`` (default) or ``float64``. The simulator
            and the trained policies compute in float64; a float64 observation is the one a
            policy of ``safeswim train`` saw, so :class:`safeswim.Policy` acts on it exactly as
            ``safeswim eval`` does (``Policy.make_env`` builds its env so).

    Attributes:
        cost_names: the names of ``info["costs"]``, in order
            (``("lift", "torque_rms", "torque_peak", "power")``).
        cost_name: the chosen signal.

    Rendering: ``render_mode="rgb_array"`` makes :meth:`render` return the limb now as a
    ``(RENDER_HEIGHT, RENDER_WIDTH, 3)`` uint8 frame in side view (carriage, thigh, shank, the web
    strip by strip as wide as it is spread, the web's force); ``gymnasium.wrappers.RecordVideo``
    records such frames at ``metadata["render_fps"]``, the control rate.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}
    RENDER_WIDTH = 480
    RENDER_HEIGHT = 320

    def __init__(
        self,
        params: Optional[Mapping[str, Any]] = None,
        params_file: Optional[str] = None,
        episode_steps: Optional[int] = None,
        phase_clock_hz: Optional[float] = None,
        reset_pose: Optional[Sequence[float]] = None,
        cost_window: int = 256,
        cost_warmup: int = 80,
        cost_update_every: int = 10,
        render_mode: Optional[str] = None,
        cost: str = "lift",
        randomize: Optional[Mapping[str, Mapping[str, Any]]] = None,
        params_toml: Optional[str] = None,
        dtype: Any = np.float32,
    ) -> None:
        extra = {"timing.episode_steps": episode_steps, "observation.phase_clock_hz": phase_clock_hz}
        if reset_pose is not None:
            extra["reset.hip"], extra["reset.knee"] = (float(x) for x in reset_pose)
        if params_file is not None and params_toml is not None:
            raise ValueError("give params_file or params_toml, not both")
        self._dtype = _obs_dtype(dtype)
        self._native = _native.TowingTank(
            _read(params_file) if params_toml is None else str(params_toml),
            _overrides(params, extra),
            cost_window,
            cost_warmup,
            cost_update_every,
            str(cost),
            _randomize_toml(randomize),
        )
        self.cost_names: Tuple[str, ...] = tuple(self._native.cost_names)
        self.cost_name: str = self._native.cost_name
        self.observation_space = _box(self._native.observation_bounds(), self._dtype)
        self.action_space = spaces.Box(low=-1.0, high=1.0, shape=(2,), dtype=np.float32)
        self.render_mode = _check_render_mode(render_mode, self.metadata)
        self.episode_steps = self._native.episode_steps

    def render(self) -> Optional[np.ndarray]:
        """The limb now as an RGB frame with ``render_mode="rgb_array"``, else ``None``."""
        if self.render_mode != "rgb_array":
            return None
        w, h = self.RENDER_WIDTH, self.RENDER_HEIGHT
        return np.frombuffer(self._native.render_rgb(w, h), dtype=np.uint8).reshape(h, w, 3)

    @property
    def params_toml(self) -> str:
        """The simulator parameters in force, as TOML."""
        return self._native.params_toml()

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        obs = _vec(self._native.reset(_seed_from(self, seed))).astype(self._dtype)
        info = {"cost": 0.0, "costs": np.zeros(len(self.cost_names)), "cycle_steps": None}
        drawn = self._native.episode_params()
        if drawn:
            info["randomized"] = dict(drawn)
        return obs, info

    def _step(self, action: Any):
        hip, knee = _check_action(action, 2).tolist()
        obs, reward, cost, terminated, truncated, info = self._native.step(hip, knee)
        for key in ("costs", "filtered", "raw", "truth", "command", "motor_torque", "motor_power"):
            info[key] = _vec(info[key])
        f = info["filtered"]
        info["fx"], info["fz"], info["my"] = float(f[0]), float(f[2]), float(f[4])
        return _vec(obs).astype(self._dtype), float(reward), float(cost), bool(terminated), bool(truncated), info

    def step(self, action: Any):
        obs, reward, _cost, terminated, truncated, info = self._step(action)
        return obs, reward, terminated, truncated, info


class TowingTankSafeEnv(TowingTankEnv):
    """:class:`TowingTankEnv` with Safety-Gymnasium's step signature:
    ``step -> (obs, reward, cost, terminated, truncated, info)``; ``info["cost"]`` stays too.
    The returned cost is the signal chosen with ``cost=`` (``gymnasium.make(
    "safeswim/TowingTankSafe-v0", cost="torque_rms")``), the lift by default; ``info["costs"]``
    has them all."""

    def step(self, action: Any):  # type: ignore[override]
        return self._step(action)


class SafetyToGymnasium(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Folds a Safety-Gymnasium 6-tuple step back into Gymnasium's 5-tuple (cost in
    ``info["cost"]``), as ``safety_gymnasium.wrappers.SafetyGymnasium2Gymnasium`` does; lets
    Gymnasium tools such as ``check_env`` run on :class:`TowingTankSafeEnv`."""

    def __init__(self, env: gym.Env) -> None:
        gym.utils.RecordConstructorArgs.__init__(self)
        gym.Wrapper.__init__(self, env)

    def step(self, action: Any):
        obs, reward, cost, terminated, truncated, info = self.env.step(action)
        info["cost"] = cost
        return obs, reward, terminated, truncated, info


class QuadrupedSwimEnv(gym.Env):
    """The free-swimming quadruped (four towing-tank limbs on a 6-DoF body in a 4 m × 1.5 m tank).

    **Action** (float32 in [-1, 1], per-step set-point changes scaled by the limbs'
    ``action.max_step``, 20° by default):

    - ``action_mode="pairs"`` (default, 4 values): ``[hip_A, knee_A, hip_B, knee_B]`` for the
      diagonal pairs A = {P1 front left, P4 rear right} and B = {P2 front right, P3 rear left},
      the paper's diagonal coordination (each pair moves alike; half-cycle offsets are the
      policy's to produce);
    - ``action_mode="limbs"`` (8 values): ``[hip_P1, knee_P1, ..., hip_P4, knee_P4]``.

    **Observation** (float32, 28): η = (x, y, z, roll, pitch, yaw) of the centre of buoyancy in
    the tank frame (m, rad, z up), ν = (u, v, w, p, q, r) in the body frame (m/s, rad/s), the
    servo angles of P1..P4 (hip, knee each, rad), then their rates (rad/s). Position bounds are
    the tank's walls; attitude and velocities are unbounded (±inf).

    **Reward**: forward progress Δx (m) per step. **Cost** (``info["cost"]``): by default the
    online half-cycle cost of the net propulsor lift Fz (N): the heave oscillation left after
    the diagonal pairs' lift cancellation. **Costs** (``info["costs"]``, float64, in the order
    of :attr:`cost_names`): ``lift`` as above (N); ``pitch_excursion``, |pitch| of the body at
    the end of the step (rad); ``surface_contact``, 1.0 when the top of the hull reached the
    water line during the step, else 0.0. ``cost=`` picks which of them ``info["cost"]`` is.
    **Episode**: the trial duration (6 s = 120 steps), then
    ``truncated=True``; a non-finite state gives ``terminated=True``. ``info`` also has
    ``propulsor`` (net wrench, body frame) and ``wall_contact``.

    Args:
        action_mode: ``"pairs"`` or ``"limbs"``.
        params, params_file: the limbs' (towing-tank) parameters, as for :class:`TowingTankEnv`.
        quad_params, quad_params_file: the body and tank (``crates/sim/params/quadruped.toml``),
            e.g. ``{"trial.duration": 10.0}``; the tank's moving water is its ``current`` table,
            e.g. ``{"current.enabled": True, "current.mean": [0.05, 0.0, 0.0]}`` (the limbs'
            ``flow`` terms are the towing tank's and are refused here).
        cost: the signal ``info["cost"]`` carries, one of :attr:`cost_names`; default ``"lift"``.

    Attributes:
        cost_names: ``("lift", "pitch_excursion", "surface_contact")``, the order of
            ``info["costs"]``.
        cost_name: the chosen signal.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}
    RENDER_WIDTH = 480

    def __init__(
        self,
        action_mode: str = "pairs",
        params: Optional[Mapping[str, Any]] = None,
        params_file: Optional[str] = None,
        quad_params: Optional[Mapping[str, Any]] = None,
        quad_params_file: Optional[str] = None,
        cost_window: int = 256,
        cost_warmup: int = 80,
        cost_update_every: int = 10,
        render_mode: Optional[str] = None,
        cost: str = "lift",
    ) -> None:
        self._native = _native.Quadruped(
            action_mode,
            _read(params_file),
            _overrides(params, {}),
            _read(quad_params_file),
            _overrides(quad_params, {}),
            cost_window,
            cost_warmup,
            cost_update_every,
            str(cost),
        )
        self.cost_names: Tuple[str, ...] = tuple(self._native.cost_names)
        self.cost_name: str = self._native.cost_name
        self.action_mode = action_mode
        self._dim = self._native.action_dim
        self.observation_space = _box(self._native.observation_bounds())
        self.action_space = spaces.Box(low=-1.0, high=1.0, shape=(self._dim,), dtype=np.float32)
        self.render_mode = _check_render_mode(render_mode, self.metadata)
        self.episode_steps = self._native.episode_steps

    def render(self) -> Optional[np.ndarray]:
        """The trial now as an RGB frame with ``render_mode="rgb_array"`` (the tank from above
        over the tank from the side, with the path so far), else ``None``."""
        if self.render_mode != "rgb_array":
            return None
        w = self.RENDER_WIDTH
        rgb, h = self._native.render_rgb(w)
        return np.frombuffer(rgb, dtype=np.uint8).reshape(h, w, 3)

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        obs = _vec(self._native.reset(_seed_from(self, seed))).astype(np.float32)
        return obs, {"cost": 0.0, "costs": np.zeros(len(self.cost_names)), "cycle_steps": None}

    def step(self, action: Any):
        a = _check_action(action, self._dim)
        obs, reward, _cost, terminated, truncated, info = self._native.step(a.tobytes())
        for key in ("costs", "propulsor", "motor_torque", "motor_power"):
            info[key] = _vec(info[key])
        return _vec(obs).astype(np.float32), float(reward), bool(terminated), bool(truncated), info


def episode_cost(
    fz: Sequence[float],
    commands: Optional[Sequence[Sequence[float]]] = None,
    fallback_period_steps: int = 40,
    sample_rate_hz: float = 20.0,
    method: str = "periodicity",
):
    """The trainer's episode-level cost: ``(H, detected, costs)`` from the whole episode's ``fz``
    and, when given, its joint ``commands`` (``info["command"]`` of each step, ``(hip, knee)``),
    with ``c_t = |Fz_t + Fz(t - P/2)|`` (``P`` the refined period, ``H = floor(P)``). Compare with
    the per-step ``info["cost"]``: after the online estimator's warm-up on a steady gait they
    agree to the small difference between the two estimates of ``P``. ``method`` picks the rule:
    ``"periodicity"`` (the default: the gait's cycle, read from the commands and checked in the
    time domain), ``"fundamental"`` (the lift's harmonic sum) or ``"dominant"`` (the lift's
    largest peak, the paper's rule); anything else raises ``ValueError``."""
    pairs = None if commands is None else [(float(c[0]), float(c[1])) for c in commands]
    h, detected, costs = _native.episode_cost(
        [float(x) for x in fz], pairs, fallback_period_steps, sample_rate_hz, method
    )
    return h, detected, np.asarray(costs)
