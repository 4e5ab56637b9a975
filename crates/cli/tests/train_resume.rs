//! Crash safety of `safeswim train`, tested with a real process kill.
//!
//! A run killed with SIGKILL part-way and continued with `--resume` must end exactly where an
//! uninterrupted run with the same seed ends: the same `progress.csv` (wall-time columns aside)
//! and a byte-identical final checkpoint.

mod common;

use common::{bin, deterministic_progress, ok, with_sets, Fixture};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn fixture() -> Fixture {
    Fixture::new(48)
}

fn train(f: &Fixture, out: &Path) -> Command {
    train_algo(f, out, "acppo-pid", 8)
}

/// A run with domain randomisation (a drawn coefficient and tow speed) in turbulent water.
fn train_randomized(f: &Fixture, out: &Path) -> Command {
    let params = f.root.join("turbulent.toml");
    let text = std::fs::read_to_string(f.root.join("short.toml")).unwrap();
    let text = text.replacen("enabled = false\nintensity = 0.0", "enabled = true\nintensity = 0.1", 1);
    assert!(text.contains("intensity = 0.1"));
    std::fs::write(&params, text).unwrap();
    let config = f.root.join("randomize.toml");
    std::fs::write(
        &config,
        "[randomize]\n\"hydro.coefficients.drag_mean\" = { dist = \"uniform\", low = 1.2, high = 1.6 }\n\
         \"carriage.speed\" = { dist = \"normal\", mean = 0.15, std = 0.01, low = 0.12, high = 0.18 }\n",
    )
    .unwrap();
    let mut c = train_with(f, out, "acppo-pid", 8, &params);
    c.arg("--config").arg(&config);
    c
}

fn train_algo(f: &Fixture, out: &Path, algo: &str, episodes: u32) -> Command {
    train_with(f, out, algo, episodes, &f.root.join("short.toml"))
}

fn train_with(f: &Fixture, out: &Path, algo: &str, episodes: u32, params: &Path) -> Command {
    let mut c = bin();
    c.args(["train", "--algo", algo, "--seed", "3", "--episodes", &episodes.to_string(), "--no-progress", "--params"])
        .arg(params)
        .arg("--demos")
        .arg(f.root.join("bf/demonstrations.json"))
        .arg("--il")
        .arg(f.root.join("il/model.ckpt"))
        .arg("--out")
        .arg(out);
    with_sets(&mut c);
    c
}

fn rows(run: &Path) -> usize {
    std::fs::read_to_string(run.join("progress.csv")).map(|t| t.lines().count().saturating_sub(1)).unwrap_or(0)
}

/// Trains straight through and, separately, kills a run part-way and resumes it twice: both must
/// end in the same `progress.csv` (wall time aside) and byte-identical checkpoints.
fn kill_and_resume(f: &Fixture, name: &str, command: impl Fn(&Fixture, &Path) -> Command) -> Vec<Vec<String>> {
    let straight = f.root.join(format!("{name}-straight"));
    ok(&mut command(f, &straight));
    assert_eq!(rows(&straight), 8);

    let crashed = f.root.join(format!("{name}-crashed"));
    let mut child = command(f, &crashed).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    let deadline = Instant::now() + Duration::from_secs(300);
    while rows(&crashed) < 3 {
        assert!(child.try_wait().unwrap().is_none(), "the run finished before it could be killed");
        assert!(Instant::now() < deadline, "the run made no progress");
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL: no chance to clean up
    child.wait().unwrap();
    let at_kill = rows(&crashed);
    assert!(at_kill < 8, "killed after it had finished");

    // Resuming twice in a row must also be harmless: the second one finds the run complete.
    ok(bin().args(["train", "--no-progress", "--resume"]).arg(&crashed));
    ok(bin().args(["train", "--no-progress", "--resume"]).arg(&crashed));
    assert_eq!(deterministic_progress(&crashed), deterministic_progress(&straight));
    let (a, b) = (
        std::fs::read(straight.join("checkpoint.ckpt")).unwrap(),
        std::fs::read(crashed.join("checkpoint.ckpt")).unwrap(),
    );
    assert!(a == b, "final checkpoints differ after a kill at episode {at_kill} and a resume");
    deterministic_progress(&straight)
}

#[test]
fn killed_and_resumed_run_equals_an_uninterrupted_one() {
    kill_and_resume(&fixture(), "plain", train);
}

#[test]
fn a_randomized_run_in_turbulent_water_resumes_bit_identically_and_logs_its_draws() {
    let f = fixture();
    let rows = kill_and_resume(&f, "randomized", train_randomized);
    let text = std::fs::read_to_string(f.root.join("randomized-straight/progress.csv")).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let header: Vec<&str> = header.into_iter().filter(|h| !h.starts_with("Time/")).collect();
    let col = |name: &str| {
        let i = header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no {name} column"));
        rows.iter().map(|r| r[i].parse::<f64>().unwrap()).collect::<Vec<f64>>()
    };
    let drag = col("Randomize/hydro.coefficients.drag_mean");
    let speed = col("Randomize/carriage.speed");
    assert!(drag.iter().all(|v| (1.2..=1.6).contains(v)), "{drag:?}");
    assert!(speed.iter().all(|v| (0.12..=0.18).contains(v)), "{speed:?}");
    assert!(drag.windows(2).all(|w| w[0] != w[1]), "drawn afresh every episode: {drag:?}");
}

#[test]
fn train_refuses_to_overwrite_a_run_and_explains_missing_inputs() {
    let f = fixture();
    let run = f.root.join("run");
    let mut c = train(&f, &run);
    ok(&mut train_algo(&f, &run, "ppo", 1));
    let again = c.output().unwrap();
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("--resume"));
    let missing = bin().args(["train", "--demos", "no/such.json", "--out"]).arg(f.root.join("x")).output().unwrap();
    assert!(String::from_utf8_lossy(&missing.stderr).contains("bf-search"));
    let bad_algo = bin().args(["train", "--algo", "ppo2"]).output().unwrap();
    assert!(!bad_algo.status.success());
    // A corrupt checkpoint is an error with its path, and the file is left as it was.
    std::fs::write(run.join("checkpoint.ckpt"), b"not a checkpoint").unwrap();
    let o = bin().args(["train", "--resume"]).arg(&run).output().unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("checkpoint"));
    assert_eq!(std::fs::read(run.join("checkpoint.ckpt")).unwrap(), b"not a checkpoint");
}
