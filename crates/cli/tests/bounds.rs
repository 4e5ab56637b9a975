//! Every numeric option of every command, found by walking clap's command tree, tried with the
//! values a slip of the keyboard gives: zero, a negative number, NaN, infinity, 1e308 and
//! u64::MAX. A value the option does not accept must be refused by the binary within seconds,
//! with a non-zero exit that is not a panic or an abort, one line on stderr that names the
//! option, and no file left behind. A value it accepts (listed in [`ACCEPTED`]) must parse.

use clap::{Arg, Command};
use safeswim_cli::{command, EXIT_USAGE};
use std::any::TypeId;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

/// The values tried on every numeric option.
const TRIED: [&str; 6] = ["0", "-1", "NaN", "inf", "1e308", "18446744073709551615"];

/// The tried values each option accepts, by command and option; every other tried value must be
/// refused. A seed takes any u64; `0` means "one per core", "never", "none" or "until Ctrl-C"
/// where the help says so.
const ACCEPTED: &[(&str, &str, &[&str])] = &[
    ("sim", "--seed", &["0", "18446744073709551615"]),
    ("bf-search", "--seed", &["0", "18446744073709551615"]),
    ("bf-search", "--threads", &["0"]),
    ("train", "--seed", &["0", "18446744073709551615"]),
    ("train", "--threads", &["0"]),
    ("eval", "--seed", &["0", "18446744073709551615"]),
    ("record-gait", "--seed", &["0", "18446744073709551615"]),
    ("swim", "--seed", &["0", "18446744073709551615"]),
    ("animate", "--seed", &["0", "18446744073709551615"]),
    ("reproduce", "--threads", &["0"]),
    ("calibrate", "--holdout", &["0"]),
    ("calibrate", "--bootstrap", &["0"]),
    ("calibrate", "--warmup", &["0"]),
    ("calibrate", "--seed", &["0", "18446744073709551615"]),
    ("pid-plant", "--seeds", &["0", "18446744073709551615"]),
    ("pid-plant", "--threads", &["0"]),
    ("rig emulate", "--seed", &["0", "18446744073709551615"]),
    ("rig emulate", "--drop-one-in", &["0"]),
    ("rig emulate", "--swap-one-in", &["0"]),
    ("rig emulate", "--corrupt-one-in", &["0"]),
    ("rig emulate", "--seconds", &["0"]),
    ("rig emulate-robot", "--seed", &["0", "18446744073709551615"]),
    ("rig emulate-robot", "--seconds", &["0"]),
    ("sweep run", "--jobs", &["0"]),
    ("sweep collect", "--eval-seed", &["0", "18446744073709551615"]),
    ("sweep cancel", "--index", &["0"]),
    ("sweep task", "INDEX", &["0"]),
    ("sweep task", "--threads", &["0"]),
];

/// What each command needs besides the option under test, so that the refusal is the option's
/// and not a missing input's. `{dir}` is the scratch folder, `{examples}` the rig examples;
/// `{=NAME}` is a numeric positional: the value under test when NAME is the option, else 0.
const REQUIRED: &[(&str, &[&str])] = &[
    ("eval", &["{dir}/no-run"]),
    ("record-gait", &["{dir}/no-run"]),
    ("swim", &["--gait", "0.7,0.5,0.45,1.57"]),
    ("animate", &["--gait", "0.7,0.5,0.45,1.57", "--out", "{dir}/a.svg"]),
    ("calibrate", &["--logs", "{dir}/no-logs"]),
    ("rig emulate", &["--config", "{examples}/emulator.toml"]),
    ("rig emulate-robot", &["--config", "{examples}/quadruped-emulator.toml", "--write-config", "{dir}/robot.toml"]),
    ("rig bench", &["--rig", "{examples}/emulator.toml"]),
    ("sweep run", &["{dir}/sweep.toml", "--backend", "slurm"]),
    ("sweep collect", &["{dir}/sweep.toml"]),
    ("sweep cancel", &["{dir}/sweep.toml", "--backend", "slurm"]),
    ("sweep task", &["{dir}/sweep.toml", "{=INDEX}"]),
];

/// A one-variant sweep; its runs would go under the scratch folder.
const MANIFEST: &str =
    "out = \"runs\"\n[base]\nepisodes = 2\ndemos = \"demos.json\"\nil = \"demos.json\"\n[axes]\nseed = [0]\n";

