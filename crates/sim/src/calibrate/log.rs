//! Reading recorded episodes for calibration: the rig's episode CSVs (`RUN_DIR/rig-log/`) and
//! `safeswim sim`'s `timeseries.csv`, which carry the same quantities under other names.
//!
//! An episode is one control-rate row per step: the joint set-points sent (replayed through the
//! simulator), and what was measured at the end of the step (joint angles, filtered carriage-frame
//! force and moment), which the fit compares against.

use super::CalibrationError;
use safeswim_core::JointPair;
use std::path::Path;

/// The compared channels, in the order of [`Episode::measured`]: joint angles (rad), filtered
/// thrust and lift (N), filtered pitching moment (N·m).
pub const CHANNELS: [&str; 5] = ["hip", "knee", "fx", "fz", "my"];

/// Number of compared channels.
pub const N_CHANNELS: usize = CHANNELS.len();

/// Index of the first force channel in [`CHANNELS`] (the force channels are `fx, fz, my`).
pub const FIRST_FORCE: usize = 2;

/// Each quantity the fit needs and the column names that carry it, rig name first.
const COLUMNS: [(&str, &[&str]); 8] = [
    ("time", &["t_s", "time"]),
    ("hip command", &["cmd_hip", "hip_cmd"]),
    ("knee command", &["cmd_knee", "knee_cmd"]),
    ("hip", &["hip"]),
    ("knee", &["knee"]),
    ("fx", &["fx", "fx_filtered"]),
    ("fz", &["fz", "fz_filtered"]),
    ("my", &["my", "my_filtered"]),
];

/// One recorded episode.
#[derive(Debug, Clone, PartialEq)]
pub struct Episode {
    /// Where it came from (the file name).
    pub name: String,
    /// Control rate the time stamps show (Hz): the inverse of the median step.
    pub rate_hz: f64,
    /// Set-point of each step; a non-finite command holds the one before it.
    pub command: Vec<JointPair>,
    /// Measured channels at the end of each step ([`CHANNELS`]); `None` where any was missing
    /// or not finite.
    pub measured: Vec<Option<[f64; N_CHANNELS]>>,
    /// Rows whose measurement was missing or not finite (skipped by the fit).
    pub skipped_rows: usize,
    /// Rows whose command was missing or not finite (the previous command was held).
    pub held_commands: usize,
}

impl Episode {
    /// Number of steps.
    pub fn len(&self) -> usize {
        self.command.len()
    }

    /// Whether the episode has no steps.
    pub fn is_empty(&self) -> bool {
        self.command.is_empty()
    }

    /// Rows usable for the fit from step `from` on.
    pub fn valid_after(&self, from: usize) -> usize {
        self.measured.iter().skip(from).filter(|m| m.is_some()).count()
    }

    /// The pose the episode starts from: the first complete measurement's joint angles, or the
    /// first command when none is complete.
    pub fn start_pose(&self) -> JointPair {
        self.measured.iter().flatten().next().map(|m| JointPair::new(m[0], m[1])).unwrap_or(self.command[0])
    }
}

impl Episode {
    /// An episode from a simulated gait record (what `safeswim sim` writes to `timeseries.csv`),
    /// at control rate `rate_hz`.
    pub fn from_record(name: &str, record: &crate::rollout::GaitRecord, rate_hz: f64) -> Self {
        let measured: Vec<Option<[f64; N_CHANNELS]>> = record
            .measured
            .iter()
            .zip(&record.filtered)
            .map(|(a, f)| {
                let m = [a.hip, a.knee, f.fx, f.fz, f.my];
                m.iter().all(|x| x.is_finite()).then_some(m)
            })
            .collect();
        let skipped_rows = measured.iter().filter(|m| m.is_none()).count();
        Episode {
            name: name.to_string(),
            rate_hz,
            command: record.command.clone(),
            measured,
            skipped_rows,
            held_commands: 0,
        }
    }
}

fn parse_field(text: &str) -> f64 {
    // Empty fields and anything unparsable are missing values, marked NaN like the rig marks
    // a current it did not read.
    text.trim().parse::<f64>().unwrap_or(f64::NAN)
}

