"""The experiment pipeline from Python (``safeswim.train``, ``evaluate``, ``Policy``) against the
``safeswim`` binary: the same library, so the same run directories bit for bit, and the
policy's control step reproduces ``safeswim eval``'s rollouts exactly.

The binary is ``$SAFESWIM_BIN`` when set (CI points it at the one its test step built), else
``cargo build --release -p safeswim-cli`` builds it in the repository this file sits in.
"""

from __future__ import annotations

import csv
import json
import os
import pathlib
import re
import shutil
import signal
import subprocess
import sys
import threading
from types import SimpleNamespace

import numpy as np
import pytest

import safeswim

REPO = pathlib.Path(__file__).resolve().parents[3]
# A small learner so the runs are quick; what is tested does not depend on size (the CLI's
# tests use the same).
SMALL = ["network.d_model=16", "network.d_ff=32", "network.head_hidden=16", "network.n_heads=2", "imitation.epochs=2"]
EPISODES = 3
SEED = 3


def _binary() -> pathlib.Path:
    given = os.environ.get("SAFESWIM_BIN")
    if given:
        path = pathlib.Path(given)
        if not path.is_file():
            pytest.fail(f"SAFESWIM_BIN={given} is not a file")
        return path
    cargo = shutil.which("cargo")
    if cargo is None or not (REPO / "crates" / "cli" / "Cargo.toml").is_file():
        pytest.skip("no safeswim binary: set SAFESWIM_BIN, or run from the repository with cargo on PATH")
    subprocess.run([cargo, "build", "--release", "-q", "-p", "safeswim-cli"], cwd=REPO, check=True)
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    return (target if target.is_absolute() else REPO / target) / "release" / "safeswim"


def _run(cmd: list) -> str:
    p = subprocess.run([str(c) for c in cmd], capture_output=True, text=True)
    assert p.returncode == 0, f"{' '.join(map(str, cmd))}\n{p.stdout}{p.stderr}"
    return p.stdout


@pytest.fixture(scope="session")
def cli() -> pathlib.Path:
    return _binary()


@pytest.fixture(scope="session")
def inputs(tmp_path_factory, cli):
    """Short episodes (48 steps), a small BF search and the imitation model trained on it."""
    root = tmp_path_factory.mktemp("lab")
    text = safeswim.TowingTankEnv().params_toml
    short = root / "short.toml"
    short.write_text(re.sub(r"(?m)^episode_steps = \d+$", "episode_steps = 48", text, count=1))
    assert "episode_steps = 48" in short.read_text()
    bf = ["bf-search", "-q", "--samples", "12", "--seconds", "3", "--top", "4", "--demos", "2", "--out", root / "bf"]
    _run([cli, *bf])
    imitate = [cli, "imitate", "-q", "--demos", root / "bf" / "demonstrations.json", "--out", root / "il"]
    _run(imitate + [a for s in SMALL for a in ("--set", s)])
    return SimpleNamespace(
        root=root, params=short, demos=root / "bf" / "demonstrations.json", il=root / "il" / "model.ckpt"
    )


def _train_py(inputs, out, preset="acppo-pid", episodes=EPISODES, sets=(), **kwargs) -> pathlib.Path:
    return safeswim.train(
        preset,
        seed=SEED,
        episodes=episodes,
        sets=SMALL + list(sets),
        params=inputs.params,
        demos=inputs.demos,
        il=inputs.il,
        out=out,
        threads=1,
        **kwargs,
    )


def _train_cli(cli, inputs, out, preset="acppo-pid", episodes=EPISODES) -> pathlib.Path:
    cmd = [cli, "train", "-q", "--no-progress", "--algo", preset, "--seed", SEED, "--episodes", episodes]
    cmd += ["--params", inputs.params, "--demos", inputs.demos, "--il", inputs.il, "--out", out, "--threads", 1]
    _run(cmd + [a for s in SMALL for a in ("--set", s)])
    return out


