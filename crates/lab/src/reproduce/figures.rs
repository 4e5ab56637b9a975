//! The report's figures: learning curves with 95 % bootstrap bands over seeds (Fig. 2, 3), quadruped distances (Fig. 4), force
//! statistics (Fig. 5) and joint trajectories over one cycle (Fig. 6).

use super::summary::{label, Results};
use super::Layout;
use crate::error::Result;
use crate::plot::{
    write_band_panels, write_bar_panels, write_panels, write_scatter, BandPanel, BandSeries, BarPanel, BarSeries,
    Panel, Series, PALETTE,
};
use crate::run_dir::RunDir;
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

fn learning_figure(r: &Results, l: &Layout, methods: &[&str], file: &str, title: &str) -> Result<()> {
    let ran: Vec<&str> = methods.iter().copied().filter(|m| r.method(m).is_some()).collect();
    let (mut reward, mut cost, mut eval_cost) = (Vec::new(), Vec::new(), Vec::new());
    for (i, m) in ran.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let mut c = curves(r, l, m, &["Metrics/EpRet", "Metrics/EpAvgCost", "Eval/EpAvgCost"])?.into_iter();
        let mut series = || BandSeries { label: label(m).into(), color, points: c.next().unwrap_or_default() };
        reward.push(series());
        cost.push(series());
        eval_cost.push(series());
    }
    write_band_panels(
        &l.figures().join(file),
        "episode",
        &[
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
        ],
    )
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
    let methods = swum(r);
    let per_method = r.profile.swim.gaits_per_method;
    let series = (1..=per_method)
        .map(|k| BarSeries {
            label: format!("gait {k}"),
            color: PALETTE[(k - 1) % PALETTE.len()],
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
    write_bar_panels(
        &l.figures().join("fig4_distance.svg"),
        &[BarPanel {
            title: format!("Distance travelled in {} s", r.profile.swim.seconds),
            y_label: "m".into(),
            categories: methods.iter().map(|m| label(m).to_string()).collect(),
            series,
        }],
    )
}

fn force_figure(r: &Results, l: &Layout) -> Result<()> {
    let methods = swum(r);
    let best: Vec<_> = methods.iter().filter_map(|m| r.best_gait(m).and_then(|g| g.swim.as_ref())).collect();
    let categories: Vec<String> = methods.iter().map(|m| label(m).to_string()).collect();
    let panel = |title: &str, unit: &str, f: &dyn Fn(&crate::swim::SwimReport) -> [f64; 2], c: usize| BarPanel {
        title: title.into(),
        y_label: unit.into(),
        categories: categories.clone(),
        series: vec![BarSeries {
            label: "best gait".into(),
            color: PALETTE[c],
            values: best.iter().map(|s| Some((f(s)[0], f(s)[1]))).collect(),
        }],
    };
    write_bar_panels(
        &l.figures().join("fig5_forces.svg"),
        &[
            panel("Mean thrust Fx", "N", &|s| s.mean_fx(), 0),
            panel("Mean lift Fz", "N", &|s| s.mean_fz(), 1),
            panel("Lift variance", "N²", &|s| s.fz_variance(), 2),
        ],
    )
}

fn joints_figure(r: &Results, l: &Layout) -> Result<()> {
    let mut hip = Vec::new();
    let mut knee = Vec::new();
    for (i, m) in ["acppo-pid", "ppo", "bf"].iter().enumerate() {
        let Some(g) = r.gaits_of(m).find(|g| g.index == 1) else { continue };
        let n = 200;
        let pts: Vec<(f64, safeswim_core::JointPair)> = (0..=n)
            .map(|k| (k as f64 / n as f64, g.primitive.at(k as f64 / n as f64 * g.primitive.period_s)))
            .collect();
        let color = PALETTE[i % PALETTE.len()];
        let name = format!("{} ({:.2} s)", label(m), g.primitive.period_s);
        hip.push(Series { label: name.clone(), color, points: pts.iter().map(|(x, q)| (*x, q.hip)).collect() });
        knee.push(Series { label: name, color, points: pts.iter().map(|(x, q)| (*x, q.knee)).collect() });
    }
    write_panels(
        &l.figures().join("fig6_joints.svg"),
        "fraction of the cycle",
        &[
            Panel { title: "Hip (HFE) command over one cycle".into(), y_label: "rad".into(), series: hip },
            Panel { title: "Knee (KFE) command over one cycle".into(), y_label: "rad".into(), series: knee },
        ],
    )
}

/// Fig. 7: every seed's final evaluation, reward against cost, with the cost limit.
fn reward_cost_figure(r: &Results, l: &Layout) -> Result<()> {
    let series: Vec<Series> = r
        .methods
        .iter()
        .enumerate()
        .map(|(i, m)| Series {
            label: label(&m.method).into(),
            color: PALETTE[i % PALETTE.len()],
            points: m.seed_costs().into_iter().zip(m.seed_rewards()).collect(),
        })
        .collect();
    write_scatter(
        &l.figures().join("fig7_reward_cost.svg"),
        "Reward against cost, every seed",
        "average cost (N)",
        "episode reward",
        &series,
        Some(("cost limit d", r.cost_limit)),
    )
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
    use super::smooth;

    #[test]
    fn moving_average_keeps_constants_and_averages_neighbours() {
        assert_eq!(smooth(&[2.0; 5], 3), vec![2.0; 5]);
        assert_eq!(smooth(&[0.0, 3.0, 0.0], 3), vec![1.5, 1.0, 1.5]);
        assert_eq!(smooth(&[1.0, 2.0], 1), vec![1.0, 2.0]);
    }
}
