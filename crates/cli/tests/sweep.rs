//! `safeswim sweep` on the local backend: a sweep killed part-way and run again ends with the
//! same run directories as an uninterrupted one (wall time aside), with no row lost or
//! repeated; bad manifests are refused before anything is written; `plan`, `status` and
//! `collect` read the run directories.

mod common;

use common::{assert_same_run, bin, deterministic_progress, ok, text, Fixture, SMALL};
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

const EPISODES: usize = 8;

/// A 2 presets × 2 seeds manifest over the fixture, writing its runs to `out`.
fn manifest(f: &Fixture, name: &str, out: &str) -> PathBuf {
    let sets: Vec<String> = SMALL.iter().map(|s| format!("{s:?}")).collect();
    let text = format!(
        "out = {out:?}\ndir = \"{{preset}}-s{{seed}}\"\n\n[base]\nepisodes = {EPISODES}\nparams = \"short.toml\"\n\
         demos = \"bf/demonstrations.json\"\nil = \"il/model.ckpt\"\nsets = [{}]\n\n[axes]\nseed = [0, 1]\n\
         preset = [\"ppo\", \"acppo-pid\"]\n",
        sets.join(", ")
    );
    let path = f.root.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn run_dirs(out: &Path) -> Vec<PathBuf> {
    ["ppo-s0", "ppo-s1", "acppo-pid-s0", "acppo-pid-s1"].iter().map(|d| out.join(d)).collect()
}

fn rows(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("progress.csv")).map(|t| t.lines().count().saturating_sub(1)).unwrap_or(0)
}

#[test]
fn a_killed_sweep_resumes_to_the_runs_of_an_uninterrupted_one() {
    let f = Fixture::new(48);
    let straight = manifest(&f, "straight.toml", "straight");
    ok(bin().args(["sweep", "run", "--no-progress", "--jobs", "2"]).arg(&straight));

    let crashed = manifest(&f, "crashed.toml", "crashed");
    let out = f.root.join("crashed");
    let mut child = bin()
        .args(["sweep", "run", "--no-progress", "--jobs", "2"])
        .arg(&crashed)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(300);
    while run_dirs(&out).iter().map(|d| rows(d)).sum::<usize>() < 5 {
        assert!(child.try_wait().unwrap().is_none(), "the sweep finished before it could be killed");
        assert!(Instant::now() < deadline, "the sweep made no progress");
        std::thread::sleep(Duration::from_millis(10));
    }
    child.kill().unwrap(); // SIGKILL: the leases stay behind with a dead PID
    child.wait().unwrap();
    let done_at_kill = run_dirs(&out).iter().filter(|d| d.join("learning_curve.svg").exists()).count();
    assert!(done_at_kill < 4, "killed after it had finished");

    let status = ok(bin().args(["sweep", "status"]).arg(&crashed));
    assert!(status.contains("interrupted"), "{status}");
    assert!(status.contains(" 0 running"), "a killed task must not look alive: {status}");
    ok(bin().args(["sweep", "run", "--no-progress", "--jobs", "2"]).arg(&crashed));
    // A second run finds nothing to do.
    let again = ok(bin().args(["sweep", "run", "--no-progress"]).arg(&crashed));
    assert!(again.contains("nothing to run"), "{again}");

    for (a, b) in run_dirs(&f.root.join("straight")).iter().zip(run_dirs(&out)) {
        assert_same_run(a, &b);
        let episodes: Vec<String> = deterministic_progress(&b).iter().map(|r| r[0].clone()).collect();
        let want: Vec<String> = (0..EPISODES).map(|e| e.to_string()).collect();
        assert_eq!(episodes, want, "{}: every episode once", b.display());
        assert!(!b.join("sweep_task.json").exists(), "a finished run keeps no lease");
    }

    let plan = ok(bin().args(["sweep", "plan"]).arg(&crashed));
    assert_eq!(plan.matches(" done ").count(), 4, "{plan}");
    let table = ok(bin().args(["sweep", "collect", "--rollouts", "2"]).arg(&crashed));
    assert!(table.contains("| ppo | 2 |") && table.contains("| acppo-pid | 2 |"), "{table}");
    for ext in ["md", "csv", "json"] {
        assert!(out.join("sweep").join(format!("collect.{ext}")).exists());
    }
    let variants: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep/variants.json")).unwrap()).unwrap();
    assert_eq!(variants.as_array().unwrap().len(), 4);
}

