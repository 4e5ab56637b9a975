//! Gait transfer through the library: a sinusoid recorded as a primitive and played on the
//! simulated quadruped, as `safeswim record-gait` and `safeswim swim` do it.

use safeswim_core::primitive::Coordination;
use safeswim_lab::record_gait::{record, RecordSource};
use safeswim_lab::swim::{run, SwimOptions};

#[test]
fn a_sinusoid_swims_on_the_quadruped_and_trials_differ_by_seed() {
    let dir = tempfile::tempdir().unwrap();
    let gait = dir.path().join("gait.json");
    let source = RecordSource::Sinusoid {
        gait: "amp_hip=pi/3,amp_knee=pi/4,freq_hz=0.6,phase=pi,offset_hip=pi/2,offset_knee=pi".into(),
        params: None,
    };
    let (primitive, written) = record(&source, Some(&gait)).unwrap();
    assert_eq!(written, gait);
    // One period of a 0.6 Hz sinusoid, sampled at 200 set-points per second.
    assert_eq!(primitive.len(), (200.0_f64 / 0.6).ceil() as usize);
    let out = dir.path().join("swim");
    let options = SwimOptions {
        gait: gait.to_str().unwrap().into(),
        trials: 2,
        seconds: 2.0,
        seed: 0,
        coordination: Coordination::HalfCycle,
        params: None,
        quad_params: None,
        out: out.clone(),
    };
    let report = run(&options).unwrap();
    assert_eq!(report.trials.len(), 2);
    assert_ne!(report.trials[0].distance_m, report.trials[1].distance_m, "seeded start disturbances differ per trial");
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 2 * 41, "header + 2 trials × (start + 40 steps at 20 Hz)");
    assert!(std::fs::read_to_string(out.join("trajectory.svg")).unwrap().contains("<svg"));
    let stored: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("swim.json")).unwrap()).unwrap();
    assert_eq!(stored["trials"].as_array().unwrap().len(), 2);
}
