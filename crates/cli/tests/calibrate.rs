//! `safeswim calibrate` end to end on files: simulated episodes stand in for rig logs, the
//! calibrated file works with `--params`, and bad input leaves no output behind.

mod common;

use common::{safeswim, text};
use std::path::{Path, PathBuf};

const GAITS: [&str; 5] = [
    "amp_hip=pi/3,amp_knee=pi/4,freq_hz=0.6,phase=pi/2,offset_hip=3pi/4,offset_knee=3pi/4",
    "amp_hip=pi/4,amp_knee=pi/6,freq_hz=0.45,phase=pi/2,offset_hip=3pi/4,offset_knee=3pi/4",
    "amp_hip=pi/6,amp_knee=pi/4,freq_hz=0.3,phase=pi/3,offset_hip=pi/2,offset_knee=pi",
    "amp_hip=pi/3,amp_knee=pi/6,freq_hz=0.5,phase=0,offset_hip=pi,offset_knee=3pi/4",
    "amp_hip=pi/5,amp_knee=pi/5,freq_hz=0.55,phase=pi,offset_hip=3pi/4,offset_knee=pi",
];

/// The embedded default parameter file with some lines replaced.
fn params_with(dir: &Path, name: &str, edits: &[(&str, &str)]) -> PathBuf {
    let mut text = safeswim_sim::params::DEFAULT_TOML.to_string();
    for (from, to) in edits {
        assert!(text.contains(from), "{from} not in the default file");
        text = text.replacen(from, to, 1);
    }
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// Runs `safeswim sim` for each gait with `params`, copying each `timeseries.csv` into `logs`.
fn simulate(dir: &Path, params: &Path, seconds: &str, logs: &Path) {
    std::fs::create_dir_all(logs).unwrap();
    for (i, gait) in GAITS.iter().enumerate() {
        let out = dir.join(format!("sim{i}"));
        let seed = i.to_string();
        let o = safeswim(&[
            "sim",
            "--params",
            params.to_str().unwrap(),
            "--gait",
            gait,
            "--seconds",
            seconds,
            "--seed",
            &seed,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o));
        std::fs::copy(out.join("timeseries.csv"), logs.join(format!("episode-{i}.csv"))).unwrap();
    }
}

#[test]
fn calibrating_on_simulated_logs_recovers_the_coefficients_and_writes_a_usable_file() {
    let dir = tempfile::tempdir().unwrap();
    let truth = params_with(
        dir.path(),
        "truth.toml",
        &[("drag_mean = 1.4 ", "drag_mean = 1.65 "), ("factor = 0.3\n", "factor = 0.45\n")],
    );
    let logs = dir.path().join("logs");
    simulate(dir.path(), &truth, "8", &logs);
    let out = dir.path().join("fit");
    let o = safeswim(&[
        "calibrate",
        "--logs",
        logs.to_str().unwrap(),
        "--fit",
        "hydro.coefficients.drag_mean,hydro.folding.factor",
        "--max-evals",
        "200",
        "--no-progress",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("fit_report.json")).unwrap()).unwrap();
    assert_eq!(report["identifiable"], true, "{report:#}");
    assert_eq!(report["train"].as_array().unwrap().len(), 4);
    assert_eq!(report["validation"].as_array().unwrap().len(), 1);
    for (i, want, tol) in [(0, 1.65, 0.04), (1, 0.45, 0.0475)] {
        let got = report["knobs"][i]["value"].as_f64().unwrap();
        assert!((got - want).abs() <= tol, "knob {i}: fitted {got}, true {want}");
    }
    let html = std::fs::read_to_string(out.join("fit_report.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("Identifiable"), "the report inlines its traces");
    assert!(std::fs::read_to_string(out.join("fit_traces.svg")).unwrap().contains("polyline"));
    // The calibrated file is a parameter file every command takes.
    let calibrated = out.join("calibrated.toml");
    let o = safeswim(&[
        "sim",
        "--params",
        calibrated.to_str().unwrap(),
        "--seconds",
        "2",
        "--out",
        dir.path().join("check").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn logs_of_pure_noise_give_a_report_but_no_calibrated_file() {
    let dir = tempfile::tempdir().unwrap();
    let logs = dir.path().join("logs");
    simulate(dir.path(), &params_with(dir.path(), "p.toml", &[]), "6", &logs);
    // Keep the commands, replace every measurement by noise (a deterministic hash).
    for entry in std::fs::read_dir(&logs).unwrap() {
        let path = entry.unwrap().path();
        let csv = std::fs::read_to_string(&path).unwrap();
        let mut lines = csv.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let noisy = ["hip", "knee", "fx_filtered", "fz_filtered", "my_filtered"];
        let mut out = header.join(",") + "\n";
        for (r, line) in lines.enumerate() {
            let cells: Vec<String> = line
                .split(',')
                .zip(&header)
                .enumerate()
                .map(|(c, (v, h))| {
                    if noisy.contains(h) {
                        let x = ((r * 7919 + c * 104729) % 1000) as f64 / 1000.0 - 0.5;
                        format!("{x}")
                    } else {
                        v.to_string()
                    }
                })
                .collect();
            out += &(cells.join(",") + "\n");
        }
        std::fs::write(&path, out).unwrap();
    }
    let out = dir.path().join("fit");
    let o = safeswim(&[
        "calibrate",
        "--logs",
        logs.to_str().unwrap(),
        "--max-evals",
        "30",
        "--bootstrap",
        "20",
        "--no-progress",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(text(&o).contains("not identifiable"), "{}", text(&o));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("fit_report.json")).unwrap()).unwrap();
    assert_eq!(report["identifiable"], false);
    assert!(!out.join("calibrated.toml").exists());
}

#[test]
fn bad_logs_and_keys_are_refused_and_leave_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let logs = dir.path().join("logs");
    simulate(dir.path(), &params_with(dir.path(), "p.toml", &[]), "6", &logs);
    let refuse = |logs: &[&Path], extra: &[&str], needle: &str| {
        let out = dir.path().join("never");
        let mut args: Vec<&str> = vec!["calibrate", "--no-progress", "--out", out.to_str().unwrap(), "--logs"];
        args.extend(logs.iter().map(|p| p.to_str().unwrap()));
        args.extend(extra);
        let o = safeswim(&args);
        assert!(!o.status.success(), "accepted: {}", text(&o));
        assert!(text(&o).contains(needle), "expected {needle:?} in:\n{}", text(&o));
        assert!(!out.exists(), "a refused calibration wrote {}", out.display());
    };
    refuse(&[&logs], &["--fit", "hydro.folding.nonsense"], "fittable keys are");
    // A log missing a column.
    let broken = dir.path().join("broken.csv");
    let csv = std::fs::read_to_string(logs.join("episode-0.csv")).unwrap();
    std::fs::write(&broken, csv.replace("my_filtered", "my_renamed")).unwrap();
    refuse(&[&logs, &broken], &[], "missing the my column");
    // Logs at two control rates (10 Hz from a parameter file with that rate).
    let slow = params_with(dir.path(), "slow.toml", &[("control_rate_hz = 20", "control_rate_hz = 10")]);
    let slow_logs = dir.path().join("slow-logs");
    simulate(dir.path(), &slow, "6", &slow_logs);
    refuse(&[&logs, &slow_logs.join("episode-1.csv")], &[], "mixed control rates");
    // Episodes too short to identify anything.
    let short_logs = dir.path().join("short-logs");
    simulate(dir.path(), &params_with(dir.path(), "p2.toml", &[]), "3", &short_logs);
    refuse(&[&short_logs], &[], "too short");
}
