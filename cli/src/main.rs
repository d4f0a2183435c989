//! The `dispick` command-line tool (see the crate documentation of `dispick_cli`).

use clap::Parser;
use dispick_cli::cli::{Cli, dispatch};

fn main() {
    let cli = Cli::parse();
    match dispatch(cli.command) {
        Ok(Some(doc)) => println!("{doc}"),
        Ok(None) => {}
        Err(e) => {
            eprintln!("dispick: {}", e.one_line());
            std::process::exit(e.exit_code());
        }
    }
}
