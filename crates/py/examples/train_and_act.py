"""Train a policy briefly, evaluate it, and act with it in the env it trained in, from Python.

The same pipeline as `safeswim train` and `safeswim eval` (the library the binary drives), cell
by cell (`# %%`, as VS Code and Jupytext read them); runs top to bottom in a few seconds:

    pip install ./crates/py
    cargo build --release -p safeswim-cli     # bf-search and imitate make the inputs, once
    python crates/py/examples/train_and_act.py

Everything goes to `runs/example/` (or `$SAFESWIM_EXAMPLE_DIR`); run it again and the training
resumes from its checkpoint instead of starting over.
"""

# %% Setup: where things go, and the `safeswim` binary for the inputs.
import os
import pathlib
import shutil
import subprocess

import numpy as np

import safeswim

work = pathlib.Path(os.environ.get("SAFESWIM_EXAMPLE_DIR", "runs/example"))
cli = os.environ.get("SAFESWIM_BIN") or shutil.which("safeswim") or "target/release/safeswim"
# A small network so that the example is quick; drop these for the paper's learner.
small = ["network.d_model=16", "network.d_ff=32", "network.head_hidden=16", "network.n_heads=2"]

# %% Inputs: a brute-force search's demonstrations (they set the phase clock and start pose of
# every episode) and the imitation model ACPPO-PID starts from. Made once, by the CLI.
demos, il = work / "bf" / "demonstrations.json", work / "il" / "model.ckpt"
if not demos.exists():
    bf = [cli, "bf-search", "-q", "--samples", "64", "--top", "8", "--demos", "4", "--out", work / "bf"]
    subprocess.run(bf, check=True, stdout=subprocess.DEVNULL)
if not il.exists():
    sets = [a for s in small + ["imitation.epochs=5"] for a in ("--set", s)]
    imitate = [cli, "imitate", "-q", "--demos", demos, "--out", work / "il", *sets]
    subprocess.run(imitate, check=True, stdout=subprocess.DEVNULL)


# %% Train ACPPO-PID for a few episodes; `progress` sees every episode (Ctrl-C stops the run
# after the episode in progress, its checkpoint intact: running this again resumes it).
def show(d):
    print(f"episode {d['episode'] + 1}/{d['episodes']}: reward {d['reward']:.2f}, "
          f"cost {d['cost']:.3f} N, λ {d['lambda']:.3f}")


out = work / "acppo-pid-s0"
if (out / "checkpoint.ckpt").exists():
    run = safeswim.train(resume=out, progress=show)
else:
    run = safeswim.train("acppo-pid", seed=0, episodes=4, sets=small, demos=demos, il=il, out=out, progress=show)
print("run directory:", run)

# %% Evaluate it as `safeswim eval` does (writes eval.json): the mean action over 2 rollouts.
report = safeswim.evaluate(run, rollouts=2, seed=0)
print(f"reward {report['reward_mean']:.2f} ± {report['reward_std']:.2f}, "
      f"average cost {report['cost_mean']:.3f} ± {report['cost_std']:.3f} N")

# %% Load the policy and build the env it trained in (its parameters, phase clock and reset
# pose; float64 observations, the ones the policy trained on).
policy = safeswim.Policy.load(run)
env = policy.make_env()
print(policy, "phase clock", round(policy.phase_clock_hz, 3), "Hz,", policy.episode_steps, "steps per episode")

# %% Act: one episode, one `act` per control step, from the env seed of eval's rollout 0.
policy.reset()
obs, info = env.reset(seed=safeswim.eval_env_seed(0, 0))
reward, fz, commands, done = 0.0, [], [], False
while not done:
    action = policy.act(obs)  # the mean action, clipped to [-1, 1]
    obs, r, terminated, truncated, info = env.step(action)
    reward += r
    fz.append(info["fz"])
    commands.append(info["command"])
    done = terminated or truncated
average_cost, h, detected = policy.episode_cost(fz, commands)

# %% The same numbers as eval's rollout 0, to the bit.
first = report["rollouts"][0]
print(f"this episode: reward {reward:.4f}, average cost {average_cost:.4f} N (cycle {h} steps)")
print(f"eval rollout: reward {first['episode_reward']:.4f}, average cost {first['average_cost']:.4f} N")
assert (reward, average_cost) == (first["episode_reward"], first["average_cost"])
print("last commands (rad):", np.round(commands[-1], 3))
