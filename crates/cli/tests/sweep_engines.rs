//! `safeswim sweep` on real job engines: a one-node Slurm cluster and a local Ray head, which
//! `.ci/run` starts (`.ci/engines/{slurm,ray}.sh`) and stops by their PID files.
//!
//! Opt-in: the Slurm test runs when `SAFESWIM_SLURM_TESTS=1` (with `SLURM_CONF` pointing at the
//! cluster), the Ray test when `SAFESWIM_RAY_ADDRESS` is set (and `SAFESWIM_RAY_TOKEN_FILE`
//! when the head wants a token); otherwise each says it is skipped and passes.
//!
//! Each runs a 4-variant sweep on the engine, cancels one task through the engine while it
//! trains, runs the sweep again, and checks that every run directory matches the local
//! backend's for the same manifest (wall-time columns aside) with every episode exactly once.

mod common;

use common::{assert_same_run, bin, deterministic_progress, ok, Fixture, SMALL};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

const EPISODES: usize = 120;
const DIRS: [&str; 4] = ["ppo-s0", "ppo-s1", "acppo-pid-s0", "acppo-pid-s1"];

/// The sweep over the fixture, writing its runs to `out` (one manifest file per backend, the
/// same variants: the ids do not depend on `out`).
fn manifest(f: &Fixture, name: &str, out: &str) -> PathBuf {
    let sets: Vec<String> = SMALL.iter().map(|s| format!("{s:?}")).collect();
    let text = format!(
        "name = \"engines\"\nout = {out:?}\ndir = \"{{preset}}-s{{seed}}\"\n\n[base]\nepisodes = {EPISODES}\n\
         params = \"short.toml\"\ndemos = \"bf/demonstrations.json\"\nil = \"il/model.ckpt\"\nsets = [{}]\n\n\
         [axes]\nseed = [0, 1]\npreset = [\"ppo\", \"acppo-pid\"]\n",
        sets.join(", ")
    );
    let path = f.root.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn rows(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("progress.csv")).map(|t| t.lines().count().saturating_sub(1)).unwrap_or(0)
}

fn states(manifest: &Path) -> Vec<String> {
    let out = ok(bin().args(["sweep", "status", "--json"]).arg(manifest));
    let start = out.find('[').expect("a JSON list");
    let v: serde_json::Value = serde_json::from_str(&out[start..]).unwrap();
    v.as_array().unwrap().iter().map(|s| s["state"].as_str().unwrap().to_string()).collect()
}

fn wait_for(what: &str, limit: Duration, mut done: impl FnMut() -> bool) {
    let deadline = Instant::now() + limit;
    while !done() {
        assert!(Instant::now() < deadline, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// One engine test at a time: both share the machine's two cores with the local sweeps.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Runs the round trip with `engine` (`slurm` or `ray`) and its extra arguments.
fn round_trip(engine: &str, extra: &[String]) {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let t0 = Instant::now();
    let f = Fixture::new(120);
    let local = manifest(&f, "local.toml", "local");
    ok(bin().args(["sweep", "run", "--no-progress", "--jobs", "2"]).arg(&local));
    let t_local = t0.elapsed();

    let remote = manifest(&f, "remote.toml", "remote");
    let out = f.root.join("remote");
    let run = |wait: bool| {
        let mut c = bin();
        c.args(["sweep", "run", "--no-progress", "--poll", "0.3", "--backend", engine]).arg(&remote).args(extra);
        if !wait {
            c.arg("--no-wait");
        }
        ok(&mut c)
    };
    let submitted = run(false);
    // Cancel the second variant through the engine part-way through its training.
    let victim = out.join(DIRS[1]);
    wait_for("the task to start training", Duration::from_secs(120), || rows(&victim) >= 3);
    assert!(rows(&victim) < EPISODES, "the task finished before it could be cancelled");
    let mut cancel = bin();
    cancel.args(["sweep", "cancel", "--backend", engine, "--index", "1"]).arg(&remote);
    if engine == "ray" {
        cancel.args(extra);
    }
    let cancelled = ok(&mut cancel);
    assert!(cancelled.contains("cancelled 1 task"), "{cancelled}");
    wait_for("the cancelled task to die", Duration::from_secs(60), || states(&remote)[1] == "interrupted");
    let at_cancel = rows(&victim);
    let status_after_cancel = ok(bin().args(["sweep", "status"]).arg(&remote));

    // Run again: the cancelled variant resumes from its checkpoint, the others are followed.
    let rerun = run(true);
    let total = t0.elapsed();
    assert!(states(&remote).iter().all(|s| s == "done"), "{rerun}");
    for d in DIRS {
        let (a, b) = (f.root.join("local").join(d), out.join(d));
        assert_same_run(&a, &b);
        let episodes: Vec<String> = deterministic_progress(&b).iter().map(|r| r[0].clone()).collect();
        assert_eq!(episodes, (0..EPISODES).map(|e| e.to_string()).collect::<Vec<_>>(), "{d}: every episode once");
    }
    let log = std::fs::read_to_string(out.join("sweep/logs/1.log")).unwrap_or_default();
    eprintln!(
        "{engine}: local sweep {:.1} s; engine sweep with a cancel at episode {at_cancel} and a rerun, {:.1} s in all\n\
         {submitted}\n-- status after the cancel --\n{status_after_cancel}\n-- rerun --\n{rerun}\n-- log of variant 1 (tail) --\n{}",
        t_local.as_secs_f64(),
        (total - t_local).as_secs_f64(),
        log.lines().rev().take(6).collect::<Vec<_>>().into_iter().rev().collect::<Vec<_>>().join("\n")
    );
}

#[test]
fn a_slurm_sweep_cancelled_and_rerun_matches_the_local_backend() {
    if std::env::var("SAFESWIM_SLURM_TESTS").as_deref() != Ok("1") {
        eprintln!("skipped: set SAFESWIM_SLURM_TESTS=1 with a Slurm cluster (.ci/engines/slurm.sh start)");
        return;
    }
    round_trip("slurm", &["--max-parallel".into(), "2".into()]);
}

#[test]
fn a_ray_sweep_stopped_and_rerun_matches_the_local_backend() {
    let Ok(address) = std::env::var("SAFESWIM_RAY_ADDRESS") else {
        eprintln!("skipped: set SAFESWIM_RAY_ADDRESS (and SAFESWIM_RAY_TOKEN_FILE) with a Ray head (.ci/engines/ray.sh start)");
        return;
    };
    let mut extra = vec!["--address".to_string(), address];
    if let Ok(token) = std::env::var("SAFESWIM_RAY_TOKEN_FILE") {
        extra.extend(["--token-file".to_string(), token]);
    }
    round_trip("ray", &extra);
}
