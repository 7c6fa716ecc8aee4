//! `dgor-gpu`, the command line: refine one frame or a sequence, list the GPU adapters, evaluate
//! a refined disparity against ground truth, and time the engine. One file per command.
//!
//! Exit codes: 0 success, 2 usage or input errors (bad arguments, unreadable or invalid files,
//! bad weights), 1 device errors (no adapter, a device limit or missing feature, GPU failure),
//! chosen from the error's variant. Every failure prints one line on stderr that names the file
//! and the problem.

mod args;
#[cfg(feature = "profiling")]
mod bench;
mod common;
mod devices;
mod eval;
mod refine;
mod runtime_dir;
mod sequence;

use std::process::ExitCode;

use clap::Parser;

use args::{Cli, Command};

fn main() -> ExitCode {
    runtime_dir::ensure_runtime_dir();
    // clap exits with code 2 on usage errors and 0 for --help/--version.
    let cli = Cli::parse();
    // Before any Vulkan instance (Mesa reads it when the driver loads): a shader cache per
    // llvmpipe vector width, since Mesa's cache key leaves the width out.
    dgor_gpu::lavapipe::isolate_shader_cache();
    let result = match cli.command {
        Command::Refine(args) if args.left_dir.is_some() => sequence::refine_sequence(&args),
        Command::Refine(args) => refine::refine_frame(&args),
        Command::Devices(args) => devices::devices(&args),
        Command::Eval(args) => eval::eval(&args),
        #[cfg(feature = "profiling")]
        Command::Bench(args) => bench::bench(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => {
            eprintln!("error: {}", failure.message);
            ExitCode::from(failure.code)
        }
    }
}
