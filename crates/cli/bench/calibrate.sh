#!/usr/bin/env bash
# Benchmark of `safeswim calibrate`: 20 simulated episodes of 18 s (ten BF-style sinusoids × two
# noise seeds) from a parameter file with all eight default knobs moved, calibrated from the
# embedded default with the default settings (16 episodes fitted, 4 held out). Prints the wall
# time of each of `--rounds` runs, their median, and the recovered-vs-true table of the last.
#
#   crates/cli/bench/calibrate.sh [--rounds 3] [--keep DIR]
set -euo pipefail
rounds=3
keep=""
while [[ $# -gt 0 ]]; do
  case "$1" in
    --rounds) rounds="$2"; shift 2 ;;
    --keep) keep="$2"; shift 2 ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
done
root="$(cd "$(dirname "$0")/../../.." && pwd)"
cargo build --release -q -p safeswim-cli --manifest-path "$root/Cargo.toml"
bin="$root/target/release/safeswim"
work="${keep:-$(mktemp -d)}"
mkdir -p "$work/logs"

# The truth: every default knob moved by more than 5 % of its calibration range.
awk '
  /^\[servo.profiles.XM430-W350\]/ { xm = 1 } /^\[servo.profiles.XM540-W270\]/ { xm = 0 }
  /^drag_mean = 1.4 /        { sub("1.4 ", "1.6 ") }
  /^factor = 0.3$/           { $0 = "factor = 0.4" }
  /^time_constant = 0.07 /   { sub("0.07 ", "0.10 ") }
  /^coefficient = 0.705/     { sub("0.705", "0.80") }
  /^b1 = 0.0455/             { $0 = "b1 = 0.035" }                # time scale 1.3
  /^b2 = 0.3$/               { $0 = "b2 = 0.23076923076923" }
  /^position_p_gain = 800.0/ { sub("800.0", "1200.0") }             # gain scale 1.5
  xm && /^stall_torque = 4.1 / { sub("4.1 ", "3.69 ") }             # stall torque scale 0.9
  xm && /^no_load_speed = 4.817/ { sub("4.817", "4.3353") }         # no-load speed scale 0.9
  { print }
' "$root/crates/sim/params/towing_tank.toml" > "$work/truth.toml"

gaits=(
  "amp_hip=pi/3,amp_knee=pi/4,freq_hz=0.6,phase=pi/2,offset_hip=3pi/4,offset_knee=3pi/4"
  "amp_hip=pi/4,amp_knee=pi/6,freq_hz=0.45,phase=pi/2,offset_hip=3pi/4,offset_knee=3pi/4"
  "amp_hip=pi/6,amp_knee=pi/4,freq_hz=0.3,phase=pi/3,offset_hip=pi/2,offset_knee=pi"
  "amp_hip=pi/3,amp_knee=pi/6,freq_hz=0.5,phase=0,offset_hip=pi,offset_knee=3pi/4"
  "amp_hip=pi/5,amp_knee=pi/5,freq_hz=0.55,phase=pi,offset_hip=3pi/4,offset_knee=pi"
  "amp_hip=pi/4,amp_knee=pi/4,freq_hz=0.4,phase=2pi/3,offset_hip=pi/2,offset_knee=3pi/4"
  "amp_hip=pi/3,amp_knee=pi/5,freq_hz=0.35,phase=pi/4,offset_hip=3pi/4,offset_knee=pi"
  "amp_hip=pi/6,amp_knee=pi/6,freq_hz=0.6,phase=pi/2,offset_hip=pi,offset_knee=pi"
  "amp_hip=pi/4,amp_knee=pi/5,freq_hz=0.5,phase=3pi/4,offset_hip=3pi/4,offset_knee=3pi/4"
  "amp_hip=pi/5,amp_knee=pi/4,freq_hz=0.45,phase=pi/6,offset_hip=pi/2,offset_knee=pi"
)
i=0
for g in "${gaits[@]}"; do
  for s in 1 2; do
    i=$((i + 1))
    "$bin" -q sim --params "$work/truth.toml" --gait "$g" --seconds 18 --seed "$i" --out "$work/sim$i" > /dev/null
    cp "$work/sim$i/timeseries.csv" "$work/logs/episode-$(printf %02d "$i").csv"
  done
done

times=()
for r in $(seq "$rounds"); do
  start=$EPOCHREALTIME
  "$bin" -q calibrate --logs "$work/logs" --out "$work/fit" --no-progress > "$work/fit.txt" || true
  end=$EPOCHREALTIME
  t=$(awk -v a="$start" -v b="$end" 'BEGIN { printf "%.1f", b - a }')
  times+=("$t")
  echo "round $r: ${t} s"
done
median=$(printf '%s\n' "${times[@]}" | sort -g | awk '{ a[NR] = $1 } END { print a[int((NR + 1) / 2)] }')
echo "median of $rounds: ${median} s (20 episodes, 8 parameters, $(nproc) cores)"
python3 - "$work/fit/fit_report.json" <<'PY'
import json, sys
truth = {"hydro.coefficients.drag_mean": 1.6, "hydro.folding.factor": 0.4, "hydro.folding.time_constant": 0.10,
         "hydro.added_mass.coefficient": 0.80, "hydro.wagner.time_scale": 1.3, "servo.stall_torque_scale": 0.9,
         "servo.no_load_speed_scale": 0.9, "servo.position_gain_scale": 1.5}
r = json.load(open(sys.argv[1]))
print(f"| parameter | base | true | fitted | bootstrap 95 % | error / range |")
print(f"|---|---|---|---|---|---|")
for k in r["knobs"]:
    t = truth[k["key"]]
    print(f"| `{k['key']}` | {k['base']:.4g} | {t:.4g} | {k['value']:.4f} | [{k['ci95'][0]:.4f}, {k['ci95'][1]:.4f}] "
          f"| {abs(k['value'] - t) / (k['max'] - k['min']) * 100:.1f} % |")
print(f"identifiable: {r['identifiable']}; warnings: {r['warnings']}; replays: {r['evaluations']}")
PY
[[ -n "$keep" ]] || rm -rf "$work"
