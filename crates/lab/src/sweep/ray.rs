//! The Ray backend: one Ray job per variant through the Jobs REST API of a cluster's head
//! (`POST /api/jobs/`, `GET /api/jobs/{id}`, `GET /api/jobs/{id}/logs`,
//! `POST /api/jobs/{id}/stop`).
//!
//! Each job's entrypoint is `safeswim sweep task MANIFEST INDEX` with `entrypoint_num_cpus`
//! reserved; its submission id is `safeswim-<sweep>-<variant id>-<ms>`, new for every attempt
//! (Ray refuses a second job under an id it has seen). Submissions are recorded in
//! `out/sweep/ray/submissions.json`; a finished job's log is saved to `out/sweep/logs/`. The
//! cluster's token, when one is configured, goes in an `Authorization: Bearer` header; without
//! one no such header is sent (a cluster without authentication refuses requests that carry
//! one). Plain `http://` only: reach a remote head through an SSH or `kubectl port-forward`
//! tunnel.

use super::manifest::Sweep;
use super::task::{episodes_done, start_episodes};
use crate::error::{bail, Context, Result};
use crate::progress::Progress;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// A Jobs API client.
pub struct RayClient {
    base: String,
    token: Option<String>,
    agent: ureq::Agent,
}

/// One recorded submission.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Submission {
    /// Ray's submission id.
    pub submission_id: String,
    /// Variant index.
    pub index: usize,
    /// Unix time of the submission.
    pub submitted: f64,
}

/// Terminal job states of the Jobs API.
const TERMINAL: [&str; 3] = ["SUCCEEDED", "FAILED", "STOPPED"];

impl RayClient {
    /// A client for the job server at `address` (`http://host:8265`), with `token` if any.
    pub fn new(address: &str, token: Option<String>) -> Result<Self> {
        let base = address.trim_end_matches('/').to_string();
        if !base.starts_with("http://") {
            bail!("Ray address {address:?}: give the job server's http:// address (e.g. http://127.0.0.1:8265)");
        }
        let agent: ureq::Agent = ureq::Agent::config_builder()
            .timeout_global(Some(Duration::from_secs(30)))
            .http_status_as_error(false)
            .build()
            .into();
        Ok(RayClient { base, token, agent })
    }

    fn call(&self, method: &str, path: &str, body: Option<&serde_json::Value>) -> Result<(u16, String)> {
        let url = format!("{}{path}", self.base);
        let auth = self.token.as_ref().map(|t| format!("Bearer {t}"));
        let result = match (method, body) {
            ("POST", body) => {
                let mut req = self.agent.post(&url).header("Content-Type", "application/json");
                if let Some(a) = &auth {
                    req = req.header("Authorization", a);
                }
                req.send(body.map(|b| b.to_string()).unwrap_or_else(|| "{}".into()))
            }
            _ => {
                let mut req = self.agent.get(&url);
                if let Some(a) = &auth {
                    req = req.header("Authorization", a);
                }
                req.call()
            }
        };
        let mut resp = result.with_context(|| format!("{method} {url}: no answer from the Ray job server"))?;
        let status = resp.status().as_u16();
        let text = resp.body_mut().read_to_string().with_context(|| format!("{method} {url}: reading the answer"))?;
        if status == 401 || status == 403 {
            bail!(
                "{method} {url}: refused ({status}); {}",
                if self.token.is_some() {
                    "the token was not accepted"
                } else {
                    "the cluster wants a token: pass --token-file or set RAY_AUTH_TOKEN"
                }
            );
        }
        Ok((status, text))
    }

    fn ok_json(&self, method: &str, path: &str, body: Option<&serde_json::Value>) -> Result<serde_json::Value> {
        let (status, text) = self.call(method, path, body)?;
        if !(200..300).contains(&status) {
            bail!("{method} {}{path}: HTTP {status}: {}", self.base, text.trim());
        }
        serde_json::from_str(&text).with_context(|| format!("{method} {}{path}: not JSON: {text:?}", self.base))
    }

    /// The Ray version the cluster runs (`GET /api/version`).
    pub fn version(&self) -> Result<String> {
        let v = self.ok_json("GET", "/api/version", None)?;
        Ok(v["ray_version"].as_str().unwrap_or("unknown").to_string())
    }

    /// Submits a job.
    pub fn submit(
        &self,
        submission_id: &str,
        entrypoint: &str,
        num_cpus: f64,
        metadata: &[(&str, &str)],
    ) -> Result<()> {
        let meta: serde_json::Map<String, serde_json::Value> =
            metadata.iter().map(|(k, v)| (k.to_string(), serde_json::Value::String(v.to_string()))).collect();
        let body = serde_json::json!({
            "entrypoint": entrypoint,
            "submission_id": submission_id,
            "entrypoint_num_cpus": num_cpus,
            "metadata": meta,
        });
        self.ok_json("POST", "/api/jobs/", Some(&body)).map(|_| ())
    }

    /// A job's status (`PENDING`, `RUNNING`, `SUCCEEDED`, `FAILED`, `STOPPED`) and message.
    pub fn status(&self, submission_id: &str) -> Result<(String, String)> {
        let v = self.ok_json("GET", &format!("/api/jobs/{submission_id}"), None)?;
        let status = v["status"].as_str().with_context(|| format!("job {submission_id}: no status in {v}"))?;
        Ok((status.to_string(), v["message"].as_str().unwrap_or("").to_string()))
    }

    /// A job's log so far.
    pub fn logs(&self, submission_id: &str) -> Result<String> {
        let v = self.ok_json("GET", &format!("/api/jobs/{submission_id}/logs"), None)?;
        Ok(v["logs"].as_str().unwrap_or("").to_string())
    }

