use clap::Parser;

fn main() -> std::process::ExitCode {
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
