//! `nlslam world ...` (being built; see the open issues).

/// World subcommands.
#[derive(clap::Subcommand)]
pub enum WorldCommand {
    /// Validate a world file and print a JSON summary.
    Check {
        /// World file.
        file: std::path::PathBuf,
    },
}

/// Run the command.
pub fn run(_cmd: WorldCommand) -> anyhow::Result<()> {
    anyhow::bail!("`nlslam world` is not built yet")
}
