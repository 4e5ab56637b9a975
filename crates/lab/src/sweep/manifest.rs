//! The sweep manifest: a base training run, axes whose product are the variants, and where the
//! runs go.
//!
//! ```toml
//! name = "kp-study"                    # default: the file's stem
//! out = "runs/kp-study"                # relative to the manifest's folder; default: next to it
//! dir = "{preset}-s{seed}-{id}"        # each variant's run directory under `out`
//!
//! [base]                               # what every variant starts from
//! preset = "acppo-pid"
//! episodes = 400
//! demos = "runs/bf-search/demonstrations.json"
//! il = "runs/il/model.ckpt"
//! # config = "learner.toml"; params = "tank.toml"; sets = ["pid.kp=0.5"]; seed = 0
//!
//! [axes]                               # the product of these lists
//! seed = [0, 1, 2]
//! preset = ["cppo-pid", "acppo-pid"]
//! "pid.kp" = [0.1, 0.5]                # any key `train --set` takes
//! # params = ["a.toml", "b.toml"]; config = ["x.toml", "y.toml"]
//! ```
//!
//! Several grids with different bases are `[[group]]` tables (each with `name`, optional `dir`,
//! `preset`, `episodes`, `config`, `params`, `sets` added to the base's, and its own `axes`),
//! in place of the top-level `[axes]`.
//!
//! **Variants.** Within a group the axes are taken in the order of their keys, `seed` always
//! last, and the product is enumerated with the last axis changing fastest, so the seeds of one
//! setting are neighbours; groups follow in file order. A variant's index is its place in that
//! list (Slurm's array index), its id a content hash: the first 12 hex digits of the SHA-256 of
//! the preset, the fully resolved learner configuration and simulator parameters, and the
//! contents of the demonstrations and (when used) the imitation model. Reformatting the
//! manifest, renaming a file or reordering the axes keeps every id; changing anything a run
//! depends on changes it. Two variants with the same id are refused, as are unknown keys, empty
//! or non-list axes, `--set` keys the learner config does not have and directory templates that
//! do not give every variant its own directory — all before anything runs.

use crate::error::{bail, Context, Result};
use crate::inputs::load_params;
use crate::run_dir::RunDir;
use crate::train::{Session, StartFiles, TrainPlan, TrainSpec};
use safeswim_core::toml_text;
use safeswim_learn::preset::Preset;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

/// The folder under `out` that holds the sweep's own files (manifest copy, variant list, logs,
/// submissions); no variant may use it as its run directory.
pub const SWEEP_DIR: &str = "sweep";

/// Default run-directory template.
const DEFAULT_DIR: &str = "{preset}-s{seed}-{id}";

/// The manifest as written.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ManifestFile {
    /// Name of the sweep (job names, submission ids); default: the file's stem.
    pub name: Option<String>,
    /// Root of the run directories, relative to the manifest's folder.
    pub out: Option<PathBuf>,
    /// Run-directory template: `{id}`, `{index}`, `{group}`, `{preset}`, `{seed}` and any axis
    /// key of the variant's group in braces.
    pub dir: Option<String>,
    /// What every variant starts from.
    #[serde(default)]
    pub base: Base,
    /// The axes of the single grid (when there are no groups).
    #[serde(default)]
    pub axes: BTreeMap<String, toml::Value>,
    /// Several grids, each with its own base changes and axes.
    #[serde(default)]
    pub group: Vec<Group>,
    /// Slurm settings.
    #[serde(default)]
    pub slurm: SlurmSettings,
    /// Ray settings.
    #[serde(default)]
    pub ray: RaySettings,
}

/// The base training run.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Base {
    /// Method preset (default `acppo-pid`).
    pub preset: Option<String>,
    /// Seed when no axis sets it (default 0).
    pub seed: Option<u64>,
    /// Training episodes (default: the config's).
    pub episodes: Option<u64>,
    /// Learner configuration file.
    pub config: Option<PathBuf>,
    /// Simulator parameter file.
    pub params: Option<PathBuf>,
    /// `--set` overrides of the learner configuration, applied after the preset.
    #[serde(default)]
    pub sets: Vec<String>,
    /// Demonstrations (`bf-search`).
    pub demos: Option<PathBuf>,
    /// Imitation model (`imitate`), needed by IL-initialised presets.
    pub il: Option<PathBuf>,
}