def _progress(run: pathlib.Path) -> list:
    """``progress.csv`` without its wall-time columns, the only nondeterministic ones."""
    with open(run / "progress.csv", newline="") as f:
        rows = list(csv.reader(f))
    keep = [i for i, name in enumerate(rows[0]) if not name.startswith("Time/")]
    assert len(keep) < len(rows[0]), "progress.csv has wall-time columns"
    return [[r[i] for i in keep] for r in rows]


def _same_run(a: pathlib.Path, b: pathlib.Path) -> None:
    names = lambda d: sorted(p.name for p in d.iterdir())  # noqa: E731
    assert names(a) == names(b)
    for name in names(a):
        x, y = a / name, b / name
        if name == "progress.csv":
            assert _progress(x.parent) == _progress(y.parent), name
        elif name == "tb":
            # Event files carry wall times; the scalars are progress.csv's columns.
            assert len(list(x.iterdir())) == len(list(y.iterdir())) == 1
        elif name == "run.json":
            assert json.loads(x.read_text()) == json.loads(y.read_text())
        else:
            assert x.read_bytes() == y.read_bytes(), f"{name} differs"


@pytest.fixture(scope="session")
def py_run(tmp_path_factory, inputs) -> pathlib.Path:
    """An ACPPO-PID run trained from Python, with the episodes the progress callback saw."""
    seen = []
    run = _train_py(inputs, tmp_path_factory.mktemp("py") / "run", progress=seen.append)
    assert [d["episode"] for d in seen] == list(range(EPISODES))
    for d in seen:
        assert d["episodes"] == EPISODES
        assert d["reward"] == d["Metrics/EpRet"] and d["cost"] == d["Metrics/EpAvgCost"]
        assert d["lambda"] == d["Metrics/LagrangeMultiplier"] and d["lambda"] >= 0.0
    return run


@pytest.mark.parametrize("preset", ["acppo-pid", "acppo-pid-no-il"])
def test_train_writes_the_run_the_cli_writes(tmp_path, cli, inputs, py_run, preset):
    ours = py_run if preset == "acppo-pid" else _train_py(inputs, tmp_path / "py", preset)
    assert isinstance(ours, pathlib.Path) and (ours / "done.json").is_file()
    theirs = _train_cli(cli, inputs, tmp_path / "cli", preset)
    _same_run(ours, theirs)
    info = json.loads((ours / "run.json").read_text())
    assert info["algo"] == preset and info["seed"] == SEED
    assert (info["il_model"] is None) == (preset == "acppo-pid-no-il")
    assert len(_progress(ours)) == EPISODES + 1


def test_a_stopped_run_resumes_to_the_uninterrupted_one(tmp_path, inputs):
    straight = _train_py(inputs, tmp_path / "straight", "acppo-pid-no-il", episodes=4)

    # Ctrl-C while the run trains (the GIL released): it stops after the episode in progress.
    def interrupt(d):
        if d["episode"] == 0:
            threading.Thread(target=os.kill, args=(os.getpid(), signal.SIGINT)).start()

    with pytest.raises(KeyboardInterrupt):
        _train_py(inputs, tmp_path / "interrupted", "acppo-pid-no-il", episodes=4, progress=interrupt)
    assert 2 <= len(_progress(tmp_path / "interrupted")) < 5
    assert not (tmp_path / "interrupted" / "done.json").exists()

    # An exception of the callback stops it too, after episode 1's checkpoint.
    def fail(d):
        if d["episode"] == 1:
            raise LookupError("enough")

    with pytest.raises(LookupError, match="enough"):
        _train_py(inputs, tmp_path / "failed", "acppo-pid-no-il", episodes=4, progress=fail)
    assert len(_progress(tmp_path / "failed")) == 3

    for name in ("interrupted", "failed"):
        seen = []
        run = safeswim.train(resume=tmp_path / name, progress=lambda d: seen.append(d["episode"]))
        assert run == tmp_path / name and seen and seen[-1] == 3
        _same_run(run, straight)


