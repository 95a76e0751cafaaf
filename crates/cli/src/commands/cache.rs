//! `cubist cache ls|clear|gc`: inspect and prune a pipeline cache.
//!
//! The cache is chosen by `--dir DIR`, else by `--config CONFIG` (its `[cache] dir`, by default
//! `.cubist-cache` beside the config), else `./.cubist-cache`.
//!
//! `gc` removes temporary files of unfinished writes older than an hour and entries that fail
//! their header check, then entries not used (read or written) for more than `--max-age-days`
//! (default 30), then the least recently used entries until the cache fits `--max-size`
//! (default: no limit).

use std::path::PathBuf;
use std::time::Duration;

use cubist_pipeline::{Cache, Config, GcPolicy};

use crate::progress::Context;

/// Arguments of `cubist cache`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    action: Action,
}

#[derive(Debug, clap::Args)]
struct Target {
    /// The cache directory.
    #[arg(long, value_name = "DIR", conflicts_with = "config")]
    dir: Option<PathBuf>,
    /// A pipeline config whose cache to use.
    #[arg(long, value_name = "CONFIG")]
    config: Option<PathBuf>,
}

#[derive(Debug, clap::Subcommand)]
enum Action {
    /// List entries: stage, key, size, age and whether the header checks out.
    Ls {
        #[command(flatten)]
        target: Target,
        /// Also verify each payload's checksum (reads every byte).
        #[arg(long)]
        verify: bool,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Remove every entry and temporary file.
    Clear {
        #[command(flatten)]
        target: Target,
    },
    /// Remove stale temporary files, broken entries, entries unused for a while, then the least
    /// recently used ones beyond a size budget.
    Gc {
        #[command(flatten)]
        target: Target,
        /// Remove entries unused for more than this many days.
        #[arg(long, default_value_t = 30.0, value_name = "DAYS")]
        max_age_days: f64,
        /// Then keep at most this many bytes (suffixes K, M, G accepted, powers of 1024).
        #[arg(long, value_name = "SIZE", value_parser = parse_size)]
        max_size: Option<u64>,
    },
}

fn parse_size(s: &str) -> Result<u64, String> {
    let s = s.trim();
    let (num, mul) = match s.char_indices().last() {
        Some((i, c)) if c.is_ascii_alphabetic() => {
            let mul = match c.to_ascii_uppercase() {
                'K' => 1u64 << 10,
                'M' => 1 << 20,
                'G' => 1 << 30,
                'B' => 1,
                _ => return Err(format!("unknown size suffix '{c}' (use K, M or G)")),
            };
            (&s[..i], mul)
        }
        _ => (s, 1),
    };
    let n: f64 = num.trim().parse().map_err(|_| format!("'{s}' is not a size"))?;
    if !(n >= 0.0 && n.is_finite()) {
        return Err(format!("'{s}' is not a size"));
    }
    Ok((n * mul as f64) as u64)
}

impl Target {
    /// The cache named; a folder that does not exist is an error (a misspelt `--dir` must
    /// not look like an empty cache).
    fn cache(&self) -> anyhow::Result<Cache> {
        let dir = match (&self.dir, &self.config) {
            (Some(d), _) => d.clone(),
            (None, Some(c)) => Config::load(c, &[])?.cache_dir(),
            (None, None) => PathBuf::from(".cubist-cache"),
        };
        match std::fs::metadata(&dir) {
            Ok(m) if m.is_dir() => Ok(Cache::new(dir)),
            Ok(_) => anyhow::bail!("{}: not a cache: it is a file, not a directory", dir.display()),
            Err(_) => anyhow::bail!("{}: no cache there (no such directory)", dir.display()),
        }
    }
}

fn size(b: u64) -> String {
    if b >= 1 << 20 {
        format!("{:.1} MiB", b as f64 / (1u64 << 20) as f64)
    } else {
        format!("{:.1} KiB", b as f64 / 1024.0)
    }
}

fn age(s: f64) -> String {
    if s < 120.0 {
        format!("{s:.0} s")
    } else if s < 7200.0 {
        format!("{:.0} min", s / 60.0)
    } else if s < 172_800.0 {
        format!("{:.0} h", s / 3600.0)
    } else {
        format!("{:.0} days", s / 86400.0)
    }
}

/// Runs `cubist cache`.
pub fn run(args: Args, ctx: &Context) -> anyhow::Result<()> {
    match args.action {
        Action::Ls { target, verify, json } => {
            let cache = target.cache()?;
            let entries = cache.list(verify)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&entries)?);
                return Ok(());
            }
            if ctx.quiet {
                return Ok(());
            }
            println!("cache {}", cache.dir().display());
            let total: u64 = entries.iter().map(|e| e.bytes).sum();
            for e in &entries {
                let key = if e.key.len() > 16 { &e.key[..16] } else { &e.key };
                let state = e.problem.as_deref().unwrap_or("ok");
                println!("{:<9} {:<16} {:>11} {:>9}  {state}", e.stage, key, size(e.bytes), age(e.age_s));
            }
            println!("{} files, {}", entries.len(), size(total));
        }
        Action::Clear { target } => {
            let cache = target.cache()?;
            let r = cache.clear()?;
            if !ctx.quiet {
                eprintln!(
                    "removed {} entries and {} other files ({}) from {}",
                    r.entries,
                    r.other_files,
                    size(r.bytes),
                    cache.dir().display()
                );
            }
        }
        Action::Gc { target, max_age_days, max_size } => {
            anyhow::ensure!(max_age_days >= 0.0 && max_age_days.is_finite(), "--max-age-days must be >= 0");
            let cache = target.cache()?;
            let policy = GcPolicy {
                max_age: Some(Duration::from_secs_f64(max_age_days * 86400.0)),
                max_bytes: max_size,
            };
            let r = cache.gc(&policy)?;
            if !ctx.quiet {
                eprintln!(
                    "removed {} entries and {} other files ({}); kept {} entries ({})",
                    r.entries,
                    r.other_files,
                    size(r.bytes),
                    r.kept,
                    size(r.kept_bytes)
                );
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes() {
        assert_eq!(parse_size("10").unwrap(), 10);
        assert_eq!(parse_size("2K").unwrap(), 2048);
        assert_eq!(parse_size("1.5G").unwrap(), 3 << 29);
        assert!(parse_size("x").is_err());
        assert!(parse_size("3Q").is_err());
    }
}