/// One grid of a manifest with several.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Group {
    /// Name (the `{group}` of templates and of `collect`'s table).
    pub name: String,
    /// Run-directory template (default: the manifest's).
    pub dir: Option<String>,
    /// Preset instead of the base's.
    pub preset: Option<String>,
    /// Episodes instead of the base's.
    pub episodes: Option<u64>,
    /// Learner configuration instead of the base's.
    pub config: Option<PathBuf>,
    /// Simulator parameters instead of the base's.
    pub params: Option<PathBuf>,
    /// More `--set` overrides, after the base's.
    #[serde(default)]
    pub sets: Vec<String>,
    /// The group's axes.
    #[serde(default)]
    pub axes: BTreeMap<String, toml::Value>,
}

/// `[slurm]`: defaults of `sweep run --backend slurm`, each overridable on the command line.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SlurmSettings {
    /// `--partition`.
    pub partition: Option<String>,
    /// `--time` (e.g. `"02:00:00"`).
    pub time: Option<String>,
    /// `--cpus-per-task` (default 1).
    pub cpus_per_task: Option<u32>,
    /// `--mem` (e.g. `"2G"`).
    pub mem: Option<String>,
    /// `--account`.
    pub account: Option<String>,
    /// At most this many array tasks at once (`--array=…%P`).
    pub max_parallel: Option<u32>,
    /// More `#SBATCH` options, verbatim (e.g. `"--qos=short"`).
    #[serde(default)]
    pub extra: Vec<String>,
    /// Shell lines run before the task (e.g. `"module load rust"`).
    #[serde(default)]
    pub setup: Vec<String>,
}

/// `[ray]`: defaults of `sweep run --backend ray`.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RaySettings {
    /// Address of the Ray dashboard's job server, e.g. `http://127.0.0.1:8265`.
    pub address: Option<String>,
    /// CPUs reserved for each task's entrypoint (default 1).
    pub num_cpus: Option<f64>,
    /// File holding the cluster's auth token (sent as a bearer token only when set).
    pub token_file: Option<PathBuf>,
}

/// One resolved variant: a training run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Variant {
    /// Place in the sweep (Slurm's array index).
    pub index: usize,
    /// Content hash.
    pub id: String,
    /// Group name (`""` for a manifest without groups).
    pub group: String,
    /// Run directory.
    pub dir: PathBuf,
    /// Preset name.
    pub preset: String,
    /// Seed.
    pub seed: u64,
    /// Training episodes.
    pub episodes: u64,
    /// Learner configuration file, if any.
    pub config: Option<PathBuf>,
    /// Simulator parameter file, if any.
    pub params: Option<PathBuf>,
    /// `--set` overrides, in order.
    pub sets: Vec<String>,
    /// Demonstrations.
    pub demos: PathBuf,
    /// Imitation model.
    pub il: PathBuf,
    /// This variant's value of every axis of its group other than `seed` (for tables).
    pub axes: Vec<(String, String)>,
}

impl Variant {
    /// The training run of this variant.
    pub fn train_spec(&self) -> Result<TrainSpec> {
        let preset = self.preset.parse::<Preset>().map_err(|e| crate::error::invalid!("preset: {e}"))?;
        Ok(TrainSpec {
            preset,
            seed: self.seed,
            episodes: Some(self.episodes),
            config: self.config.clone(),
            sets: self.sets.clone(),
            start: StartFiles { params: self.params.clone(), demos: self.demos.clone(), il: self.il.clone() },
            out: Some(self.dir.clone()),
            rig: None,
        })
    }

    /// Opens this variant's run: a fresh one, or a resume when its directory holds a checkpoint.
    pub fn open_session(&self, threads: usize) -> Result<Session> {
        crate::bounds::threads("--threads", threads)?;
        let mut s = if RunDir::at(&self.dir).checkpoint().exists() {
            Session::resume(&self.dir, None)?
        } else {
            Session::start(&TrainPlan::resolve(&self.train_spec()?)?)?
        };
        s.set_threads(threads)?;
        Ok(s)
    }

    /// A short description: group, preset, seed and axis values.
    pub fn label(&self) -> String {
        let mut s = if self.group.is_empty() { String::new() } else { format!("{} ", self.group) };
        s.push_str(&format!("{} s{}", self.preset, self.seed));
        for (k, v) in &self.axes {
            if k != "preset" {
                s.push_str(&format!(" {k}={v}"));
            }
        }
        s
    }

