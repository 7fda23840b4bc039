//! `mcmot serve`: the HTTP tracking service (docs/design.md §11).
use crate::serve::config::ServeConfig;
use anyhow::Result;
use std::net::SocketAddr;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct ServeArgs {
    /// Serve config (TOML); `MCMOT_SERVE_<KEY>` variables override its keys.
    #[arg(long, default_value = "configs/serve.toml")]
    pub config: PathBuf,
    /// Checkpoint to serve, over the config's `model`.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Address to listen on, over the config's `listen` (port 0 picks a free port).
    #[arg(long)]
    pub listen: Option<SocketAddr>,
}

pub fn run(args: ServeArgs) -> Result<()> {
    let mut config = ServeConfig::load(Some(&args.config), std::env::vars())?;
    if let Some(model) = args.model {
        config.model = Some(model);
    }
    if let Some(listen) = args.listen {
        config.listen = listen;
    }
    crate::serve::server::run(config, super::track::num_threads())
}
