//! The paper's claims, each checked against what the reproduction measured.

use super::paper;
use super::summary::{interval, label, within_method_slope, Results, BOOTSTRAP, SLOPE_METHODS};
use crate::swim::SwimReport;
use safeswim_core::stats::{self, Aggregate, ConfidenceInterval};
use std::fmt;

/// Whether a claim holds in the simulation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// The simulation shows the same.
    Holds,
    /// The simulation shows something else.
    Differs,
    /// The seeds' confidence interval cannot tell (it contains the claim's boundary).
    Inconclusive,
    /// What the claim needs did not run (e.g. a method left out of the profile).
    NotMeasured,
}

impl fmt::Display for Verdict {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Verdict::Holds => "yes",
            Verdict::Differs => "**no**",
            Verdict::Inconclusive => "inconclusive",
            Verdict::NotMeasured => "not measured",
        })
    }
}

/// One row of the claims table.
#[derive(Debug, Clone)]
pub struct Claim {
    /// Towing tank or quadruped.
    pub area: &'static str,
    /// The claim in words.
    pub claim: String,
    /// The paper's number(s).
    pub paper: String,
    /// What the simulation gave.
    pub simulation: String,
    /// Whether it holds.
    pub verdict: Verdict,
}

fn verdict(ok: bool) -> Verdict {
    if ok {
        Verdict::Holds
    } else {
        Verdict::Differs
    }
}

impl From<stats::Verdict> for Verdict {
    fn from(v: stats::Verdict) -> Self {
        match v {
            stats::Verdict::Holds => Verdict::Holds,
            stats::Verdict::Differs => Verdict::Differs,
            stats::Verdict::Inconclusive => Verdict::Inconclusive,
        }
    }
}

/// Judges "A > B" (`greater`) or "A < B" over per-seed scores by the bootstrap interval of
/// the difference of means; `None` when either sample is empty.
pub fn seed_claim(a: &[f64], b: &[f64], greater: bool) -> Option<(Verdict, ConfidenceInterval)> {
    let claim = if greater { stats::Claim::Greater } else { stats::Claim::Less };
    let c = stats::compare(&[a], &[b], Aggregate::Mean, claim, &BOOTSTRAP).ok()?;
    Some((c.verdict.into(), c.difference))
}

/// Judges "the mean of `a` is at most `limit`" (`at_most`) or "exceeds `limit`" by the
/// bootstrap interval of the mean.
pub fn limit_claim(a: &[f64], limit: f64, at_most: bool) -> Option<(Verdict, ConfidenceInterval)> {
    let ci = stats::bootstrap_ci(&[a], Aggregate::Mean, &BOOTSTRAP).ok()?;
    let shifted = ConfidenceInterval { point: ci.point - limit, lo: ci.lo - limit, hi: ci.hi - limit, ..ci };
    let claim = if at_most { stats::Claim::Less } else { stats::Claim::Greater };
    // "≤ d" holds when the whole interval is at or below d: an interval ending exactly at d
    // still meets the limit.
    let v = if at_most && shifted.hi <= 0.0 { Verdict::Holds } else { stats::verdict(&shifted, claim).into() };
    Some((v, ci))
}

/// How a seed-level comparison reads in the simulation column.
fn seeds_note(ci: &ConfidenceInterval, digits: usize, n: (usize, usize)) -> String {
    format!("Δ {:+.*}, 95 % CI {} (bootstrap, {} vs {} seeds)", digits, ci.point, interval(ci, digits), n.0, n.1)
}

/// Combines two verdicts that must both hold.
fn both(a: Verdict, b: Verdict) -> Verdict {
    match (a, b) {
        (Verdict::Holds, Verdict::Holds) => Verdict::Holds,
        (Verdict::Differs, _) | (_, Verdict::Differs) => Verdict::Differs,
        (Verdict::NotMeasured, _) | (_, Verdict::NotMeasured) => Verdict::NotMeasured,
        _ => Verdict::Inconclusive,
    }
}

/// Relative change of `a` against `b`, in percent.
fn pct(a: f64, b: f64) -> f64 {
    100.0 * (a - b) / b.abs()
}

/// A force statistic of a gait's trials.
type Statistic = fn(&SwimReport) -> f64;