/// Per option, the longest a refusal may take.
const PATIENCE: Duration = Duration::from_secs(20);

fn numeric(arg: &Arg) -> bool {
    let t = arg.get_value_parser().type_id();
    [
        TypeId::of::<f64>(),
        TypeId::of::<f32>(),
        TypeId::of::<u64>(),
        TypeId::of::<u32>(),
        TypeId::of::<u16>(),
        TypeId::of::<u8>(),
        TypeId::of::<usize>(),
        TypeId::of::<i64>(),
        TypeId::of::<i32>(),
    ]
    .into_iter()
    .any(|id| t == id)
}

/// How the command line spells the option: `--long`, or the value name of a positional.
fn spelling(arg: &Arg) -> String {
    match arg.get_long() {
        Some(long) => format!("--{long}"),
        None => arg.get_value_names().and_then(|v| v.first()).map_or(arg.get_id().to_string(), |v| v.to_string()),
    }
}

/// Every (command path, numeric option) of the tree.
fn numeric_options() -> Vec<(String, Arg)> {
    fn walk(path: &str, cmd: &Command, out: &mut Vec<(String, Arg)>) {
        for arg in cmd.get_arguments().filter(|a| numeric(a)) {
            out.push((path.to_string(), arg.clone()));
        }
        for sub in cmd.get_subcommands().filter(|s| s.get_name() != "help") {
            let p = if path.is_empty() { sub.get_name().to_string() } else { format!("{path} {}", sub.get_name()) };
            walk(&p, sub, out);
        }
    }
    let mut out = Vec::new();
    walk("", &command(), &mut out);
    out
}

struct Scratch {
    dir: tempfile::TempDir,
    examples: PathBuf,
}

impl Scratch {
    fn new() -> Self {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("sweep.toml"), MANIFEST).unwrap();
        std::fs::write(dir.path().join("demos.json"), "{}").unwrap();
        let examples = Path::new(env!("CARGO_MANIFEST_DIR")).join("../rig/examples").canonicalize().unwrap();
        Scratch { dir, examples }
    }

    /// The command line for `value` of `option` under `path`, with the command's other inputs.
    fn argv(&self, path: &str, option: &Arg, value: &str) -> Vec<String> {
        let mut argv: Vec<String> = path.split(' ').map(String::from).collect();
        let name = spelling(option);
        let fill = |s: &str| match s.strip_prefix("{=").and_then(|s| s.strip_suffix('}')) {
            Some(positional) if positional == name => value.to_string(),
            Some(_) => "0".to_string(),
            None => s
                .replace("{dir}", &self.dir.path().display().to_string())
                .replace("{examples}", &self.examples.display().to_string()),
        };
        let mut positional_given = false;
        if let Some((_, extra)) = REQUIRED.iter().find(|(p, _)| *p == path) {
            positional_given = extra.iter().any(|s| s.strip_prefix("{=") == Some(&format!("{name}}}")));
            argv.extend(extra.iter().map(|s| fill(s)));
        }
        // Outputs go to the scratch folder, whose listing must not change.
        let cmd = find(path);
        if cmd.get_arguments().any(|a| a.get_long() == Some("out")) && !argv.iter().any(|a| a == "--out") {
            argv.extend(["--out".to_string(), fill("{dir}/out")]);
        }
        match option.get_long() {
            Some(long) => argv.extend([format!("--{long}"), value.to_string()]),
            None if positional_given => {}
            None => argv.push(value.to_string()),
        }
        argv
    }

    fn listing(&self) -> BTreeSet<PathBuf> {
        fn walk(dir: &Path, out: &mut BTreeSet<PathBuf>) {
            for e in std::fs::read_dir(dir).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    walk(&p, out);
                }
                out.insert(p);
            }
        }
        let mut out = BTreeSet::new();
        walk(self.dir.path(), &mut out);
        out
    }
}

fn find(path: &str) -> Command {
    let mut cmd = command();
    for name in path.split(' ') {
        cmd = cmd.find_subcommand(name).unwrap_or_else(|| panic!("no command {path}")).clone();
    }
    cmd
}

fn accepted(path: &str, option: &str) -> &'static [&'static str] {
    ACCEPTED.iter().find(|(p, o, _)| *p == path && *o == option).map_or(&[], |(_, _, v)| v)
}

