//! The report's figures: learning curves with 95 % bootstrap bands over seeds (Fig. 2, 3), quadruped distances (Fig. 4), force
//! statistics (Fig. 5) and joint trajectories over one cycle (Fig. 6).
//!
//! Each method keeps one colour in every figure ([`method_colors`]); a figure whose series would
//! outnumber the palette fails instead of repeating a colour.

use super::summary::{label, Results};
use super::Layout;
use crate::error::{Context, Result};
use crate::plot::{
    method_colors, write_band_panels, write_bar_panels, write_panels, write_scatter, BandPanel, BandSeries, BarPanel,
    BarSeries, Panel, Series,
};
use crate::run_dir::RunDir;
use plotters::style::RGBColor;
use safeswim_core::stats::{self, Aggregate, BootstrapConfig};
use safeswim_learn::preset::Preset;

const BASELINES: [&str; 5] = ["ppo", "ppo-penalty", "cppo-pid", "cppo-pid-h", "acppo-pid"];
const ABLATIONS: [&str; 4] = ["acppo-pid", "acppo-pid-no-cycle", "acppo-pid-no-asym", "acppo-pid-no-il"];

/// Centred moving average over `w` points (shorter at the ends).
fn smooth(x: &[f64], w: usize) -> Vec<f64> {
    let h = w / 2;
    (0..x.len())
        .map(|i| {
            let (a, b) = (i.saturating_sub(h), (i + h + 1).min(x.len()));
            x[a..b].iter().sum::<f64>() / (b - a) as f64
        })
        .collect()
}

/// Resamples per point of a learning curve's confidence band (fewer than the report's tables:
/// a curve has hundreds of points).
const CURVE_BOOTSTRAP: BootstrapConfig = BootstrapConfig { reps: 1000, confidence: 0.95, seed: 0 };

/// A band series' points: (episode, mean, CI low, CI high).
type BandPoints = Vec<(f64, f64, f64, f64)>;

/// For each of `columns`, per episode, the mean over seeds of that progress column and its
/// 95 % bootstrap confidence interval over seeds (seeds that ran shorter drop out); each seed's
/// log is read once. Training columns are smoothed by a moving average first; `Eval/…` columns
/// keep only the rows with an evaluation (the others are NaN) and are not smoothed.
fn curves(r: &Results, l: &Layout, method: &str, columns: &[&str]) -> Result<Vec<BandPoints>> {
    let preset: Preset = method.parse().map_err(|e| crate::error::invalid!("{e}"))?;
    let mut logs = Vec::new();
    for &seed in &r.profile.train.seeds {
        let dir = RunDir::at(&l.run(preset, seed));
        logs.push(dir.read_progress(r.profile.train.episodes as usize)?);
    }
    let mut out = Vec::new();
    for &column in columns {
        let w = if column.starts_with("Eval/") { 1 } else { (r.profile.train.episodes as usize / 40).max(1) };
        let per_seed: Vec<Vec<f64>> =
            logs.iter().map(|log| smooth(&log.column(column).unwrap_or_default(), w)).collect();
        let n = per_seed.iter().map(Vec::len).max().unwrap_or(0);
        let mut points = Vec::new();
        for i in 0..n {
            let v: Vec<f64> = per_seed.iter().filter_map(|s| s.get(i).copied()).filter(|x| x.is_finite()).collect();
            if v.is_empty() {
                continue;
            }
            let ci = stats::bootstrap_ci(&[v.as_slice()], Aggregate::Mean, &CURVE_BOOTSTRAP)?;
            points.push((i as f64, ci.point, ci.lo, ci.hi));
        }
        out.push(points);
    }
    Ok(out)
}

/// The progress columns of a learning figure's three panels, in panel order.
const LEARNING_COLUMNS: [&str; 3] = ["Metrics/EpRet", "Metrics/EpAvgCost", "Eval/EpAvgCost"];

fn learning_figure(r: &Results, l: &Layout, methods: &[&str], file: &str, title: &str) -> Result<()> {
    let panels = learning_panels(r, methods, title, |m| curves(r, l, m, &LEARNING_COLUMNS))?;
    write_band_panels(&l.figures().join(file), "episode", &panels)
}

