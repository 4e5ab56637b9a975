//! Helpers shared by the binary's integration tests (each test file uses some of them).
#![allow(dead_code)]

/// The lab's independent event-file decoder, to compare two runs' TensorBoard logs.
#[path = "../../../lab/tests/common/events.rs"]
pub mod events;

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

/// `progress.csv` of the run in `run` without the wall-time columns, which are the only
/// nondeterministic ones.
pub fn deterministic_progress(run: &std::path::Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(run.join("progress.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let keep: Vec<usize> = (0..header.len()).filter(|&i| !header[i].starts_with("Time/")).collect();
    lines
        .map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            keep.iter().map(|&i| v[i].to_string()).collect()
        })
        .collect()
}

/// The scalars of every event file under `tb`, as `(step, tag) → value bits`, a later write of
/// the same step winning (a resumed run rewrites the steps after its checkpoint); wall times, the
/// `Time/` scalars (wall-time columns) and restart markers are left out.
pub fn tensorboard_scalars(tb: &std::path::Path) -> std::collections::BTreeMap<(i64, String), Option<u32>> {
    let mut files: Vec<std::path::PathBuf> = std::fs::read_dir(tb).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    let mut out = std::collections::BTreeMap::new();
    for f in files {
        let (events, tail) = events::decode_file(&f);
        assert_eq!(tail, events::Tail::Clean, "{}", f.display());
        for e in events {
            for (tag, v) in e.summary.unwrap_or_default() {
                if !tag.starts_with("Time/") {
                    out.insert((e.step, tag), v);
                }
            }
        }
    }
    out
}

/// Asserts that the run directories `a` and `b` hold the same run: the same files, byte for byte,
/// except `progress.csv` (compared without its wall-time columns) and the TensorBoard log
/// (compared scalar by scalar, see [`tensorboard_scalars`]).
pub fn assert_same_run(a: &std::path::Path, b: &std::path::Path) {
    let names = |d: &std::path::Path| {
        let mut v: Vec<String> =
            std::fs::read_dir(d).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        v.sort();
        v
    };
    assert_eq!(names(a), names(b), "{} and {} hold different files", a.display(), b.display());
    for name in names(a) {
        let (x, y) = (a.join(&name), b.join(&name));
        match name.as_str() {
            "progress.csv" => assert_eq!(deterministic_progress(a), deterministic_progress(b), "{}", x.display()),
            "tb" => assert_eq!(tensorboard_scalars(&x), tensorboard_scalars(&y), "{}", x.display()),
            _ => assert!(
                std::fs::read(&x).unwrap() == std::fs::read(&y).unwrap(),
                "{} and {} differ",
                x.display(),
                y.display()
            ),
        }
    }
}