    /// Asks a job to stop.
    pub fn stop(&self, submission_id: &str) -> Result<()> {
        self.ok_json("POST", &format!("/api/jobs/{submission_id}/stop"), None).map(|_| ())
    }
}

fn submissions_path(sweep: &Sweep) -> PathBuf {
    sweep.sweep_dir().join("ray").join("submissions.json")
}

/// The sweep's submissions so far, oldest first.
pub fn submissions(sweep: &Sweep) -> Result<Vec<Submission>> {
    crate::output::read_json_or_default(&submissions_path(sweep))
}

/// Reads the token of `file`, else `RAY_AUTH_TOKEN`; `None` when neither is set.
pub fn token(file: Option<&Path>) -> Result<Option<String>> {
    if let Some(f) = file {
        let t = std::fs::read_to_string(f).with_context(|| format!("reading the Ray token file {}", f.display()))?;
        let t = t.trim().to_string();
        if t.is_empty() {
            bail!("the Ray token file {} is empty", f.display());
        }
        return Ok(Some(t));
    }
    Ok(std::env::var("RAY_AUTH_TOKEN").ok().map(|t| t.trim().to_string()).filter(|t| !t.is_empty()))
}

/// Single-quotes `s` for the entrypoint's shell.
fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// Submits one job per variant of `indices`; returns the submissions.
pub fn submit(
    sweep: &Sweep,
    client: &RayClient,
    indices: &[usize],
    num_cpus: f64,
    exe: &Path,
) -> Result<Vec<Submission>> {
    let mut all = submissions(sweep)?;
    let mut new = Vec::new();
    for &i in indices {
        let v = &sweep.variants[i];
        let ms = (super::state::unix_now() * 1000.0) as u64;
        let sid = format!("safeswim-{}-{}-{ms}", sweep.name, v.id);
        let threads = (num_cpus.floor() as usize).max(1);
        let entrypoint = format!(
            "{} sweep task {} {i} --threads {threads} --via {}",
            quote(&exe.display().to_string()),
            quote(&sweep.manifest.display().to_string()),
            quote(&format!("ray {sid}"))
        );
        client
            .submit(&sid, &entrypoint, num_cpus, &[("sweep", &sweep.name), ("variant", &v.id)])
            .with_context(|| format!("submitting variant {i}"))?;
        let s = Submission { submission_id: sid, index: i, submitted: super::state::unix_now() };
        all.push(s.clone());
        new.push(s);
        // Record as we go: a failure half-way leaves every accepted job on file.
        crate::output::ensure_dir(&sweep.sweep_dir().join("ray"))?;
        crate::output::write_json(&submissions_path(sweep), &all)?;
    }
    Ok(new)
}

/// Polls `subs` every `poll` until each is terminal, saving each one's log as it ends; returns
/// `(index, status, message)` for every job that did not succeed.
pub fn follow(
    sweep: &Sweep,
    client: &RayClient,
    subs: &[Submission],
    poll: Duration,
    progress: &dyn Progress,
) -> Result<Vec<(usize, String, String)>> {
    start_episodes(sweep, progress);
    let mut open: Vec<&Submission> = subs.iter().collect();
    let mut bad = Vec::new();
    let mut misses = 0;
    while !open.is_empty() {
        progress.set_position(episodes_done(sweep));
        let mut still = Vec::new();
        for s in open {
            match client.status(&s.submission_id) {
                Ok((st, msg)) if TERMINAL.contains(&st.as_str()) => {
                    misses = 0;
                    save_log(sweep, client, s);
                    if st != "SUCCEEDED" {
                        bad.push((s.index, st, msg));
                    }
                }
                Ok(_) => {
                    misses = 0;
                    still.push(s);
                }
                Err(e) => {
                    misses += 1;
                    if misses >= 10 {
                        progress.finish();
                        return Err(e.context("lost the Ray job server; the jobs go on: check with `sweep status`"));
                    }
                    still.push(s);
                }
            }
        }
        open = still;
        progress.message(&format!("episodes of {} runs, {} Ray jobs open", sweep.variants.len(), open.len()));
        if !open.is_empty() {
            std::thread::sleep(poll);
        }
    }
    progress.set_position(episodes_done(sweep));
    progress.finish();
    Ok(bad)
}

fn save_log(sweep: &Sweep, client: &RayClient, s: &Submission) {
    match client.logs(&s.submission_id) {
        Ok(text) => super::task::append_log(
            &sweep.log(s.index),
            &format!("--- Ray job {} ---\n{}", s.submission_id, text.trim_end()),
        ),
        Err(e) => tracing::warn!("no log for {}: {}", s.submission_id, e.chain()),
    }
}

/// The sweep's submissions that have not ended yet (each variant's latest).
pub fn open(sweep: &Sweep, client: &RayClient) -> Result<Vec<Submission>> {
    let mut latest: std::collections::BTreeMap<usize, Submission> = std::collections::BTreeMap::new();
    for s in submissions(sweep)? {
        latest.insert(s.index, s);
    }
    let mut out = Vec::new();
    for s in latest.into_values() {
        let (st, _) = client.status(&s.submission_id)?;
        if !TERMINAL.contains(&st.as_str()) {
            out.push(s);
        }
    }
    Ok(out)
}

/// Stops the sweep's open jobs of `indices` (all of them when empty); returns how many.
pub fn cancel(sweep: &Sweep, client: &RayClient, indices: &[usize]) -> Result<usize> {
    let mut n = 0;
    for s in submissions(sweep)? {
        if !indices.is_empty() && !indices.contains(&s.index) {
            continue;
        }
        let (st, _) = client.status(&s.submission_id)?;
        if !TERMINAL.contains(&st.as_str()) {
            client.stop(&s.submission_id)?;
            n += 1;
        }
    }
    Ok(n)
}
