//! What a reproduction found, and the report document built from it.

use super::profile::Profile;
use super::settle::{self, Settling};
use super::Timings;
use crate::method::Method;
use crate::report::{Block, Document};
use crate::swim::SwimReport;
use safeswim_core::primitive::GaitPrimitive;
use safeswim_core::stats::{self, Aggregate, BootstrapConfig, ConfidenceInterval};
use safeswim_learn::eval::{mean_std, EvalReport};
use std::path::PathBuf;

/// Evaluation of one method: every seed's report, pooled over seeds × rollouts.
#[derive(Debug, Clone)]
pub struct MethodEval {
    /// Preset name, or `bf`.
    pub method: String,
    /// (seed, evaluation) per trained model.
    pub runs: Vec<(u64, EvalReport)>,
    /// Episode reward, mean and sample std over seeds × rollouts.
    pub reward: [f64; 2],
    /// Average cost, mean and sample std over seeds × rollouts.
    pub cost: [f64; 2],
}

impl MethodEval {
    /// Pools the rollouts of every seed.
    pub fn new(method: &str, runs: Vec<(u64, EvalReport)>) -> Self {
        let all = || runs.iter().flat_map(|(_, r)| r.rollouts.iter());
        let (rm, rs) = mean_std(&all().map(|r| r.episode_reward).collect::<Vec<_>>());
        let (cm, cs) = mean_std(&all().map(|r| r.average_cost).collect::<Vec<_>>());
        MethodEval { method: method.to_string(), reward: [rm, rs], cost: [cm, cs], runs }
    }

    /// Each seed's mean episode reward over its rollouts: the unit of comparison between methods
    /// (rollouts of one model are near-duplicates under the mean action).
    pub fn seed_rewards(&self) -> Vec<f64> {
        self.runs.iter().map(|(_, r)| r.reward_mean).collect()
    }

    /// Each seed's mean average cost over its rollouts.
    pub fn seed_costs(&self) -> Vec<f64> {
        self.runs.iter().map(|(_, r)| r.cost_mean).collect()
    }

    /// Each seed's reward moved along a reward–cost slope `beta` (reward per N) to the cost
    /// `d`: `r_i + β(d − c_i)`, the seed's reward had it ended at the cost limit.
    pub fn rewards_at_cost(&self, beta: f64, d: f64) -> Vec<f64> {
        self.runs.iter().map(|(_, r)| r.reward_mean + beta * (d - r.cost_mean)).collect()
    }

    /// Seeds, best evaluation reward first (ties: lower seed first).
    pub fn seeds_by_reward(&self) -> Vec<u64> {
        let mut v: Vec<(u64, f64)> = self.runs.iter().map(|(s, r)| (*s, r.reward_mean)).collect();
        v.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        // BF has one "seed" but two gaits: rank 1 and rank 2 of the search.
        if self.method == "bf" {
            return vec![1, 2];
        }
        v.into_iter().map(|(s, _)| s).collect()
    }
}

/// One transferred gait and its trials.
#[derive(Debug, Clone)]
pub struct GaitEntry {
    /// Method it came from.
    pub method: String,
    /// 1-based gait number within the method.
    pub index: usize,
    /// Training seed (BF: search rank).
    pub seed: u64,
    /// Primitive file.
    pub path: PathBuf,
    /// The primitive.
    pub primitive: GaitPrimitive,
    /// Free-swimming trials.
    pub swim: Option<SwimReport>,
}

/// Everything the report shows.
pub struct Results {
    /// The profile that ran.
    pub profile: Profile,
    /// Cost limit d of the runs.
    pub cost_limit: f64,
    /// Episodes between the runs' periodic mean-action evaluations.
    pub eval_every: u64,
    /// Table I rows (presets in profile order, then BF).
    pub methods: Vec<MethodEval>,
    /// The same methods scored over the end of training (each run's last periodic evaluations;
    /// BF as in `methods`).
    pub late: Vec<MethodEval>,
    /// Transferred gaits.
    pub gaits: Vec<GaitEntry>,
    /// Whether each training run (method, seed) had settled by its end.
    pub settling: Vec<(String, u64, Settling)>,
    /// Every run's cycle against the period of its recorded gait.
    pub cycles: Vec<super::cycles::RunCycles>,
    /// The two-constraint study, when the profile runs it.
    pub study: Option<super::study::StudyResult>,
    /// The robustness stage, when the profile runs it.
    pub robustness: Option<super::robust::RobustnessResult>,
    /// What each fix of the learner buys (empty without `[fixes]`).
    pub fixes: Vec<super::learner::MethodFigures>,
    /// The training-margin study (empty without `[margin]`).
    pub margins: Vec<super::learner::MethodFigures>,
}

