//! `ssrao`: screen-space ray-cast ambient occlusion from the command line.

mod cli;
mod common;
mod eval;
mod output;
mod render;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    let command = cli
        .command
        .unwrap_or_else(|| cli::Command::Render(cli::RenderArgs::defaults()));
    let result = match command {
        cli::Command::Render(args) => render::run(&args),
        cli::Command::Reference(args) => eval::run_reference(&args),
        cli::Command::Eval(args) => eval::run_eval(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error}");
            ExitCode::FAILURE
        }
    }
}
