//! Helpers shared by the binary's integration tests (each test file uses some of them).
#![allow(dead_code)]

use std::process::{Command, Output};

/// Runs the `safeswim` binary built for these tests.
pub fn safeswim(args: &[&str]) -> Output {
    bin().args(args).output().expect("the binary runs")
}

/// stdout and stderr of a finished command, for assertion messages.
pub fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// The `safeswim` binary as a command to configure.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_safeswim"))
}

/// Runs `cmd`, asserts it succeeded and returns its stdout and stderr.
pub fn ok(cmd: &mut Command) -> String {
    let o = cmd.output().expect("runs");
    let text = text(&o);
    assert!(o.status.success(), "{text}");
    text
}

/// A small learner so the tests are quick; the mechanisms under test do not depend on size.
pub const SMALL: [&str; 5] =
    ["network.d_model=16", "network.d_ff=32", "network.head_hidden=16", "network.n_heads=2", "imitation.epochs=2"];

/// Adds `--set` for every [`SMALL`] override.
pub fn with_sets(cmd: &mut Command) -> &mut Command {
    for s in SMALL {
        cmd.args(["--set", s]);
    }
    cmd
}

/// A scratch directory with a short-episode parameter file (`short.toml`), a small BF search
/// (`bf/`) and the imitation model trained on it (`il/model.ckpt`): what `train` needs.
pub struct Fixture {
    _dir: tempfile::TempDir,
    /// The directory.
    pub root: std::path::PathBuf,
}

impl Fixture {
    /// The fixture with episodes of `episode_steps` control steps.
    pub fn new(episode_steps: usize) -> Self {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().to_path_buf();
        let text = safeswim_sim::params::DEFAULT_TOML
            .replace("episode_steps = 360", &format!("episode_steps = {episode_steps}"));
        std::fs::write(root.join("short.toml"), text).unwrap();
        ok(bin()
            .args(["bf-search", "--samples", "12", "--seconds", "3", "--top", "4", "--demos", "2", "--out"])
            .arg(root.join("bf")));
        ok(with_sets(
            bin()
                .args(["imitate", "--demos"])
                .arg(root.join("bf/demonstrations.json"))
                .arg("--out")
                .arg(root.join("il")),
        ));
        Fixture { _dir: dir, root }
    }
}