impl Results {
    /// The evaluation of `method`, if it ran.
    pub fn method(&self, method: &str) -> Option<&MethodEval> {
        self.methods.iter().find(|m| m.method == method)
    }

    /// The gaits of `method`.
    pub fn gaits_of<'a>(&'a self, method: &str) -> impl Iterator<Item = &'a GaitEntry> + 'a {
        let method = method.to_string();
        self.gaits.iter().filter(move |g| g.method == method)
    }

    /// The gait of `method` that travelled farthest on average.
    pub fn best_gait(&self, method: &str) -> Option<&GaitEntry> {
        self.gaits_of(method)
            .filter(|g| g.swim.is_some())
            .max_by(|a, b| distance(a).total_cmp(&distance(b)).then(b.index.cmp(&a.index)))
    }

    /// Mean distance over every trial of every gait of `method`.
    pub fn mean_distance(&self, method: &str) -> Option<f64> {
        let d: Vec<f64> = self
            .gaits_of(method)
            .filter_map(|g| g.swim.as_ref())
            .flat_map(|s| s.trials.iter().filter_map(|t| t.distance_m))
            .collect();
        (!d.is_empty()).then(|| d.iter().sum::<f64>() / d.len() as f64)
    }
}

fn distance(g: &GaitEntry) -> f64 {
    g.swim.as_ref().map_or(f64::NEG_INFINITY, |s| s.distance()[0])
}

/// Whether a method's gaits go onto the quadruped ([`Method::transferred`] by name).
pub fn transferred(method: &str) -> bool {
    method.parse::<Method>().map_or(true, Method::transferred)
}

/// The name the paper uses for a method ([`Method::label`] by name; `?` for a name that is no
/// method).
pub fn label(method: &str) -> &'static str {
    method.parse::<Method>().map_or("?", Method::label)
}

/// Where the report's animation of `method`'s first gait is, relative to the report: on the
/// towing tank, or (`quadruped`) its first free-swimming trial.
pub fn animation_file(method: &str, quadruped: bool) -> String {
    format!("animations/{method}-{}.svg", if quadruped { "quadruped" } else { "tank" })
}

/// Order of Table I in the paper; the run without IL, which it does not list, comes last.
fn table_order() -> impl Iterator<Item = &'static str> {
    Method::TABLE_ONE.iter().map(|(m, _)| m.name()).chain(["acppo-pid-no-il"])
}

/// The bootstrap every interval of the report uses: 2000 resamples, 95 %, seed 0.
pub const BOOTSTRAP: BootstrapConfig = BootstrapConfig { reps: 2000, confidence: 0.95, seed: 0 };

/// Mean, IQM and the stratified-bootstrap CI of the mean of per-seed scores, or `None` for an
/// empty sample.
pub fn seed_summary(scores: &[f64]) -> Option<(f64, f64, ConfidenceInterval)> {
    let ci = stats::bootstrap_ci(&[scores], Aggregate::Mean, &BOOTSTRAP).ok()?;
    Some((ci.point, stats::iqm(scores).ok()?, ci))
}

/// The reward–cost slope within methods, pooled over `methods` (analysis of covariance with
/// one intercept per method and a common slope): how much reward a seed earns per newton of
/// extra average cost, against the other seeds of its own method. Returns (slope, its standard
/// error, number of seeds); `None` with fewer than two seeds' worth of spread or no residual
/// degrees of freedom.
pub fn within_method_slope(r: &Results, methods: &[&str]) -> Option<(f64, f64, usize)> {
    let groups: Vec<(Vec<f64>, Vec<f64>)> =
        methods.iter().filter_map(|m| r.method(m)).map(|m| (m.seed_costs(), m.seed_rewards())).collect();
    common_slope(&groups)
}