/// Runs the binary on `argv` (with `SAFESWIM_MAX_SECONDS` unset, so the day limit holds) and
/// returns its exit code and stderr, or fails when it outlives [`PATIENCE`].
fn refuse(argv: &[String], cwd: &Path) -> (Option<i32>, String, String) {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_safeswim"))
        .args(argv)
        .current_dir(cwd)
        .env_remove("SAFESWIM_MAX_SECONDS")
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > PATIENCE {
            child.kill().unwrap();
            let _ = child.wait();
            panic!("`safeswim {}` still ran after {PATIENCE:?}", argv.join(" "));
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let o = child.wait_with_output().unwrap();
    (o.status.code(), String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
}

#[test]
fn every_numeric_option_refuses_what_it_does_not_accept() {
    let options = numeric_options();
    // The walk finds the options the issue named, so it walks the whole tree.
    for (path, long) in
        [("sim", "--seconds"), ("bf-search", "--demos"), ("rig bench", "--steps"), ("sweep task", "INDEX")]
    {
        assert!(options.iter().any(|(p, a)| p == path && spelling(a) == long), "the walk missed {path} {long}");
    }
    // The tables name only options that exist.
    for (path, option, _) in ACCEPTED {
        assert!(options.iter().any(|(p, a)| p == path && spelling(a) == *option), "no numeric {path} {option}");
    }
    let scratch = Scratch::new();
    let before = scratch.listing();
    let (mut refused, mut parsed) = (0, 0);
    for (path, arg) in &options {
        let name = spelling(arg);
        for value in TRIED {
            let argv = scratch.argv(path, arg, value);
            if accepted(path, &name).contains(&value) {
                let parse = command().try_get_matches_from(std::iter::once("safeswim".to_string()).chain(argv.clone()));
                assert!(parse.is_ok(), "`safeswim {}` should parse: {}", argv.join(" "), parse.unwrap_err());
                parsed += 1;
                continue;
            }
            let shown = format!("`safeswim {}`", argv.join(" "));
            let (code, stdout, stderr) = refuse(&argv, scratch.dir.path());
            let code = code.unwrap_or_else(|| panic!("{shown} was killed by a signal:\n{stderr}"));
            assert!(code != 0, "{shown} exited 0:\n{stdout}");
            assert!(code != 101 && !stderr.contains("panicked"), "{shown} panicked:\n{stderr}");
            assert_eq!(code, i32::from(EXIT_USAGE), "{shown}: a refused option is a usage error:\n{stderr}");
            let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
            assert_eq!(lines.len(), 1, "{shown} should print one line:\n{stderr}");
            assert!(lines[0].starts_with("error: "), "{shown}: {}", lines[0]);
            assert!(lines[0].contains(&name), "{shown} should name {name}: {}", lines[0]);
            assert_eq!(scratch.listing(), before, "{shown} left files behind");
            refused += 1;
        }
    }
    eprintln!("{} numeric options: {refused} values refused, {parsed} accepted", options.len());
    assert!(refused > 150, "only {refused} refusals tried");
}

/// The cross-option rules and its other cases, each named in its refusal.
#[test]
fn cross_option_rules_are_checked_by_the_command() {
    let scratch = Scratch::new();
    let before = scratch.listing();
    let dir = scratch.dir.path().display().to_string();
    let cases: &[(&[&str], &str)] = &[
        (&["bf-search", "--samples", "5", "--top", "50", "--demos", "40"], "--top"),
        (&["bf-search", "--samples", "50", "--top", "5", "--demos", "40"], "--demos"),
        (&["calibrate", "--logs", "x", "--max-evals", "0"], "--max-evals"),
        (&["train", "--episodes", "18446744073709551615"], "--episodes"),
        (&["sim", "--seconds", "1e7"], "--seconds"),
        (&["swim", "--gait", "0.7,0.5,0.45,1.57", "--seconds", "1e7"], "--seconds"),
    ];
    for (args, name) in cases {
        let mut argv: Vec<String> = args.iter().map(|s| s.to_string()).collect();
        argv.extend(["--out".to_string(), format!("{dir}/out")]);
        let (code, _, stderr) = refuse(&argv, scratch.dir.path());
        let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
        assert_eq!(code, Some(i32::from(EXIT_USAGE)), "{argv:?}: {stderr}");
        assert!(lines.len() == 1 && lines[0].contains(name), "{argv:?} should name {name} on one line: {stderr}");
        assert_eq!(scratch.listing(), before, "{argv:?} left files behind");
    }
}
