"""safeswim: Gymnasium, Safety-Gymnasium and OmniSafe environments of the safeswim simulators.

Importing the package registers with Gymnasium:

- ``safeswim/TowingTank-v0``: the single-limb CMDP (Gymnasium API, cost in ``info["cost"]``);
- ``safeswim/TowingTankSafe-v0``: the same with Safety-Gymnasium's
  ``(obs, reward, cost, terminated, truncated, info)`` step;
- ``safeswim/QuadrupedSwim-v0``: the free-swimming quadruped.

``safeswim.vector.TowingTankVec(n)`` steps n towing tanks in one native call;
``safeswim.omnisafe`` (imports OmniSafe when imported itself) registers an OmniSafe ``CMDP``.

The experiment pipeline of the ``safeswim`` binary, on the same library (:mod:`safeswim.lab`):
:func:`train` writes a run directory as ``safeswim train`` does, :func:`evaluate` its
``eval.json`` as ``safeswim eval`` does, and :class:`Policy` steps a trained policy one control
step at a time in the env the run trained in (``Policy.make_env()``), and :func:`reproduce`
runs the paper's reproduction as ``safeswim reproduce`` does.

The per-step cost is causal: the cycle length ``H`` comes from the recent joint commands and Fz
(``info["cycle_steps"]``), while the trainer of the Rust side detects ``H`` once over the whole
episode (:func:`safeswim.envs.episode_cost`). On a steady gait the two agree after the warm-up,
to the small difference between their estimates of the refined period that the lag is half of.
"""

from __future__ import annotations

import gymnasium as _gym

from . import _native
from .envs import QuadrupedSwimEnv, SafetyToGymnasium, TowingTankEnv, TowingTankSafeEnv, episode_cost
from .lab import PRESETS, Policy, eval_env_seed, evaluate, reproduce, train

__version__ = _native.__version__
__all__ = [
    "TowingTankEnv",
    "TowingTankSafeEnv",
    "QuadrupedSwimEnv",
    "SafetyToGymnasium",
    "episode_cost",
    "ENV_IDS",
    "train",
    "evaluate",
    "reproduce",
    "eval_env_seed",
    "Policy",
    "PRESETS",
]

ENV_IDS = ("safeswim/TowingTank-v0", "safeswim/TowingTankSafe-v0", "safeswim/QuadrupedSwim-v0")


def _register() -> None:
    registry = _gym.envs.registry
    if "safeswim/TowingTank-v0" not in registry:
        _gym.register(id="safeswim/TowingTank-v0", entry_point="safeswim.envs:TowingTankEnv")
    if "safeswim/TowingTankSafe-v0" not in registry:
        # Gymnasium's passive checker expects a 5-tuple step; this env returns Safety-Gymnasium's
        # 6-tuple, so the checker is off for it (check it through SafetyToGymnasium instead).
        _gym.register(
            id="safeswim/TowingTankSafe-v0",
            entry_point="safeswim.envs:TowingTankSafeEnv",
            disable_env_checker=True,
        )
    if "safeswim/QuadrupedSwim-v0" not in registry:
        _gym.register(id="safeswim/QuadrupedSwim-v0", entry_point="safeswim.envs:QuadrupedSwimEnv")


_register()
