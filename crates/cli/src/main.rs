//! The `cubist` binary: see the library crate for the command line.

fn main() -> std::process::ExitCode {
    cubist::main()
}
