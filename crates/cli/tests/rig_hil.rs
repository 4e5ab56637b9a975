//! `safeswim` on a rig, end to end: the emulators run in their own process (`rig emulate`) and
//! every command talks to them over the real transports — `rig check`, `bf-search --rig`,
//! `imitate`, `train --rig` stopped by Ctrl-C mid-run, `train --resume`, `eval --rig`.
//! Requirement: a Ctrl-C is a safe stop that leaves the last checkpoint intact, and the resumed
//! run ends with one progress row per episode, none lost or repeated.

mod common;

use common::{bin, ok, with_sets};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The emulator process; killed (and so its pty and sockets closed) however the test ends.
struct Emulators(Child);

impl Drop for Emulators {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn wait_for(path: &Path, what: &str) {
    let start = Instant::now();
    while !path.exists() {
        assert!(start.elapsed() < Duration::from_secs(120), "{what} did not appear");
        std::thread::sleep(Duration::from_millis(100));
    }
}

fn rows(run: &Path) -> Vec<String> {
    std::fs::read_to_string(run.join("progress.csv")).unwrap().lines().skip(1).map(str::to_string).collect()
}

#[test]
fn train_on_the_emulated_rig_survives_ctrl_c_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let root: PathBuf = dir.path().to_path_buf();
    let template = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../rig/examples/emulator.toml"))
        .unwrap()
        .replace("episode_steps = 360", "episode_steps = 40")
        .replace("settle_s = 0.5", "settle_s = 0.1");
    std::fs::write(root.join("emulator.toml"), template).unwrap();
    let rig = root.join("rig.toml");
    let _emu = Emulators(
        bin()
            .args(["rig", "emulate", "--config"])
            .arg(root.join("emulator.toml"))
            .arg("--write-config")
            .arg(&rig)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    wait_for(&rig, "the emulators' rig config");

    let check = ok(bin().args(["rig", "check", "--rig"]).arg(&rig));
    assert!(check.contains("servo 1: model 1020") && check.contains("all devices answered"), "{check}");

    ok(bin()
        .args(["-q", "bf-search", "--samples", "2", "--seconds", "2", "--top", "2", "--demos", "1", "--rig"])
        .arg(&rig)
        .arg("--out")
        .arg(root.join("bf")));
    ok(with_sets(
        bin()
            .args(["-q", "imitate", "--demos"])
            .arg(root.join("bf/demonstrations.json"))
            .arg("--out")
            .arg(root.join("il")),
    ));

    let run = root.join("run");
    let mut train = bin();
    train
        .args(["train", "--episodes", "3", "--no-progress", "--rig"])
        .arg(&rig)
        .arg("--demos")
        .arg(root.join("bf/demonstrations.json"))
        .arg("--il")
        .arg(root.join("il/model.ckpt"))
        .arg("--out")
        .arg(&run)
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    let child = with_sets(&mut train).spawn().unwrap();
    wait_for(&run.join("checkpoint.ckpt"), "the first checkpoint");
    let status = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(status.success());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    if out.status.success() {
        // The machine was fast enough to finish before the signal: nothing left to resume.
        assert_eq!(rows(&run).len(), 3);
    } else {
        assert!(stderr.contains("safe stop") || stderr.contains("stop requested"), "{stderr}");
        // A command stopped by Ctrl-C exits as interrupted (README, "Exit codes").
        assert_eq!(out.status.code(), Some(i32::from(safeswim_cli::EXIT_INTERRUPTED)), "{stderr}");
        let before = rows(&run);
        assert!(!before.is_empty() && before.len() < 3, "{before:?}");
        let report = std::fs::read_to_string(run.join("rig_report.json")).unwrap();
        assert!(report.contains("\"safe_stops\"") || report.contains("stop requested"), "{report}");
        ok(bin().args(["train", "--no-progress", "--resume"]).arg(&run));
    }
    let after = rows(&run);
    assert_eq!(after.len(), 3, "{after:?}");
    let episodes: Vec<&str> = after.iter().map(|r| r.split(',').next().unwrap()).collect();
    let mut unique = episodes.clone();
    unique.dedup();
    assert_eq!(unique.len(), 3, "one row per episode: {episodes:?}");

    let eval = ok(bin().args(["eval", "--rollouts", "1", "--rig"]).arg(&rig).arg(&run));
    assert!(eval.contains("rollout 0"), "{eval}");
}