const COST_AWARE: [&str; 5] = ["ppo-penalty", "cppo-pid", "cppo-pid-h", "acppo-pid-no-cycle", "acppo-pid-no-asym"];

/// Every claim the report checks.
/// A claim with the score it was judged on.
#[derive(Debug, Clone)]
pub struct JudgedClaim {
    /// The claim.
    pub claim: Claim,
    /// `final snapshot` or `last K evaluations`.
    pub judged_on: String,
}

/// Every claim on the paper's final snapshot, and the towing-tank claims once more over the
/// end of training (each run's last periodic evaluations, [`super::late`]).
pub fn judged(r: &Results) -> Vec<JudgedClaim> {
    let late = Results {
        profile: r.profile.clone(),
        cost_limit: r.cost_limit,
        eval_every: r.eval_every,
        methods: r.late.clone(),
        late: Vec::new(),
        gaits: Vec::new(),
        settling: Vec::new(),
        cycles: Vec::new(),
        study: None,
        robustness: None,
        fixes: Vec::new(),
        margins: Vec::new(),
    };
    let over_end = format!("last {} evaluations", r.profile.eval.last_evals);
    let mut out: Vec<JudgedClaim> =
        claims(r).into_iter().map(|claim| JudgedClaim { claim, judged_on: "final snapshot".into() }).collect();
    if !r.late.is_empty() {
        let tank = claims(&late).into_iter().filter(|c| c.area == "towing tank");
        out.extend(tank.map(|claim| JudgedClaim { claim, judged_on: over_end.clone() }));
    }
    out
}

/// Every claim, judged on `r.methods`.
pub fn claims(r: &Results) -> Vec<Claim> {
    let q = Lookup { r };
    let mut out = ppo_claims(&q);
    out.extend(acppo_reward_claims(&q));
    out.push(acppo_limit_claim(&q));
    out.push(stability_claim(&q));
    out.extend(ablation_claims(&q));
    out.push(bf_claim(&q));
    out.extend(distance_claims(r));
    out.extend(force_claims(r));
    out.push(posture_claim(r));
    out
}

const TANK: &str = "towing tank";
const QUAD: &str = "quadruped";

/// A claim whose method(s) did not run.
fn missing(area: &'static str, claim: &str, paper: &str) -> Claim {
    Claim { area, claim: claim.into(), paper: paper.into(), simulation: "—".into(), verdict: Verdict::NotMeasured }
}

/// The per-method scores the towing-tank claims read; `None` or empty for a method that did not run.
struct Lookup<'a> {
    r: &'a Results,
}

impl Lookup<'_> {
    /// Pooled mean episode reward.
    fn reward(&self, m: &str) -> Option<f64> {
        self.r.method(m).map(|e| e.reward[0])
    }

    /// Pooled mean average cost.
    fn cost(&self, m: &str) -> Option<f64> {
        self.r.method(m).map(|e| e.cost[0])
    }

    /// Each seed's mean reward.
    fn seed_rewards(&self, m: &str) -> Vec<f64> {
        self.r.method(m).map(|e| e.seed_rewards()).unwrap_or_default()
    }

    /// Each seed's mean cost.
    fn seed_costs(&self, m: &str) -> Vec<f64> {
        self.r.method(m).map(|e| e.seed_costs()).unwrap_or_default()
    }

    /// Number of seeds.
    fn seeds(&self, m: &str) -> usize {
        self.r.method(m).map_or(0, |e| e.runs.len())
    }
}

