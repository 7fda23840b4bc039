//! The `mcmot` command line; everything it does lives in the library (`mcmot::cli`).
#![deny(clippy::too_many_lines)]
use clap::Parser;

fn main() -> std::process::ExitCode {
    // Die quietly on a closed pipe (`mcmot inspect --json | head`), as Unix tools do, instead
    // of panicking inside println!.
    // SAFETY: restoring the default disposition of SIGPIPE before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = mcmot::cli::Cli::parse();
    mcmot::cli::init_logging(cli.log_json);
    match mcmot::cli::run(cli.command) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
