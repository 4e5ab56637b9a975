"""Type stubs of the native extension ``safeswim._native`` (Rust, PyO3).

Arrays cross the boundary as ``bytes`` of native-endian float64; read them with
``numpy.frombuffer(b, dtype=numpy.float64)``.
"""

from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

__version__: str
OBS_CHANNELS: List[str]

class TowingTank:
    episode_steps: int
    control_rate_hz: float
    cost_names: List[str]
    cost_name: str
    def __init__(
        self,
        params_toml: Optional[str] = None,
        overrides: Sequence[Tuple[str, str]] = ...,
        cost_window: int = 256,
        cost_warmup: int = 80,
        cost_update_every: int = 10,
        cost: str = "lift",
        randomize_toml: Optional[str] = None,
    ) -> None: ...
    def reset(self, seed: int) -> bytes: ...
    def step(self, hip: float, knee: float) -> Tuple[bytes, float, float, bool, bool, dict]: ...
    def observation_bounds(self) -> Tuple[bytes, bytes]: ...
    def params_toml(self) -> str: ...
    def episode_params(self) -> List[Tuple[str, float]]: ...
    def render_rgb(self, width: int, height: int) -> bytes: ...

class TowingTankBatch:
    episode_steps: int
    cost_names: List[str]
    def __init__(
        self,
        n: int,
        params_toml: Optional[str] = None,
        overrides: Sequence[Tuple[str, str]] = ...,
        cost_window: int = 256,
        cost_warmup: int = 80,
        cost_update_every: int = 10,
        parallel: bool = False,
        cost: str = "lift",
        randomize_toml: Optional[str] = None,
    ) -> None: ...
    def reset(self, seeds: Sequence[int]) -> bytes: ...
    def step(self, actions: bytes) -> List[bytes]:
        """obs, reward, cost, terminated, truncated, filtered, raw, cycle_steps, autoreset, costs."""
    def observation_bounds(self) -> Tuple[bytes, bytes]: ...
    def __len__(self) -> int: ...

class Quadruped:
    action_dim: int
    episode_steps: int
    cost_names: List[str]
    cost_name: str
    def __init__(
        self,
        action_mode: str = "pairs",
        params_toml: Optional[str] = None,
        overrides: Sequence[Tuple[str, str]] = ...,
        quad_toml: Optional[str] = None,
        quad_overrides: Sequence[Tuple[str, str]] = ...,
        cost_window: int = 256,
        cost_warmup: int = 80,
        cost_update_every: int = 10,
        cost: str = "lift",
    ) -> None: ...
    def reset(self, seed: int) -> bytes: ...
    def step(self, action: bytes) -> Tuple[bytes, float, float, bool, bool, dict]: ...
    def observation_bounds(self) -> Tuple[bytes, bytes]: ...
    def render_rgb(self, width: int) -> Tuple[bytes, int]: ...

def episode_cost(
    fz: Sequence[float],
    commands: Optional[Sequence[Tuple[float, float]]] = None,
    fallback_period_steps: int = 40,
    sample_rate_hz: float = 20.0,
    method: str = "periodicity",
) -> Tuple[int, bool, List[float]]: ...

# The experiment pipeline (safeswim-lab); see safeswim.lab for the documented wrappers.

DEFAULT_DEMOS: str
PRESETS: List[str]
DEFAULT_IL: str

def train(
    preset: str = "acppo-pid",
    seed: int = 0,
    episodes: Optional[int] = None,
    config: Optional[str] = None,
    sets: Sequence[str] = ...,
    params: Optional[str] = None,
    demos: Optional[str] = None,
    il: Optional[str] = None,
    out: Optional[str] = None,
    resume: Optional[str] = None,
    threads: int = 0,
    progress: Optional[Callable[[Dict[str, Any]], Any]] = None,
) -> Path:
    """Trains (or resumes) a run; returns its directory."""

def reproduce(
    profile: str = "paper",
    profile_file: Optional[str] = None,
    out: Optional[str] = None,
    threads: int = 0,
    params: Optional[str] = None,
    progress: Optional[Callable[[Dict[str, Any]], Any]] = None,
) -> Path:
    """Runs (or resumes) the paper's reproduction; returns its directory."""

def evaluate(run_dir: str, rollouts: int = 3, seed: int = 0) -> str:
    """Evaluates a run, writes its eval.json; returns the report as JSON text."""

def eval_env_seed(seed: int, i: int) -> int: ...

class Policy:
    run_dir: Path
    algo: str
    seed: int
    phase_clock_hz: float
    reset_pose: Tuple[float, float]
    episode_steps: int
    episodes: int
    def __init__(self, run_dir: str) -> None: ...
    def act(self, obs: bytes) -> Tuple[float, float]:
        """9 float64 observation values in bytes -> the clipped mean action."""
    def reset(self) -> None: ...
    def env_params_toml(self) -> str: ...
    def episode_cost(self, fz: Sequence[float], commands: Sequence[Tuple[float, float]]) -> Tuple[float, int, bool]:
        """(average cost, H, detected)."""
