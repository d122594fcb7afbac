//! The `monolayer` command line.
//!
//! Every write to stdout goes through [`cli::print_quietly`] (the `say!`
//! macro; clippy's `print_stdout` refuses `print!` here): a closed pipe
//! (`monolayer run | head -1`) ends the output quietly, and a stdout that
//! cannot be written (a full disk) is an error naming it — never a panic
//! after a run whose folder is already written.

#![deny(clippy::print_stdout)]

mod bench;
mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