def test_policy_acts_as_eval_does(py_run):
    report = safeswim.evaluate(py_run, rollouts=2, seed=5)
    assert report == json.loads((py_run / "eval.json").read_text())
    assert len(report["rollouts"]) == 2
    policy = safeswim.Policy.load(py_run)
    assert (policy.algo, policy.seed, policy.episode_steps) == ("acppo-pid", SEED, 48)
    info = json.loads((py_run / "run.json").read_text())
    assert policy.phase_clock_hz == info["phase_clock_hz"]
    assert policy.reset_pose == (info["reset_pose"]["hip"], info["reset_pose"]["knee"])

    env = policy.make_env()
    assert env.observation_space.dtype == np.float64
    assert env.unwrapped._native.episode_steps == 48
    for i, expected in enumerate(report["rollouts"]):
        seed = safeswim.eval_env_seed(5, i)
        assert seed == expected["env_seed"]
        policy.reset()
        obs, _ = env.reset(seed=seed)
        reward, fz, commands, done = 0.0, [], [], False
        while not done:
            action = policy.act(obs)
            assert action.shape == (2,) and np.all(np.abs(action) <= 1.0)
            obs, r, terminated, truncated, step_info = env.step(action)
            reward += r
            fz.append(step_info["fz"])
            commands.append(step_info["command"])
            done = terminated or truncated
        average, h, detected = policy.episode_cost(fz, commands)
        assert len(fz) == expected["steps"]
        assert reward == expected["episode_reward"], f"rollout {i}"
        assert average == expected["average_cost"], f"rollout {i}"
        assert (h, detected) == (expected["cycle_length"], expected["cycle_detected"])
        # The same loop, packaged.
        again = policy.rollout(seed)
        assert (again["episode_reward"], again["average_cost"]) == (reward, average)
        assert again["actions"].shape == (48, 2)


def test_bad_input_raises_one_line_python_errors(tmp_path, inputs, py_run):
    def one_line(e: pytest.ExceptionInfo) -> str:
        text = str(e.value)
        assert text and "\n" not in text, repr(text)
        return text

    with pytest.raises(ValueError) as e:
        safeswim.train("acppo", demos=inputs.demos, out=tmp_path / "x")
    assert 'unknown preset "acppo"' in one_line(e)
    with pytest.raises(ValueError) as e:
        safeswim.train("acppo-pid-no-il", demos=tmp_path / "missing.json", out=tmp_path / "x")
    assert "missing.json not found" in one_line(e) and "bf-search" in one_line(e)
    with pytest.raises(ValueError) as e:
        safeswim.train("acppo-pid", demos=inputs.demos, il=tmp_path / "none.ckpt", out=tmp_path / "x")
    assert "imitation model" in one_line(e)
    with pytest.raises(ValueError) as e:
        _train_py(inputs, tmp_path / "x", sets=["no.such.key=1"])
    assert "no.such.key" in one_line(e)
    with pytest.raises(ValueError) as e:
        _train_py(inputs, py_run)
    assert "already holds a run" in one_line(e)
    with pytest.raises(FileNotFoundError) as e:
        safeswim.train(config=tmp_path / "none.toml", demos=inputs.demos, out=tmp_path / "x")
    assert "none.toml" in one_line(e)
    with pytest.raises(FileNotFoundError) as e:
        safeswim.evaluate(tmp_path / "nothing")
    assert "not a run directory" in one_line(e)
    with pytest.raises(FileNotFoundError):
        safeswim.Policy.load(tmp_path / "nothing")
    with pytest.raises(ValueError) as e:
        safeswim.evaluate(py_run, rollouts=0)
    one_line(e)
    assert not (tmp_path / "x").exists(), "a refused run wrote nothing"
    policy = safeswim.Policy.load(py_run)
    with pytest.raises(ValueError, match="shape"):
        policy.act(np.zeros(8))
    with pytest.raises(ValueError, match="finite"):
        policy.act(np.full(9, np.nan))


