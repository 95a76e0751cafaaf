//! The command line under test: the same `cubist::main` as the shipped binary.

fn main() -> std::process::ExitCode {
    cubist::main()
}