/// Reads one episode log (rig CSV or `timeseries.csv`); lines starting with `#` are notes.
pub fn read_episode(path: &Path) -> Result<Episode, CalibrationError> {
    let file = path.display().to_string();
    let bad = |reason: String| CalibrationError::Log { file: file.clone(), reason };
    let text = std::fs::read_to_string(path).map_err(|e| bad(format!("cannot read it: {e}")))?;
    let mut reader = csv::ReaderBuilder::new().comment(Some(b'#')).flexible(false).from_reader(text.as_bytes());
    let header = reader.headers().map_err(|e| bad(format!("no CSV header: {e}")))?.clone();
    let mut index = [0usize; COLUMNS.len()];
    for (slot, (what, names)) in index.iter_mut().zip(COLUMNS) {
        *slot = names.iter().find_map(|n| header.iter().position(|h| h.trim() == *n)).ok_or_else(|| {
            bad(format!(
                "missing the {what} column (named {})",
                names.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(" or ")
            ))
        })?;
    }
    let (mut time, mut command, mut measured) = (Vec::new(), Vec::new(), Vec::new());
    let (mut skipped_rows, mut held_commands) = (0, 0);
    let mut last_command: Option<JointPair> = None;
    for (row, record) in reader.records().enumerate() {
        let record = record.map_err(|e| bad(format!("row {}: {e}", row + 2)))?;
        let v: Vec<f64> = index.iter().map(|&i| parse_field(record.get(i).unwrap_or(""))).collect();
        if !v[0].is_finite() {
            return Err(bad(format!("row {}: the time stamp is not a number", row + 2)));
        }
        time.push(v[0]);
        let cmd = JointPair::new(v[1], v[2]);
        if cmd.is_finite() {
            last_command = Some(cmd);
            command.push(Some(cmd));
        } else {
            held_commands += 1;
            command.push(last_command);
        }
        let m = [v[3], v[4], v[5], v[6], v[7]];
        if m.iter().all(|x| x.is_finite()) {
            measured.push(Some(m));
        } else {
            skipped_rows += 1;
            measured.push(None);
        }
    }
    let first = command.iter().flatten().next().copied().ok_or_else(|| bad("no row has a finite command".into()))?;
    // Commands missing at the start hold the first one given.
    let command: Vec<JointPair> = command.into_iter().map(|c| c.unwrap_or(first)).collect();
    if time.len() < 3 {
        return Err(bad(format!("{} rows: too short to identify anything", time.len())));
    }
    let mut steps: Vec<f64> = time.windows(2).map(|w| w[1] - w[0]).collect();
    if steps.iter().any(|dt| *dt <= 0.0) {
        return Err(bad("time stamps do not increase".into()));
    }
    steps.sort_by(f64::total_cmp);
    let median = steps[steps.len() / 2];
    // A rig step may run late; a log whose steps are mostly of another length mixes two rates.
    let off = steps.iter().filter(|dt| (**dt - median).abs() > 0.25 * median).count();
    if off * 10 > steps.len() {
        return Err(bad(format!(
            "mixed control rates: {off} of {} steps differ from the median step {median:.4} s by more than 25 %",
            steps.len()
        )));
    }
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or(file.clone());
    Ok(Episode { name, rate_hz: 1.0 / median, command, measured, skipped_rows, held_commands })
}