    /// The setting this variant is a seed of: everything but the seed (`collect`'s rows).
    pub fn setting(&self) -> String {
        let mut parts: Vec<String> = Vec::new();
        if !self.group.is_empty() {
            parts.push(self.group.clone());
        }
        parts.push(self.preset.clone());
        parts.extend(self.axes.iter().filter(|(k, _)| k != "preset").map(|(k, v)| format!("{k}={v}")));
        parts.join(" ")
    }
}

/// A resolved manifest.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// Name.
    pub name: String,
    /// The manifest file (absolute).
    pub manifest: PathBuf,
    /// Root of the run directories (absolute).
    pub out: PathBuf,
    /// The manifest as written.
    pub file: ManifestFile,
    /// Every variant, in index order.
    pub variants: Vec<Variant>,
}

impl Sweep {
    /// The sweep's own folder (`out/sweep`).
    pub fn sweep_dir(&self) -> PathBuf {
        self.out.join(SWEEP_DIR)
    }

    /// Where variant `index`'s task log goes.
    pub fn log(&self, index: usize) -> PathBuf {
        self.sweep_dir().join("logs").join(format!("{index}.log"))
    }

    /// Reads, checks and resolves the manifest at `path`.
    pub fn load(path: &Path) -> Result<Sweep> {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading manifest {}", path.display()))?;
        let file: ManifestFile = toml_text::parse(&text, &path.display().to_string()).context("malformed manifest")?;
        let manifest = std::path::absolute(path).with_context(|| format!("resolving {}", path.display()))?;
        Sweep::resolve(file, &manifest).with_context(|| format!("manifest {}", path.display()))
    }

    /// Resolves `file`, whose relative paths are taken from `manifest`'s folder.
    pub fn resolve(file: ManifestFile, manifest: &Path) -> Result<Sweep> {
        let folder = manifest.parent().unwrap_or(Path::new(".")).to_path_buf();
        let at = |p: &Path| if p.is_absolute() { p.to_path_buf() } else { folder.join(p) };
        let stem = manifest.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "sweep".into());
        let name = file.name.clone().unwrap_or(stem.clone());
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c)) {
            bail!("name {name:?}: use letters, digits, '-', '_' and '.' only (it names jobs)");
        }
        let out = at(file.out.as_deref().unwrap_or(Path::new(&stem)));
        if !file.group.is_empty() && !file.axes.is_empty() {
            bail!("give either [axes] or [[group]] tables, not both");
        }
        let groups: Vec<Group> = if file.group.is_empty() {
            vec![Group { axes: file.axes.clone(), ..Group::default() }]
        } else {
            file.group.clone()
        };
        let mut names = std::collections::HashSet::new();
        for g in &file.group {
            if g.name.is_empty() || !names.insert(g.name.clone()) {
                bail!("every [[group]] needs a name of its own (found {:?} twice or empty)", g.name);
            }
        }
        let demos = at(file.base.demos.as_deref().unwrap_or(Path::new("runs/bf-search/demonstrations.json")));
        let il = at(file.base.il.as_deref().unwrap_or(Path::new("runs/il/model.ckpt")));
        let mut hasher_inputs = HashCache::default();
        let mut variants = Vec::new();
        for g in &groups {
            let axes = axes_of(&g.axes).with_context(|| group_context(g))?;
            let template = g.dir.clone().or(file.dir.clone()).unwrap_or(DEFAULT_DIR.to_string());
            let count: usize = axes.iter().map(|(_, v)| v.len()).product();
            for k in 0..count {
                // Mixed-radix digits of k, the last axis fastest.
                let mut pick = vec![0; axes.len()];
                let mut rest = k;
                for (i, (_, values)) in axes.iter().enumerate().rev() {
                    pick[i] = rest % values.len();
                    rest /= values.len();
                }
                let mut v = Draft {
                    preset: g.preset.clone().or(file.base.preset.clone()).unwrap_or("acppo-pid".into()),
                    seed: file.base.seed.unwrap_or(0),
                    episodes: g.episodes.or(file.base.episodes),
                    config: g.config.as_deref().or(file.base.config.as_deref()).map(at),
                    params: g.params.as_deref().or(file.base.params.as_deref()).map(at),
                    sets: file.base.sets.iter().chain(&g.sets).cloned().collect(),
                    shown: Vec::new(),
                };
                for ((key, values), &i) in axes.iter().zip(&pick) {
                    v.set(key, &values[i], &at);
                }
                let index = variants.len();
                let variant = v
                    .finish(index, &g.name, &template, &out, &demos, &il, &mut hasher_inputs)
                    .with_context(|| format!("{} (variant {index})", group_context(g)))?;
                variants.push(variant);
            }
        }
        check_unique(&variants)?;
        Ok(Sweep { name, manifest: manifest.to_path_buf(), out, file, variants })
    }

    /// Writes the manifest as given and the resolved variant list into `out/sweep/`.
    pub fn write_record(&self) -> Result<()> {
        let dir = self.sweep_dir();
        crate::output::ensure_dir(&dir)?;
        let text = toml::to_string_pretty(&self.file).context("serialising the manifest")?;
        safeswim_core::io::write_atomic(&dir.join("manifest.toml"), text.as_bytes())?;
        crate::output::write_json(&dir.join("variants.json"), &self.variants)
    }
}

