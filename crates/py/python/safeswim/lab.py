"""The experiment pipeline from Python: train a run, evaluate it, act with its policy.

These drive the same library as the ``safeswim`` binary (``safeswim-lab``), with the same
presets, configuration files, ``KEY=VALUE`` overrides and native engine, so a run trained here
is the run ``safeswim train`` makes from the same inputs, file for file (wall-time columns of
``progress.csv`` aside):

- :func:`train` (``safeswim train``) writes a run directory and returns its path;
- :func:`evaluate` (``safeswim eval``) rolls the mean action out and writes ``eval.json``;
- :class:`Policy` loads a run's policy and steps it one control step at a time in the env the
  run trained in (:meth:`Policy.make_env`), the action ``safeswim eval`` takes;
- :func:`reproduce` (``safeswim reproduce``) runs every experiment of the paper with its report.

Failures raise ``ValueError`` (a refused argument, setting or malformed file),
``FileNotFoundError`` and the other ``OSError`` kinds (files), or ``RuntimeError`` (the
simulation or the learner failed while running), each with a one-line message.
"""

from __future__ import annotations

import json
import os
import pathlib
from typing import Any, Callable, Dict, Iterable, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _native
from .envs import TowingTankEnv, TowingTankSafeEnv, _toml_literal

PathLike = Union[str, "os.PathLike[str]"]

#: Where ``safeswim bf-search`` writes the demonstrations (relative to the working directory).
DEFAULT_DEMOS: str = _native.DEFAULT_DEMOS
#: Where ``safeswim imitate`` writes the imitation model (relative to the working directory).
DEFAULT_IL: str = _native.DEFAULT_IL
#: The presets, in the paper's order (the learner's own list).
PRESETS: tuple = tuple(_native.PRESETS)


def _path(p: Optional[PathLike]) -> Optional[str]:
    return None if p is None else os.fspath(p)


def _sets(sets: Union[Iterable[str], Mapping[str, Any]]) -> list:
    """``KEY=VALUE`` strings, from strings as given or from a mapping of Python values."""
    if isinstance(sets, Mapping):
        return [f"{k}={_toml_literal(k, v)}" for k, v in sets.items()]
    if isinstance(sets, (str, bytes)):
        raise TypeError(f"sets must be a sequence of 'KEY=VALUE' strings or a mapping, got the string {sets!r}")
    return [str(s) for s in sets]


def train(
    preset: str = "acppo-pid",
    *,
    seed: int = 0,
    episodes: Optional[int] = None,
    config: Optional[PathLike] = None,
    sets: Union[Sequence[str], Mapping[str, Any]] = (),
    params: Optional[PathLike] = None,
    demos: Optional[PathLike] = DEFAULT_DEMOS,
    il: Optional[PathLike] = DEFAULT_IL,
    out: Optional[PathLike] = None,
    resume: Optional[PathLike] = None,
    threads: int = 0,
    progress: Optional[Callable[[Dict[str, Any]], Any]] = None,
) -> pathlib.Path:
    """Trains one run of ``preset`` on the towing tank, as ``safeswim train`` does; returns the
    run directory.

    After every episode the run writes its ``progress.csv`` row, TensorBoard scalars and a
    checkpoint, then calls ``progress`` (if given) with a dict of the episode: ``episode``
    (0-based), ``episodes`` (the run's total), ``reward`` (Σ r), ``cost`` (average cost per
    step), ``lambda`` (the Lagrange multiplier), and every ``progress.csv`` column by its name
    (``"Metrics/EpRet"``, ...). Ctrl-C (or an exception raised by ``progress``) stops the run
    after the episode in progress and propagates; the last checkpoint stays valid and
    ``train(resume=run_dir)`` continues from it, bit-identically to an uninterrupted run.

    Args:
        preset: the method, one of :data:`PRESETS` (``safeswim train --algo``).
        seed: master seed (weights, exploration noise, minibatch order, env noise).
        episodes: training episodes; the configuration's value (400) when ``None``.
        config: learner configuration file (TOML); the documented defaults when ``None``.
        sets: overrides applied after the preset, ``["pid.kp=0.5", ...]`` as ``--set`` takes
            them, or a mapping ``{"pid.kp": 0.5}``.
        params: simulator parameter file (TOML); the embedded default when ``None``.
        demos: demonstrations of ``safeswim bf-search`` (the phase clock and start pose of the
            episodes); default :data:`DEFAULT_DEMOS`.
        il: imitation model of ``safeswim imitate`` that every IL-initialised preset starts
            from; default :data:`DEFAULT_IL`.
        out: run directory; ``runs/train/<preset>-s<seed>`` when ``None``. A directory that
            already holds a run is refused (``ValueError``): resume it instead.
        resume: continue the run in this directory from its last checkpoint; every other
            argument but ``threads`` and ``progress`` is then ignored (the run's own files say
            how it was set up).
        threads: threads for each PPO update (0: one per core, up to 3); the results do not
            depend on it.
        progress: called after every episode with the dict above.

    Raises:
        ValueError: an unknown preset, a refused override or configuration, a run already in
            ``out``, missing demonstrations or imitation model.
        FileNotFoundError: a configuration or parameter file that does not exist.
        KeyboardInterrupt: Ctrl-C, after the episode's checkpoint.
    """
    root = _native.train(
        str(preset),
        int(seed),
        None if episodes is None else int(episodes),
        _path(config),
        _sets(sets),
        _path(params),
        _path(demos),
        _path(il),
        _path(out),
        _path(resume),
        int(threads),
        progress,
    )
    return pathlib.Path(root)


