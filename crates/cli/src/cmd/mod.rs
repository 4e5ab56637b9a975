//! One module per subcommand: its clap options, a call into `safeswim_lab`, and what it prints.

pub mod animate;
pub mod bf_search;
pub mod calibrate;
pub mod eval;
pub mod imitate;
pub mod pid_plant;
pub mod record_gait;
pub mod reproduce;
pub mod rig;
pub mod robustness;
pub mod sim;
pub mod sweep;
pub mod swim;
pub mod train;
