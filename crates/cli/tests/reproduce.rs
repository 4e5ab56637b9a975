//! `safeswim reproduce --profile quick` end to end (the CI run of the whole pipeline), its
//! resumption, and the gait-transfer commands it is built from.

use std::path::Path;
mod common;

use common::{safeswim, text};

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

const PRESETS: [&str; 8] = [
    "ppo",
    "ppo-penalty",
    "cppo-pid",
    "cppo-pid-h",
    "acppo-pid",
    "acppo-pid-no-cycle",
    "acppo-pid-no-asym",
    "acppo-pid-no-il",
];

#[test]
fn quick_reproduction_writes_the_report_and_resumes_instead_of_redoing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("quick");
    // A parameter file of its own (as `calibrate` writes one) reaches every stage.
    let params = dir.path().join("calibrated.toml");
    let default = safeswim_sim::params::DEFAULT_TOML;
    std::fs::write(&params, default.replacen("factor = 0.3\n", "factor = 0.35\n", 1)).unwrap();
    let params = params.to_str().unwrap();
    let run = |extra: &[&str]| {
        let mut args = vec!["reproduce", "--profile", "quick", "--no-progress", "--out", out.to_str().unwrap()];
        args.extend(extra);
        safeswim(&args)
    };
    let o = run(&["--params", params]);
    assert!(o.status.success(), "{}", text(&o));
    let used = |p: &Path| safeswim_sim::TowingTankParams::load(p).unwrap();
    assert_eq!(used(&out.join("params.toml")).hydro.folding.factor, 0.35);
    for p in PRESETS {
        assert_eq!(used(&out.join(format!("train/{p}-s0/params.toml"))), used(&out.join("params.toml")), "{p}");
    }

    // Every stage left its files.
    for seed in [0, 1] {
        for p in PRESETS {
            let run = out.join(format!("train/{p}-s{seed}"));
            let progress = read(&run.join("progress.csv"));
            assert_eq!(progress.lines().count(), 1 + 5, "{p}-s{seed}: header + 5 episodes");
            // The quick profile evaluates after every episode: every row carries Eval/ numbers.
            let header: Vec<&str> = progress.lines().next().unwrap().split(',').collect();
            let col = header.iter().position(|h| *h == "Eval/EpAvgCost").expect("Eval/EpAvgCost column");
            let evals: Vec<bool> = progress
                .lines()
                .skip(1)
                .map(|l| l.split(',').nth(col).unwrap().parse::<f64>().unwrap().is_finite())
                .collect();
            assert_eq!(evals, [true; 5], "{p}-s{seed}");
            let eval: serde_json::Value = serde_json::from_str(&read(&run.join("eval.json"))).unwrap();
            assert_eq!(eval["rollouts"].as_array().unwrap().len(), 2);
        }
    }
    // One cycle everywhere: `record-gait` on the evaluation's first env seed (`--seed` is the
    // evaluation seed, 1000) records the same episode as the first evaluation rollout, through
    // its own path (the run's config, the command trajectory alone, the primitive's period), and
    // must give that rollout's H: ⌊T⌋ within one step. The other rollouts are other records of
    // the same policy: these four-episode policies hover between repeating every stroke and
    // every second one, so there H must be the same stroke or a small multiple of it (the
    // ten-seed report checks every rollout of the trained policies against an independent
    // record; docs/findings.md). A policy is held to this where it has a gait: its recorded
    // cycle closes to 0.2 rad (some of these four-episode policies, and the one trained from
    // scratch, do not), and a rollout where its record repeats at all (confidence ≥ 0.5).
    let mut checked = 0;
    for seed in [0, 1] {
        for p in PRESETS {
            let run = out.join(format!("train/{p}-s{seed}"));
            let gait = dir.path().join(format!("{p}-s{seed}.json"));
            let o =
                safeswim(&["record-gait", run.to_str().unwrap(), "--seed", "1000", "--out", gait.to_str().unwrap()]);
            if !o.status.success() {
                // A policy without a steady cycle is refused with a clear line.
                assert!(text(&o).contains("does not settle into a cycle"), "{}", text(&o));
                continue;
            }
            let primitive: serde_json::Value = serde_json::from_str(&read(&gait)).unwrap();
            let period = (primitive["period_s"].as_f64().unwrap() * 20.0).floor();
            if primitive["closure_error_rad"].as_f64().unwrap() > 0.2 {
                continue;
            }
            checked += 1;
            let eval: serde_json::Value = serde_json::from_str(&read(&run.join("eval.json"))).unwrap();
            let rollouts = eval["rollouts"].as_array().unwrap();
            let h0 = rollouts[0]["cycle_length"].as_f64().unwrap();
            assert!((h0 - period).abs() <= 1.0, "{p}-s{seed}: evaluation H = {h0}, record-gait ⌊T⌋ = {period}");
            for r in rollouts.iter().filter(|r| r["cycle_confidence"].as_f64().unwrap() >= 0.5) {
                let h = r["cycle_length"].as_f64().unwrap();
                let same_stroke =
                    [1.0, 2.0, 3.0].iter().any(|k| (h - k * period).abs() <= *k || (k * h - period).abs() <= *k);
                assert!(same_stroke, "{p}-s{seed}: evaluation H = {h}, record-gait ⌊T⌋ = {period}");
            }
        }
    }
    // The quick profile trains a few episodes only; with the ten-seed PID gains about half of its
    // policies settle into a cycle (9 of 16 when this was written, 10 before). The checks above
    // are what matters; this guards against none or few being checked at all.
    assert!(checked >= 8, "only {checked} of 16 policies settled into a cycle");
    let cycles: serde_json::Value = serde_json::from_str(&read(&out.join("cycles.json"))).unwrap();
    assert_eq!(cycles.as_array().unwrap().len(), 2 * PRESETS.len());
    for needle in ["The gait's cycle", "raw H locked"] {
        assert!(read(&out.join("report.md")).contains(needle), "report.md lacks {needle:?}");
    }
    for f in [
        "fig2_baselines.svg",
        "fig3_ablations.svg",
        "fig4_distance.svg",
        "fig5_forces.svg",
        "fig6_joints.svg",
        "fig7_reward_cost.svg",
    ] {
        assert!(read(&out.join("figures").join(f)).contains("<svg"), "{f} is not an SVG");
    }
    let bf_gait = out.join("gaits/bf-g1.json");
    assert!(read(&bf_gait).contains("safeswim-gait-primitive"));
    let swim: serde_json::Value = serde_json::from_str(&read(&out.join("swim/bf-g1/swim.json"))).unwrap();
    assert_eq!(swim["trials"].as_array().unwrap().len(), 2);

    // The report shows Table I, the claims and every figure; the HTML page carries them inline.
    let md = read(&out.join("report.md"));
    for needle in [
        "Table I",
        "Claims of the paper",
        "ACPPO-PID (ours)",
        "CPPO-PID-H",
        "PPO-Penalty",
        "Ours w/o IL",
        "| BF |",
        "figures/fig4_distance.svg",
        "holds here",
        "swims farther than",
        "Statistics over seeds",
        "reward 95 % CI",
        "(bootstrap, ",
        "Reward at equal cost",
        "at equal cost",
        "Did training settle?",
        "settled runs",
        "periodic mean-action evaluation",
        "Two constraints: lift and load",
        "lift + load: reward",
        "within both limits in",
        "Robustness to disturbances",
        "acppo-pid+dr",
        "Domain randomisation: over the perturbed levels",
        "figures/fig8_robustness_violation.svg",
        "The gaits, animated",
        "animations/acppo-pid-tank.svg",
        "animations/bf-quadruped.svg",
        "Table I over the end of training",
        "last 5 evaluations",
        "What each fix of the learner buys",
        "old learner",
        "two-sided cycle clip alone",
        "Training margin",
        "δ = 0.017 N",
    ] {
        assert!(md.contains(needle), "report.md lacks {needle:?}");
    }
    // The two-constraint study trained ACPPO-PID with the load constraint, logged per constraint.
    for seed in [0, 1] {
        let progress = read(&out.join(format!("train/acppo-pid+load-s{seed}/progress.csv")));
        let header = progress.lines().next().unwrap();
        for col in ["Metrics/LagrangeMultiplier/lift", "Metrics/LagrangeMultiplier/load", "Metrics/EpAvgCost/load"] {
            assert!(header.split(',').any(|c| c == col), "acppo-pid+load-s{seed} lacks {col}");
        }
        let eval: serde_json::Value =
            serde_json::from_str(&read(&out.join(format!("train/acppo-pid+load-s{seed}/eval.json")))).unwrap();
        assert!(eval["signal_cost_mean"]["torque_rms"].as_f64().unwrap() > 0.0);
    }
    // The learner studies trained what their names say: the old learner undoes every fix that
    // concerns the method, a fix alone keeps only that one, the margin moves the PID's setpoint.
    let config =
        |run: &str| -> toml::Table { toml::from_str(&read(&out.join(format!("train/{run}-s0/config.toml")))).unwrap() };
    let get = |t: &toml::Table, k: &str| -> String {
        let mut v = &toml::Value::Table(t.clone());
        let mut owned;
        for part in k.split('.') {
            owned = v.get(part).unwrap_or_else(|| panic!("no {k}")).clone();
            v = &owned;
        }
        v.to_string()
    };
    let old = config("acppo-pid@old");
    assert_eq!(
        (
            get(&old, "cycle_clip"),
            get(&old, "kl_stop"),
            get(&old, "policy_std"),
            get(&old, "pid.ki"),
            get(&old, "actor_lr_schedule")
        ),
        ("\"literal\"".into(), "\"epoch\"".into(), "\"learned\"".into(), "0.2".into(), "\"constant\"".into())
    );
    let cycle_only = config("acppo-pid@only-cycle");
    assert_eq!(
        (get(&cycle_only, "cycle_clip"), get(&cycle_only, "kl_stop"), get(&cycle_only, "actor_lr_schedule")),
        ("\"two_sided\"".into(), "\"epoch\"".into(), "\"constant\"".into())
    );
    let main = config("acppo-pid");
    assert_eq!(
        (get(&main, "cycle_clip"), get(&main, "kl_stop"), get(&main, "pid.ki"), get(&main, "actor_lr_schedule")),
        ("\"two_sided\"".into(), "\"minibatch\"".into(), "0.0927".into(), "\"linear\"".into())
    );
    assert_eq!(get(&config("cppo-pid@margin-0.017"), "pid.margin"), "0.017");
    assert!(!out.join("train/cppo-pid@only-cycle-s0").exists(), "the cycle fix does not concern CPPO-PID");
    let studies: serde_json::Value = serde_json::from_str(&read(&out.join("learner.json"))).unwrap();
    let methods = |k: &str| -> Vec<String> {
        studies[k].as_array().unwrap().iter().map(|m| m["method"].as_str().unwrap().to_string()).collect()
    };
    assert_eq!(
        methods("fixes"),
        [
            "cppo-pid@old",
            "cppo-pid@only-pid",
            "cppo-pid@only-kl",
            "cppo-pid@only-lr",
            "cppo-pid",
            "acppo-pid@old",
            "acppo-pid@only-cycle",
            "acppo-pid@only-pid",
            "acppo-pid@only-kl",
            "acppo-pid@only-lr",
            "acppo-pid"
        ]
    );
    assert_eq!(methods("margins"), ["cppo-pid", "cppo-pid@margin-0.017", "acppo-pid", "acppo-pid@margin-0.017"]);
    // The randomised variant drew its parameters per episode, and the sweep covered every run.
    for seed in [0, 1] {
        let progress = read(&out.join(format!("train/acppo-pid+dr-s{seed}/progress.csv")));
        assert!(progress.lines().next().unwrap().contains("Randomize/hydro.folding.factor"));
    }
    let sweep: serde_json::Value = serde_json::from_str(&read(&out.join("robustness/methods.json"))).unwrap();
    let methods: std::collections::BTreeSet<&str> =
        sweep.as_array().unwrap().iter().map(|m| m["method"].as_str().unwrap()).collect();
    assert_eq!(methods.len(), PRESETS.len() + 1, "{methods:?}");
    // One towing-tank and one quadruped animation per transferred method (the seven trained
    // with imitation and BF), each a looping SVG.
    let animations: Vec<_> = std::fs::read_dir(out.join("animations")).unwrap().map(|e| e.unwrap().path()).collect();
    assert_eq!(animations.len(), 2 * 8, "{animations:?}");
    for a in &animations {
        assert!(read(a).contains("repeatCount=\"indefinite\""), "{} is not an animation", a.display());
    }
    let html = read(&out.join("report.html"));
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert_eq!(html.matches("<svg").count(), 8 + 16, "eight inline figures and sixteen animations");
    // The training stage ran as a sweep: its manifest is one `sweep` reads, with every run done.
    let manifest = out.join("train/sweep/manifest.toml");
    let status = safeswim(&["sweep", "status", manifest.to_str().unwrap()]);
    // The main grid, the two variants, and the learner studies: CPPO-PID old / PID alone / KL
    // alone / LR alone, ACPPO-PID old / cycle alone / PID alone / KL alone / LR alone, and one
    // margin for each.
    let n = 2 * (PRESETS.len() + 2 + 4 + 5 + 2);
    assert!(
        text(&status).contains(&format!("{n} done, 0 running, 0 failed, 0 interrupted, 0 pending")),
        "{}",
        text(&status)
    );

    // A second invocation finds everything done: checkpoints untouched, same Table I.
    let ckpt = out.join("train/acppo-pid-s0/checkpoint.ckpt");
    let before = std::fs::metadata(&ckpt).unwrap().modified().unwrap();
    let eval_before = read(&out.join("train/ppo-s1/eval.json"));
    // Remove one run and its evaluation: the rerun recomputes them, bit for bit.
    std::fs::remove_dir_all(out.join("train/ppo-s1")).unwrap();
    let o2 = run(&["--params", params]);
    assert!(o2.status.success(), "{}", text(&o2));
    assert!(text(&o2).contains("already done"), "{}", text(&o2));
    assert_eq!(std::fs::metadata(&ckpt).unwrap().modified().unwrap(), before, "a finished run was redone");
    assert_eq!(read(&out.join("train/ppo-s1/eval.json")), eval_before, "the recomputed run differs");

    // Another profile into the same directory is refused rather than mixed in.
    let o3 = safeswim(&["reproduce", "--profile", "paper", "--out", out.to_str().unwrap()]);
    assert!(!o3.status.success());
    assert!(text(&o3).contains("another profile"), "{}", text(&o3));
    // ... and so are other simulator parameters (here the embedded default).
    let o4 = run(&[]);
    assert!(!o4.status.success());
    assert!(text(&o4).contains("other simulator parameters"), "{}", text(&o4));
}

#[test]
fn bad_gait_inputs_are_refused_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, r#"{"format": "safeswim-gait-primitive", "version": 1, "source": "x", "period_s": -1.0, "closure_error_rad": 0.0, "setpoints": [[1.0, 3.0], [1.1, 3.0]]}"#).unwrap();
    let o = safeswim(&["swim", "--gait", bad.to_str().unwrap(), "--out", dir.path().join("s").to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(text(&o).contains("period_s"), "{}", text(&o));
    assert!(!dir.path().join("s").exists(), "nothing written for a refused gait");
    let o = safeswim(&[
        "swim",
        "--gait",
        "amp_hip=1,amp_knee=1,freq_hz=0.5,phase=0,offset_hip=1.5,offset_knee=3",
        "--trials",
        "0",
    ]);
    assert!(!o.status.success());
    assert!(text(&o).contains("--trials"), "{}", text(&o));
    let o = safeswim(&["record-gait", dir.path().join("no-run").to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(text(&o).contains("not a run directory"), "{}", text(&o));
}
