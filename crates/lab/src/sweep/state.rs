//! Where each variant stands, read from its run directory (the shared file system is the
//! source of truth, whatever backend ran it).
//!
//! A task holds a lease on its variant: `sweep_task.json` in the run directory, naming the host
//! and process that runs it, refreshed after every episode (at most once a second). The file is
//! removed when the run finishes and says `failed` (with the error) when it stopped on an error.
//! A lease whose process is gone (same host: no such PID; any host: no refresh for
//! `stale_after`) belongs to a killed task: the variant is *interrupted* and the next run
//! resumes it from its checkpoint.

use crate::error::{Context, Result};
use safeswim_core::io::write_atomic;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// The lease file's name in a run directory.
pub const LEASE: &str = "sweep_task.json";

/// A lease older than this without a refresh counts as abandoned when its host is not this one.
pub const STALE_AFTER: Duration = Duration::from_secs(120);

/// What a task wrote about itself.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Lease {
    /// `running` or `failed`.
    pub state: LeaseState,
    /// Host of the process.
    pub host: String,
    /// Its PID.
    pub pid: u32,
    /// Distinguishes two tasks of the same process (the local backend runs many).
    pub token: u64,
    /// Who started it (`local`, `slurm <job>`, `ray <submission>`, …).
    pub via: String,
    /// Unix time of the start (s).
    pub started: f64,
    /// Unix time of the last refresh (s).
    pub heartbeat: f64,
    /// The error, when failed.
    pub error: Option<String>,
}

/// The lease's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LeaseState {
    /// A task is (or was, if its process is gone) training the variant.
    Running,
    /// The last task stopped on an error.
    Failed,
}

/// A variant's state.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "state")]
pub enum Status {
    /// Every episode trained and the run closed.
    Done,
    /// A live task is training it.
    Running {
        /// Episodes trained.
        episodes: u64,
        /// Who.
        via: String,
    },
    /// The last task failed.
    Failed {
        /// Episodes trained before.
        episodes: u64,
        /// The error.
        error: String,
    },
    /// Started, then killed: resumes from its checkpoint.
    Interrupted {
        /// Episodes trained.
        episodes: u64,
    },
    /// Not started.
    Pending,
}

impl Status {
    /// One word for tables.
    pub fn word(&self) -> &'static str {
        match self {
            Status::Done => "done",
            Status::Running { .. } => "running",
            Status::Failed { .. } => "failed",
            Status::Interrupted { .. } => "interrupted",
            Status::Pending => "pending",
        }
    }

    /// Whether a run of the sweep should start a task for it.
    pub fn wants_task(&self) -> bool {
        !matches!(self, Status::Done | Status::Running { .. })
    }
}

/// Now as Unix seconds.
pub fn unix_now() -> f64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64())
}

/// This machine's host name.
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown-host".into())
}

/// Whether the process of `lease` may still be running: its heartbeat is recent and, on this
/// host, its PID exists (a PID reused by another process still fails the heartbeat).
fn alive(lease: &Lease, now: f64, stale_after: Duration) -> bool {
    let fresh = now - lease.heartbeat < stale_after.as_secs_f64();
    if lease.host == host_name() && Path::new("/proc/self").exists() {
        return fresh && Path::new(&format!("/proc/{}", lease.pid)).exists();
    }
    fresh
}

/// Episodes with a row in `progress.csv`.
pub fn episodes_logged(dir: &Path) -> u64 {
    std::fs::read(dir.join("progress.csv"))
        .map(|b| b.iter().filter(|&&c| c == b'\n').count().saturating_sub(1) as u64)
        .unwrap_or(0)
}

/// Whether the run in `dir` trained every episode (its done marker; an older run without one is
/// resumed, finds nothing left to train and writes it).
pub fn finished(dir: &Path) -> bool {
    crate::run_dir::RunDir::at(dir).is_done()
}

/// Reads the lease of `dir`, if any (an unreadable one counts as none: it is rewritten).
pub fn read_lease(dir: &Path) -> Option<Lease> {
    serde_json::from_str(&std::fs::read_to_string(dir.join(LEASE)).ok()?).ok()
}

/// The state of the variant whose run directory is `dir`.
pub fn status(dir: &Path, stale_after: Duration) -> Status {
    if finished(dir) {
        return Status::Done;
    }
    let episodes = episodes_logged(dir);
    match read_lease(dir) {
        Some(l) if l.state == LeaseState::Failed => {
            Status::Failed { episodes, error: l.error.unwrap_or_else(|| "unknown error".into()) }
        }
        Some(l) if alive(&l, unix_now(), stale_after) => Status::Running { episodes, via: l.via },
        Some(_) => Status::Interrupted { episodes },
        None if dir.join("checkpoint.ckpt").exists() || episodes > 0 => Status::Interrupted { episodes },
        None => Status::Pending,
    }
}

/// A task's hold on a variant; [`Self::refresh`] after every episode, then [`Self::release`] or
/// [`Self::fail`].
#[derive(Debug)]
pub struct Claim {
    path: PathBuf,
    lease: Lease,
}

