"""Train OmniSafe's CPPOPID on safeswim/TowingTankSafe-v0 (CPU, a short run by default).

    pip install omnisafe          # pulls torch
    python crates/py/examples/omnisafe_cppopid.py --total-steps 7200

The cost limit is OmniSafe's per-episode sum: the trainer's 0.28 N per step (the d derived in
docs/decisions.md) times the episode length (360 steps) ≈ 101. OmniSafe's network sizes and PID gains are its own
CPPOPID defaults; only the budget, logging and threads are set here.
"""

from __future__ import annotations

import argparse
import os
import tempfile

# The env's default episode length; OmniSafe's CPPOPID config has no `env_cfgs` key to change it.
EPISODE_STEPS = 360


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--total-steps", type=int, default=7200, help="environment steps (default 20 episodes)")
    ap.add_argument("--steps-per-epoch", type=int, default=1440, help="steps per update (default 4 episodes)")
    ap.add_argument("--update-iters", type=int, default=4)
    ap.add_argument("--cost-limit-per-step", type=float, default=0.28, help="d in N per step")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--log-dir", default=None, help="default: a temporary directory")
    args = ap.parse_args()

    # Import the adapter first: it registers SafeswimCMDP and works around a safety-gymnasium
    # that cannot be imported (see safeswim.omnisafe) before OmniSafe is imported.
    import safeswim.omnisafe  # noqa: F401

    import omnisafe

    log_dir = args.log_dir or tempfile.mkdtemp(prefix="safeswim-omnisafe-")
    cfgs = {
        "seed": args.seed,
        "train_cfgs": {
            "total_steps": args.total_steps,
            "vector_env_nums": 1,
            "parallel": 1,
            "torch_threads": 1,
            "device": "cpu",
        },
        "algo_cfgs": {
            "steps_per_epoch": args.steps_per_epoch,
            "update_iters": args.update_iters,
        },
        "lagrange_cfgs": {"cost_limit": args.cost_limit_per_step * EPISODE_STEPS},
        "logger_cfgs": {
            "use_wandb": False,
            "use_tensorboard": False,
            "save_model_freq": 1_000_000,
            "log_dir": log_dir,
        },
    }
    agent = omnisafe.Agent("CPPOPID", "safeswim/TowingTankSafe-v0", custom_cfgs=cfgs)
    ep_ret, ep_cost, ep_len = agent.learn()
    print(f"final: EpRet {ep_ret:.3f}  EpCost {ep_cost:.3f}  EpLen {ep_len:.0f}  (logs in {log_dir})")
    assert os.path.isdir(log_dir)


if __name__ == "__main__":
    main()