/// Reads every episode under `paths`: files as given, directories for their `*.csv` files in
/// name order. Nothing is returned unless every file reads.
pub fn read_episodes(paths: &[impl AsRef<Path>]) -> Result<Vec<Episode>, CalibrationError> {
    let mut files = Vec::new();
    for p in paths {
        let p = p.as_ref();
        if p.is_dir() {
            let mut found: Vec<_> = std::fs::read_dir(p)
                .map_err(|e| CalibrationError::Log { file: p.display().to_string(), reason: e.to_string() })?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.extension().is_some_and(|x| x == "csv"))
                .collect();
            if found.is_empty() {
                return Err(CalibrationError::Log {
                    file: p.display().to_string(),
                    reason: "holds no .csv file".into(),
                });
            }
            found.sort();
            files.extend(found);
        } else {
            files.push(p.to_path_buf());
        }
    }
    files.iter().map(|f| read_episode(f)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const RIG_HEADER: &str =
        "step,t_s,cmd_hip,cmd_knee,hip,knee,hip_vel,knee_vel,cur_hip,cur_knee,fx,fy,fz,mx,my,mz,raw_fx,raw_fz,raw_my,late";

    fn rig_row(k: usize, dt: f64) -> String {
        let t = k as f64 * dt;
        format!("{k},{t:.4},1.5,3.1,1.49,3.09,0,0,NaN,NaN,0.01,0,-0.02,0,0.001,0,0,0,0,0")
    }

    fn write(name: &str, text: &str) -> (tempfile::TempDir, std::path::PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        (dir, path)
    }

    #[test]
    fn a_rig_log_reads_with_its_notes_and_unread_currents() {
        let mut text = format!("{RIG_HEADER}\n");
        for k in 1..=40 {
            text.push_str(&rig_row(k, 0.05));
            text.push('\n');
        }
        text.push_str("# safe stop: carriage fault\n");
        let (_d, path) = write("episode-00000-seed0.csv", &text);
        let e = read_episode(&path).unwrap();
        assert_eq!(e.len(), 40);
        assert!((e.rate_hz - 20.0).abs() < 1e-6);
        assert_eq!(e.measured[0], Some([1.49, 3.09, 0.01, -0.02, 0.001]));
        assert_eq!(e.command[0], JointPair::new(1.5, 3.1));
        assert_eq!((e.skipped_rows, e.held_commands), (0, 0));
    }

    #[test]
    fn non_finite_rows_are_skipped_and_missing_commands_held() {
        let mut text = format!("{RIG_HEADER}\n");
        for k in 1..=10 {
            let mut row = rig_row(k, 0.05);
            if k == 4 {
                row = row.replace(",0.01,", ",NaN,");
            }
            if k == 5 {
                row = row.replace(",-0.02,", ",inf,");
            }
            if k == 6 {
                row = row.replace(",1.5,3.1,", ",,3.3,");
            }
            text.push_str(&row);
            text.push('\n');
        }
        let (_d, path) = write("e.csv", &text);
        let e = read_episode(&path).unwrap();
        assert_eq!(e.skipped_rows, 2);
        assert_eq!(e.measured[3], None);
        assert_eq!(e.measured[4], None);
        assert_eq!(e.held_commands, 1);
        assert_eq!(e.command[5], JointPair::new(1.5, 3.1), "the previous command is held");
    }

    #[test]
    fn a_sim_timeseries_reads_by_its_own_column_names() {
        let text = "time,hip_cmd,knee_cmd,hip,knee,fx_raw,fz_raw,my_raw,fx_filtered,fz_filtered,my_filtered\n\
                    0.05,1,2,1.1,2.1,9,9,9,0.5,0.6,0.07\n0.10,1,2,1.1,2.1,9,9,9,0.5,0.6,0.07\n0.15,1,2,1.1,2.1,9,9,9,0.5,0.6,0.07\n";
        let (_d, path) = write("timeseries.csv", text);
        let e = read_episode(&path).unwrap();
        assert_eq!(e.measured[1], Some([1.1, 2.1, 0.5, 0.6, 0.07]), "filtered, not raw, forces");
    }

    #[test]
    fn bad_logs_are_refused_with_the_reason() {
        let err = |text: &str| read_episode(&write("bad.csv", text).1).unwrap_err().to_string();
        assert!(err("t_s,cmd_hip,cmd_knee,hip,knee,fx,fz\n0,1,1,1,1,1,1\n").contains("missing the my column"));
        let mut rows = format!("{RIG_HEADER}\n");
        for k in [1, 2, 2, 3] {
            rows.push_str(&rig_row(k, 0.05));
            rows.push('\n');
        }
        assert!(err(&rows).contains("do not increase"));
        // Half the steps at 20 Hz, half at 50 Hz.
        let mut mixed = format!("{RIG_HEADER}\n");
        let mut t = 0.0;
        for k in 0..40 {
            t += if k < 20 { 0.05 } else { 0.02 };
            mixed.push_str(&rig_row(k, 0.0).replacen(",0.0000,", &format!(",{t:.4},"), 1));
            mixed.push('\n');
        }
        assert!(err(&mixed).contains("mixed control rates"));
        assert!(err(&format!("{RIG_HEADER}\n")).contains("no row has a finite command"));
        let dir = tempfile::tempdir().unwrap();
        assert!(read_episodes(&[dir.path()]).unwrap_err().to_string().contains("holds no .csv file"));
    }
}