/// The panels of a learning figure over those of `methods` that ran, with `curves` giving a
/// method's band points per column of [`LEARNING_COLUMNS`].
fn learning_panels(
    r: &Results,
    methods: &[&str],
    title: &str,
    mut curves: impl FnMut(&str) -> Result<Vec<BandPoints>>,
) -> Result<Vec<BandPanel>> {
    let ran: Vec<&str> = methods.iter().copied().filter(|m| r.method(m).is_some()).collect();
    let colors = method_colors(&ran)?;
    let (mut reward, mut cost, mut eval_cost) = (Vec::new(), Vec::new(), Vec::new());
    for (m, &color) in ran.iter().zip(&colors) {
        let mut c = curves(m)?.into_iter();
        let mut series = || BandSeries { label: label(m).into(), color, points: c.next().unwrap_or_default() };
        reward.push(series());
        cost.push(series());
        eval_cost.push(series());
    }
    Ok(vec![
        BandPanel {
            title: format!("{title}: episode reward"),
            y_label: "Σ r".into(),
            series: reward,
            references: vec![],
        },
        BandPanel {
            title: format!("{title}: average cost per step"),
            y_label: "N".into(),
            series: cost,
            references: vec![("cost limit d".into(), r.cost_limit)],
        },
        BandPanel {
            title: format!("{title}: average cost of the periodic mean-action evaluation"),
            y_label: "N".into(),
            series: eval_cost,
            references: vec![("cost limit d".into(), r.cost_limit)],
        },
    ])
}

/// Methods with swim results, in the order of the report's Table I.
fn swum(r: &Results) -> Vec<String> {
    let mut v: Vec<String> = Vec::new();
    for g in &r.gaits {
        if g.swim.is_some() && !v.contains(&g.method) {
            v.push(g.method.clone());
        }
    }
    v
}

fn distance_figure(r: &Results, l: &Layout) -> Result<()> {
    write_bar_panels(&l.figures().join("fig4_distance.svg"), &[distance_panel(r)?])
}

/// The legend swatch of a gait rank in Fig. 4, whose bars take their method's colour.
const GAIT_SWATCH: RGBColor = RGBColor(64, 64, 64);

/// The fill opacity of gait `k` of `n` in Fig. 4: the first gait darkest, the last lightest.
fn gait_opacity(k: usize, n: usize) -> f64 {
    0.9 - 0.6 * (k - 1) as f64 / n.saturating_sub(1).max(1) as f64
}

/// Fig. 4's panel: a group of bars per method in its colour, a bar per gait rank, lighter as
/// the rank falls (rank also orders the bars within a group, so any number of gaits reads).
fn distance_panel(r: &Results) -> Result<BarPanel> {
    let methods = swum(r);
    let per_method = r.profile.swim.gaits_per_method;
    let colors = method_colors(&methods).context("Fig. 4: a colour per method")?;
    let series = (1..=per_method)
        .map(|k| BarSeries {
            label: format!("gait {k}"),
            color: GAIT_SWATCH,
            bar_colors: colors.clone(),
            opacity: gait_opacity(k, per_method),
            values: methods
                .iter()
                .map(|m| {
                    r.gaits_of(m)
                        .find(|g| g.index == k)
                        .and_then(|g| g.swim.as_ref())
                        .map(|s| (s.distance()[0], s.distance()[1]))
                })
                .collect(),
        })
        .collect();
    Ok(BarPanel {
        title: format!("Distance travelled in {} s", r.profile.swim.seconds),
        y_label: "m".into(),
        categories: methods.iter().map(|m| label(m).to_string()).collect(),
        series,
    })
}

fn force_figure(r: &Results, l: &Layout) -> Result<()> {
    write_bar_panels(&l.figures().join("fig5_forces.svg"), &force_panels(r)?)
}

/// Fig. 5's panels: per method, its farthest-swimming gait's mean Fx, mean Fz and Fz variance,
/// a bar in the method's colour (the category names it, so no legend).
fn force_panels(r: &Results) -> Result<Vec<BarPanel>> {
    let methods = swum(r);
    let best: Vec<Option<&crate::swim::SwimReport>> =
        methods.iter().map(|m| r.best_gait(m).and_then(|g| g.swim.as_ref())).collect();
    let categories: Vec<String> = methods.iter().map(|m| label(m).to_string()).collect();
    let colors = method_colors(&methods).context("Fig. 5: a colour per method")?;
    let panel = |title: &str, unit: &str, f: &dyn Fn(&crate::swim::SwimReport) -> [f64; 2]| BarPanel {
        title: title.into(),
        y_label: unit.into(),
        categories: categories.clone(),
        series: vec![BarSeries {
            label: String::new(),
            color: GAIT_SWATCH,
            bar_colors: colors.clone(),
            opacity: 0.85,
            values: best.iter().map(|s| s.map(|s| (f(s)[0], f(s)[1]))).collect(),
        }],
    };
    Ok(vec![
        panel("Mean thrust Fx", "N", &|s| s.mean_fx()),
        panel("Mean lift Fz", "N", &|s| s.mean_fz()),
        panel("Lift variance", "N²", &|s| s.fz_variance()),
    ])
}

