//! `safeswim animate`: a sinusoid animated on the towing tank and on the quadruped (frame
//! counts from the gait's period, the control rate and the frame rate), and bad inputs refused
//! with a clear error and nothing written.

mod common;

use common::{bin, ok, text};

const GAIT: &str = "amp_hip=1.0,amp_knee=0.7,freq_hz=0.5,phase=3.14,offset_hip=0.8,offset_knee=3.1";

#[test]
fn a_sinusoid_animates_on_the_tank_and_on_the_quadruped() {
    let dir = tempfile::tempdir().unwrap();
    let tank = dir.path().join("tank.svg");
    ok(bin().args(["animate", "--gait", GAIT, "--cycles", "2", "--fps", "10", "--out"]).arg(&tank));
    let svg = std::fs::read_to_string(&tank).unwrap();
    // 2 cycles of 2 s at the 20 Hz control rate are 80 steps; every 2nd is a frame, plus the start.
    assert_eq!(svg.matches("<animate ").count(), 41);
    assert!(svg.contains("dur=\"4.1000s\""), "41 frames at 10 frames/s");
    assert!(svg.contains("Fx ") && svg.contains("tow 0.15 m/s"));

    let quad = dir.path().join("quad.svg");
    ok(bin().args(["animate", "--gait", GAIT, "--quadruped", "--cycles", "1", "--fps", "5", "--out"]).arg(&quad));
    let svg = std::fs::read_to_string(&quad).unwrap();
    // 1 cycle: 40 steps, every 4th a frame, plus the start; two pictures each.
    assert_eq!(svg.matches("<animate ").count(), 11);
    assert_eq!(svg.matches("<g transform=\"translate(0,").count(), 22);
    assert!(svg.contains("yaw") && svg.contains("pitch") && svg.contains("Fx "));
}

#[test]
fn bad_inputs_are_refused_clearly_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("a.svg");
    let out_s = out.to_str().unwrap();
    let cases: [(&[&str], &str); 8] = [
        (&["animate", "--out", out_s], "--run"),
        (&["animate", "--gait", GAIT, "--run", "x", "--out", out_s], "cannot be used with"),
        (&["animate", "--gait", GAIT, "--cycles", "0", "--out", out_s], "--cycles"),
        (&["animate", "--gait", GAIT, "--fps", "50", "--out", out_s], "above the control rate"),
        (&["animate", "--gait", GAIT, "--width", "10", "--out", out_s], "--width"),
        (&["animate", "--gait", GAIT, "--out", "a.png"], ".svg"),
        (&["animate", "--gait", "amp_hip=oops", "--out", out_s], "amp_hip"),
        (&["animate", "--run", "/no/such/run", "--out", out_s], "/no/such/run"),
    ];
    for (args, expect) in cases {
        let o = bin().args(args).output().unwrap();
        assert!(!o.status.success(), "{args:?} was accepted");
        assert!(text(&o).contains(expect), "{args:?}: {}", text(&o));
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
}