/// Least-squares slope of y on x with one intercept per group and a common slope, its standard
/// error and the number of points; groups of fewer than two points are left out.
pub fn common_slope(groups: &[(Vec<f64>, Vec<f64>)]) -> Option<(f64, f64, usize)> {
    let (mut sxy, mut sxx, mut syy, mut n, mut used) = (0.0, 0.0, 0.0, 0usize, 0usize);
    for (x, y) in groups.iter().filter(|(x, y)| x.len() >= 2 && x.len() == y.len()) {
        let (xm, ym) = (x.iter().sum::<f64>() / x.len() as f64, y.iter().sum::<f64>() / y.len() as f64);
        for (a, b) in x.iter().zip(y) {
            sxy += (a - xm) * (b - ym);
            sxx += (a - xm) * (a - xm);
            syy += (b - ym) * (b - ym);
        }
        n += x.len();
        used += 1;
    }
    let dof = n.checked_sub(used + 1).filter(|&d| d > 0)?;
    if sxx <= 0.0 {
        return None;
    }
    let beta = sxy / sxx;
    let sse = (syy - beta * sxy).max(0.0);
    Some((beta, (sse / dof as f64 / sxx).sqrt(), n))
}

/// The methods whose seeds set the reward–cost slope: every trained method with IL (the run
/// without IL never leaves the start and BF is one sinusoid).
pub const SLOPE_METHODS: [&str; 7] =
    ["ppo", "ppo-penalty", "cppo-pid", "cppo-pid-h", "acppo-pid", "acppo-pid-no-cycle", "acppo-pid-no-asym"];

fn equal_cost_rows(r: &Results, beta: f64) -> Vec<Vec<String>> {
    table_order()
        .filter(|m| SLOPE_METHODS.contains(m))
        .filter_map(|m| r.method(m))
        .filter_map(|m| {
            let at_d = m.rewards_at_cost(beta, r.cost_limit);
            let (mean, _, ci) = seed_summary(&at_d)?;
            let gap = m.cost[0] - r.cost_limit;
            Some(vec![
                label(&m.method).to_string(),
                format!("{:.3}", m.cost[0]),
                format!("{:+.3}", gap),
                format!("{:.2}", m.reward[0]),
                format!("{mean:.2}"),
                interval(&ci, 2),
            ])
        })
        .collect()
}

/// `[lo, hi]` with `digits` decimals.
pub fn interval(ci: &ConfidenceInterval, digits: usize) -> String {
    format!("[{:.*}, {:.*}]", digits, ci.lo, digits, ci.hi)
}

fn statistics_rows(r: &Results) -> Vec<Vec<String>> {
    table_order()
        .filter_map(|m| r.method(m))
        .filter_map(|m| {
            let (rm, ri, rc) = seed_summary(&m.seed_rewards())?;
            let (cm, cin, cc) = seed_summary(&m.seed_costs())?;
            Some(vec![
                label(&m.method).to_string(),
                m.runs.len().to_string(),
                format!("{rm:.2}"),
                format!("{ri:.2}"),
                interval(&rc, 2),
                format!("{cm:.3}"),
                format!("{cin:.3}"),
                interval(&cc, 3),
            ])
        })
        .collect()
}

fn pm(x: [f64; 2], digits: usize) -> String {
    format!("{:.*} ± {:.*}", digits, x[0], digits, x[1])
}

fn table_one_rows(r: &Results) -> Vec<Vec<String>> {
    table_one_rows_of(&r.methods, r.cost_limit)
}

fn table_one_rows_of(methods: &[MethodEval], cost_limit: f64) -> Vec<Vec<String>> {
    table_order()
        .filter_map(|m| methods.iter().find(|e| e.method == m))
        .map(|m| {
            let paper = super::paper::table_one(&m.method)
                .map(|p| (pm([p[0], p[1]], 2), pm([p[2], p[3]], 3)))
                .unwrap_or(("excluded".into(), "excluded".into()));
            vec![
                label(&m.method).to_string(),
                pm(m.reward, 2),
                pm(m.cost, 3),
                if m.cost[0] <= cost_limit { "yes".into() } else { "no".into() },
                paper.0,
                paper.1,
            ]
        })
        .collect()
}

/// Table I as plain text for the terminal.
pub fn table_one_text(r: &Results) -> String {
    let mut s = format!("Table I (simulation, cost limit d = {}):\n", r.cost_limit);
    s.push_str(&format!("{:<22} {:>18} {:>18} {:>9}\n", "method", "episode reward", "average cost", "feasible"));
    for row in table_one_rows(r) {
        s.push_str(&format!("{:<22} {:>18} {:>18} {:>9}\n", row[0], row[1], row[2], row[3]));
    }
    s
}

