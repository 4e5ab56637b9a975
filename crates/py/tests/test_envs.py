"""The Gymnasium environments: Gymnasium's own checker, determinism, spaces, bad actions."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import safeswim
from safeswim.envs import QuadrupedSwimEnv, SafetyToGymnasium, TowingTankEnv, TowingTankSafeEnv
from safeswim.vector import TowingTankVec


@pytest.mark.parametrize("env_id", safeswim.ENV_IDS)
def test_gymnasium_check_env_passes(env_id):
    env = gym.make(env_id).unwrapped
    if isinstance(env, TowingTankSafeEnv):
        # check_env expects the 5-tuple step; the Safety-Gymnasium env is checked through the
        # standard 6-to-5 adapter (cost folded into info).
        env = SafetyToGymnasium(env)
    check_env(env, skip_render_check=True)


def test_quadruped_limbs_mode_passes_check_env():
    check_env(QuadrupedSwimEnv(action_mode="limbs"), skip_render_check=True)


def test_spaces_are_float32_with_true_bounds():
    env = gym.make("safeswim/TowingTank-v0")
    obs_space, act_space = env.observation_space, env.action_space
    assert obs_space.dtype == np.float32 and obs_space.shape == (9,)
    assert act_space.dtype == np.float32 and act_space.shape == (2,)
    assert np.all(act_space.low == -1) and np.all(act_space.high == 1)
    lo, hi = obs_space.low, obs_space.high
    # The loaded motor servo (default) has no hard bound on joint angle or rate.
    assert np.all(np.isinf(lo[:4])) and np.all(np.isinf(hi[:4]))
    assert np.all(lo[4:6] == -1) and np.all(hi[4:6] == 1)
    assert np.all(np.isinf(lo[6:])) and np.all(np.isinf(hi[6:]))
    # The kinematic follower: joint limits [-π/12, 19π/12] widened by its overshoot (< 0.3 rad),
    # rates bounded by its max_rate.
    kin = gym.make("safeswim/TowingTank-v0", params={"servo.model": "kinematic"})
    lo, hi = kin.observation_space.low, kin.observation_space.high
    assert -np.pi / 12 - 0.3 < lo[0] < -np.pi / 12 and 19 * np.pi / 12 < hi[0] < 19 * np.pi / 12 + 0.3
    assert np.allclose(hi[2:4], 6.0) and np.allclose(lo[2:4], -6.0)


def rollout(env, seed, steps, actions):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    costs = []
    for t in range(steps):
        obs, reward, terminated, truncated, info = env.step(actions[t])
        out.append(obs)
        costs.append((reward, info["cost"]))
        if terminated or truncated:
            break
    return np.array(out), np.array(costs)


@pytest.mark.parametrize("env_id", ["safeswim/TowingTank-v0", "safeswim/QuadrupedSwim-v0"])
def test_same_seed_same_trajectory(env_id):
    env_a, env_b = gym.make(env_id), gym.make(env_id)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, size=(60,) + env_a.action_space.shape).astype(np.float32)
    a = rollout(env_a, 11, 60, actions)
    b = rollout(env_b, 11, 60, actions)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    c = rollout(env_b, 12, 60, actions)
    assert not np.array_equal(a[0], c[0])


@pytest.mark.parametrize("env_id", ["safeswim/TowingTank-v0", "safeswim/QuadrupedSwim-v0"])
def test_every_observation_is_in_the_space(env_id):
    env = gym.make(env_id)
    obs, _ = env.reset(seed=3)
    assert env.observation_space.contains(obs)
    rng = np.random.default_rng(1)
    n = 0
    for t in range(400):
        # Bang-bang actions push the joints into their limits, where the servo overshoots.
        a = np.sign(rng.uniform(-1, 1, size=env.action_space.shape)).astype(np.float32)
        obs, _, terminated, truncated, _ = env.step(a)
        assert env.observation_space.contains(obs), (t, obs)
        n += 1
        if terminated or truncated:
            obs, _ = env.reset()
            assert env.observation_space.contains(obs)
    assert n == 400


def test_towing_tank_episode_is_360_steps_and_truncates():
    env = gym.make("safeswim/TowingTank-v0")
    env.reset(seed=0)
    for t in range(360):
        _, _, terminated, truncated, info = env.step(np.zeros(2, dtype=np.float32))
        assert not terminated
        assert truncated == (t == 359)
    assert {"cost", "fx", "fz", "my", "filtered", "raw", "truth", "cycle_steps", "cycle_detected"} <= set(info)
    assert info["filtered"].shape == (6,) and info["raw"].shape == (6,)
    assert info["fz"] == info["filtered"][2]


def test_quadruped_episode_is_the_6_s_trial():
    env = gym.make("safeswim/QuadrupedSwim-v0")
    assert env.action_space.shape == (4,) and env.observation_space.shape == (28,)
    env.reset(seed=0)
    x = []
    for t in range(120):
        ph = 2 * np.pi * 0.5 * t / 20
        a = np.array([np.sin(ph), np.cos(ph), -np.sin(ph), -np.cos(ph)], dtype=np.float32)
        obs, reward, terminated, truncated, info = env.step(a)
        x.append(reward)
        assert truncated == (t == 119) and not terminated
    assert {"cost", "propulsor", "wall_contact", "cycle_steps"} <= set(info)
    assert info["propulsor"].shape == (6,)
    assert np.isclose(np.sum(x), obs[0] - 0.5, atol=0.05)  # reward is Δx; start x = 0.5 m ± disturbance


def test_safety_gymnasium_signature():
    env = gym.make("safeswim/TowingTankSafe-v0")
    env.reset(seed=0)
    out = env.step(env.action_space.sample())
    assert len(out) == 6
    obs, reward, cost, terminated, truncated, info = out
    assert cost == info["cost"] and cost >= 0.0


@pytest.mark.parametrize(
    "action, match",
    [
        (np.array([np.nan, 0.0]), "finite"),
        (np.array([0.0, np.inf]), "finite"),
        (np.zeros(3), "shape"),
        (np.zeros((1, 2)), "shape"),
        ("left", "numbers|shape"),
    ],
)
def test_bad_actions_raise_value_error(action, match):
    env = TowingTankEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        env.step(action)
    env.step(np.zeros(2))  # the env is still usable


def test_bad_quadruped_actions_raise_value_error():
    env = QuadrupedSwimEnv(action_mode="limbs")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(4))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.full(8, np.nan))
    with pytest.raises(ValueError, match="action_mode"):
        QuadrupedSwimEnv(action_mode="wings")


def test_step_before_reset_is_a_clear_error():
    env = TowingTankEnv()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2))


def test_parameters_are_settable_through_make():
    env = gym.make("safeswim/TowingTank-v0", params={"carriage.speed": 0.25, "sensor.noise": False}, episode_steps=7)
    assert "speed = 0.25" in env.unwrapped.params_toml
    env.reset(seed=0)
    for t in range(7):
        *_, truncated, _ = env.step(np.zeros(2))
    assert truncated
    quad = gym.make("safeswim/QuadrupedSwim-v0", quad_params={"trial.duration": 1.0})
    assert quad.unwrapped.episode_steps == 20
    with pytest.raises(ValueError, match="carriage.sped"):
        gym.make("safeswim/TowingTank-v0", params={"carriage.sped": 0.2})
    with pytest.raises(ValueError, match="speed"):
        gym.make("safeswim/TowingTank-v0", params={"carriage.speed": -1.0})


def test_params_file_replaces_the_embedded_default(tmp_path):
    text = TowingTankEnv().params_toml.replace("episode_steps = 360", "episode_steps = 3")
    path = tmp_path / "tank.toml"
    path.write_text(text)
    env = gym.make("safeswim/TowingTank-v0", params_file=str(path))
    assert env.unwrapped.episode_steps == 3
    with pytest.raises(ValueError, match="params_toml"):
        path.write_text("version = 1\n")
        gym.make("safeswim/TowingTank-v0", params_file=str(path))


def test_flow_disturbances_are_settable_through_params():
    def thrusts(params):
        # Noise and drift off: in still water the resting limb's reading does not move.
        quiet = {"sensor.noise": False, "sensor.drift": False}
        env = gym.make("safeswim/TowingTank-v0", params={**quiet, **params}, episode_steps=40)
        env.reset(seed=3)
        out = []
        for _ in range(40):
            _, _, _, _, info = env.step(np.zeros(2))
            out.append(info["fx"])
        return np.array(out)

    calm = thrusts({})
    zero = thrusts({"flow.turbulence.enabled": True})
    turbulent = thrusts({"flow.turbulence.enabled": True, "flow.turbulence.intensity": 0.2})
    assert np.array_equal(calm, zero), "zero intensity changes nothing"
    assert np.std(turbulent[10:]) > 0.005 > 100 * np.std(calm[10:]), (np.std(turbulent[10:]), np.std(calm[10:]))
    with pytest.raises(ValueError, match="intensity"):
        gym.make("safeswim/TowingTank-v0", params={"flow.turbulence.intensity": -1.0})


def test_the_quadrupeds_tank_current_is_settable_through_quad_params():
    def distance(quad_params):
        env = gym.make("safeswim/QuadrupedSwim-v0", quad_params={"trial.duration": 2.0, **quad_params})
        env.reset(seed=4)
        total, truncated = 0.0, False
        while not truncated:
            _, reward, _, truncated, _ = env.step(np.zeros(4))
            total += reward
        return total

    still = distance({})
    # A robot released at rest in a 10 cm/s current is pushed downstream by it.
    carried = distance({"current.enabled": True, "current.mean": [0.1, 0.0, 0.0], "current.wall_layer": 0.0})
    assert carried > still + 0.01, (carried, still)
    with pytest.raises(ValueError, match="current.wall_layer"):
        gym.make("safeswim/QuadrupedSwim-v0", quad_params={"current.wall_layer": 5.0})


def test_domain_randomization_draws_per_reset_from_the_seed():
    spec = {"carriage.speed": {"dist": "uniform", "low": 0.1, "high": 0.2}}
    env = gym.make("safeswim/TowingTank-v0", randomize=spec, episode_steps=5)
    _, a = env.reset(seed=1)
    _, b = env.reset(seed=2)
    _, again = env.reset(seed=1)
    assert set(a["randomized"]) == {"carriage.speed"}
    assert 0.1 <= a["randomized"]["carriage.speed"] <= 0.2
    assert a["randomized"] == again["randomized"] != b["randomized"]
    # The drawn speed is the one simulated.
    assert f"speed = {again['randomized']['carriage.speed']!r}" in env.unwrapped.params_toml
    with pytest.raises(ValueError, match="randomize"):
        gym.make("safeswim/TowingTank-v0", randomize={"carriage.speed": {"dist": "beta", "low": 0, "high": 1}})
    with pytest.raises(ValueError, match="speed"):
        gym.make("safeswim/TowingTank-v0", randomize={"carriage.speed": {"dist": "uniform", "low": -1.0, "high": 0.1}})
    vec = TowingTankVec(2, randomize=spec, episode_steps=5)
    obs, _ = vec.reset(seed=0)
    assert obs.shape == (2, 9)


@pytest.mark.parametrize("env_class", [TowingTankEnv, TowingTankSafeEnv, QuadrupedSwimEnv])
def test_rgb_frames_have_the_declared_shape_repeat_by_seed_and_follow_the_motion(env_class):
    def frames(seed):
        env = env_class(render_mode="rgb_array")
        assert "rgb_array" in env.metadata["render_modes"] and env.metadata["render_fps"] == 20
        env.reset(seed=seed)
        out = [env.render()]
        for k in range(12):
            env.step(np.full(env.action_space.shape, 1.0 if k < 6 else -1.0, dtype=np.float32))
            out.append(env.render())
        return out

    a, b = frames(5), frames(5)
    for f in a:
        assert f.dtype == np.uint8 and f.ndim == 3 and f.shape[2] == 3 and f.shape[1] == 480
    assert all(np.array_equal(x, y) for x, y in zip(a, b)), "the same seed and actions give the same frames"
    assert not np.array_equal(a[0], a[6]), "the frame follows the limbs as they move"
    # Not blank: the picture has the water's colour and at least the limbs' dark grey.
    colours = {tuple(int(v) for v in c) for c in np.unique(a[6].reshape(-1, 3), axis=0)}
    assert (232, 242, 250) in colours and (60, 60, 70) in colours


def test_render_without_a_render_mode_gives_nothing_and_a_bad_mode_is_refused():
    env = TowingTankEnv()
    env.reset(seed=0)
    assert env.render() is None
    with pytest.raises(ValueError, match="render_mode"):
        TowingTankEnv(render_mode="human")
    with pytest.raises(ValueError, match="render_mode"):
        QuadrupedSwimEnv(render_mode="ansi")


def test_record_video_writes_an_mp4_of_an_episode(tmp_path):
    pytest.importorskip("moviepy", reason="RecordVideo needs moviepy (pip install moviepy)")
    env = gym.make("safeswim/TowingTank-v0", render_mode="rgb_array", episode_steps=30)
    env = gym.wrappers.RecordVideo(env, str(tmp_path / "videos"), episode_trigger=lambda e: True, disable_logger=True)
    env.reset(seed=1)
    truncated = False
    while not truncated:
        _, _, _, truncated, _ = env.step(env.action_space.sample())
    env.close()
    videos = list((tmp_path / "videos").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000, videos