fn group_context(g: &Group) -> String {
    if g.name.is_empty() {
        "[axes]".into()
    } else {
        format!("[[group]] {:?}", g.name)
    }
}

/// One axis value.
#[derive(Debug, Clone)]
enum AxisValue {
    Seed(u64),
    Text(String),
    /// A learner-config value, as its TOML literal.
    Set(String),
}

/// The group's axes in enumeration order (keys sorted, `seed` last), each checked.
fn axes_of(table: &BTreeMap<String, toml::Value>) -> Result<Vec<(String, Vec<AxisValue>)>> {
    let mut axes = Vec::new();
    for (key, value) in table {
        let toml::Value::Array(items) = value else {
            bail!("axis {key:?} must be a list of values, got {value}");
        };
        if items.is_empty() {
            bail!("axis {key:?} is empty: a sweep over it would have no variants");
        }
        let values = items
            .iter()
            .map(|item| match (key.as_str(), item) {
                ("seed", toml::Value::Integer(n)) if *n >= 0 => Ok(AxisValue::Seed(*n as u64)),
                ("seed", other) => bail!("axis \"seed\": {other} is not a non-negative integer"),
                ("preset" | "params" | "config", toml::Value::String(s)) => Ok(AxisValue::Text(s.clone())),
                ("preset" | "params" | "config", other) => bail!("axis {key:?}: {other} is not a string"),
                (_, other) => Ok(AxisValue::Set(other.to_string())),
            })
            .collect::<Result<Vec<_>>>()?;
        axes.push((key.clone(), values));
    }
    axes.sort_by_key(|(k, _)| (k == "seed", k.clone()));
    Ok(axes)
}

/// A variant being assembled.
struct Draft {
    preset: String,
    seed: u64,
    episodes: Option<u64>,
    config: Option<PathBuf>,
    params: Option<PathBuf>,
    sets: Vec<String>,
    /// Non-seed axis values for display and templates.
    shown: Vec<(String, String)>,
}