#[test]
fn bad_manifests_are_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("demos.json"), "{}").unwrap();
    let base = "out = \"runs\"\n[base]\nepisodes = 2\ndemos = \"demos.json\"\nil = \"demos.json\"\n";
    let cases = [
        ("unknown key", format!("{base}epsiodes = 3\n[axes]\nseed = [0]\n"), "epsiodes"),
        ("empty axis", format!("{base}[axes]\nseed = []\n"), "is empty"),
        ("axis not a list", format!("{base}[axes]\nseed = 3\n"), "must be a list"),
        ("duplicate variant", format!("{base}[axes]\nseed = [1, 1]\n"), "same run"),
        ("unknown setting", format!("{base}[axes]\n\"pid.kq\" = [0.1, 0.2]\n"), "pid.kq"),
        ("unknown preset", format!("{base}[axes]\npreset = [\"ppo\", \"ppo2\"]\n"), "ppo2"),
        ("shared directory", format!("dir = \"{{preset}}\"\n{base}[axes]\nseed = [0, 1]\n"), "share the run directory"),
        ("unknown placeholder", format!("dir = \"{{kp}}\"\n{base}[axes]\nseed = [0, 1]\n"), "{kp}"),
        ("axes and groups", format!("{base}[axes]\nseed = [0]\n[[group]]\nname = \"g\"\n"), "not both"),
    ];
    for (what, body, expect) in cases {
        let path = dir.path().join("m.toml");
        std::fs::write(&path, body).unwrap();
        for sub in ["plan", "run"] {
            let o = bin().args(["sweep", sub]).arg(&path).output().unwrap();
            let msg = text(&o);
            assert!(!o.status.success(), "{what}: {sub} accepted it");
            assert!(msg.contains(expect), "{what}: {sub} said {msg}");
        }
        assert!(!dir.path().join("runs").exists(), "{what}: something was written");
    }
}

#[test]
fn a_failed_variant_is_reported_with_its_log_and_the_others_finish() {
    let f = Fixture::new(48);
    let m = manifest(&f, "m.toml", "runs");
    let out = f.root.join("runs");
    // A run directory with a checkpoint but nothing else: its resume fails, the file is left alone.
    let broken = out.join("ppo-s1");
    std::fs::create_dir_all(&broken).unwrap();
    std::fs::write(broken.join("checkpoint.ckpt"), b"not a checkpoint").unwrap();
    let o = bin().args(["sweep", "run", "--no-progress", "--jobs", "2"]).arg(&m).output().unwrap();
    assert!(!o.status.success(), "a sweep with a failed variant must not report success");
    assert!(text(&o).contains("1 variant(s) not finished"), "{}", text(&o));
    let status = ok(bin().args(["sweep", "status"]).arg(&m));
    assert!(status.contains("3 done, 0 running, 1 failed"), "{status}");
    let failed_line =
        status.lines().position(|l| l.contains("failed ") && l.contains("ppo s1")).expect("the failed row");
    let tail: String = status.lines().skip(failed_line + 1).take_while(|l| l.trim_start().starts_with('|')).collect();
    assert!(tail.contains("not a run directory"), "the log's tail names the cause: {status}");
    assert_eq!(std::fs::read(broken.join("checkpoint.ckpt")).unwrap(), b"not a checkpoint");
    // Once the cause is gone, a rerun trains it; the others are not touched.
    let done_before = std::fs::metadata(out.join("ppo-s0/checkpoint.ckpt")).unwrap().modified().unwrap();
    std::fs::remove_dir_all(&broken).unwrap();
    ok(bin().args(["sweep", "run", "--no-progress"]).arg(&m));
    assert!(ok(bin().args(["sweep", "status"]).arg(&m)).contains("4 done"));
    assert_eq!(std::fs::metadata(out.join("ppo-s0/checkpoint.ckpt")).unwrap().modified().unwrap(), done_before);
}
