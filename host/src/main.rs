//! The `gantry` command-line tool; see [`gantry_host::cli`].

fn main() {
    std::process::exit(gantry_host::cli::main());
}
