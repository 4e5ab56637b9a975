//! `safeswim`: safe reinforcement learning of swimming gaits for paddling robots. The command
//! line lives in the `safeswim_cli` library; see `safeswim --help`.

fn main() -> std::process::ExitCode {
    safeswim_cli::main()
}