def reproduce(
    profile: Union[str, "os.PathLike[str]"] = "paper",
    *,
    out: Optional[PathLike] = None,
    threads: int = 0,
    params: Optional[PathLike] = None,
    progress: Optional[Callable[[Dict[str, Any]], Any]] = None,
) -> pathlib.Path:
    """Runs every experiment of the paper in simulation, with its report, as
    ``safeswim reproduce`` does; returns the output directory (``report.md``, ``report.html``,
    the runs, figures and tables).

    Running it again into the same directory skips what is done and resumes what is not (a
    training run from its last checkpoint), so a stopped reproduction loses at most the
    episodes in progress.

    Args:
        profile: ``"paper"`` (the paper's protocol: 5000 BF gaits, 8 methods × 3 seeds × 400
            episodes, ...), ``"rigorous"`` (the same with 10 seeds per method) or ``"quick"``
            (every stage in a few minutes); or the path of a profile file of the same shape as
            ``crates/lab/profiles/paper.toml`` (an ``os.PathLike``, or a string ending in
            ``.toml``).
        out: output directory; ``runs/reproduce/<profile>`` when ``None``. A directory holding
            a reproduction of another profile is refused.
        threads: worker threads for the search and the training runs (0: one per core).
        params: simulator parameter file for every stage (e.g. ``safeswim calibrate``'s
            ``calibrated.toml``); the embedded default when ``None``.
        progress: called with a dict per progress report of the stages: ``event``
            (``"start"``, ``"length"``, ``"advance"``, ``"position"``, ``"message"``,
            ``"finish"``) and the current phase's ``position``, ``length`` and ``message``. It
            may be called often (once per gait in the search), always from the calling thread.

    Ctrl-C (or an exception of ``progress``) stops the reproduction at its next progress
    report and propagates; what it wrote stays, and the next call resumes from it.
    """
    as_file = isinstance(profile, os.PathLike) or str(profile).endswith(".toml")
    root = _native.reproduce(
        "paper" if as_file else str(profile),
        os.fspath(profile) if as_file else None,
        _path(out),
        int(threads),
        _path(params),
        progress,
    )
    return pathlib.Path(root)


def evaluate(run_dir: PathLike, *, rollouts: int = 3, seed: int = 0) -> Dict[str, Any]:
    """Evaluates the run in ``run_dir`` with its policy's mean action, as ``safeswim eval``
    does: ``rollouts`` episodes in the env the run trained in, env seeds
    ``eval_env_seed(seed, i)``. Writes ``eval.json`` in the run directory and returns its
    content: ``rollouts`` (each with ``env_seed``, ``episode_reward``, ``average_cost``,
    ``steps``, ``cycle_length``, ``cycle_detected``, ``cycle_confidence``,
    ``closure_error_rad``, ``signal_costs``), ``reward_mean``, ``reward_std``, ``cost_mean``,
    ``cost_std`` and ``signal_cost_mean``."""
    return json.loads(_native.evaluate(os.fspath(run_dir), int(rollouts), int(seed)))


def eval_env_seed(seed: int, i: int) -> int:
    """The env seed of rollout ``i`` of :func:`evaluate` (and ``safeswim eval``) with ``seed``."""
    return _native.eval_env_seed(int(seed), int(i))


