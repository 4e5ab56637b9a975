#!/usr/bin/env python3
"""PyTorch mirror of safeswim's per-episode PPO update (crates/learn/src/ppo/update.rs).

Three networks with identical Transformer encoders and separate weights (policy, reward
critic, cost critic), trained on the same synthetic 360-step episode as the Rust bench
`update_compare`: contiguous 2-cycle minibatch segments, one banded causal pass per network
per segment, step surrogate blended with the cycle surrogate, two critic MSEs, one backward,
per-network global-norm clipping and Adam. One thread, CPU.

    python3 torch_update.py --json                      # 10 epochs, eager
    python3 torch_update.py --json --target-kl 0.02     # the default training setting
    python3 torch_update.py --json --compile            # torch.compile'd networks
    python3 torch_update.py --json --inference          # single-window policy inference
    python3 torch_update.py --describe                  # parameter counts, a loss check

See README.md beside this file.
"""

import argparse
import json
import math
import random
import resource
import statistics
import sys
import time
import warnings

# PyPI's torch warns at import when NumPy is absent; the mirror does not use NumPy.
warnings.filterwarnings("ignore", message="Failed to initialize NumPy")

import torch
import torch.nn as nn
import torch.nn.functional as F

# ----------------------------------------------------------------------------- sizes

D_IN = 9          # scalars per observation
D_ACT = 2         # action dimension
D_MODEL = 64
N_HEADS = 4
HEAD_DIM = D_MODEL // N_HEADS   # 16
D_FF = 128
HEAD_HIDDEN = 64
BANDS = (16, 17)  # causal band per block; Σ(w − 1) + 1 = W = 32
WINDOW = 32
MAX_SEQ = 512     # RoPE table size (Rust: EncoderConfig::max_seq_len)
ROPE_THETA = 10000.0
LOG_STD_INIT = -3.5
POLICY_OUTPUT_GAIN = 0.01
LN_2PI = math.log(2.0 * math.pi)

# ----------------------------------------------------------------------------- update settings
# (PpoConfig::default() in crates/learn/src/config.rs)

T = 360
PERIOD = 40
MINIBATCH_CYCLES = 2          # round(minibatch_steps 60 / H 40) = 2 cycles = 80 steps
CLIP_EPS = 0.2
CYCLE_EPS = 0.4
CYCLE_ALPHA = 0.2             # actor = α·L_step + (1 − α)·L_cyc
ACTOR_LR = 1e-4
CRITIC_LR = 1e-3
MAX_GRAD_NORM = 0.5
ADAM_BETAS = (0.9, 0.999)
ADAM_EPS = 1e-8


# ----------------------------------------------------------------------------- networks