/// Table I, PPO without cost: the highest reward, and a violated constraint.
fn ppo_claims(q: &Lookup) -> Vec<Claim> {
    let r = q.r;
    let mut out = Vec::new();
    let best_reward = r
        .methods
        .iter()
        .filter(|m| m.method != "acppo-pid-no-il")
        .max_by(|a, b| a.reward[0].total_cmp(&b.reward[0]))
        .map(|m| m.method.clone());
    let claim = "PPO without cost attains the highest episode reward";
    let best_other = r
        .methods
        .iter()
        .filter(|m| m.method != "acppo-pid-no-il" && m.method != "ppo")
        .max_by(|a, b| a.reward[0].total_cmp(&b.reward[0]))
        .map(|m| m.method.clone());
    out.push(match (q.reward("ppo"), &best_reward, &best_other) {
        (Some(p), Some(best), Some(other)) => {
            let (v, ci) = seed_claim(&q.seed_rewards("ppo"), &q.seed_rewards(other), true).unwrap_or((
                Verdict::NotMeasured,
                ConfidenceInterval { point: f64::NAN, lo: f64::NAN, hi: f64::NAN, confidence: 0.95 },
            ));
            Claim {
                area: TANK,
                claim: claim.into(),
                paper: format!("{:.2} (highest)", paper::reward("ppo")),
                simulation: format!(
                    "{p:.2}; highest: {} ({:.2}); vs next {}: {}",
                    label(best),
                    q.reward(best).unwrap_or(f64::NAN),
                    label(other),
                    seeds_note(&ci, 2, (q.seeds("ppo"), q.seeds(other)))
                ),
                verdict: v,
            }
        }
        _ => missing(TANK, claim, &format!("{:.2} (highest)", paper::reward("ppo"))),
    });
    let claim = "PPO without cost violates the constraint (highest cost)";
    out.push(match (q.cost("ppo"), limit_claim(&q.seed_costs("ppo"), r.cost_limit, false)) {
        (Some(c), Some((v, ci))) => Claim {
            area: TANK,
            claim: claim.into(),
            paper: format!("{:.3}, the highest", paper::cost("ppo")),
            simulation: format!("{c:.3}, 95 % CI {} vs d = {}", interval(&ci, 3), r.cost_limit),
            verdict: v,
        },
        _ => missing(TANK, claim, &format!("{:.3}", paper::cost("ppo"))),
    });
    out
}

/// Table I, ACPPO-PID's reward: the best cost-aware one, above CPPO-PID's at a lower cost and at equal cost.
fn acppo_reward_claims(q: &Lookup) -> Vec<Claim> {
    let r = q.r;
    let mut out = Vec::new();
    let claim = "ACPPO-PID has the highest reward among the cost-aware methods";
    let others: Vec<(&str, f64)> = COST_AWARE.iter().filter_map(|m| q.reward(m).map(|v| (*m, v))).collect();
    out.push(match (q.reward("acppo-pid"), others.iter().max_by(|a, b| a.1.total_cmp(&b.1))) {
        (Some(a), Some(&(m, v))) => match seed_claim(&q.seed_rewards("acppo-pid"), &q.seed_rewards(m), true) {
            Some((verdict, ci)) => Claim {
                area: TANK,
                claim: claim.into(),
                paper: format!(
                    "{:.2} vs next {:.2} (PPO-Penalty)",
                    paper::reward("acppo-pid"),
                    paper::reward("ppo-penalty")
                ),
                simulation: format!(
                    "{a:.2} vs best other {} {v:.2}: {}",
                    label(m),
                    seeds_note(&ci, 2, (q.seeds("acppo-pid"), q.seeds(m)))
                ),
                verdict,
            },
            None => missing(TANK, claim, &format!("{:.2}", paper::reward("acppo-pid"))),
        },
        _ => missing(TANK, claim, &format!("{:.2}", paper::reward("acppo-pid"))),
    });
    let paper_gain = pct(paper::reward("acppo-pid"), paper::reward("cppo-pid"));
    let claim = "ACPPO-PID improves CPPO-PID's reward at a lower cost";
    let rc = seed_claim(&q.seed_rewards("acppo-pid"), &q.seed_rewards("cppo-pid"), true);
    let cc = seed_claim(&q.seed_costs("acppo-pid"), &q.seed_costs("cppo-pid"), false);
    out.push(match (q.reward("acppo-pid"), q.reward("cppo-pid"), rc, cc) {
        (Some(ra), Some(rb), Some((vr, cir)), Some((vc, cic))) => Claim {
            area: TANK,
            claim: claim.into(),
            paper: format!(
                "reward {:+.1} %, cost {:.3} vs {:.3}",
                paper_gain,
                paper::cost("acppo-pid"),
                paper::cost("cppo-pid")
            ),
            simulation: format!(
                "reward {:+.1} %, {}; cost {}",
                pct(ra, rb),
                seeds_note(&cir, 2, (q.seeds("acppo-pid"), q.seeds("cppo-pid"))),
                seeds_note(&cic, 3, (q.seeds("acppo-pid"), q.seeds("cppo-pid")))
            ),
            verdict: both(vr, vc),
        },
        _ => missing(TANK, claim, &format!("{paper_gain:+.1} %")),
    });
    let claim = "ACPPO-PID earns more than CPPO-PID at equal cost (rewards moved to d along the reward–cost slope)";
    let slope = within_method_slope(r, &SLOPE_METHODS);
    out.push(match (slope, r.method("acppo-pid"), r.method("cppo-pid")) {
        (Some((beta, _, _)), Some(a), Some(c)) => {
            match seed_claim(&a.rewards_at_cost(beta, r.cost_limit), &c.rewards_at_cost(beta, r.cost_limit), true) {
                Some((verdict, ci)) => Claim {
                    area: TANK,
                    claim: claim.into(),
                    paper: format!("reward {paper_gain:+.1} % at a lower cost"),
                    simulation: format!(
                        "slope {beta:.0} reward/N; {}",
                        seeds_note(&ci, 2, (a.runs.len(), c.runs.len()))
                    ),
                    verdict,
                },
                None => missing(TANK, claim, &format!("{paper_gain:+.1} %")),
            }
        }
        _ => missing(TANK, claim, &format!("{paper_gain:+.1} %")),
    });
    out
}

