//! `safeswim robustness` end to end on small trained runs: the unperturbed level is exactly the
//! run's own evaluation, perturbations move the numbers the way physics says, and a malformed
//! spec is refused before anything is evaluated or written.

mod common;

use common::{bin, ok, text, with_sets, Fixture};
use std::path::Path;

/// Two presets trained for three short episodes each.
fn fixture() -> Fixture {
    let f = Fixture::new(60);
    let root = &f.root;
    let params = root.join("short.toml");
    for algo in ["ppo", "acppo-pid"] {
        let mut c = bin();
        c.args(["train", "--algo", algo, "--seed", "1", "--episodes", "3", "--no-progress", "--params"])
            .arg(&params)
            .arg("--demos")
            .arg(root.join("bf/demonstrations.json"))
            .arg("--il")
            .arg(root.join("il/model.ckpt"))
            .arg("--out")
            .arg(root.join(algo));
        ok(with_sets(&mut c));
    }
    f
}

fn robustness(f: &Fixture, spec: &str, out: &Path) -> std::process::Output {
    let path = f.root.join("spec.toml");
    std::fs::write(&path, spec).unwrap();
    bin()
        .args(["robustness", "--no-progress", "--spec"])
        .arg(&path)
        .arg("--out")
        .arg(out)
        .arg(f.root.join("ppo"))
        .arg(f.root.join("acppo-pid"))
        .output()
        .unwrap()
}

const SPEC: &str = r#"
rollouts = 2
seed = 11
[[axis]]
name = "head current"
kind = "current"
levels = [0.0, -0.04]
[[axis]]
name = "observation delay"
kind = "observation_delay"
levels = [0, 3]
[[axis]]
name = "servo torque derating"
kind = "knob"
key = "servo.stall_torque_scale"
levels = [1.0, 0.7]
"#;

#[test]
fn the_sweep_starts_at_the_runs_own_evaluation_and_feels_the_perturbations() {
    let f = fixture();
    let out = f.root.join("rob");
    let o = robustness(&f, SPEC, &out);
    assert!(o.status.success(), "{}", text(&o));
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("robustness.json")).unwrap()).unwrap();
    let methods = r["methods"].as_array().unwrap();
    assert_eq!(methods.len(), 3 * 2 * 2, "axes × levels × methods");
    for m in methods {
        let v = m["violation_rate"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&v));
        assert!(m["cvar90_cost"].as_f64().unwrap() >= m["mean_cost"].as_f64().unwrap() - 1e-12);
    }
    // The unperturbed level is the run's plain evaluation with the same seed, bit for bit.
    ok(bin().args(["eval", "--rollouts", "2", "--seed", "11"]).arg(f.root.join("ppo")));
    let eval: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(f.root.join("ppo/eval.json")).unwrap()).unwrap();
    let want: Vec<f64> =
        eval["rollouts"].as_array().unwrap().iter().map(|x| x["episode_reward"].as_f64().unwrap()).collect();
    let runs = r["runs"].as_array().unwrap();
    let level = |axis: &str, level: f64| {
        runs.iter()
            .find(|x| {
                x["axis"] == axis && x["level"].as_f64() == Some(level) && x["run"].as_str().unwrap().ends_with("ppo")
            })
            .unwrap()["rewards"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect::<Vec<f64>>()
    };
    for axis in ["head current", "observation delay"] {
        assert_eq!(level(axis, 0.0), want, "{axis} at its reference level");
    }
    // A head current drags the limb back: less thrust, less reward, on every rollout.
    let (calm, head) = (level("head current", 0.0), level("head current", -0.04));
    assert!(head.iter().zip(&calm).all(|(h, c)| h < c), "{head:?} vs {calm:?}");
    assert_ne!(level("observation delay", 3.0), want);
    for file in ["robustness.md", "robustness.html", "robustness_violation.svg", "robustness_reward.svg"] {
        assert!(out.join(file).exists(), "{file}");
    }
}

#[test]
fn a_malformed_spec_is_refused_and_writes_nothing() {
    let f = fixture();
    let out = f.root.join("never");
    for (spec, needle) in [
        ("rollouts = 2\nseed = 1\n[[axis]]\nname = \"x\"\nkind = \"gravity\"\nlevels = [1.0]\n", "malformed robustness spec"),
        ("rollouts = 2\nseed = 1\n[[axis]]\nname = \"x\"\nkind = \"current\"\nlevels = []\n", "at least one level"),
        ("rollouts = 2\nseed = 1\n[[axis]]\nname = \"x\"\nkind = \"action_delay\"\nlevels = [1.5]\n", "whole numbers"),
        ("rollouts = 2\nseed = 1\n[[axis]]\nname = \"x\"\nkind = \"knob\"\nlevels = [1.0]\n", "needs `key`"),
        ("rollouts = 2\nseed = 1\n[[axis]]\nname = \"x\"\nkind = \"knob\"\nkey = \"hydro.nope\"\nlevels = [1.0]\n", "fittable keys"),
        ("rollouts = 0\nseed = 1\n[[axis]]\nname = \"x\"\nkind = \"current\"\nlevels = [0.0]\n", "at least 1"),
        ("rollouts = 2\nseed = 1\n[[axis]]\nname = \"x\"\nkind = \"knob\"\nkey = \"hydro.folding.factor\"\nlevels = [0.3, 7.0]\n", "folding.factor"),
    ] {
        let o = robustness(&f, spec, &out);
        assert!(!o.status.success(), "accepted:\n{spec}");
        assert!(text(&o).contains(needle), "expected {needle:?} in:\n{}", text(&o));
        assert!(!out.exists(), "a refused sweep wrote {}", out.display());
    }
}
