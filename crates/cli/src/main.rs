//! The `cubist` binary: see the library crate for the command line.

/// mimalloc rather than glibc's malloc: the decimator's large vectors grow and are freed many
/// times, and glibc maps and unmaps each large block anew (page faults every time); see the
/// workspace `Cargo.toml`.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> std::process::ExitCode {
    cubist::main()
}
