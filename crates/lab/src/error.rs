//! The one error type of the lab, sorted by kind, with the context a person needs to act on it.
//!
//! Every failure of a stage is a [`LabError`]. Its kind ([`ErrorKind`]) says whose move it is:
//! the user's input was refused, a file could not be read or written, a file's contents are
//! malformed, a device or a job engine failed, or an engine (the simulator, the learner)
//! refused its inputs. [`Context`] adds what the lab was doing, like `anyhow::Context`, without
//! losing the kind underneath; the front ends print the chain and map the kind to an exit code.

use std::error::Error as StdError;
use std::fmt::Display;

/// A boxed error of one of the crates the lab drives.
pub type BoxedError = Box<dyn StdError + Send + Sync + 'static>;

/// What went wrong in the lab.
#[derive(Debug, thiserror::Error)]
pub enum LabError {
    /// The user's input was refused: an option, a setting, a combination of them.
    #[error("{0}")]
    Invalid(String),
    /// A file or directory could not be read or written.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// A file's contents are malformed (JSON, TOML, CSV, a checkpoint, a log).
    #[error(transparent)]
    Format(BoxedError),
    /// A device, its link or a job engine (Slurm, Ray) failed.
    #[error(transparent)]
    Device(BoxedError),
    /// An engine (simulator, learner, statistics) refused its inputs or failed.
    #[error(transparent)]
    Engine(BoxedError),
    /// What the lab was doing when `source` happened.
    #[error("{context}")]
    Context {
        /// What was being done, e.g. "reading runs/x/config.toml".
        context: String,
        /// The failure underneath.
        #[source]
        source: Box<LabError>,
    },
}

/// The kind of a [`LabError`], with its context peeled off.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// See [`LabError::Invalid`].
    Invalid,
    /// See [`LabError::Io`].
    Io,
    /// See [`LabError::Format`].
    Format,
    /// See [`LabError::Device`].
    Device,
    /// See [`LabError::Engine`].
    Engine,
}

impl LabError {
    /// A refusal of the user's input, with its reason.
    pub fn invalid(reason: impl Display) -> Self {
        LabError::Invalid(reason.to_string())
    }

    /// The kind under all context.
    pub fn kind(&self) -> ErrorKind {
        match self {
            LabError::Invalid(_) => ErrorKind::Invalid,
            LabError::Io(_) => ErrorKind::Io,
            LabError::Format(_) => ErrorKind::Format,
            LabError::Device(_) => ErrorKind::Device,
            LabError::Engine(_) => ErrorKind::Engine,
            LabError::Context { source, .. } => source.kind(),
        }
    }

    /// The message with every cause after it on one line: see [`one_line`].
    pub fn chain(&self) -> String {
        one_line(self)
    }

    /// This error with `context` in front.
    pub fn context(self, context: impl Display) -> Self {
        LabError::Context { context: context.to_string(), source: Box::new(self) }
    }
}