fn joints_figure(r: &Results, l: &Layout) -> Result<()> {
    write_panels(&l.figures().join("fig6_joints.svg"), "fraction of the cycle", &joint_panels(r)?)
}

/// Fig. 6's hip and knee panels: the first gait of ACPPO-PID, PPO and BF over one cycle.
fn joint_panels(r: &Results) -> Result<Vec<Panel>> {
    let gaits: Vec<(&str, &super::summary::GaitEntry)> = ["acppo-pid", "ppo", "bf"]
        .into_iter()
        .filter_map(|m| r.gaits_of(m).find(|g| g.index == 1).map(|g| (m, g)))
        .collect();
    let colors = method_colors(&gaits.iter().map(|(m, _)| *m).collect::<Vec<_>>())?;
    let mut hip = Vec::new();
    let mut knee = Vec::new();
    for (&(m, g), &color) in gaits.iter().zip(&colors) {
        let n = 200;
        let pts: Vec<(f64, safeswim_core::JointPair)> = (0..=n)
            .map(|k| (k as f64 / n as f64, g.primitive.at(k as f64 / n as f64 * g.primitive.period_s)))
            .collect();
        let name = format!("{} ({:.2} s)", label(m), g.primitive.period_s);
        hip.push(Series { label: name.clone(), color, points: pts.iter().map(|(x, q)| (*x, q.hip)).collect() });
        knee.push(Series { label: name, color, points: pts.iter().map(|(x, q)| (*x, q.knee)).collect() });
    }
    Ok(vec![
        Panel { title: "Hip (HFE) command over one cycle".into(), y_label: "rad".into(), series: hip },
        Panel { title: "Knee (KFE) command over one cycle".into(), y_label: "rad".into(), series: knee },
    ])
}

/// Fig. 7: every seed's final evaluation, reward against cost, with the cost limit.
fn reward_cost_figure(r: &Results, l: &Layout) -> Result<()> {
    write_scatter(
        &l.figures().join("fig7_reward_cost.svg"),
        "Reward against cost, every seed",
        "average cost (N)",
        "episode reward",
        &reward_cost_series(r)?,
        Some(("cost limit d", r.cost_limit)),
    )
}

/// Fig. 7's series: per method, each seed's (cost, reward).
fn reward_cost_series(r: &Results) -> Result<Vec<Series>> {
    let colors = method_colors(&r.methods.iter().map(|m| m.method.as_str()).collect::<Vec<_>>())?;
    Ok(r.methods
        .iter()
        .zip(colors)
        .map(|(m, color)| Series {
            label: label(&m.method).into(),
            color,
            points: m.seed_costs().into_iter().zip(m.seed_rewards()).collect(),
        })
        .collect())
}

