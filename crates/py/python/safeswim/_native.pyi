"""Type stubs of the native extension ``safeswim._native`` (Rust, PyO3).

Arrays cross the boundary as ``bytes`` of native-endian float64; read them with
``numpy.frombuffer(b, dtype=numpy.float64)``.
"""

from typing import List, Optional, Sequence, Tuple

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