fn settling_rows(r: &Results) -> Vec<Vec<String>> {
    let mut rows = Vec::new();
    for preset in &r.profile.train.presets {
        let runs: Vec<_> = r.settling.iter().filter(|(m, _, _)| m == preset).collect();
        let settled = runs.iter().filter(|(_, _, s)| s.settled()).count();
        let unsettled: Vec<String> = runs
            .iter()
            .filter(|(_, _, s)| !s.settled())
            .map(|(_, seed, s)| {
                format!("s{seed}: {:+.3} N, {:+.2} / {:.2}", s.cost_trend, s.lambda_trend, s.lambda_mean)
            })
            .collect();
        rows.push(vec![
            label(preset).to_string(),
            format!("{settled}/{}", runs.len()),
            if unsettled.is_empty() { "—".into() } else { unsettled.join("; ") },
        ]);
    }
    rows
}

/// The learner studies' sections: what each fix buys, and the training margin.
fn learner_blocks(r: &Results, d: &mut Document) {
    let rows = |m: &[super::learner::MethodFigures]| m.iter().map(|f| f.row(r.cost_limit)).collect();
    let k = r.profile.eval.last_evals;
    if !r.fixes.is_empty() {
        d.push(Block::Heading(2, "What each fix of the learner buys".into()));
        d.push(Block::Para(format!(
            "The learner now follows its sources in four places (docs/decisions.md): the cycle loss's trust region \
             (the paper's printed two-sided clip instead of each step's own sign), PID gains sized to the measured \
             plant with conditional integration at λ's cap, the KL stop before every minibatch's step with a fixed \
             exploration σ, and the actor's learning rate decaying linearly to zero over the run (OmniSafe's \
             default). Each row trains the method on the same seeds with the old learner, with one fix \
             alone, or with all of them (the main grid). Reward and cost are mean ± std over seeds, at the final \
             snapshot and over the last {k} evaluations; settled by the rule below; over d: seeds whose cost exceeds \
             d; updates with KL > 0.05: the share of updates whose largest minibatch KL (measured before that \
             minibatch's step) exceeds 0.05, averaged over seeds."
        )));
        d.push(Block::Table { header: super::learner::header(), rows: rows(&r.fixes) });
    }
    if !r.margins.is_empty() {
        d.push(Block::Heading(2, "Training margin".into()));
        d.push(Block::Para(format!(
            "The PID may regulate the cost to d − δ while runs are still judged against d. The rule for δ: the \
             spread s of a settled run's mean-action evaluations (measured by `safeswim pid-plant` with λ held \
             fixed), so that a run held at d − δ shows a single evaluation above d about one time in six. Each row \
             trains the method again on the same seeds with the margin; columns as in the table above, over the \
             final snapshot and the last {k} evaluations."
        )));
        d.push(Block::Table { header: super::learner::header(), rows: rows(&r.margins) });
    }
}

/// The report.
pub fn document(r: &Results, timings: &Timings, claims: &[super::claims::JudgedClaim]) -> Document {
    let p = &r.profile;
    let mut d =
        Document::new(format!("safeswim — reproduction of “Swimming Under Constraints” (profile `{}`)", p.name));
    intro_blocks(r, timings, &mut d);
    claims_blocks(r, claims, &mut d);
    table_one_blocks(r, &mut d);
    statistics_blocks(r, &mut d);
    settling_blocks(r, &mut d);
    cycle_blocks(r, &mut d);
    equal_cost_blocks(r, &mut d);
    training_figures(&mut d);
    learner_blocks(r, &mut d);
    if let Some(st) = &r.study {
        for b in st.blocks() {
            d.push(b);
        }
    }
    if let Some(rb) = &r.robustness {
        for b in rb.blocks() {
            d.push(b);
        }
    }
    quadruped_blocks(r, &mut d);
    animation_blocks(r, &mut d);
    reading_blocks(&mut d);
    wall_time_blocks(timings, &mut d);
    d
}

/// The overview: what ran, at what budget, and a warning on the `quick` profile.
fn intro_blocks(r: &Results, timings: &Timings, d: &mut Document) {
    let p = &r.profile;
    d.push(Block::Para(format!(
        "Everything below was produced in simulation by `safeswim reproduce --profile {}`: a brute-force search over \
         {} sinusoids, imitation learning on {} demonstrations, {} methods × {} seeds × {} episodes of towing-tank \
         training, {} inference rollouts per model, and {} gait(s) per method × {} free-swimming trials of {} s on the \
         simulated quadruped. Total wall time {:.1} min on {} core(s).",
        p.name,
        p.bf.samples,
        p.bf.demos,
        p.train.presets.len(),
        p.train.seeds.len(),
        p.train.episodes,
        p.eval.rollouts,
        p.swim.gaits_per_method,
        p.swim.trials,
        p.swim.seconds,
        timings.total() / 60.0,
        std::thread::available_parallelism().map_or(1, |n| n.get())
    )));
    if p.name == "quick" {
        d.push(Block::Para(
            "**This is the `quick` profile**: a few-episode smoke run of every stage. Its numbers show that the \
             pipeline works end to end, not what the methods achieve; run `--profile paper` for that."
                .into(),
        ));
    }
}

