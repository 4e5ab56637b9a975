"""``TowingTankVec``: n towing tanks stepped in one native call, Gymnasium's vector API.

All n environments step inside a single call into Rust with the GIL released (sequentially by
default, over a rayon thread pool with ``parallel=True``). Autoreset is Gymnasium's default
*next-step* mode (``metadata["autoreset_mode"]``): when env ``i`` ends at one ``step``, the
following ``step`` ignores its action and returns its first observation of a new episode with
zero reward and cost, ``terminated = truncated = False`` and ``infos["autoreset"][i] = True``.
Seeds: ``reset(seed=s)`` seeds env ``i`` with ``s + i`` (or takes a list of n seeds); the k-th
automatic reset of env ``i`` uses a seed derived from that one and k, so seeded runs repeat.
"""

from __future__ import annotations

from typing import Any, Mapping, Optional, Sequence, Union

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector.utils import batch_space

from . import _native
from .envs import _box, _overrides, _randomize_toml, _read

_F64 = np.float64

try:  # Gymnasium >= 1.1
    from gymnasium.vector import AutoresetMode

    _NEXT_STEP: Any = AutoresetMode.NEXT_STEP
except ImportError:  # pragma: no cover - older Gymnasium
    _NEXT_STEP = "next_step"


class TowingTankVec(gym.vector.VectorEnv):
    """n copies of ``safeswim/TowingTank-v0`` in one native batch.

    Arrays: observations ``(n, 9)`` float32, rewards ``(n,)`` float64, flags ``(n,)`` bool.
    ``infos`` holds ``cost`` (n,) (the signal chosen with ``cost=``), ``costs`` (n, 4) (every
    signal, columns in the order of :attr:`cost_names`), ``cycle_steps`` (n,), ``fx``, ``fz``,
    ``my`` (n,), ``filtered`` and ``raw`` (n, 6) and ``autoreset`` (n,), each with Gymnasium's
    ``_key`` mask.

    Args:
        num_envs: n.
        parallel: step the envs on rayon's thread pool instead of one after the other.
        **kwargs: as :class:`safeswim.envs.TowingTankEnv` (``params``, ``params_file``,
            ``episode_steps``, ``phase_clock_hz``, ``cost_window``, ``cost_warmup``,
            ``cost_update_every``, ``cost``, ``randomize``).
    """

    metadata = {"autoreset_mode": _NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int,
        params: Optional[Mapping[str, Any]] = None,
        params_file: Optional[str] = None,
        episode_steps: Optional[int] = None,
        phase_clock_hz: Optional[float] = None,
        cost_window: int = 256,
        cost_warmup: int = 80,
        cost_update_every: int = 10,
        parallel: bool = False,
        cost: str = "lift",
        randomize: Optional[Mapping[str, Mapping[str, Any]]] = None,
    ) -> None:
        if int(num_envs) < 1:
            raise ValueError(f"num_envs must be at least 1, got {num_envs}")
        extra = {"timing.episode_steps": episode_steps, "observation.phase_clock_hz": phase_clock_hz}
        self.num_envs = int(num_envs)
        self._native = _native.TowingTankBatch(
            self.num_envs,
            _read(params_file),
            _overrides(params, extra),
            cost_window,
            cost_warmup,
            cost_update_every,
            parallel,
            str(cost),
            _randomize_toml(randomize),
        )
        self.cost_names = tuple(self._native.cost_names)
        self.cost_name = str(cost)
        self.single_observation_space = _box(self._native.observation_bounds())
        self.single_action_space = spaces.Box(low=-1.0, high=1.0, shape=(2,), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.episode_steps = self._native.episode_steps
        self.closed = False
        self._np_random = None
        self._np_random_seed = None

    def reset(self, *, seed: Union[int, Sequence[int], None] = None, options: Optional[dict] = None):
        n = self.num_envs
        if seed is None:
            seeds = [int(s) for s in self.np_random.integers(0, 2**63 - 1, size=n)]
        elif isinstance(seed, (int, np.integer)):
            self._np_random, self._np_random_seed = gym.utils.seeding.np_random(int(seed))
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = [int(s) for s in seed]
            if len(seeds) != n:
                raise ValueError(f"expected {n} seeds, got {len(seeds)}")
        obs = np.frombuffer(self._native.reset(seeds), dtype=_F64).reshape(n, 9).astype(np.float32)
        return obs, {}

    def close(self, **kwargs: Any) -> None:
        """Nothing to release beyond the native batch (freed with the object)."""
        self.closed = True

    def step(self, actions: Any):
        n = self.num_envs
        try:
            a = np.asarray(actions, dtype=_F64)
        except (TypeError, ValueError) as e:
            raise ValueError(f"actions must be an ({n}, 2) array of numbers, got {actions!r}") from e
        if a.shape != (n, 2):
            raise ValueError(f"actions must have shape ({n}, 2), got shape {a.shape}")
        if not np.isfinite(a).all():
            raise ValueError("actions must be finite (found NaN or inf)")
        parts = self._native.step(np.ascontiguousarray(a).tobytes())
        obs, reward, cost, term, trunc, filt, raw, cyc, auto, costs = (np.frombuffer(p, dtype=_F64) for p in parts)
        filtered = filt.reshape(n, 6)
        mask = np.ones(n, dtype=bool)
        infos = {
            "cost": cost.copy(),
            "costs": costs.reshape(n, len(self.cost_names)).copy(),
            "cycle_steps": cyc.astype(np.int64),
            "fx": filtered[:, 0].copy(),
            "fz": filtered[:, 2].copy(),
            "my": filtered[:, 4].copy(),
            "filtered": filtered.copy(),
            "raw": raw.reshape(n, 6).copy(),
            "autoreset": auto.astype(bool),
        }
        for key in list(infos):
            infos["_" + key] = mask
        return (
            obs.reshape(n, 9).astype(np.float32),
            reward.copy(),
            term.astype(bool),
            trunc.astype(bool),
            infos,
        )
