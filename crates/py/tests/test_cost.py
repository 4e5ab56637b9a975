"""The online per-step cost against the trainer's episode-level cost."""

import numpy as np

from safeswim.envs import TowingTankEnv, episode_cost


def test_online_cost_agrees_with_episode_cost_on_a_steady_sinusoidal_gait():
    # A BF-style sinusoidal gait at 0.45 Hz, played as set-point changes of the tank.
    f, fs = 0.45, 20.0
    env = TowingTankEnv(phase_clock_hz=f)
    env.reset(seed=5)
    max_step = np.deg2rad(20.0)
    amp_h, amp_k = np.pi / 4, np.pi / 6
    hip0, knee0 = np.pi / 2, np.pi
    prev = np.array([hip0, knee0])
    fz, commands, costs, hs = [], [], [], []
    for t in range(360):
        s = 2 * np.pi * f * (t + 1) / fs
        target = np.array([hip0 + amp_h * np.sin(s), knee0 + amp_k * np.sin(s - 1.0)])
        a = np.clip((target - prev) / max_step, -1, 1)
        prev = prev + a * max_step
        _, _, _, _, info = env.step(a)
        fz.append(info["fz"])
        commands.append(info["command"])
        costs.append(info["cost"])
        hs.append(info["cycle_steps"])
    h, detected, offline = episode_cost(fz, commands)
    assert detected
    # The gait's cycle is the sinusoid's own period, whatever the lift's strongest line is (the
    # web lifts on both strokes); so is the lift-only fundamental rule's here.
    assert abs(h - fs / f) <= 1, h
    h_fund, _, _ = episode_cost(fz, method="fundamental")
    assert abs(h_fund - fs / f) <= 1, h_fund
    # The paper's largest-peak rule finds the period or half of it.
    h_dom, _, _ = episode_cost(fz, method="dominant")
    assert min(abs(h_dom - fs / f), abs(h_dom - fs / (2 * f))) <= 1, h_dom
    # After the warm-up the online H is the episode's H. The refined periods P of the two
    # windows then differ by under a quarter step, and the interpolated lag P/2 moves a cost by
    # at most |ΔP|/2 times the largest step-to-step change of the lift.
    settled = max(i + 1 for i, x in enumerate(hs) if x != h) if any(x != h for x in hs) else 0
    assert settled <= 80 + 3 * h, (settled, hs)  # warm-up of 80 steps, then about two cycles
    slope = np.max(np.abs(np.diff(fz)))
    np.testing.assert_allclose(np.array(costs[settled:]), offline[settled:], rtol=0, atol=0.125 * slope)
    # Before it the online cost is causal and may differ; both start zero-padded (c_0 = |Fz_0|).
    assert costs[0] == abs(fz[0]) == offline[0]


def test_unknown_cycle_method_is_refused():
    import pytest

    with pytest.raises(ValueError, match="loudest"):
        episode_cost([0.0, 1.0] * 20, method="loudest")
