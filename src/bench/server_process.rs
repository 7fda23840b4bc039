//! A real `mcmot serve` child process on 127.0.0.1 with a free port, stopped on drop.
use crate::serve::server::LISTENING_PREFIX;
use anyhow::{bail, Context, Result};
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};

pub struct ServerProcess {
    child: Child,
    pub url: String,
}

impl ServerProcess {
    /// Starts this executable's `serve` with `checkpoint` and `threads` torch threads; waits
    /// until it listens (the model is loaded by then).
    pub fn start(serve_config: &Path, checkpoint: &Path, threads: i32) -> Result<Self> {
        let exe = std::env::current_exe().context("cannot find the mcmot executable")?;
        let mut child = Command::new(exe)
            .arg("serve")
            .arg("--config")
            .arg(serve_config)
            .arg("--model")
            .arg(checkpoint)
            .args(["--listen", "127.0.0.1:0"])
            .env("MCMOT_THREADS", threads.to_string())
            .env("RUST_LOG", "warn")
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .context("cannot start mcmot serve")?;
        let mut line = String::new();
        let stdout = child.stdout.take().context("mcmot serve has no stdout")?;
        BufReader::new(stdout).read_line(&mut line)?;
        let Some(address) = line.trim().strip_prefix(LISTENING_PREFIX) else {
            let _ = child.kill();
            bail!("mcmot serve did not start (it printed {line:?})");
        };
        let url = format!("http://{address}");
        Ok(Self { child, url })
    }
}

impl Drop for ServerProcess {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