/// Writes every figure into `figures/`.
pub fn write_all(r: &Results, l: &Layout) -> Result<()> {
    reward_cost_figure(r, l)?;
    learning_figure(r, l, &BASELINES, "fig2_baselines.svg", "Baselines")?;
    learning_figure(r, l, &ABLATIONS, "fig3_ablations.svg", "Ablations")?;
    distance_figure(r, l)?;
    force_figure(r, l)?;
    joints_figure(r, l)?;
    if let Some(rb) = &r.robustness {
        let (violation, reward) =
            (l.figures().join("fig8_robustness_violation.svg"), l.figures().join("fig9_robustness_reward.svg"));
        crate::robustness::write_curves(&violation, &reward, &rb.spec, &rb.methods)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::profile::{Profile, QUICK_TOML};
    use super::super::robust::{RobustnessResult, RANDOMIZED};
    use super::super::summary::{GaitEntry, MethodEval};
    use super::*;
    use crate::method::Method;
    use crate::plot::method_color;
    use crate::robustness::{MethodLevel, Spec};
    use crate::swim::SwimReport;
    use safeswim_core::primitive::{Coordination, GaitPrimitive};
    use safeswim_core::JointPair;
    use safeswim_learn::eval::EvalReport;

    #[test]
    fn moving_average_keeps_constants_and_averages_neighbours() {
        assert_eq!(smooth(&[2.0; 5], 3), vec![2.0; 5]);
        assert_eq!(smooth(&[0.0, 3.0, 0.0], 3), vec![1.5, 1.0, 1.5]);
        assert_eq!(smooth(&[1.0, 2.0], 1), vec![1.0, 2.0]);
    }

    /// Every method a report can hold: the learner's presets and BF.
    fn every_method() -> Vec<Method> {
        Preset::ALL.into_iter().map(Method::Trained).chain([Method::Bf]).collect()
    }

    /// A reproduction's results with every method in it: two seeds' evaluations each, every
    /// transferred method's gaits swum, and the robustness sweep over every preset and the
    /// randomised variant.
    fn full_results() -> Results {
        let profile = Profile::from_toml(QUICK_TOML).unwrap();
        let eval = |reward: f64, cost: f64| EvalReport {
            rollouts: Vec::new(),
            reward_mean: reward,
            reward_std: 0.0,
            cost_mean: cost,
            cost_std: 0.0,
            signal_cost_mean: Default::default(),
        };
        let methods: Vec<MethodEval> = every_method()
            .iter()
            .enumerate()
            .map(|(i, m)| MethodEval::new(m.name(), vec![(1, eval(i as f64, 0.2)), (2, eval(i as f64 + 0.5, 0.3))]))
            .collect();
        let setpoints = vec![JointPair { hip: 0.1, knee: -0.2 }, JointPair { hip: 0.3, knee: 0.1 }];
        let gaits = every_method()
            .into_iter()
            .filter(|m| m.transferred())
            .flat_map(|m| (1..=profile.swim.gaits_per_method).map(move |k| (m, k)))
            .map(|(m, k)| GaitEntry {
                method: m.name().to_string(),
                index: k,
                seed: k as u64,
                path: format!("gaits/{m}-{k}.json").into(),
                primitive: GaitPrimitive::new("test", 0.5, 0.0, setpoints.clone()),
                swim: Some(SwimReport {
                    source: "simulator".into(),
                    gait_source: "test".into(),
                    period_s: 0.5,
                    coordination: Coordination::HalfCycle,
                    seconds: profile.swim.seconds,
                    trials: Vec::new(),
                    distance: Some([k as f64, 0.1]),
                    mean_fx: Some([1.0, 0.1]),
                    mean_fz: Some([0.2, 0.1]),
                    fz_variance: Some([0.05, 0.01]),
                }),
            })
            .collect();
        let spec = Spec::embedded().unwrap();
        let names = Preset::ALL.iter().map(|p| p.name().to_string()).chain([RANDOMIZED.to_string()]);
        let levels: Vec<MethodLevel> = names
            .flat_map(|method| {
                spec.axes.iter().flat_map(|a| a.levels.iter().map(|&l| (a.name.clone(), l))).map(
                    move |(axis, level)| MethodLevel {
                        method: method.clone(),
                        axis,
                        level,
                        mean_reward: 1.0,
                        violation_rate: 0.1,
                        mean_cost: 0.2,
                        cvar90_cost: 0.3,
                        rollouts: 1,
                    },
                )
            })
            .collect();
        Results {
            profile,
            cost_limit: 0.25,
            eval_every: 10,
            methods,
            late: Vec::new(),
            gaits,
            settling: Vec::new(),
            cycles: Vec::new(),
            study: None,
            robustness: Some(RobustnessResult { spec, methods: levels }),
            fixes: Vec::new(),
            margins: Vec::new(),
        }
    }

    /// The method a series or category of a figure stands for, by its paper label (Fig. 6 adds
    /// the period in brackets) or its name (the robustness curves).
    fn method_of(label: &str) -> Option<Method> {
        every_method()
            .into_iter()
            .find(|m| label == m.label() || label == m.name() || label.starts_with(&format!("{} (", m.label())))
    }

    /// Per panel of every per-method figure: (figure and panel, [(series, colour)]), each series
    /// a method (or, in the robustness curves, the randomised variant).
    fn per_method_panels(r: &Results) -> Vec<(String, Vec<(String, RGBColor)>)> {
        let mut out = Vec::new();
        let flat = |_: &str| -> Result<Vec<BandPoints>> {
            Ok(vec![vec![(0.0, 1.0, 0.5, 1.5), (1.0, 2.0, 1.5, 2.5)]; LEARNING_COLUMNS.len()])
        };
        for (fig, methods) in [("Fig. 2", &BASELINES[..]), ("Fig. 3", &ABLATIONS[..])] {
            for p in learning_panels(r, methods, fig, flat).unwrap() {
                out.push((p.title, p.series.into_iter().map(|s| (s.label, s.color)).collect()));
            }
        }
        // Bar figures colour a category (a method) per bar; each series is the same methods.
        let bars = |fig: &str, p: BarPanel| {
            p.series
                .iter()
                .map(|s| {
                    assert_eq!(s.bar_colors.len(), p.categories.len(), "{fig} {}: a colour per category", p.title);
                    (
                        format!("{fig} {}, {}", p.title, s.label),
                        p.categories.iter().cloned().zip(s.bar_colors.clone()).collect(),
                    )
                })
                .collect::<Vec<_>>()
        };
        out.extend(bars("Fig. 4", distance_panel(r).unwrap()));
        for p in force_panels(r).unwrap() {
            out.extend(bars("Fig. 5", p));
        }
        for p in joint_panels(r).unwrap() {
            out.push((format!("Fig. 6 {}", p.title), p.series.into_iter().map(|s| (s.label, s.color)).collect()));
        }
        out.push(("Fig. 7".into(), reward_cost_series(r).unwrap().into_iter().map(|s| (s.label, s.color)).collect()));
        let rb = r.robustness.as_ref().unwrap();
        for (fig, metric) in
            [("Fig. 8", (|m: &MethodLevel| m.violation_rate) as fn(&MethodLevel) -> f64), ("Fig. 9", |m| m.mean_reward)]
        {
            for p in crate::robustness::panels(&rb.spec, &rb.methods, metric, "y").unwrap() {
                out.push((format!("{fig} {}", p.title), p.series.into_iter().map(|s| (s.label, s.color)).collect()));
            }
        }
        out
    }

    #[test]
    fn every_per_method_figure_gives_each_method_its_own_colour() {
        let r = full_results();
        let panels = per_method_panels(&r);
        // The report's fullest figures hold every method: Fig. 7 all nine, the robustness
        // curves every preset and the randomised variant.
        let fig7 = &panels.iter().find(|(f, _)| f == "Fig. 7").unwrap().1;
        assert_eq!(fig7.len(), every_method().len());
        assert!(panels.iter().any(|(f, s)| f.starts_with("Fig. 8") && s.len() == Preset::ALL.len() + 1));
        let mut randomized = None;
        for (figure, series) in &panels {
            assert!(series.len() >= 2, "{figure} should compare methods: {series:?}");
            for (i, (a, ca)) in series.iter().enumerate() {
                for (b, cb) in &series[..i] {
                    assert_ne!(ca, cb, "{figure}: {a} and {b} share a colour");
                }
                // The same method has the same colour in every figure of the report.
                match method_of(a) {
                    Some(m) => assert_eq!(*ca, method_color(m), "{figure}: {a}"),
                    None => {
                        assert_eq!(a, RANDOMIZED, "{figure}: {a} is no method");
                        assert_eq!(*randomized.get_or_insert(*ca), *ca, "{figure}: {a} changed colour");
                    }
                }
            }
        }
        // Each method's own colour is one no other method has.
        let all: Vec<RGBColor> = every_method().into_iter().map(method_color).collect();
        for (i, c) in all.iter().enumerate() {
            assert!(!all[..i].contains(c), "{:?} repeats a colour", every_method()[i]);
        }
        assert!(!all.contains(&randomized.unwrap()));
    }

    #[test]
    fn fig4_shades_the_gaits_of_a_method_darkest_first() {
        let r = full_results();
        let p = distance_panel(&r).unwrap();
        let n = r.profile.swim.gaits_per_method;
        assert_eq!(p.series.len(), n);
        assert!(p.series.windows(2).all(|w| w[0].opacity > w[1].opacity));
        assert!(p.series.iter().all(|s| s.opacity > 0.0 && s.opacity <= 1.0));
        assert_eq!((gait_opacity(1, 1), gait_opacity(1, 5)), (0.9, 0.9));
        assert!((gait_opacity(5, 5) - 0.3).abs() < 1e-12);
    }
}
