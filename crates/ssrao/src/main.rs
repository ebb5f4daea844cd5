//! `ssrao`: screen-space ray-cast ambient occlusion from the command line.

mod args;
mod bake_files;
mod cli;
mod commands;
mod common;
mod output;
mod view;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    // Mesa's Vulkan device-select layer connects to Wayland while listing adapters, and without
    // a session (CI, ssh, containers) libwayland prints an error line to stderr. The layer only
    // reorders adapters, so skip it when there is no session; still single-threaded here.
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() && std::env::var_os("NODEVICE_SELECT").is_none() {
        std::env::set_var("NODEVICE_SELECT", "1");
    }
    // A panic inside a third-party file parser becomes an ordinary error naming the file; keep
    // the default report for every other panic (those are ssrao bugs).
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if !ssrao_scene::load::in_foreign_parser() {
            default_hook(info);
        }
    }));
    let cli = cli::Cli::parse();
    output::set_verbose(cli.verbose);
    let command = cli
        .command
        .unwrap_or_else(|| cli::Command::Render(commands::render::RenderArgs::defaults()));
    let result = match command {
        cli::Command::Render(args) => commands::render::run(&args),
        cli::Command::Reference(args) => commands::reference::run(&args),
        cli::Command::Eval(args) => commands::eval::run(&args),
        cli::Command::Bench(args) => commands::bench::run(&args),
        cli::Command::View(args) => view::run(&args),
        cli::Command::Ao(args) => commands::ao::run(&args),
        cli::Command::Bake(args) => commands::bake::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error}");
            ExitCode::FAILURE
        }
    }
}