impl Draft {
    fn set(&mut self, key: &str, value: &AxisValue, at: &impl Fn(&Path) -> PathBuf) {
        match (key, value) {
            ("seed", AxisValue::Seed(n)) => self.seed = *n,
            ("preset", AxisValue::Text(s)) => {
                self.preset = s.clone();
                self.shown.push((key.into(), s.clone()));
            }
            ("params", AxisValue::Text(s)) => {
                self.params = Some(at(Path::new(s)));
                self.shown.push((key.into(), file_stem(s)));
            }
            ("config", AxisValue::Text(s)) => {
                self.config = Some(at(Path::new(s)));
                self.shown.push((key.into(), file_stem(s)));
            }
            (_, AxisValue::Set(literal)) => {
                self.sets.push(format!("{key}={literal}"));
                self.shown.push((key.into(), literal.trim_matches('"').to_string()));
            }
            _ => unreachable!("axes_of types every value by its key"),
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn finish(
        self,
        index: usize,
        group: &str,
        template: &str,
        out: &Path,
        demos: &Path,
        il: &Path,
        cache: &mut HashCache,
    ) -> Result<Variant> {
        let mut v = Variant {
            index,
            id: String::new(),
            group: group.to_string(),
            dir: PathBuf::new(),
            preset: self.preset,
            seed: self.seed,
            episodes: 0,
            config: self.config,
            params: self.params,
            sets: self.sets,
            demos: demos.to_path_buf(),
            il: il.to_path_buf(),
            axes: self.shown,
        };
        let mut spec = v.train_spec()?;
        spec.episodes = self.episodes;
        let cfg = spec.resolve_config()?;
        v.preset = spec.preset.name().to_string();
        v.episodes = cfg.episodes;
        let params = load_params(v.params.as_deref())?;
        let mut h = Sha256::new();
        for part in [v.preset.as_str(), &cfg.to_toml()?, &params.to_toml_string()] {
            h.update((part.len() as u64).to_le_bytes());
            h.update(part.as_bytes());
        }
        h.update(cache.digest(demos, "demonstrations (run `safeswim bf-search`)")?);
        if cfg.il_init {
            h.update(cache.digest(il, "imitation model (run `safeswim imitate`)")?);
        }
        v.id = h.finalize().iter().take(6).map(|b| format!("{b:02x}")).collect();
        let name = expand(template, &v)?;
        if name == SWEEP_DIR {
            bail!("dir template {template:?} gives {SWEEP_DIR:?}, the sweep's own folder");
        }
        v.dir = out.join(name);
        Ok(v)
    }
}

/// SHA-256 of input files, read once per resolution.
#[derive(Default)]
struct HashCache(HashMap<PathBuf, [u8; 32]>);

impl HashCache {
    fn digest(&mut self, path: &Path, what: &str) -> Result<[u8; 32]> {
        if let Some(d) = self.0.get(path) {
            return Ok(*d);
        }
        let bytes = std::fs::read(path).with_context(|| format!("{what}: {}", path.display()))?;
        let d: [u8; 32] = Sha256::digest(&bytes).into();
        self.0.insert(path.to_path_buf(), d);
        Ok(d)
    }
}

fn file_stem(s: &str) -> String {
    Path::new(s).file_stem().map(|x| x.to_string_lossy().into_owned()).unwrap_or_else(|| s.to_string())
}

/// The template with every `{key}` replaced; the result must be one plain path component.
fn expand(template: &str, v: &Variant) -> Result<String> {
    let mut out = String::new();
    let mut rest = template;
    while let Some(open) = rest.find('{') {
        out.push_str(&rest[..open]);
        let close =
            rest[open..].find('}').map(|c| open + c).with_context(|| format!("dir {template:?}: unclosed '{{'"))?;
        let key = &rest[open + 1..close];
        let value = match key {
            "id" => v.id.clone(),
            "index" => v.index.to_string(),
            "group" => v.group.clone(),
            "preset" => v.preset.clone(),
            "seed" => v.seed.to_string(),
            _ => v.axes.iter().find(|(k, _)| k == key).map(|(_, x)| x.clone()).with_context(|| {
                format!(
                    "dir {template:?}: {{{key}}} is neither id, index, group, preset, seed nor an axis of this variant"
                )
            })?,
        };
        out.push_str(&value);
        rest = &rest[close + 1..];
    }
    out.push_str(rest);
    let bad = out.is_empty() || out == "." || out == ".." || out.contains(['/', '\\']);
    if bad {
        bail!("dir {template:?} gives {out:?}, which is not a single directory name");
    }
    Ok(out)
}

/// Every id and every run directory once.
fn check_unique(variants: &[Variant]) -> Result<()> {
    let mut ids: HashMap<&str, usize> = HashMap::new();
    let mut dirs: HashMap<&Path, usize> = HashMap::new();
    for v in variants {
        if let Some(first) = ids.insert(&v.id, v.index) {
            bail!(
                "variants {first} and {} are the same run (id {}: {} and {}); remove the duplicate axis value",
                v.index,
                v.id,
                variants[first].label(),
                v.label()
            );
        }
        if let Some(first) = dirs.insert(&v.dir, v.index) {
            bail!(
                "variants {first} and {} would share the run directory {}; put {{id}} or the differing axis in `dir`",
                v.index,
                v.dir.display()
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A folder with stand-in inputs: ids hash file contents, which need not be valid here.
    fn folder() -> tempfile::TempDir {
        let d = tempfile::tempdir().unwrap();
        std::fs::write(d.path().join("demos.json"), "demonstrations").unwrap();
        std::fs::write(d.path().join("il.ckpt"), "imitation model").unwrap();
        let tank = safeswim_sim::params::DEFAULT_TOML;
        std::fs::write(d.path().join("a.toml"), tank).unwrap();
        std::fs::write(d.path().join("a-copy.toml"), tank).unwrap();
        std::fs::write(d.path().join("b.toml"), tank.replace("episode_steps = 360", "episode_steps = 200")).unwrap();
        d
    }

    fn sweep(dir: &Path, text: &str) -> Result<Sweep> {
        let path = dir.join("m.toml");
        std::fs::write(&path, text).unwrap();
        Sweep::load(&path)
    }

    const BASE: &str = "[base]\nepisodes = 5\ndemos = \"demos.json\"\nil = \"il.ckpt\"\n";

    fn ids(s: &Sweep) -> Vec<String> {
        s.variants.iter().map(|v| v.id.clone()).collect()
    }

    #[test]
    fn the_product_runs_seeds_fastest_and_ids_ignore_layout_and_axis_order() {
        let d = folder();
        let a =
            sweep(d.path(), &format!("{BASE}[axes]\npreset = [\"ppo\", \"cppo-pid\"]\nseed = [3, 4, 5]\n")).unwrap();
        assert_eq!(a.variants.len(), 6);
        let order: Vec<(String, u64)> = a.variants.iter().map(|v| (v.preset.clone(), v.seed)).collect();
        assert_eq!(order[..3], [("ppo".into(), 3), ("ppo".into(), 4), ("ppo".into(), 5)]);
        assert_eq!(order[3], ("cppo-pid".into(), 3));
        // The same sweep written differently: axes swapped, comments, spacing, inline base.
        let b = sweep(
            d.path(),
            "# the same grid\nbase = { episodes = 5, demos = \"demos.json\", il = \"il.ckpt\" }\n\n[axes]\nseed   = [3, 4, 5]   # seeds\npreset = [\"ppo\", \"cppo-pid\"]\n",
        )
        .unwrap();
        assert_eq!(ids(&a), ids(&b));
        assert!(ids(&a).iter().all(|id| id.len() == 12 && id.chars().all(|c| c.is_ascii_hexdigit())));
        assert_eq!(a.variants[0].dir, d.path().join("m").join(format!("ppo-s3-{}", a.variants[0].id)));
    }

    #[test]
    fn ids_follow_the_contents_a_run_depends_on() {
        let d = folder();
        let with = |params: &str, extra: &str| {
            sweep(d.path(), &format!("{BASE}params = {params:?}\n{extra}[axes]\nseed = [0]\n")).unwrap().variants[0]
                .id
                .clone()
        };
        let a = with("a.toml", "");
        assert_eq!(a, with("a-copy.toml", ""), "a renamed file with the same contents is the same run");
        assert_ne!(a, with("b.toml", ""), "other simulator parameters are another run");
        assert_ne!(a, with("a.toml", "sets = [\"pid.kp=0.5\"]\n"), "another learner setting is another run");
        // The imitation model counts only for presets that start from it.
        let no_il = || {
            sweep(d.path(), &format!("{BASE}preset = \"acppo-pid-no-il\"\n[axes]\nseed = [0]\n")).unwrap().variants[0]
                .id
                .clone()
        };
        let before = no_il();
        std::fs::write(d.path().join("il.ckpt"), "another imitation model").unwrap();
        assert_ne!(a, with("a.toml", ""));
        assert_eq!(before, no_il());
    }

    #[test]
    fn setting_axes_become_sets_and_groups_add_their_own_base() {
        let d = folder();
        let s = sweep(
            d.path(),
            &format!(
                "dir = \"{{group}}-{{preset}}-kp{{pid.kp}}-s{{seed}}\"\n{BASE}\n[[group]]\nname = \"tuned\"\npreset = \"cppo-pid\"\n\
                 [group.axes]\n\"pid.kp\" = [0.1, 0.5]\nseed = [0, 1]\n\n[[group]]\nname = \"plain\"\ndir = \"plain-s{{seed}}\"\nparams = \"b.toml\"\n\
                 [group.axes]\nseed = [0]\n"
            ),
        )
        .unwrap();
        assert_eq!(s.variants.len(), 5);
        let v = &s.variants[1];
        assert_eq!((v.group.as_str(), v.preset.as_str(), v.seed), ("tuned", "cppo-pid", 1));
        assert_eq!(v.sets, vec!["pid.kp=0.1".to_string()]);
        assert_eq!(v.dir.file_name().unwrap(), "tuned-cppo-pid-kp0.1-s1");
        assert_eq!(v.setting(), "tuned cppo-pid pid.kp=0.1");
        let plain = &s.variants[4];
        assert_eq!(plain.dir.file_name().unwrap(), "plain-s0");
        assert_eq!(plain.params.as_deref(), Some(d.path().join("b.toml").as_path()));
        assert_eq!(plain.preset, "acppo-pid");
    }
}
