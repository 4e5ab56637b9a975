//! The error of the Python core types: every failure of building, resetting or stepping an
//! environment, typed so that the bindings choose the Python exception by kind (a bad argument
//! is a `ValueError`, a call out of order a `RuntimeError`) rather than by message text.

use safeswim_core::spectrum::SpectrumError;
use safeswim_core::EnvError;
use safeswim_sim::{ParamsError, QuadError};

/// Why an environment call failed; nothing moved.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CoreError {
    /// The simulator's parameters were refused.
    #[error(transparent)]
    Params(#[from] ParamsError),
    /// The quadruped simulator refused its parameters or failed.
    #[error(transparent)]
    Quad(#[from] QuadError),
    /// The online cost estimator's settings were refused.
    #[error(transparent)]
    Cost(#[from] SpectrumError),
    /// The towing-tank simulator failed at reset.
    #[error(transparent)]
    Env(#[from] EnvError),
    /// An argument of the wrong length or value (a NaN action, a missing seed).
    #[error("{0}")]
    BadInput(String),
    /// `step` before `reset` or after the episode ended.
    #[error("step called on an episode that is not running; call reset first")]
    NotRunning,
    /// One environment of a batch failed.
    #[error("env {index}: {source}")]
    InBatch {
        /// Its index in the batch.
        index: usize,
        /// What it reported.
        #[source]
        source: Box<CoreError>,
    },
}

impl CoreError {
    /// A cost name that is none of `names`, the valid ones listed in the message.
    pub fn unknown_cost(name: &str, names: &[&str]) -> Self {
        CoreError::BadInput(format!("unknown cost {name:?}; the valid costs are: {}", names.join(", ")))
    }

    /// True for a call made out of order (step without reset), false for a bad argument or
    /// configuration.
    pub fn is_out_of_order(&self) -> bool {
        match self {
            CoreError::NotRunning => true,
            CoreError::InBatch { source, .. } => source.is_out_of_order(),
            _ => false,
        }
    }
}

/// The Python exception a failure of the experiment pipeline ([`safeswim_lab`]) raises.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PyErrorKind {
    /// `ValueError`: an argument, setting or file content was refused.
    Value,
    /// `FileNotFoundError`: a file or directory the call needs is missing.
    FileNotFound,
    /// `FileExistsError`: something is in the way of a file to be written.
    FileExists,
    /// `PermissionError`: a file could not be read or written for lack of permission.
    Permission,
    /// `OSError`: any other failure of reading or writing files.
    Os,
    /// `RuntimeError`: the simulation, the learner or a device failed while running.
    Runtime,
}

/// Which exception `e` is: the lab's kind decides ([`safeswim_lab::error::ErrorKind`]):
///
/// - `Invalid` (a refused option or combination), `Format` (a malformed file) and an engine's
///   refusal of its inputs (a bad override, parameter or configuration): `ValueError`;
/// - `Io`: by the operating system's error, `FileNotFoundError`, `FileExistsError`,
///   `PermissionError`, else `OSError`;
/// - an engine failing while it runs (a simulation that became non-finite, a learner's
///   environment error) and `Device` (the rig, a job engine): `RuntimeError`.
pub fn lab_error_kind(e: &safeswim_lab::error::LabError) -> PyErrorKind {
    use safeswim_lab::error::LabError;
    use safeswim_learn::LearnError;
    match e {
        LabError::Context { source, .. } => lab_error_kind(source),
        LabError::Invalid(_) | LabError::Format(_) => PyErrorKind::Value,
        LabError::Io(io) => match io.kind() {
            std::io::ErrorKind::NotFound => PyErrorKind::FileNotFound,
            std::io::ErrorKind::AlreadyExists => PyErrorKind::FileExists,
            std::io::ErrorKind::PermissionDenied => PyErrorKind::Permission,
            _ => PyErrorKind::Os,
        },
        LabError::Device(_) => PyErrorKind::Runtime,
        LabError::Engine(source) => {
            let running = source.downcast_ref::<EnvError>().is_some()
                || matches!(
                    source.downcast_ref::<LearnError>(),
                    Some(LearnError::Env { .. } | LearnError::NonFinite { .. })
                );
            if running {
                PyErrorKind::Runtime
            } else {
                PyErrorKind::Value
            }
        }
    }
}

/// The message of a lab failure as one line: what was being done, then each cause, `: `-separated.
pub fn lab_error_message(e: &safeswim_lab::error::LabError) -> String {
    e.chain().lines().map(str::trim).filter(|l| !l.is_empty()).collect::<Vec<_>>().join(" ")
}

/// `e` as the Python exception [`lab_error_kind`] chooses, with [`lab_error_message`].
#[cfg(feature = "extension-module")]
pub(crate) fn lab_py_err(e: safeswim_lab::error::LabError) -> pyo3::PyErr {
    use pyo3::exceptions::*;
    let message = lab_error_message(&e);
    match lab_error_kind(&e) {
        PyErrorKind::Value => PyValueError::new_err(message),
        PyErrorKind::FileNotFound => PyFileNotFoundError::new_err(message),
        PyErrorKind::FileExists => PyFileExistsError::new_err(message),
        PyErrorKind::Permission => PyPermissionError::new_err(message),
        PyErrorKind::Os => PyOSError::new_err(message),
        PyErrorKind::Runtime => PyRuntimeError::new_err(message),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use safeswim_lab::error::{Context, LabError};

    #[test]
    fn lab_errors_map_to_python_exceptions_by_kind() {
        let missing = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        let e = Err::<(), _>(missing).context("reading runs/x/run.json").unwrap_err().context("loading the run");
        assert_eq!(lab_error_kind(&e), PyErrorKind::FileNotFound);
        assert_eq!(lab_error_message(&e), "loading the run: reading runs/x/run.json: no such file");
        assert_eq!(lab_error_kind(&LabError::invalid("bad\nchoice")), PyErrorKind::Value);
        assert_eq!(lab_error_message(&LabError::invalid("bad\nchoice")), "bad choice");
        let refused: LabError = safeswim_core::overrides::OverrideError::UnknownKey { key: "x.y".into() }.into();
        assert_eq!(lab_error_kind(&refused.context("--set")), PyErrorKind::Value);
        let blew_up: LabError = EnvError::NotRunning.into();
        assert_eq!(lab_error_kind(&blew_up), PyErrorKind::Runtime);
    }
}