/// The claims table, each claim with the score it was judged on.
fn claims_blocks(r: &Results, claims: &[super::claims::JudgedClaim], d: &mut Document) {
    let p = &r.profile;
    d.push(Block::Heading(2, "Claims of the paper against this simulation".into()));
    d.push(Block::Para(format!(
        "Each row states a claim of the paper, the paper's figure, what this reproduction measured, and whether the \
         claim holds here. Differences are reported as they came out; the simulator is a reduced-order model of the \
         rigs, not the rigs. Every claim is judged on the paper's protocol, the **final snapshot** (each model \
         evaluated after its last episode); the towing-tank claims are judged once more **over the end of \
         training**, on the mean of each run's last {} periodic mean-action evaluations (every {} episode(s)), \
         which a run that holds its cost at d does not exceed by chance half of the time.",
        p.eval.last_evals, r.eval_every
    )));
    d.push(Block::Table {
        header: ["area", "claim", "judged on", "paper", "simulation", "holds here"]
            .iter()
            .map(|s| s.to_string())
            .collect(),
        rows: claims
            .iter()
            .map(|j| {
                let c = &j.claim;
                vec![
                    c.area.into(),
                    c.claim.clone(),
                    j.judged_on.clone(),
                    c.paper.clone(),
                    c.simulation.clone(),
                    c.verdict.to_string(),
                ]
            })
            .collect(),
    });
}

/// Table I on the final snapshot, and again over the end of training when that was scored.
fn table_one_blocks(r: &Results, d: &mut Document) {
    let p = &r.profile;
    d.push(Block::Heading(2, "Table I — single limb in the towing tank".into()));
    d.push(Block::Para(format!(
        "Undiscounted episode reward (Σ Fx over 360 steps at 20 Hz) and average half-cycle lift cost per step, mean ± \
         std over seeds × rollouts; feasible means average cost ≤ d = {} N. The paper's values are from its rig and are \
         shown for the ordering, not the scale.",
        r.cost_limit
    )));
    d.push(Block::Table {
        header: ["method", "episode reward", "average cost (N)", "feasible", "paper reward", "paper cost"]
            .iter()
            .map(|s| s.to_string())
            .collect(),
        rows: table_one_rows(r),
    });
    if !r.late.is_empty() {
        d.push(Block::Heading(3, "Table I over the end of training".into()));
        d.push(Block::Para(format!(
            "The same methods scored on the mean of each run's last {} periodic mean-action evaluations instead of \
             one final snapshot (mean ± std over seeds × evaluations; BF does not train and keeps its snapshot). \
             Feasible: that mean ≤ d.",
            p.eval.last_evals
        )));
        d.push(Block::Table {
            header: ["method", "episode reward", "average cost (N)", "feasible", "paper reward", "paper cost"]
                .iter()
                .map(|s| s.to_string())
                .collect(),
            rows: table_one_rows_of(&r.late, r.cost_limit),
        });
    }
}