/// `error` and its causes as one line, `: `-separated like `anyhow`'s `{:#}`, for a person to
/// read once: a cause whose text its outer message already ends with is not repeated (an error
/// that prints its source *and* returns it from `source()`), and line breaks inside a message
/// become spaces.
pub fn one_line(error: &(dyn StdError + 'static)) -> String {
    let mut text = String::new();
    let mut cause = Some(error);
    while let Some(c) = cause {
        let message = c.to_string().split_whitespace().collect::<Vec<_>>().join(" ");
        if !message.is_empty() && !text.ends_with(&message) {
            if !text.is_empty() {
                text.push_str(": ");
            }
            text.push_str(&message);
        }
        cause = c.source();
    }
    text
}

/// The first [`ErrorKind`] in the causes of `error` (any error type, such as `anyhow`'s chain
/// of a front end), or `None` when no cause is a [`LabError`].
pub fn kind_of(error: &(dyn StdError + 'static)) -> Option<ErrorKind> {
    let mut cause = Some(error);
    while let Some(c) = cause {
        if let Some(e) = c.downcast_ref::<LabError>() {
            return Some(e.kind());
        }
        cause = c.source();
    }
    None
}

/// The lab's result type.
pub type Result<T, E = LabError> = std::result::Result<T, E>;

/// Adds what the lab was doing to a failure (`anyhow::Context`'s two methods, kept typed).
pub trait Context<T> {
    /// Wraps the error with `context`.
    fn context<C: Display>(self, context: C) -> Result<T>;
    /// Wraps the error with the context `f` builds, only on failure.
    fn with_context<C: Display, F: FnOnce() -> C>(self, f: F) -> Result<T>;
}

impl<T, E: Into<LabError>> Context<T> for std::result::Result<T, E> {
    fn context<C: Display>(self, context: C) -> Result<T> {
        self.map_err(|e| e.into().context(context))
    }
    fn with_context<C: Display, F: FnOnce() -> C>(self, f: F) -> Result<T> {
        self.map_err(|e| e.into().context(f()))
    }
}

/// A missing value is a refused input, described by the context.
impl<T> Context<T> for Option<T> {
    fn context<C: Display>(self, context: C) -> Result<T> {
        self.ok_or_else(|| LabError::invalid(context))
    }
    fn with_context<C: Display, F: FnOnce() -> C>(self, f: F) -> Result<T> {
        self.ok_or_else(|| LabError::invalid(f()))
    }
}

/// Returns early with a [`LabError::Invalid`] built like `format!`.
macro_rules! bail {
    ($($arg:tt)*) => {
        return Err($crate::error::LabError::Invalid(format!($($arg)*)))
    };
}
pub(crate) use bail;

/// A [`LabError::Invalid`] built like `format!`.
macro_rules! invalid {
    ($($arg:tt)*) => {
        $crate::error::LabError::Invalid(format!($($arg)*))
    };
}
pub(crate) use invalid;

/// `From` for the errors of the crates the lab drives, each filed under its kind.
macro_rules! file_under {
    ($kind:ident: $($ty:ty),+ $(,)?) => {
        $(impl From<$ty> for LabError {
            fn from(e: $ty) -> Self {
                LabError::$kind(Box::new(e))
            }
        })+
    };
}

file_under!(Format: safeswim_core::toml_text::TomlError, serde_json::Error, toml::de::Error, toml::ser::Error, csv::Error, std::num::ParseFloatError,
    std::num::ParseIntError, safeswim_rig::config::ConfigError, csv::IntoInnerError<csv::Writer<Vec<u8>>>);
file_under!(Device: safeswim_rig::RigError, ureq::Error);
file_under!(Engine: safeswim_core::env::EnvError,
    safeswim_core::randomize::RandomizeError, safeswim_core::stats::StatsError, safeswim_core::gait::GaitError,
    safeswim_core::demo::DemoError, safeswim_core::primitive::PrimitiveError,
    safeswim_sim::quadruped::QuadError, safeswim_sim::calibrate::CalibrationError, safeswim_sim::PlantError, rayon::ThreadPoolBuildError);

/// A `--set` that names no setting or is not `KEY=VALUE` is the user's input refused.
impl From<safeswim_core::overrides::OverrideError> for LabError {
    fn from(e: safeswim_core::overrides::OverrideError) -> Self {
        LabError::Invalid(e.to_string())
    }
}

/// A learner failure by what it is about: a setting out of range is refused input, a
/// configuration, checkpoint or demonstration file that does not read is input data, the rest
/// is the engine's.
impl From<safeswim_learn::LearnError> for LabError {
    fn from(e: safeswim_learn::LearnError) -> Self {
        use safeswim_learn::LearnError as L;
        match e {
            L::InvalidConfig { .. } => LabError::Invalid(e.to_string()),
            L::ConfigToml(_) | L::Checkpoint { .. } | L::Demonstrations(_) | L::Io { .. } => {
                LabError::Format(Box::new(e))
            }
            _ => LabError::Engine(Box::new(e)),
        }
    }
}

/// A parameter file that does not read is input data; a value outside its physical range is a
/// refused setting.
impl From<safeswim_sim::params::ParamsError> for LabError {
    fn from(e: safeswim_sim::params::ParamsError) -> Self {
        use safeswim_sim::params::ParamsError as P;
        match e {
            P::Invalid { .. } => LabError::Invalid(e.to_string()),
            _ => LabError::Format(Box::new(e)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn context_keeps_the_kind_and_chains_the_cause() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "gone");
        let e: LabError = Err::<(), _>(io).context("reading a.toml").unwrap_err().context("loading the run");
        assert_eq!(e.kind(), ErrorKind::Io);
        assert_eq!(e.to_string(), "loading the run");
        let chain: Vec<String> = std::iter::successors(Some(&e as &dyn StdError), |e: &&dyn StdError| (*e).source())
            .map(|e| e.to_string())
            .collect();
        assert_eq!(chain, ["loading the run", "reading a.toml", "gone"]);
        assert_eq!(e.chain(), "loading the run: reading a.toml: gone");
        assert_eq!(kind_of(&e), Some(ErrorKind::Io));
    }

    /// An error that prints its source and also returns it, as `#[error("…: {source}")]` with a
    /// `source` field does.
    #[derive(Debug, thiserror::Error)]
    #[error("cannot read a.toml: {source}")]
    struct Repeats {
        source: std::io::Error,
    }

    #[test]
    fn one_line_says_each_cause_once_on_one_line() {
        let gone = std::io::Error::new(std::io::ErrorKind::NotFound, "No such file (os error 2)");
        let e = LabError::Engine(Box::new(Repeats { source: gone })).context("loading\n  the run");
        assert_eq!(one_line(&e), "loading the run: cannot read a.toml: No such file (os error 2)");
        assert_eq!(None::<u8>.context("no value").unwrap_err().kind(), ErrorKind::Invalid);
    }
}