class Policy:
    """A trained run's policy in inference mode, stepped one control step at a time through the
    native control step (``PolicyRunner::mean_action``, the one ``safeswim eval`` uses).

    The policy is a Transformer over a window of recent observations: :meth:`act` feeds one
    observation into that window and returns the action for it, so call :meth:`reset` at the
    start of every episode and :meth:`act` exactly once per step::

        policy = safeswim.Policy.load("runs/train/acppo-pid-s0")
        env = policy.make_env()
        policy.reset()
        obs, info = env.reset(seed=safeswim.eval_env_seed(0, 0))
        done = False
        while not done:
            obs, reward, terminated, truncated, info = env.step(policy.act(obs))
            done = terminated or truncated

    That loop is rollout 0 of ``safeswim eval``: the same rewards, to the bit.
    """

    def __init__(self, native: "_native.Policy") -> None:
        self._native = native

    @classmethod
    def load(cls, run_dir: PathLike) -> "Policy":
        """The policy of the run in ``run_dir`` (its ``checkpoint.ckpt``, ``run.json``,
        ``config.toml`` and ``params.toml``), ready for a new episode."""
        return cls(_native.Policy(os.fspath(run_dir)))

    def act(self, obs: Any) -> np.ndarray:
        """The mean action (float64, shape ``(2,)``, clipped to [-1, 1] as ``safeswim eval``
        clips it) for ``obs``, the 9 values of the towing tank's observation. A float64
        observation (:meth:`make_env`'s env) gives the action ``eval`` takes; a float32 one is
        read as the float32 values it holds."""
        o = np.asarray(obs, dtype=np.float64)
        if o.shape != (9,):
            raise ValueError(f"obs must have shape (9,), got shape {o.shape}")
        if not np.isfinite(o).all():
            raise ValueError(f"obs must be finite, got {o.tolist()}")
        return np.array(self._native.act(o.tobytes()), dtype=np.float64)

    def reset(self) -> None:
        """Starts a new episode: clears the observation window (the KV cache)."""
        self._native.reset()

    def make_env(self, *, safe: bool = False, dtype: Any = np.float64, **kwargs: Any) -> TowingTankEnv:
        """The env the run trained in: a :class:`~safeswim.envs.TowingTankEnv` (with
        ``safe=True`` a :class:`~safeswim.envs.TowingTankSafeEnv`) on the run's
        ``params.toml``, with its phase clock and reset pose (``run.json``). Observations are
        float64 by default, the values the policy trained on. ``kwargs`` go to the env
        (``render_mode=``, ``cost=``, ...; ``params=`` overrides depart from the run's env)."""
        cls = TowingTankSafeEnv if safe else TowingTankEnv
        return cls(params_toml=self._native.env_params_toml(), dtype=dtype, **kwargs)

    def episode_cost(self, fz: Sequence[float], commands: Sequence[Sequence[float]]) -> Tuple[float, int, bool]:
        """``(average cost, H, detected)`` of an episode as ``safeswim eval`` judges it: the
        half-cycle lift cost over the whole episode with the run's cycle detection, from each
        step's ``info["fz"]`` and ``info["command"]``."""
        pairs = [(float(c[0]), float(c[1])) for c in commands]
        return self._native.episode_cost([float(x) for x in fz], pairs)

    def rollout(self, seed: int, env: Optional[TowingTankEnv] = None) -> Dict[str, Any]:
        """One episode with the mean action from env seed ``seed`` in ``env`` (default
        :meth:`make_env`): ``episode_reward``, ``average_cost``, ``cycle_length``,
        ``cycle_detected``, ``steps`` as in :func:`evaluate`'s rollouts, and the
        ``actions`` taken (``steps × 2``)."""
        env = self.make_env() if env is None else env
        base = env.unwrapped
        if not isinstance(base, TowingTankEnv):
            raise TypeError(f"env must be a towing-tank env, got {type(base).__name__}")
        self.reset()
        obs, _ = base.reset(seed=int(seed))
        reward, fz, commands, actions = 0.0, [], [], []
        while True:
            a = self.act(obs)
            actions.append(a)
            # Both towing-tank envs share this step (the Safety-Gymnasium one returns it whole).
            obs, r, _cost, terminated, truncated, info = base._step(a)
            reward += r
            fz.append(info["fz"])
            commands.append(info["command"])
            if terminated or truncated:
                break
        average, h, detected = self.episode_cost(fz, commands)
        return {
            "env_seed": int(seed),
            "episode_reward": reward,
            "average_cost": average,
            "cycle_length": h,
            "cycle_detected": detected,
            "steps": len(fz),
            "actions": np.array(actions),
        }

    @property
    def run_dir(self) -> pathlib.Path:
        """The run directory."""
        return pathlib.Path(self._native.run_dir)

    @property
    def algo(self) -> str:
        """The run's preset."""
        return self._native.algo

    @property
    def seed(self) -> int:
        """The run's master seed."""
        return self._native.seed

    @property
    def phase_clock_hz(self) -> float:
        """The phase clock of the run's env (Hz)."""
        return self._native.phase_clock_hz

    @property
    def reset_pose(self) -> Tuple[float, float]:
        """The pose ``(hip, knee)`` (rad) every episode of the run starts from."""
        return self._native.reset_pose

    @property
    def episode_steps(self) -> int:
        """Control steps per episode of the run's env."""
        return self._native.episode_steps

    def __repr__(self) -> str:
        return f"Policy({os.fspath(self.run_dir)!r}, algo={self.algo!r}, seed={self.seed})"