/// Seed-level statistics: mean, IQM and bootstrap interval of each method's scores.
fn statistics_blocks(r: &Results, d: &mut Document) {
    let p = &r.profile;
    d.push(Block::Heading(2, "Statistics over seeds".into()));
    d.push(Block::Para(format!(
        "Each trained model (seed) is one sample: its score is the mean over its {} inference rollouts. Per \
         method: the number of seeds, the mean and the interquartile mean (IQM, the mean of the middle half of the \
         seeds, as scipy's trim_mean(·, 0.25); it equals the mean below 4 seeds) of the seeds' scores, and the 95 % \
         stratified percentile-bootstrap confidence interval of the mean ({} resamples, seed {}), as in Agarwal et \
         al., “Deep RL at the edge of the statistical precipice” (2021). The claims above that compare two methods \
         are judged on the bootstrap interval of the difference of their means: **yes** when it excludes 0 on the \
         claimed side, **no** when it excludes 0 on the other, inconclusive when it contains 0; a claim about the \
         cost limit is judged on the interval of the mean against d. BF is one deterministic sinusoid, one sample, \
         so its interval is a point.",
        p.eval.rollouts, BOOTSTRAP.reps, BOOTSTRAP.seed
    )));
    d.push(Block::Table {
        header: [
            "method",
            "seeds",
            "reward mean",
            "reward IQM",
            "reward 95 % CI",
            "cost mean (N)",
            "cost IQM (N)",
            "cost 95 % CI (N)",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect(),
        rows: statistics_rows(r),
    });
}

/// Whether each method's runs had settled by their end.
fn settling_blocks(r: &Results, d: &mut Document) {
    d.push(Block::Heading(2, "Did training settle?".into()));
    d.push(Block::Para(format!(
        "Table I evaluates each model after its last episode; that says where a method ends only if the run had \
         stopped moving. A run counts as settled when, over its last {} training episodes (fewer in a shorter run), \
         the least-squares trend of the average cost moves it by at most {:.0} % of d and the trend of λ moves it by \
         at most {:.0} % of its mean (or by less than {} in absolute terms). `progress.csv` also carries a \
         mean-action evaluation every few episodes (`Eval/EpRet`, `Eval/EpCost`, `Eval/EpAvgCost`), drawn in the \
         learning curves' third panel.",
        settle::WINDOW,
        100.0 * settle::COST_DRIFT,
        100.0 * settle::LAMBDA_DRIFT,
        settle::LAMBDA_FLOOR
    )));
    d.push(Block::Table {
        header: ["method", "settled runs", "not settled (seed: cost trend, λ trend / mean λ)"]
            .iter()
            .map(|s| s.to_string())
            .collect(),
        rows: settling_rows(r),
    });
}

/// Each method's cycle H against the period of its gait.
fn cycle_blocks(r: &Results, d: &mut Document) {
    let p = &r.profile;
    d.push(Block::Heading(2, "The gait's cycle".into()));
    d.push(Block::Para(
        "The lift cost compares the lift half a cycle apart, so its cycle H must be the gait's own cycle, the \
         one the quadruped transfer plays. Per method: the training episodes; the share whose raw H (the \
         episode's own estimate) and whose accepted H (after the run's tracker) is an integer ratio away from \
         the gait period of the policy at the time (the H of the next periodic mean-action evaluation): a \
         harmonic or subharmonic lock, while a gradual change of stroke is none; the share where the tracker \
         held the earlier H; the periods `record-gait` finds for the final policies; the final evaluation \
         rollouts' H; and how many of those are more than one step from the H their policy's recorded period \
         T gives, ⌊T⌋ (`record-gait` on an env seed of its own)."
            .into(),
    ));
    d.push(Block::Table {
        header: [
            "method",
            "training episodes",
            "raw H locked",
            "accepted H locked",
            "held",
            "gait period (steps)",
            "evaluation H",
            "evaluations off > 1 step",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect(),
        rows: super::cycles::rows(&r.cycles, &p.train.presets),
    });
}

/// The methods compared at equal cost along the within-method reward–cost slope.
fn equal_cost_blocks(r: &Results, d: &mut Document) {
    d.push(Block::Heading(2, "Reward at equal cost".into()));
    match within_method_slope(r, &SLOPE_METHODS) {
        Some((beta, se, n)) => {
            d.push(Block::Para(format!(
                "The methods end at different costs, and reward trades against cost, so raw rewards favour whoever \
                 ends higher. Across the seeds of each method, one more newton of average cost buys {beta:.0} ± \
                 {se:.0} reward (within-method slope, common to all methods: an analysis of covariance over {n} \
                 seeds of {} methods, ± one standard error). Moving each seed's reward along that slope to the cost \
                 limit d = {} N compares the methods at equal cost; far from d (the unconstrained methods) this is \
                 an extrapolation. The claims table compares raw rewards except the row that says \"at equal \
                 cost\".",
                SLOPE_METHODS.len(),
                r.cost_limit
            )));
            d.push(Block::Table {
                header: ["method", "cost (N)", "cost − d (N)", "reward", "reward at d", "reward at d, 95 % CI"]
                    .iter()
                    .map(|s| s.to_string())
                    .collect(),
                rows: equal_cost_rows(r, beta),
            });
        }
        None => d.push(Block::Para(
            "Too few seeds with spread in cost to estimate a reward–cost slope: no equal-cost comparison.".into(),
        )),
    }
}

/// The reward–cost scatter and the learning curves of baselines and ablations.
fn training_figures(d: &mut Document) {
    d.push(Block::Figure {
        file: "figures/fig7_reward_cost.svg".into(),
        caption: "Fig. 7 — final evaluation reward against average cost of every seed of every method; the dashed \
                  grey line is the cost limit d."
            .into(),
    });
    d.push(Block::Figure {
        file: "figures/fig2_baselines.svg".into(),
        caption: "Fig. 2 — learning curves of the baselines: training episode reward, training average cost and the \
                  average cost of the periodic mean-action evaluation; lines are the mean over seeds, bands its 95 % \
                  bootstrap confidence interval; the dashed grey line is the cost limit."
            .into(),
    });
    d.push(Block::Figure {
        file: "figures/fig3_ablations.svg".into(),
        caption: "Fig. 3 — ablations of ACPPO-PID (cycle loss, asymmetric clipping, imitation learning), panels as in \
                  Fig. 2: mean over seeds with its 95 % bootstrap band; dashed grey: cost limit."
            .into(),
    });
}

/// The quadruped trials of every transferred gait, with Figs. 4–6.
fn quadruped_blocks(r: &Results, d: &mut Document) {
    let p = &r.profile;
    d.push(Block::Heading(2, "Quadruped free swimming".into()));
    d.push(Block::Para(format!(
        "Each method's best {} seed(s) by evaluation reward were run once more in inference mode; one steady cycle of \
         the commanded joint trajectory became a gait primitive, played on all four limbs with the diagonal pairs \
         {{P1, P4}} and {{P2, P3}} half a cycle apart. BF contributes the two best sinusoids of the search. Forces are \
         the net propulsor force in the body frame; closure is how far the recorded trajectory was from repeating \
         itself over the chosen cycle (RMS, rad): a large value means the policy had not settled into a cycle.",
        p.swim.gaits_per_method
    )));
    d.push(Block::Table {
        header: [
            "gait",
            "cycle (s)",
            "closure (rad)",
            "distance (m)",
            "mean Fx (N)",
            "mean Fz (N)",
            "Fz var (N²)",
            "pitch (deg)",
            "wall",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect(),
        rows: gait_rows(r),
    });
    d.push(Block::Figure {
        file: "figures/fig4_distance.svg".into(),
        caption: format!(
            "Fig. 4 — distance travelled in {} s, mean ± std over trials, {} gait(s) per method in its colour, the \
             first gait darkest.",
            p.swim.seconds, p.swim.gaits_per_method
        ),
    });
    d.push(Block::Figure {
        file: "figures/fig5_forces.svg".into(),
        caption: "Fig. 5 — net propulsor force of each method's farthest-swimming gait: mean Fx, mean Fz and Fz \
                  variance, mean ± std over trials."
            .into(),
    });
    d.push(Block::Figure {
        file: "figures/fig6_joints.svg".into(),
        caption:
            "Fig. 6 — one cycle of the commanded hip and knee angles (servo coordinates) of ACPPO-PID, PPO and BF."
                .into(),
    });
}

/// One row per gait that swam: its cycle, closure, distance, forces, pitch range and wall contact.
fn gait_rows(r: &Results) -> Vec<Vec<String>> {
    r.gaits
        .iter()
        .filter_map(|g| g.swim.as_ref().map(|s| (g, s)))
        .map(|(g, s)| {
            let pitch = s.trials.iter().fold([f64::INFINITY, f64::NEG_INFINITY], |a, t| {
                let r = t.pitch_range_deg.unwrap_or([f64::NAN; 2]);
                [a[0].min(r[0]), a[1].max(r[1])]
            });
            vec![
                if g.method == "bf" {
                    format!("BF gait {} (search rank {})", g.index, g.seed)
                } else {
                    format!("{} gait {} (seed {})", label(&g.method), g.index, g.seed)
                },
                format!("{:.2}", g.primitive.period_s),
                format!("{:.3}", g.primitive.closure_error_rad),
                pm(s.distance(), 3),
                pm(s.mean_fx(), 3),
                pm(s.mean_fz(), 3),
                format!("{:.4}", s.fz_variance()[0]),
                format!("{:.1} … {:.1}", pitch[0], pitch[1]),
                if s.trials.iter().any(|t| t.wall_contact == Some(true)) { "yes".into() } else { "no".into() },
            ]
        })
        .collect()
}

/// Each method's first gait, animated on the towing tank and on the quadruped.
fn animation_blocks(r: &Results, d: &mut Document) {
    d.push(Block::Heading(2, "The gaits, animated".into()));
    d.push(Block::Para(
        "Each method's first gait (its best seed by evaluation reward; BF: the best sinusoid of the search), played \
         from rest: one cycle on the towing tank (the limb from the side, the web drawn as wide as it is spread, \
         the web's force in red), and its first free-swimming trial on the quadruped (from above, then from the \
         side, with the path of the centre of buoyancy). The animations loop."
            .into(),
    ));
    for m in table_order() {
        if r.gaits_of(m).any(|g| g.index == 1) {
            for (quadruped, what) in [(false, "one cycle on the towing tank"), (true, "its first quadruped trial")] {
                d.push(Block::Figure {
                    file: animation_file(m, quadruped),
                    caption: format!("{} — {what}.", label(m)),
                });
            }
        }
    }
}

/// What the simulation can and cannot say about the paper.
fn reading_blocks(d: &mut Document) {
    d.push(Block::Heading(2, "How to read these results".into()));
    d.push(Block::List(vec![
        "The rigs are simulated (`crates/sim`): reduced-order blade-element hydrodynamics with web folding, \
         Wagner lag and added mass; the quadruped is a 6-DoF Fossen body. Absolute forces and rewards are the \
         model's, so compare orderings and ratios with the paper, not values."
            .into(),
        "Reward and cost use the Kalman-filtered, 20 Hz sensor signal as on the rig; the quadruped's forces are the \
         simulator's true net propulsor force (the paper's robot has no force sensor either)."
            .into(),
        "The cost limit d and every learner default are documented in `docs/decisions.md` and \
         `crates/learn/src/config.rs`; all presets share them."
            .into(),
        "A claim marked **no** is a real difference between the paper and this simulation at this profile's \
         budget, not an error of the report; one marked inconclusive is a difference that this number of seeds \
         cannot resolve either way."
            .into(),
    ]));
}

/// Wall time per stage, and where the files are.
fn wall_time_blocks(timings: &Timings, d: &mut Document) {
    d.push(Block::Heading(2, "Wall time".into()));
    d.push(Block::Table {
        header: vec!["stage".into(), "seconds".into()],
        rows: timings
            .stages
            .iter()
            .map(|(s, t)| vec![s.clone(), format!("{t:.1}")])
            .chain(std::iter::once(vec!["total".into(), format!("{:.1}", timings.total())]))
            .collect(),
    });
    d.push(Block::Para(
        "Files: `bf/` (search), `il/` (imitation), `train/<method>-s<seed>/` (runs with progress.csv, TensorBoard \
         logs, checkpoints, eval.json), `gaits/` (primitives), `swim/` (trials with trajectories), `figures/`."
            .into(),
    ));
}

#[cfg(test)]
mod tests {
    use super::common_slope;

    #[test]
    fn the_slope_is_within_groups_not_across_them() {
        // Both groups rise by 2 per unit, but the high-x group sits far lower: the pooled
        // slope would be negative.
        let g = vec![(vec![0.0, 1.0, 2.0], vec![1.0, 3.0, 5.0]), (vec![10.0, 11.0], vec![-40.0, -38.0])];
        let (beta, se, n) = common_slope(&g).unwrap();
        assert!((beta - 2.0).abs() < 1e-12 && se < 1e-9 && n == 5);
        // A hand case with residuals: x = (0, 1, 2), y = (0, 2, 1) and x = (0, 1), y = (1, 1):
        // Sxx = 2 + 0.5, Sxy = 1 + 0, β = 0.4; SSE = Syy − β Sxy = 2 − 0.4 = 1.6, dof = 5 − 3.
        let g = vec![(vec![0.0, 1.0, 2.0], vec![0.0, 2.0, 1.0]), (vec![0.0, 1.0], vec![1.0, 1.0])];
        let (beta, se, _) = common_slope(&g).unwrap();
        assert!((beta - 0.4).abs() < 1e-12);
        assert!((se - (1.6f64 / 2.0 / 2.5).sqrt()).abs() < 1e-12);
        // No spread, or no residual degrees of freedom: no slope.
        assert!(common_slope(&[(vec![1.0, 1.0], vec![2.0, 3.0])]).is_none());
        assert!(common_slope(&[(vec![0.0, 1.0], vec![2.0, 3.0])]).is_none());
    }
}