def rope_tables(max_seq=MAX_SEQ, head_dim=HEAD_DIM, theta=ROPE_THETA):
    """cos and sin of p·θ_i, θ_i = theta^(−2i/head_dim), shape [max_seq, head_dim/2]."""
    i = torch.arange(head_dim // 2, dtype=torch.float64)
    freq = theta ** (-2.0 * i / head_dim)
    p = torch.arange(max_seq, dtype=torch.float64)
    ang = p[:, None] * freq[None, :]
    return torch.cos(ang).float(), torch.sin(ang).float()


def apply_rope(x, cos, sin):
    """Interleaved-pair rotary encoding. x: [B, H, S, hd]; cos, sin: [S, hd/2]."""
    b, h, s, hd = x.shape
    x = x.reshape(b, h, s, hd // 2, 2)
    xe, xo = x[..., 0], x[..., 1]
    out = torch.stack((xe * cos - xo * sin, xe * sin + xo * cos), dim=-1)
    return out.reshape(b, h, s, hd)


def band_mask(seq, band):
    """[seq, seq] bool, True = key j visible to query i: i − band < j ≤ i (torch's polarity,
    the opposite of burn's)."""
    i = torch.arange(seq)[:, None]
    j = torch.arange(seq)[None, :]
    return (j <= i) & (j > i - band)


class Block(nn.Module):
    def __init__(self):
        super().__init__()
        self.norm_attn = nn.LayerNorm(D_MODEL, eps=1e-5)
        self.qkv = nn.Linear(D_MODEL, 3 * D_MODEL)
        self.out = nn.Linear(D_MODEL, D_MODEL)
        self.norm_ff = nn.LayerNorm(D_MODEL, eps=1e-5)
        self.ff_in = nn.Linear(D_MODEL, D_FF)
        self.ff_out = nn.Linear(D_FF, D_MODEL)

    def attend(self, h, mask, cos, sin):
        b, s, d = h.shape
        # [B, S, 3d] → [3, B, H, S, hd]: q = cols 0..d, k = d..2d, v = 2d..3d; head h = h·hd..
        qkv = self.qkv(h).reshape(b, s, 3, N_HEADS, HEAD_DIM).permute(2, 0, 3, 1, 4)
        q, k, v = qkv[0], qkv[1], qkv[2]
        q = apply_rope(q, cos, sin)
        k = apply_rope(k, cos, sin)
        # Default scale 1/sqrt(hd) = 1/4. The diagonal is always visible, so no row is empty.
        ctx = F.scaled_dot_product_attention(q, k, v, attn_mask=mask)
        return self.out(ctx.transpose(1, 2).reshape(b, s, d))

    def forward(self, x, mask, cos, sin):
        x = x + self.attend(self.norm_attn(x), mask, cos, sin)
        return x + self.ff_out(F.gelu(self.ff_in(self.norm_ff(x))))  # exact (erf) GELU

    def step(self, x, cache, band, cos_tab, sin_tab):
        """One new position with this layer's key/value cache (keys kept unrotated, at most
        `band` of them); mirrors RopeAttention::step."""
        h = self.norm_attn(x)
        qkv = self.qkv(h).reshape(1, 1, 3, N_HEADS, HEAD_DIM).permute(2, 0, 3, 1, 4)
        q, k, v = qkv[0], qkv[1], qkv[2]
        if cache is not None:
            k = torch.cat((cache[0], k), dim=2)[:, :, -band:]
            v = torch.cat((cache[1], v), dim=2)[:, :, -band:]
        n = k.shape[2]
        qr = apply_rope(q, cos_tab[n - 1:n], sin_tab[n - 1:n])
        kr = apply_rope(k, cos_tab[:n], sin_tab[:n])
        ctx = F.scaled_dot_product_attention(qr, kr, v)
        x = x + self.out(ctx.transpose(1, 2).reshape(1, 1, D_MODEL))
        x = x + self.ff_out(F.gelu(self.ff_in(self.norm_ff(x))))
        return x, (k, v)


class Encoder(nn.Module):
    def __init__(self):
        super().__init__()
        self.embed = nn.Linear(D_IN, D_MODEL)
        self.blocks = nn.ModuleList(Block() for _ in BANDS)
        self.norm_out = nn.LayerNorm(D_MODEL, eps=1e-5)
        cos, sin = rope_tables()
        self.register_buffer("rope_cos", cos, persistent=False)
        self.register_buffer("rope_sin", sin, persistent=False)

    def forward(self, obs, masks):
        """obs [B, S, 9], masks: one [S, S] bool mask per block → [B, S, 64]."""
        s = obs.shape[1]
        cos, sin = self.rope_cos[:s], self.rope_sin[:s]
        x = self.embed(obs)
        for block, mask in zip(self.blocks, masks):
            x = block(x, mask, cos, sin)
        return self.norm_out(x)

    def step(self, obs, caches):
        x = self.embed(obs)
        new = []
        for block, band, c in zip(self.blocks, BANDS, caches):
            x, c = block.step(x, c, band, self.rope_cos, self.rope_sin)
            new.append(c)
        return self.norm_out(x), new


class Head(nn.Module):
    def __init__(self, d_out):
        super().__init__()
        self.hidden = nn.Linear(D_MODEL, HEAD_HIDDEN)
        self.output = nn.Linear(HEAD_HIDDEN, d_out)

    def forward(self, x):
        return self.output(torch.tanh(self.hidden(x)))


class Policy(nn.Module):
    def __init__(self):
        super().__init__()
        self.encoder = Encoder()
        self.head = Head(D_ACT)
        self.log_std = nn.Parameter(torch.full((D_ACT,), LOG_STD_INIT))

    def forward(self, obs, masks):
        """Action means at every position: [B, S, 2]."""
        return self.head(self.encoder(obs, masks))

    def log_prob(self, mean, actions):
        """Σ_k −½((a−μ)/σ)² − log σ − ½ ln 2π; mean, actions [N, 2] → [N]."""
        z = (actions - mean) / self.log_std.exp()
        return (-0.5 * z.pow(2) - self.log_std - 0.5 * LN_2PI).sum(dim=1)


class Critic(nn.Module):
    def __init__(self):
        super().__init__()
        self.encoder = Encoder()
        self.head = Head(1)

    def forward(self, obs, masks):
        """Values at every position: [B, S]."""
        return self.head(self.encoder(obs, masks)).squeeze(-1)


def seeded_init(net, gen, output_gains=()):
    """crates/learn/src/nets/init.rs: linear weights U(±g/√fan_in) (g = 1 except the named
    output layers), biases 0, LayerNorm and log-std as constructed."""
    gains = dict(output_gains)
    with torch.no_grad():
        for name, mod in net.named_modules():
            if isinstance(mod, nn.Linear):
                bound = gains.get(name, 1.0) / math.sqrt(mod.in_features)
                mod.weight.uniform_(-bound, bound, generator=gen)
                mod.bias.zero_()
    return net


def count_params(net):
    return sum(p.numel() for p in net.parameters())


# ----------------------------------------------------------------------------- episode

def synthetic_episode(seed=2):
    """The Rust bench's episode: same distributions (not the same numbers)."""
    g = torch.Generator().manual_seed(seed)

    def u(n, lo, hi):
        return lo + (hi - lo) * torch.rand(n, generator=g)

    return {
        "obs": u((1, T + 1, D_IN), -1.0, 1.0),
        "actions": u((T, D_ACT), -0.5, 0.5),
        "logp_old": u(T, 0.9, 1.1),
        "adv": u(T, -1.0, 1.0),
        "upper": torch.full((T,), 1.2),
        "ret_r": u(T, 9.0, 11.0),
        "ret_c": u(T, 19.0, 21.0),
        "period": PERIOD,
    }


def plan_segments(steps, period, cycles):
    """Contiguous segments of `cycles` whole cycles; a remainder shorter than half a segment
    joins the last one (plan_segments in update.rs). 360/40/2 → 4×80 + 40."""
    seg = cycles * period
    out = [[s, min(s + seg, steps)] for s in range(0, steps, seg)]
    if len(out) >= 2 and 2 * (out[-1][1] - out[-1][0]) < seg:
        out[-2][1] = out.pop()[1]
    return [tuple(r) for r in out]


# ----------------------------------------------------------------------------- losses

def step_surrogate(logp, logp_old, adv, upper, eps=CLIP_EPS):
    ratio = torch.exp(logp - logp_old)
    clipped = torch.minimum(torch.clamp(ratio, min=1.0 - eps), upper)
    return -torch.minimum(ratio * adv, clipped * adv).mean()


def cycle_surrogate(logp, logp_old, adv, period, eps_p=CYCLE_EPS):
    """−mean_p ρ̃_p Ā_p over the whole cycles, or None when there is none."""
    n = adv.shape[0]
    cycles = n // period
    if cycles == 0:
        return None
    used = cycles * period
    sign = torch.sign(adv[:used])
    iota = (logp[:used] - logp_old[:used]) * sign
    kept = torch.clamp(iota, max=eps_p) * sign
    rho = kept.reshape(cycles, period).mean(dim=1).exp()
    mean_adv = adv[:used].reshape(cycles, period).mean(dim=1)
    return -(rho * mean_adv).mean()


def segment_losses(policy_fwd, vr_fwd, vc_fwd, log_std_net, x, masks, off, sl, ep):
    """Forward passes and losses of one segment. `sl` = the segment's slice of the episode."""
    n = sl.stop - sl.start
    mean = policy_fwd(x, masks)[0, off:off + n]
    logp = log_std_net.log_prob(mean, ep["actions"][sl])
    logp_old, adv, upper = ep["logp_old"][sl], ep["adv"][sl], ep["upper"][sl]
    l_step = step_surrogate(logp, logp_old, adv, upper)
    l_cyc = cycle_surrogate(logp, logp_old, adv, ep["period"])
    l_actor = l_step if l_cyc is None else CYCLE_ALPHA * l_step + (1.0 - CYCLE_ALPHA) * l_cyc
    vr = vr_fwd(x, masks)[0, off:off + n]
    vc = vc_fwd(x, masks)[0, off:off + n]
    l_vr = (vr - ep["ret_r"][sl]).pow(2).mean()
    l_vc = (vc - ep["ret_c"][sl]).pow(2).mean()
    return logp, l_actor, l_step, l_cyc, l_vr, l_vc


# ----------------------------------------------------------------------------- the update

class Learner:
    def __init__(self, seed=0, compile_nets=False, adam_impl="default"):
        g = torch.Generator().manual_seed(seed)
        self.policy = seeded_init(Policy(), g, [("head.output", POLICY_OUTPUT_GAIN)])
        self.vr = seeded_init(Critic(), g)
        self.vc = seeded_init(Critic(), g)
        kw = {"betas": ADAM_BETAS, "eps": ADAM_EPS}
        if adam_impl == "foreach":
            kw["foreach"] = True
        elif adam_impl == "fused":
            kw["fused"] = True
        self.opt = [
            torch.optim.Adam(self.policy.parameters(), lr=ACTOR_LR, **kw),
            torch.optim.Adam(self.vr.parameters(), lr=CRITIC_LR, **kw),
            torch.optim.Adam(self.vc.parameters(), lr=CRITIC_LR, **kw),
        ]
        if compile_nets:
            self.fwd = [torch.compile(n) for n in (self.policy, self.vr, self.vc)]
        else:
            self.fwd = [self.policy, self.vr, self.vc]
        self.masks = {}   # sequence length → per-block masks, built once (MaskCache)
        self.rng = random.Random(seed)

    def masks_for(self, seq):
        m = self.masks.get(seq)
        if m is None:
            m = self.masks[seq] = [band_mask(seq, w) for w in BANDS]
        return m

    def update(self, ep, epochs, target_kl=None):
        """One PPO update on `ep`; returns its statistics (like UpdateStats)."""
        nets = (self.policy, self.vr, self.vc)
        segments = plan_segments(T, ep["period"], MINIBATCH_CYCLES)
        stats = {"loss_actor": 0.0, "loss_step": 0.0, "loss_cycle": 0.0, "loss_vr": 0.0,
                 "loss_vc": 0.0, "grad_norm_actor": 0.0, "approx_kl": 0.0, "epochs": 0,
                 "minibatches": 0}
        n_clip = n_steps = 0.0
        for _ in range(epochs):
            self.rng.shuffle(segments)
            kl_sum = 0.0
            for s, e in segments:
                ctx = max(0, s - (WINDOW - 1))
                x = ep["obs"][:, ctx:e]
                sl = slice(s, e)
                logp, l_actor, l_step, l_cyc, l_vr, l_vc = segment_losses(
                    self.fwd[0], self.fwd[1], self.fwd[2], self.policy, x,
                    self.masks_for(e - ctx), s - ctx, sl, ep)
                for o in self.opt:
                    o.zero_grad(set_to_none=True)
                (l_actor + l_vr + l_vc).backward()
                norms = [torch.nn.utils.clip_grad_norm_(n.parameters(), MAX_GRAD_NORM) for n in nets]
                for o in self.opt:
                    o.step()
                # Statistics pulled to the host each segment, as the Rust update does.
                with torch.no_grad():
                    log_ratio = logp.detach() - ep["logp_old"][sl]
                    ratio = log_ratio.exp()
                    kl = ((ratio - 1.0) - log_ratio).mean()
                    clipped = ((ratio < 1.0 - CLIP_EPS) | (ratio > ep["upper"][sl])).float().mean()
                    zero = torch.zeros(())
                    vals = torch.stack([kl, clipped, l_actor.detach(), l_step.detach(),
                                        zero if l_cyc is None else l_cyc.detach(),
                                        l_vr.detach(), l_vc.detach(), norms[0]]).tolist()
                kl_sum += vals[0]
                n_clip += vals[1] * (e - s)
                n_steps += e - s
                for k, v in zip(("loss_actor", "loss_step", "loss_cycle", "loss_vr", "loss_vc",
                                 "grad_norm_actor"), vals[2:]):
                    stats[k] += v
                stats["minibatches"] += 1
            stats["epochs"] += 1
            stats["approx_kl"] = kl_sum / len(segments)
            if target_kl is not None and stats["approx_kl"] > target_kl:
                break
        m = max(stats["minibatches"], 1)
        for k in ("loss_actor", "loss_step", "loss_cycle", "loss_vr", "loss_vc", "grad_norm_actor"):
            stats[k] /= m
        stats["clip_fraction"] = n_clip / n_steps if n_steps else 0.0
        return stats


# ----------------------------------------------------------------------------- modes

def percentile(sorted_v, q):
    """Linear interpolation between closest ranks (numpy's default)."""
    if len(sorted_v) == 1:
        return sorted_v[0]
    pos = (len(sorted_v) - 1) * q
    lo = int(math.floor(pos))
    hi = min(lo + 1, len(sorted_v) - 1)
    return sorted_v[lo] + (sorted_v[hi] - sorted_v[lo]) * (pos - lo)


def peak_rss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KiB on Linux


def run_update_bench(args):
    learner = Learner(seed=0, compile_nets=args.compile, adam_impl=args.adam)
    ep = synthetic_episode()
    for _ in range(args.warmup):
        learner.update(ep, args.epochs, args.target_kl)
    times, epochs_run, last = [], [], None
    for _ in range(args.reps):
        t0 = time.perf_counter()
        last = learner.update(ep, args.epochs, args.target_kl)
        times.append((time.perf_counter() - t0) * 1e3)
        epochs_run.append(last["epochs"])
    ts = sorted(times)
    out = {
        "impl": "pytorch-compile" if args.compile else "pytorch-eager",
        "torch": torch.__version__,
        "threads": torch.get_num_threads(),
        "epochs": args.epochs,
        "target_kl": args.target_kl,
        "median_ms": round(statistics.median(ts), 3),
        "p10_ms": round(percentile(ts, 0.1), 3),
        "p90_ms": round(percentile(ts, 0.9), 3),
        "reps": args.reps,
        "peak_rss_mb": round(peak_rss_mb(), 1),
        "epochs_run_mean": statistics.mean(epochs_run),
        "adam": args.adam,
    }
    if args.json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f"{k:16} {v}")
        print("last update stats:", {k: (round(v, 6) if isinstance(v, float) else v) for k, v in last.items()})


def run_inference_bench(args):
    g = torch.Generator().manual_seed(0)
    policy = seeded_init(Policy(), g, [("head.output", POLICY_OUTPUT_GAIN)]).eval()
    fwd = torch.compile(policy) if args.compile else policy
    gen = torch.Generator().manual_seed(1)
    window = (torch.rand((1, WINDOW, D_IN), generator=gen) * 2 - 1)
    masks = [band_mask(WINDOW, w) for w in BANDS]
    n_calls, n_warm = args.inference_calls, 64 if not args.compile else 200
    times = []
    with torch.inference_mode():
        if args.inference_step:
            # Incremental path (KV cache per layer), what safeswim's PolicyRunner runs.
            caches = [None] * len(BANDS)
            for i in range(n_warm + n_calls):
                o = torch.rand((1, 1, D_IN), generator=gen) * 2 - 1
                t0 = time.perf_counter()
                h, caches = policy.encoder.step(o, caches)
                a = policy.head(h)[0, 0].tolist()
                if i >= n_warm:
                    times.append((time.perf_counter() - t0) * 1e6)
        else:
            for i in range(n_warm + n_calls):
                # Slide the window by one new observation (done outside the timed region).
                window = torch.cat((window[:, 1:], torch.rand((1, 1, D_IN), generator=gen) * 2 - 1), dim=1)
                t0 = time.perf_counter()
                a = fwd(window, masks)[0, -1].tolist()
                if i >= n_warm:
                    times.append((time.perf_counter() - t0) * 1e6)
    assert all(math.isfinite(v) for v in a)
    ts = sorted(times)
    name = "pytorch-compile" if args.compile else "pytorch-eager"
    out = {
        "impl": name,
        "mode": "kv-step" if args.inference_step else "window32",
        "torch": torch.__version__,
        "threads": torch.get_num_threads(),
        "inference_p50_us": round(percentile(ts, 0.5), 1),
        "inference_p99_us": round(percentile(ts, 0.99), 1),
        "inference_max_us": round(ts[-1], 1),
        "calls": n_calls,
        "peak_rss_mb": round(peak_rss_mb(), 1),
    }
    if args.json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f"{k:18} {v}")


