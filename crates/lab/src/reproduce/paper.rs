//! Every number the paper reports that the reproduction compares with, typed once (Table I is
//! [`Method::TABLE_ONE`]). The claims and the report's tables take their figures from here;
//! nothing else re-types them.

use crate::method::Method;

/// The paper's Table I row of `method` (reward mean, std; cost mean, std), where it reports one
/// ([`Method::paper_row`] by name).
pub fn table_one(method: &str) -> Option<[f64; 4]> {
    method.parse::<Method>().ok().and_then(Method::paper_row)
}

/// The paper's Table I reward mean of `method` (NaN where it reports none).
pub fn reward(method: &str) -> f64 {
    table_one(method).map_or(f64::NAN, |r| r[0])
}

/// The paper's Table I reward std of `method` (NaN where it reports none).
pub fn reward_std(method: &str) -> f64 {
    table_one(method).map_or(f64::NAN, |r| r[1])
}

/// The paper's Table I cost mean of `method` (NaN where it reports none).
pub fn cost(method: &str) -> f64 {
    table_one(method).map_or(f64::NAN, |r| r[2])
}

/// Fig. 4: how much farther ACPPO-PID's gaits carry the quadruped than each method's.
pub const DISTANCE_GAINS: [(&str, &str); 3] = [("cppo-pid", "+7 %"), ("ppo", "+8–9 %"), ("bf", "+19–20 %")];

/// Fig. 5: the change of a force statistic of ACPPO-PID's best gait against another method's:
/// (statistic, the other method, the paper's change).
pub const FORCE_CHANGES: [(&str, &str, &str); 9] = [
    ("mean thrust", "cppo-pid", "+27 %"),
    ("mean thrust", "bf", "+86 %"),
    ("mean thrust", "ppo", "−24.7 %"),
    ("|mean lift|", "ppo", "−20.4 %"),
    ("|mean lift|", "bf", "−61.9 %"),
    ("|mean lift|", "cppo-pid", "+10.3 %"),
    ("lift variance", "ppo", "−55.9 %"),
    ("lift variance", "bf", "−49.2 %"),
    ("lift variance", "cppo-pid", "−16.7 %"),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_holds_the_orderings_the_paper_states() {
        // The paper's text: PPO has the highest reward and cost; ACPPO-PID is the best cost-aware
        // method and beats CPPO-PID by about 14 %; BF has the lowest reward.
        let rewards: Vec<f64> = Method::TABLE_ONE.iter().map(|(_, r)| r[0]).collect();
        assert_eq!(rewards.iter().cloned().fold(f64::MIN, f64::max), reward("ppo"));
        assert_eq!(rewards.iter().cloned().fold(f64::MAX, f64::min), reward("bf"));
        let gain = 100.0 * (reward("acppo-pid") - reward("cppo-pid")) / reward("cppo-pid");
        assert!((gain - 14.2).abs() < 0.05, "{gain}");
        assert!(table_one("acppo-pid-no-il").is_none() && reward("nope").is_nan());
        // The claims know these three statistics; a fourth would be skipped.
        assert!(FORCE_CHANGES
            .iter()
            .all(|(what, _, _)| ["mean thrust", "|mean lift|", "lift variance"].contains(what)));
    }
}