static NEXT_TOKEN: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);

impl Claim {
    /// Takes the lease of `dir` for this process, unless a live task holds it (then the error
    /// names it). The lease is written, then read back: of two tasks that raced for it, the one
    /// whose write landed last owns it and the other backs off.
    pub fn take(dir: &Path, via: &str, stale_after: Duration) -> Result<Claim> {
        crate::output::ensure_dir(dir)?;
        let now = unix_now();
        if let Some(l) = read_lease(dir) {
            if l.state == LeaseState::Running && alive(&l, now, stale_after) {
                crate::error::bail!(
                    "{} is already being trained by {} (pid {} on {})",
                    dir.display(),
                    l.via,
                    l.pid,
                    l.host
                );
            }
        }
        let token = (std::process::id() as u64) << 32 | NEXT_TOKEN.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let lease = Lease {
            state: LeaseState::Running,
            host: host_name(),
            pid: std::process::id(),
            token,
            via: via.to_string(),
            started: now,
            heartbeat: now,
            error: None,
        };
        let claim = Claim { path: dir.join(LEASE), lease };
        claim.write()?;
        std::thread::sleep(Duration::from_millis(50));
        match read_lease(dir) {
            Some(l) if l.token == token && l.host == claim.lease.host => Ok(claim),
            Some(l) => crate::error::bail!(
                "{} was taken at the same moment by {} (pid {} on {})",
                dir.display(),
                l.via,
                l.pid,
                l.host
            ),
            None => crate::error::bail!("the lease {} vanished while it was taken", claim.path.display()),
        }
    }

    fn write(&self) -> Result<()> {
        let text = serde_json::to_string_pretty(&self.lease)?;
        write_atomic(&self.path, text.as_bytes()).with_context(|| format!("writing {}", self.path.display()))
    }

    /// Renews the heartbeat.
    pub fn refresh(&mut self) -> Result<()> {
        self.lease.heartbeat = unix_now();
        self.write()
    }

    /// The run finished: the lease goes.
    pub fn release(self) -> Result<()> {
        match std::fs::remove_file(&self.path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                Err(e).with_context(|| format!("removing {}", self.path.display()))
            }
            _ => Ok(()),
        }
    }

    /// The run stopped on `error`: the lease says so.
    pub fn fail(mut self, error: &str) -> Result<()> {
        self.lease.state = LeaseState::Failed;
        self.lease.heartbeat = unix_now();
        self.lease.error = Some(error.to_string());
        self.write()
    }
}

/// The last `n` lines of `path`, if it exists.
pub fn tail(path: &Path, n: usize) -> Option<String> {
    let text = std::fs::read_to_string(path).ok()?;
    let lines: Vec<&str> = text.lines().collect();
    Some(lines[lines.len().saturating_sub(n)..].join("\n"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lease(host: &str, pid: u32, heartbeat: f64) -> Lease {
        Lease {
            state: LeaseState::Running,
            host: host.into(),
            pid,
            token: 1,
            via: "test".into(),
            started: heartbeat,
            heartbeat,
            error: None,
        }
    }

    #[test]
    fn a_lease_is_alive_only_with_a_recent_heartbeat_and_here_a_live_pid() {
        let (now, stale) = (1000.0, Duration::from_secs(120));
        let me = std::process::id();
        assert!(alive(&lease(&host_name(), me, now - 1.0), now, stale));
        // Our own PID but a heartbeat older than the window: a reused PID, not the task.
        assert!(!alive(&lease(&host_name(), me, now - 500.0), now, stale));
        // Another host: the heartbeat decides.
        assert!(alive(&lease("elsewhere", 1, now - 60.0), now, stale));
        assert!(!alive(&lease("elsewhere", 1, now - 121.0), now, stale));
        // This host, a PID that does not exist (PIDs stay below 2^22 on Linux).
        if Path::new("/proc/self").exists() {
            assert!(!alive(&lease(&host_name(), 4_194_999, now), now, stale));
        }
    }

    #[test]
    fn states_follow_the_run_directory() {
        let d = tempfile::tempdir().unwrap();
        let dir = d.path();
        assert_eq!(status(dir, STALE_AFTER), Status::Pending);
        let claim = Claim::take(dir, "test", STALE_AFTER).unwrap();
        assert!(matches!(status(dir, STALE_AFTER), Status::Running { .. }));
        // A second task cannot take a live lease.
        assert!(Claim::take(dir, "other", STALE_AFTER).unwrap_err().to_string().contains("already being trained"));
        claim.fail("boom").unwrap();
        assert_eq!(status(dir, STALE_AFTER), Status::Failed { episodes: 0, error: "boom".into() });
        let claim = Claim::take(dir, "retry", STALE_AFTER).unwrap();
        std::fs::write(dir.join("checkpoint.ckpt"), b"x").unwrap();
        claim.release().unwrap();
        assert_eq!(status(dir, STALE_AFTER), Status::Interrupted { episodes: 0 });
        std::fs::write(dir.join("done.json"), b"{}").unwrap();
        assert_eq!(status(dir, STALE_AFTER), Status::Done);
    }
}