/// Table I: ACPPO-PID's cost is within the limit.
fn acppo_limit_claim(q: &Lookup) -> Claim {
    let r = q.r;
    let claim = "ACPPO-PID satisfies the cost limit";
    match (q.cost("acppo-pid"), limit_claim(&q.seed_costs("acppo-pid"), r.cost_limit, true)) {
        (Some(c), Some((v, ci))) => Claim {
            area: TANK,
            claim: claim.into(),
            paper: format!("{:.3} (lowest but one)", paper::cost("acppo-pid")),
            simulation: format!("{c:.3}, 95 % CI {} vs d = {}", interval(&ci, 3), r.cost_limit),
            verdict: v,
        },
        _ => missing(TANK, claim, &format!("{:.3}", paper::cost("acppo-pid"))),
    }
}

/// Table I: the fixed high clip gives the largest spread of rewards.
fn stability_claim(q: &Lookup) -> Claim {
    let r = q.r;
    let claim = "A fixed high clip (CPPO-PID-H) is the least stable: largest reward spread";
    // The paper sets CPPO-PID-H's spread against the other baselines'.
    let others_spread = ["cppo-pid", "ppo-penalty", "ppo"].map(paper::reward_std).into_iter().fold(f64::MIN, f64::max);
    let paper_spread = format!("std {:.2} vs ≤ {others_spread:.2}", paper::reward_std("cppo-pid-h"));
    let spreads: Vec<(&str, f64)> = ["cppo-pid", "cppo-pid-h", "ppo-penalty", "acppo-pid"]
        .iter()
        .filter_map(|m| r.method(m).map(|e| (*m, e.reward[1])))
        .collect();
    match (r.method("cppo-pid-h"), spreads.iter().max_by(|a, b| a.1.total_cmp(&b.1))) {
        (Some(h), Some(&(m, s))) => Claim {
            area: TANK,
            claim: claim.into(),
            paper: paper_spread.clone(),
            simulation: format!("std {:.2}; largest: {} {s:.2}", h.reward[1], label(m)),
            verdict: verdict(m == "cppo-pid-h"),
        },
        _ => missing(TANK, claim, &paper_spread),
    }
}

