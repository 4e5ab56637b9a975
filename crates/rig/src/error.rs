//! The rig's error type.

use crate::config::ConfigError;
use crate::devices::CarriageError;
use crate::dxl::DxlError;
use crate::rdt::RdtError;

/// What can go wrong setting up or running the rig.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RigError {
    /// The servo bus.
    #[error(transparent)]
    Dxl(#[from] DxlError),
    /// The force/torque sensor.
    #[error(transparent)]
    Rdt(#[from] RdtError),
    /// The carriage.
    #[error(transparent)]
    Carriage(#[from] CarriageError),
    /// The configuration.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// Opening a device or a file.
    #[error("{0}")]
    Io(String),
    /// A value handed to the rig is out of range.
    #[error("{0}")]
    Invalid(String),
}