def describe(_args):
    g = torch.Generator().manual_seed(0)
    policy = seeded_init(Policy(), g, [("head.output", POLICY_OUTPUT_GAIN)])
    vr, vc = seeded_init(Critic(), g), seeded_init(Critic(), g)
    block = 128 + (64 * 192 + 192) + (64 * 64 + 64) + 128 + (64 * 128 + 128) + (128 * 64 + 64)
    enc = (9 * 64 + 64) + 2 * block + 128
    expect = {"policy": enc + (64 * 64 + 64) + (64 * 2 + 2) + 2,
              "reward_critic": enc + (64 * 64 + 64) + (64 * 1 + 1),
              "cost_critic": enc + (64 * 64 + 64) + (64 * 1 + 1)}
    ok = True
    for name, net in (("policy", policy), ("reward_critic", vr), ("cost_critic", vc)):
        n = count_params(net)
        ok &= n == expect[name]
        print(f"{name:14} {n:7d} parameters (expected {expect[name]})")
    print(f"{'total':14} {sum(count_params(n) for n in (policy, vr, vc)):7d}")
    for name, p in policy.named_parameters():
        print(f"  policy.{name:34} {tuple(p.shape)}")
    print("segments:", plan_segments(T, PERIOD, MINIBATCH_CYCLES))

    # 1. Banded pass == single windows: the output at position t of a pass over a chunk equals
    #    the last output of a window of the W observations ending at t (what the update relies on).
    ep = synthetic_episode()
    with torch.no_grad():
        x = ep["obs"][:, 289:360]
        full = policy(x, [band_mask(x.shape[1], w) for w in BANDS])[0]
        worst = 0.0
        for t in range(31, x.shape[1]):
            w = x[:, t - 31:t + 1]
            single = policy(w, [band_mask(WINDOW, b) for b in BANDS])[0, -1]
            worst = max(worst, (single - full[t]).abs().max().item())
        print(f"window equivalence: max |banded − single window| = {worst:.2e}")
        ok &= worst < 1e-5
        # 2. Incremental KV-cache steps == single windows.
        caches, worst = [None] * len(BANDS), 0.0
        for t in range(x.shape[1]):
            h, caches = policy.encoder.step(x[:, t:t + 1], caches)
            if t >= 31:
                worst = max(worst, (policy.head(h)[0, 0] - full[t]).abs().max().item())
        print(f"kv-step equivalence: max |step − banded| = {worst:.2e}")
        ok &= worst < 1e-5

    # 3. RoPE against the formula, element by element.
    cos, sin = rope_tables(8, HEAD_DIM)
    v = torch.randn(1, 1, 8, HEAD_DIM, generator=g)
    r = apply_rope(v, cos, sin)
    p, i = 5, 3
    th = ROPE_THETA ** (-2 * i / HEAD_DIM)
    a, b = v[0, 0, p, 2 * i].item(), v[0, 0, p, 2 * i + 1].item()
    want = (a * math.cos(p * th) - b * math.sin(p * th), a * math.sin(p * th) + b * math.cos(p * th))
    got = (r[0, 0, p, 2 * i].item(), r[0, 0, p, 2 * i + 1].item())
    print(f"rope p={p} i={i}: got {got[0]:.6f},{got[1]:.6f} want {want[0]:.6f},{want[1]:.6f}")
    ok &= max(abs(got[0] - want[0]), abs(got[1] - want[1])) < 1e-5

    # 4. Losses by hand on a tiny case (H = 2, 5 steps → 2 whole cycles, last step only in L_step).
    logp = torch.tensor([0.1, -0.5, 0.3, 0.0, 0.2], dtype=torch.float64)
    old = torch.zeros(5, dtype=torch.float64)
    adv = torch.tensor([1.0, -2.0, 0.5, 1.0, -1.0], dtype=torch.float64)
    up = torch.full((5,), 1.2, dtype=torch.float64)
    l_step = step_surrogate(logp, old, adv, up).item()
    terms = []
    for lp, a_ in zip(logp.tolist(), adv.tolist()):
        rho = math.exp(lp)
        terms.append(min(rho * a_, min(max(rho, 0.8), 1.2) * a_))
    want_step = -sum(terms) / 5
    l_cyc = cycle_surrogate(logp, old, adv, 2).item()
    cyc = []
    for c in range(2):
        ks = []
        for t in (2 * c, 2 * c + 1):
            s_ = math.copysign(1.0, adv[t].item())
            ks.append(min(s_ * logp[t].item(), 0.4) * s_)
        cyc.append(math.exp(sum(ks) / 2) * (adv[2 * c].item() + adv[2 * c + 1].item()) / 2)
    want_cyc = -sum(cyc) / 2
    print(f"L_step {l_step:.9f} (by hand {want_step:.9f}); L_cyc {l_cyc:.9f} (by hand {want_cyc:.9f})")
    ok &= abs(l_step - want_step) < 1e-12 and abs(l_cyc - want_cyc) < 1e-12
    mean = torch.tensor([[0.0, 0.1]])
    act = torch.tensor([[0.03, 0.1]])
    lp = policy.log_prob(mean, act).item()
    sig = math.exp(LOG_STD_INIT)
    want_lp = -0.5 * (0.03 / sig) ** 2 + 2 * (-LOG_STD_INIT - 0.5 * LN_2PI)
    print(f"log_prob {lp:.5f} (by hand {want_lp:.5f})")
    ok &= abs(lp - want_lp) < 1e-4

    # 5. The synthetic episode's regime (both implementations share it).
    with torch.no_grad():
        mean = policy(ep["obs"][:, :T], [band_mask(T, w) for w in BANDS])[0]
        lr = policy.log_prob(mean, ep["actions"]) - ep["logp_old"]
    print(f"synthetic episode: log ratio mean {lr.mean().item():.1f} (min {lr.min().item():.1f}, "
          f"max {lr.max().item():.1f}); the first epoch's approx KL is ≫ 0.02, so --target-kl 0.02 "
          f"stops after one epoch")
    print("all checks passed" if ok else "SOME CHECK FAILED")
    return 0 if ok else 1


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--epochs", type=int, default=10)
    ap.add_argument("--target-kl", type=float, default=None)
    ap.add_argument("--compile", action="store_true", help="torch.compile the three networks (default mode)")
    ap.add_argument("--reps", type=int, default=20, help="timed updates")
    ap.add_argument("--warmup", type=int, default=3, help="untimed updates first (compilation happens here)")
    ap.add_argument("--adam", choices=("default", "foreach", "fused"), default="default",
                    help="torch.optim.Adam implementation (default: torch's choice, the for-loop one on CPU)")
    ap.add_argument("--json", action="store_true", help="print one JSON line")
    ap.add_argument("--inference", action="store_true", help="time single-window policy inference")
    ap.add_argument("--inference-step", action="store_true",
                    help="with --inference: the incremental KV-cache step instead of a 32-step window pass")
    ap.add_argument("--inference-calls", type=int, default=5000)
    ap.add_argument("--describe", action="store_true", help="parameter counts and mirror checks")
    args = ap.parse_args()

    torch.set_num_threads(1)
    torch.set_num_interop_threads(1)
    if args.describe:
        return describe(args)
    if args.inference or args.inference_step:
        run_inference_bench(args)
    else:
        run_update_bench(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
