//! The `safeswim` binary end to end: files written, errors clear, nothing half-written.

use std::path::Path;
mod common;

use common::{safeswim, text};

#[test]
fn sim_writes_timeseries_plot_and_metrics() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sim");
    let o = safeswim(&[
        "sim",
        "--gait",
        "amp_hip=pi/3,amp_knee=pi/4,freq_hz=0.5,phase=2,offset_hip=3pi/4,offset_knee=pi",
        "--seconds",
        "4",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    for needle in
        ["mean thrust", "mean lift", "lift variance", "average cost", "peak torque", "RMS torque", "mean power"]
    {
        assert!(stdout.contains(needle), "missing {needle:?} in:\n{stdout}");
    }
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    for col in
        ["hip_cmd", "knee", "fx_raw", "mz_raw", "fz_filtered", "my_filtered", "hip_torque", "knee_torque", "hip_power"]
    {
        assert!(header.split(',').any(|c| c == col), "column {col} missing from {header}");
    }
    assert_eq!(lines.count(), 80, "4 s at 20 Hz is 80 rows");
    let svg = std::fs::read_to_string(out.join("timeseries.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("polyline"), "not a plot");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert!(m["metrics"]["mean_thrust"].is_f64());
    // The motor servos work against the water: a positive peak and mean electrical power.
    assert!(m["effort"]["peak_torque"]["hip"].as_f64().unwrap() > 0.0);
    assert!(m["effort"]["mean_power"]["hip"].as_f64().unwrap() > 0.0);
}

#[test]
fn bf_search_writes_ranking_bf_gait_and_demonstrations() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bf");
    let o = safeswim(&[
        "bf-search",
        "--samples",
        "24",
        "--seconds",
        "6",
        "--top",
        "6",
        "--demos",
        "3",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let ranked = std::fs::read_to_string(out.join("bf_ranked.csv")).unwrap();
    let rows: Vec<&str> = ranked.lines().skip(1).collect();
    assert_eq!(rows.len(), 24);
    // Ranked by thrust: the mean_thrust column never increases.
    let header: Vec<&str> = ranked.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|c| *c == "mean_thrust").unwrap();
    let thrust: Vec<f64> = rows.iter().map(|r| r.split(',').nth(col).unwrap().parse().unwrap()).collect();
    assert!(thrust.windows(2).all(|w| w[0] >= w[1]), "not sorted: {thrust:?}");
    let bf: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("bf_gait.json")).unwrap()).unwrap();
    assert_eq!(bf["metrics"]["mean_thrust"].as_f64().unwrap(), thrust[0]);
    let demos = safeswim_core::demo::DemonstrationSet::load(&out.join("demonstrations.json")).unwrap();
    assert_eq!(demos.demos.len(), 3);
    assert!(demos.demos.iter().all(|d| d.observations.len() == 120 && d.actions.len() == 120));
    // The BF gait file replays with `sim`.
    let replay = safeswim(&[
        "sim",
        "--gait",
        out.join("bf_gait.json").to_str().unwrap(),
        "--seconds",
        "2",
        "--out",
        dir.path().join("replay").to_str().unwrap(),
    ]);
    assert!(replay.status.success(), "{}", text(&replay));
}

#[test]
fn bad_input_gives_a_clear_error_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("never");
    let cases: [(&[&str], &str); 9] = [
        (&["sim", "--gait", "amp_hip=nan,amp_knee=0.5,freq_hz=0.5,phase=1,offset_hip=1,offset_knee=2"], "amp_hip"),
        (&["sim", "--gait", "amp_hip=0.5,freq_hz=0.5"], "amp_knee"),
        (&["sim", "--gait", "no/such/file.json"], "neither an existing file"),
        (&["sim", "--seconds", "-3"], "--seconds"),
        (&["sim", "--gait", "amp_hip=0.5,amp_knee=0.5,freq_hz=1e9,phase=1,offset_hip=1.6,offset_knee=2.9"], "Nyquist"),
        (&["bf-search", "--samples", "10", "--top", "2", "--demos", "5"], "--demos"),
        (&["pid-plant", "--lambdas", "1.5,0.5"], "λ_lo < λ_hi"),
        (&["pid-plant", "--lambdas", "1"], "exactly two"),
        (&["pid-plant", "--episodes", "3"], "--episodes"),
    ];
    for (args, needle) in cases {
        let mut a: Vec<&str> = args.to_vec();
        a.extend(["--out", out.to_str().unwrap()]);
        let o = safeswim(&a);
        assert!(!o.status.success(), "{args:?} should fail");
        let msg = text(&o);
        assert!(msg.contains(needle), "{args:?}: expected {needle:?} in {msg}");
        assert!(!Path::new(&out).join("timeseries.csv").exists());
        assert!(!Path::new(&out).exists(), "{args:?} created its output directory");
    }
}

#[test]
fn malformed_parameter_file_is_refused_with_its_name_line_and_key_on_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let params = dir.path().join("broken.toml");
    std::fs::write(&params, "version = 1\n[water]\ndensity = \"heavy\"\n").unwrap();
    let o = safeswim(&["sim", "--params", params.to_str().unwrap(), "--out", dir.path().join("o").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(i32::from(safeswim_cli::EXIT_INPUT)), "{}", text(&o));
    let stderr = String::from_utf8_lossy(&o.stderr);
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "{stderr}");
    let at = format!("{}, line 3, key `water.density`: invalid type", params.display());
    assert!(lines[0].starts_with("error: malformed parameter file ") && lines[0].contains(&at), "{stderr}");
}

/// The exit status says whose move it is (README, "Exit codes"): each kind of failure from a
/// case only it explains, each message said once on one line.
#[test]
fn the_exit_status_follows_the_kind_of_failure() {
    use safeswim_cli::{EXIT_DEVICE, EXIT_INPUT, EXIT_USAGE};
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    std::fs::write(p("config.toml"), "episodes = 3\nbogus = 1\n").unwrap();
    // A rig whose servo bus is a device that is not there.
    let example = include_str!("../../rig/examples/emulator.toml");
    std::fs::write(p("rig.toml"), example.replace("port = \"EMULATED\"", &format!("port = {:?}", p("no-tty"))))
        .unwrap();
    let cases: [(&[&str], u8, &str); 5] = [
        (&["sim", "--seconds", "0"], EXIT_USAGE, "--seconds"),
        (&["train", "--set", "pid.kq=1", "--out", &p("run")], EXIT_USAGE, "pid.kq"),
        (&["sim", "--params", &p("missing.toml")], EXIT_INPUT, "missing.toml: No such file"),
        (&["train", "--config", &p("config.toml"), "--out", &p("run")], EXIT_INPUT, "line 2, key `bogus`"),
        (&["rig", "check", "--rig", &p("rig.toml")], EXIT_DEVICE, "no-tty"),
    ];
    for (args, code, needle) in cases {
        let o = safeswim(args);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(i32::from(code)), "{args:?}: {stderr}");
        let lines: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error: ")).collect();
        assert_eq!(lines.len(), 1, "{args:?}: {stderr}");
        assert!(lines[0].contains(needle), "{args:?}: expected {needle:?} in {stderr}");
        let said: Vec<&str> = lines[0].split(": ").collect();
        let mut unique = said.clone();
        unique.dedup();
        assert_eq!(said, unique, "{args:?} repeats a cause: {}", lines[0]);
    }
}
