//! The `monolayer` command line with one more scene kind, a ring of cells
//! pulled radially ([`kind`]): the example docs/CONTRIBUTING.md follows
//! for "A new scene kind". The kind is registered in one line; everything
//! else is the command line of the `monolayer` binary, compiled in:
//!
//!     cargo run --release --example ring -- run ring --out out/ring
//!     cargo run --release --example ring -- template ring > ring.toml
//!     cargo run --release --example ring -- run ring.toml
//!     cargo run --release --example ring -- keys

#[path = "../../src/bench/mod.rs"]
mod bench;
#[path = "../../src/cli/mod.rs"]
mod cli;
mod kind;

fn main() -> std::process::ExitCode {
    if let Err(e) = monolayer::scenes::kind::register(&kind::RING) {
        eprintln!("error: {e}");
        return std::process::ExitCode::FAILURE;
    }
    cli::main()
}