def test_the_example_runs_top_to_bottom(tmp_path, cli):
    example = pathlib.Path(__file__).resolve().parents[1] / "examples" / "train_and_act.py"
    env = dict(os.environ, SAFESWIM_BIN=str(cli), SAFESWIM_EXAMPLE_DIR=str(tmp_path / "example"))
    for _ in range(2):  # the second time resumes the finished run
        p = subprocess.run([sys.executable, example], cwd=tmp_path, env=env, capture_output=True, text=True)
        assert p.returncode == 0, p.stdout + p.stderr
        assert "eval rollout: reward" in p.stdout


def test_float64_observations_are_the_float32_ones_unrounded():
    from gymnasium.utils.env_checker import check_env

    wide, narrow = safeswim.TowingTankEnv(dtype=np.float64), safeswim.TowingTankEnv()
    check_env(wide, skip_render_check=True)
    a, _ = wide.reset(seed=7)
    b, _ = narrow.reset(seed=7)
    for _ in range(5):
        assert a.dtype == np.float64 and b.dtype == np.float32 and wide.observation_space.contains(a)
        assert np.array_equal(a.astype(np.float32), b)
        a, *_ = wide.step([0.4, -0.3])
        b, *_ = narrow.step([0.4, -0.3])
    same = safeswim.TowingTankEnv(params_toml=wide.params_toml, dtype=np.float64)
    assert same.params_toml == wide.params_toml
    with pytest.raises(ValueError, match="not both"):
        safeswim.TowingTankEnv(params_toml=wide.params_toml, params_file="x.toml")
    with pytest.raises(ValueError, match="float32 or float64"):
        safeswim.TowingTankEnv(dtype=np.int32)


def test_overrides_as_a_mapping_are_the_key_value_strings(tmp_path, inputs, py_run):
    sets = {k: int(v) for k, v in (s.split("=") for s in SMALL)}
    run = safeswim.train(
        "acppo-pid", seed=SEED, episodes=EPISODES, sets=sets, params=inputs.params, demos=inputs.demos,
        il=inputs.il, out=tmp_path / "run",
    )
    assert (run / "config.toml").read_bytes() == (py_run / "config.toml").read_bytes()
    with pytest.raises(TypeError, match="KEY=VALUE"):
        safeswim.train(sets="gamma=0.9", demos=inputs.demos, out=tmp_path / "x")


def test_reproduce_refuses_unknown_profiles_and_stops_when_asked(tmp_path):
    with pytest.raises(ValueError) as e:
        safeswim.reproduce("fast", out=tmp_path / "r")
    assert "unknown profile" in str(e.value) and "\n" not in str(e.value)
    with pytest.raises(FileNotFoundError, match="missing.toml"):
        safeswim.reproduce(tmp_path / "missing.toml", out=tmp_path / "r")
    assert not (tmp_path / "r").exists()

    # The first progress report stops it (as Ctrl-C would); what it wrote stays for a rerun.
    events = []

    def stop(d):
        events.append(d)
        raise InterruptedError("stop here")

    with pytest.raises(InterruptedError, match="stop here"):
        safeswim.reproduce("quick", out=tmp_path / "r", threads=1, progress=stop)
    assert len(events) == 1 and set(events[0]) == {"event", "position", "length", "message"}
    assert (tmp_path / "r" / "profile.toml").is_file() and not (tmp_path / "r" / "report.md").exists()


def test_a_reproduction_stopped_by_ctrl_c_in_training_leaves_its_runs_resumable(tmp_path):
    out, sent = tmp_path / "quick", []

    def interrupt_in_training(d):
        if d["event"] == "advance" and d["message"].startswith("episodes of") and not sent:
            sent.append(d["position"])
            threading.Thread(target=os.kill, args=(os.getpid(), signal.SIGINT)).start()

    with pytest.raises(KeyboardInterrupt):
        safeswim.reproduce("quick", out=out, threads=1, progress=interrupt_in_training)
    assert sent and not (out / "report.md").exists()
    assert any(out.glob("train/*/checkpoint.ckpt"))
    # The runs it was training hold no lease of this (live) process: a rerun now resumes them
    # instead of waiting two minutes for the leases to go stale.
    assert list(out.glob("train/*/sweep_task.json")) == []