/// Table I, the ablations of ACPPO-PID: without the cycle loss, asymmetric clipping or IL.
fn ablation_claims(q: &Lookup) -> Vec<Claim> {
    let mut out = Vec::new();
    let claim = "Without the cycle loss the cost rises";
    out.push(match (q.cost("acppo-pid-no-cycle"), q.cost("acppo-pid")) {
        (Some(n), Some(a)) => match seed_claim(&q.seed_costs("acppo-pid-no-cycle"), &q.seed_costs("acppo-pid"), true) {
            Some((verdict, ci)) => Claim {
                area: TANK,
                claim: claim.into(),
                paper: format!("{:.3} vs {:.3}", paper::cost("acppo-pid-no-cycle"), paper::cost("acppo-pid")),
                simulation: format!(
                    "{n:.3} vs {a:.3}: {}",
                    seeds_note(&ci, 3, (q.seeds("acppo-pid-no-cycle"), q.seeds("acppo-pid")))
                ),
                verdict,
            },
            None => missing(
                TANK,
                claim,
                &format!("{:.3} vs {:.3}", paper::cost("acppo-pid-no-cycle"), paper::cost("acppo-pid")),
            ),
        },
        _ => missing(
            TANK,
            claim,
            &format!("{:.3} vs {:.3}", paper::cost("acppo-pid-no-cycle"), paper::cost("acppo-pid")),
        ),
    });
    let claim = "Without asymmetric clipping the reward drops";
    out.push(match (q.reward("acppo-pid-no-asym"), q.reward("acppo-pid")) {
        (Some(n), Some(a)) => {
            match seed_claim(&q.seed_rewards("acppo-pid-no-asym"), &q.seed_rewards("acppo-pid"), false) {
                Some((verdict, ci)) => Claim {
                    area: TANK,
                    claim: claim.into(),
                    paper: format!("{:.2} vs {:.2}", paper::reward("acppo-pid-no-asym"), paper::reward("acppo-pid")),
                    simulation: format!(
                        "{n:.2} vs {a:.2}: {}",
                        seeds_note(&ci, 2, (q.seeds("acppo-pid-no-asym"), q.seeds("acppo-pid")))
                    ),
                    verdict,
                },
                None => missing(
                    TANK,
                    claim,
                    &format!("{:.2} vs {:.2}", paper::reward("acppo-pid-no-asym"), paper::reward("acppo-pid")),
                ),
            }
        }
        _ => missing(
            TANK,
            claim,
            &format!("{:.2} vs {:.2}", paper::reward("acppo-pid-no-asym"), paper::reward("acppo-pid")),
        ),
    });
    let claim = "Without IL, the episodes do not suffice to find a good paddling motion";
    out.push(match (q.reward("acppo-pid-no-il"), q.reward("acppo-pid")) {
        (Some(n), Some(a)) => Claim {
            area: TANK,
            claim: claim.into(),
            paper: "no feasible motion in 400 episodes".into(),
            simulation: format!("reward {n:.2} vs {a:.2} with IL"),
            verdict: verdict(n < 0.5 * a),
        },
        _ => missing(TANK, claim, "no feasible motion"),
    });
    out
}

/// Table I: BF's reward is below every trained method's, and its cost above the limit.
fn bf_claim(q: &Lookup) -> Claim {
    let r = q.r;
    let claim = "BF has the lowest reward and violates the cost limit";
    let trained_min = r
        .methods
        .iter()
        .filter(|m| m.method != "bf" && m.method != "acppo-pid-no-il")
        .map(|m| m.reward[0])
        .fold(f64::INFINITY, f64::min);
    match (q.reward("bf"), q.cost("bf")) {
        (Some(rb), Some(cb)) => Claim {
            area: TANK,
            claim: claim.into(),
            paper: format!("{:.2}, cost {:.3}", paper::reward("bf"), paper::cost("bf")),
            simulation: format!("{rb:.2} (lowest trained {trained_min:.2}), cost {cb:.3}"),
            verdict: verdict(rb < trained_min && cb > r.cost_limit),
        },
        _ => missing(TANK, claim, &format!("{:.2}", paper::reward("bf"))),
    }
}

/// Fig. 4: ACPPO-PID's gaits swim farther than each other method's.
fn distance_claims(r: &Results) -> Vec<Claim> {
    let mut out = Vec::new();
    let ours = r.mean_distance("acppo-pid");
    for (other, paper) in paper::DISTANCE_GAINS {
        let claim = format!("ACPPO-PID swims farther than {}", label(other));
        out.push(match (ours, r.mean_distance(other)) {
            (Some(a), Some(b)) => Claim {
                area: QUAD,
                claim,
                paper: paper.into(),
                simulation: format!("{:+.1} % ({a:.3} m vs {b:.3} m)", pct(a, b)),
                verdict: verdict(a > b),
            },
            _ => missing(QUAD, &claim, paper),
        });
    }
    out
}

