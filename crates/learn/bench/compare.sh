#!/usr/bin/env bash
# Compares one PPO episode update of safeswim (native and burn engines) with the PyTorch mirror
# (torch_update.py, eager and torch.compile), alternating the four on one pinned core, for two
# settings: 10 full epochs, and the default target-kl 0.02 early stop. Every run prints one JSON
# line; they are collected in a JSONL file and summarised as a markdown table at the end.
#
#   crates/learn/bench/compare.sh [--rounds N] [--core C] [--reps N] [--out FILE]
#                                 [--no-compile] [--torch-adam default|foreach|fused]
#                                 [--skip-rust] [--skip-torch] [--table-only]
#
# --rounds N     rounds of the four implementations × two settings (default 3)
# --core C       the core every run is pinned to with taskset (default 1)
# --reps N       timed updates per run, passed to both sides (default: each side's own, 20)
# --out FILE     JSONL output (default runs/bench/compare.jsonl, relative to the repository root);
#                an existing file is moved to FILE.prev
# --no-compile   skip pytorch-compile (it is also skipped, with the reason, when it fails)
# --torch-adam   torch.optim.Adam implementation for the mirror (default: torch's default)
# --skip-rust / --skip-torch   run only one side (e.g. to check the script)
# --table-only   only print the table of an existing --out file
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../../.." && pwd)"
cd "$root"

rounds=3
core=1
reps=""
out="runs/bench/compare.jsonl"
do_compile=1
torch_adam=default
skip_rust=0
skip_torch=0
table_only=0
py="${PYTHON:-python3}"

while [ $# -gt 0 ]; do
    case "$1" in
        --rounds) rounds="$2"; shift 2 ;;
        --core) core="$2"; shift 2 ;;
        --reps) reps="$2"; shift 2 ;;
        --out) out="$2"; shift 2 ;;
        --no-compile) do_compile=0; shift ;;
        --torch-adam) torch_adam="$2"; shift 2 ;;
        --skip-rust) skip_rust=1; shift ;;
        --skip-torch) skip_torch=1; shift ;;
        --table-only) table_only=1; shift ;;
        -h|--help) sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) echo "compare.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
    esac
done

print_table() {
    "$py" - "$1" <<'PY'
import json, statistics, sys

rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
order = ["safeswim-native", "safeswim-burn", "pytorch-eager", "pytorch-compile"]
settings = [("epochs10", "10 epochs, no KL stop"), ("default", "default: target-kl 0.02")]
for key, title in settings:
    sel = [r for r in rows if r.get("setting") == key]
    if not sel:
        continue
    med = {}
    for impl in order + sorted({r["impl"] for r in sel} - set(order)):
        ms = [r["median_ms"] for r in sel if r["impl"] == impl]
        if ms:
            med[impl] = (statistics.median(ms), ms, [r for r in sel if r["impl"] == impl])
    native = med.get("safeswim-native", (None,))[0]
    print(f"\n### {title}\n")
    print("| impl | median of medians (ms) | runs | range of medians (ms) | epochs run | peak RSS (MB) | x faster than: impl ms / safeswim-native ms |")
    print("|---|---:|---:|---|---:|---:|---:|")
    for impl, (m, ms, rs) in med.items():
        ratio = f"{m / native:.2f}" if native else "n/a"
        ep = [r.get("epochs_run_mean") for r in rs if r.get("epochs_run_mean") is not None]
        ep = f"{statistics.mean(ep):g}" if ep else "?"
        rss = [r.get("peak_rss_mb") for r in rs if r.get("peak_rss_mb") is not None]
        rss = f"{max(rss):.0f}" if rss else "?"
        print(f"| {impl} | {m:.1f} | {len(ms)} | {min(ms):.1f}–{max(ms):.1f} | {ep} | {rss} | {ratio} |")
meta = sorted({(r.get("impl"), r.get("torch")) for r in rows if r.get("torch")})
if meta:
    print(f"\ntorch {meta[0][1]}, 1 thread; every run pinned to core {rows[0].get('core', '?')}.")
PY
}

if [ "$table_only" = 1 ]; then
    print_table "$out"
    exit 0
fi

command -v taskset >/dev/null || { echo "compare.sh: taskset not found (util-linux)" >&2; exit 1; }
if [ "$skip_torch" = 0 ]; then
    if ! torch_version="$("$py" -c 'import torch; print(torch.__version__)' 2>/dev/null)"; then
        echo "compare.sh: '$py' cannot import torch; see crates/learn/bench/README.md (or pass --skip-torch)" >&2
        exit 1
    fi
    echo "torch $torch_version"
fi

mkdir -p "$(dirname "$out")"
[ -e "$out" ] && mv "$out" "$out.prev"
: > "$out"
log="$(mktemp -d)"
trap 'rm -rf "$log"' EXIT

if [ "$skip_rust" = 0 ]; then
    echo "building the Rust bench (cargo bench --workspace --bench update_compare --no-run) ..."
    cargo bench --workspace --bench update_compare --no-run
fi

reps_arg=()
[ -n "$reps" ] && reps_arg=(--reps "$reps")

# One run: $1 = impl, $2 = setting key, $3 = round; the rest of the command line is the run.
# Keeps the last JSON line of its stdout, tagged with setting, round and core.
run_one() {
    local impl="$1" setting="$2" round="$3"
    shift 3
    echo "  round $round  $setting  $impl ..." >&2
    local rc=0
    taskset -c "$core" "$@" >"$log/stdout" 2>"$log/stderr" || rc=$?
    if [ "$rc" != 0 ]; then
        echo "  $impl failed (exit $rc): $(tail -n 5 "$log/stderr" | tr '\n' ' ')" >&2
        return 1
    fi
    local line
    line="$(grep '^{' "$log/stdout" | tail -n 1 || true)"
    if [ -z "$line" ]; then
        echo "  $impl printed no JSON line; stderr: $(tail -n 5 "$log/stderr" | tr '\n' ' ')" >&2
        return 1
    fi
    "$py" -c 'import json,sys; r=json.loads(sys.argv[1]); r.update(setting=sys.argv[2], round=int(sys.argv[3]), core=int(sys.argv[4])); print(json.dumps(r))' \
        "$line" "$setting" "$round" "$core" | tee -a "$out"
}

torch_py="$here/torch_update.py"
compile_ok="$do_compile"
[ "$do_compile" = 0 ] && echo "pytorch-compile skipped (--no-compile)"

for round in $(seq 1 "$rounds"); do
    for setting in epochs10 default; do
        kl=()
        [ "$setting" = default ] && kl=(--target-kl 0.02)
        if [ "$skip_rust" = 0 ]; then
            for engine in native burn; do
                run_one "safeswim-$engine" "$setting" "$round" \
                    cargo bench --workspace --bench update_compare -- \
                    --json --epochs 10 "${kl[@]}" --engine "$engine" "${reps_arg[@]}" || true
            done
        fi
        if [ "$skip_torch" = 0 ]; then
            run_one pytorch-eager "$setting" "$round" \
                "$py" "$torch_py" --json --epochs 10 "${kl[@]}" --adam "$torch_adam" "${reps_arg[@]}" || true
            if [ "$compile_ok" = 1 ]; then
                if ! run_one pytorch-compile "$setting" "$round" \
                    "$py" "$torch_py" --json --compile --epochs 10 "${kl[@]}" --adam "$torch_adam" "${reps_arg[@]}"; then
                    echo "pytorch-compile skipped from now on: it failed (reason above)" >&2
                    compile_ok=0
                fi
            fi
        fi
    done
done

echo
echo "runs: $out"
print_table "$out"