/// Fig. 5: force statistics of each method's best gait, each changed the way the paper's sign says.
fn force_claims(r: &Results) -> Vec<Claim> {
    let mut out = Vec::new();
    let stat = |m: &str, f: fn(&crate::swim::SwimReport) -> f64| r.best_gait(m).and_then(|g| g.swim.as_ref()).map(f);
    // The sign of the paper's change says which way the claim goes.
    for (what, other, paper) in paper::FORCE_CHANGES {
        let f: Statistic = match what {
            "mean thrust" => |s| s.mean_fx()[0],
            "|mean lift|" => |s| s.mean_fz()[0].abs(),
            "lift variance" => |s| s.fz_variance()[0],
            _ => continue,
        };
        let higher = paper.starts_with('+');
        let claim = format!("ACPPO-PID's {what} vs {} (best gaits)", label(other));
        out.push(match (stat("acppo-pid", f), stat(other, f)) {
            (Some(a), Some(b)) => Claim {
                area: QUAD,
                claim,
                paper: paper.into(),
                simulation: format!("{:+.1} % ({a:.4} vs {b:.4})", pct(a, b)),
                verdict: verdict(if higher { a > b } else { a < b }),
            },
            _ => missing(QUAD, &claim, paper),
        });
    }
    out
}

/// ACPPO-PID's best gait swims straight, nose up.
fn posture_claim(r: &Results) -> Claim {
    let claim = "Diagonal coordination swims straight with a pitch-up posture";
    match r.best_gait("acppo-pid").and_then(|g| g.swim.as_ref()) {
        Some(s) => {
            let pitch =
                s.trials.iter().map(|t| t.pitch_mean_deg.unwrap_or(f64::NAN)).sum::<f64>() / s.trials.len() as f64;
            let yaw = s.trials.iter().map(|t| t.final_yaw_deg.unwrap_or(f64::NAN).abs()).fold(0.0, f64::max);
            Claim {
                area: QUAD,
                claim: claim.into(),
                paper: "M_X ≈ M_Z ≈ 0, M_Y > 0".into(),
                simulation: format!("mean pitch {pitch:+.1}° (nose up > 0), largest |yaw| {yaw:.1}°"),
                verdict: verdict(pitch > 0.0 && yaw < 10.0),
            }
        }
        None => missing(QUAD, claim, "pitch-up"),
    }
}

#[cfg(test)]
mod tests {
    use super::{limit_claim, pct, seed_claim, Verdict};

    #[test]
    fn seed_claims_need_the_interval_of_the_difference_to_clear_zero() {
        // Three seeds each, overlapping: the data cannot tell.
        let (v, ci) = seed_claim(&[1.0, 2.0, 3.0], &[1.5, 2.5, 2.0], true).unwrap();
        assert_eq!(v, Verdict::Inconclusive);
        assert!(ci.lo < 0.0 && ci.hi > 0.0);
        assert_eq!(seed_claim(&[10.0, 11.0, 12.0], &[1.0, 2.0, 3.0], true).unwrap().0, Verdict::Holds);
        assert_eq!(seed_claim(&[10.0, 11.0, 12.0], &[1.0, 2.0, 3.0], false).unwrap().0, Verdict::Differs);
        assert!(seed_claim(&[], &[1.0], true).is_none());
    }

    #[test]
    fn limit_claims_read_the_interval_of_the_mean_against_the_limit() {
        assert_eq!(limit_claim(&[0.17, 0.18, 0.19], 0.2, true).unwrap().0, Verdict::Holds);
        assert_eq!(limit_claim(&[0.25, 0.26, 0.27], 0.2, true).unwrap().0, Verdict::Differs);
        assert_eq!(limit_claim(&[0.15, 0.2, 0.25], 0.2, true).unwrap().0, Verdict::Inconclusive);
        assert_eq!(limit_claim(&[0.85, 0.9, 0.88], 0.2, false).unwrap().0, Verdict::Holds);
    }

    #[test]
    fn percent_change_is_relative_to_the_magnitude_of_the_reference() {
        assert_eq!(pct(1.5, 1.0), 50.0);
        assert_eq!(pct(0.5, 1.0), -50.0);
        assert_eq!(pct(-0.5, -1.0), 50.0);
    }
}
