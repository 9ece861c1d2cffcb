//! `setpoint data`: fetching the public data the comfort models learn from.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use clap::{Args, Subcommand};

use crate::comfort::dataset::sha256_hex;

/// The measurement table of the ASHRAE Global Thermal Comfort Database II, version 2.1.0, in the
/// repository of its maintainers at the Center for the Built Environment.
pub const DEFAULT_DB2_URL: &str = "https://raw.githubusercontent.com/CenterForTheBuiltEnvironment/ashrae-db-II/master/v2.1.0/db_measurements_v2.1.0.csv.gz";

/// Arguments of `setpoint data`.
#[derive(Debug, Args)]
pub struct DataArgs {
    /// What to do with the data.
    #[command(subcommand)]
    pub command: DataCommand,
}

/// Subcommands of `setpoint data`.
#[derive(Debug, Subcommand)]
pub enum DataCommand {
    /// Download the database file, verify its checksum and write it atomically.
    Fetch(FetchArgs),
}

/// Arguments of `setpoint data fetch`.
#[derive(Debug, Args)]
pub struct FetchArgs {
    /// Where to download from.
    #[arg(long, env = "SETPOINT_DB2_URL", default_value = DEFAULT_DB2_URL)]
    pub url: String,
    /// Expected SHA-256 of the downloaded bytes, hex; the file is refused on a mismatch. Without
    /// it the checksum is printed so it can be pinned.
    #[arg(long, env = "SETPOINT_DB2_SHA256")]
    pub sha256: Option<String>,
    /// Destination file.
    #[arg(long, default_value = "data/ashrae-db2/db_measurements_v2.1.0.csv.gz")]
    pub out: PathBuf,
}

impl DataArgs {
    /// Runs the subcommand.
    pub fn run(self) -> anyhow::Result<()> {
        match self.command {
            DataCommand::Fetch(args) => fetch(&args),
        }
    }
}

fn fetch(args: &FetchArgs) -> anyhow::Result<()> {
    eprintln!("downloading {}", args.url);
    let response = reqwest::blocking::Client::builder()
        .timeout(std::time::Duration::from_secs(300))
        .build()
        .context("while building the HTTP client")?
        .get(&args.url)
        .send()
        .with_context(|| format!("while requesting {}", args.url))?
        .error_for_status()
        .with_context(|| format!("while requesting {}", args.url))?;
    let bytes = response.bytes().context("while reading the response body")?;
    let sha256 = write_verified(&bytes, args.sha256.as_deref(), &args.out)?;
    println!(
        "{} bytes written to {} (sha256 {sha256})",
        bytes.len(),
        args.out.display()
    );
    Ok(())
}

/// Checks `bytes` against the expected SHA-256 (when given) and writes them to `dest` through a
/// temporary file in the same directory, renamed into place, so a reader never sees half a file.
/// Returns the SHA-256 of the bytes.
pub fn write_verified(bytes: &[u8], expected_sha256: Option<&str>, dest: &Path) -> anyhow::Result<String> {
    let actual = sha256_hex(bytes);
    if let Some(expected) = expected_sha256 {
        if !expected.trim().eq_ignore_ascii_case(&actual) {
            bail!(
                "checksum mismatch: expected sha256 {}, got {actual}; nothing written",
                expected.trim()
            );
        }
    }
    let dir = match dest.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent.to_owned(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&dir).with_context(|| format!("while creating {}", dir.display()))?;
    let mut temp = tempfile::NamedTempFile::new_in(&dir)
        .with_context(|| format!("while creating a temporary file in {}", dir.display()))?;
    temp.write_all(bytes)
        .context("while writing the temporary file")?;
    temp.as_file()
        .sync_all()
        .context("while syncing the temporary file")?;
    temp.persist(dest)
        .with_context(|| format!("while renaming into {}", dest.display()))?;
    Ok(actual)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_when_the_checksum_matches() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("sub").join("file.bin");
        let expected = sha256_hex(b"hello");
        let actual = write_verified(b"hello", Some(&expected.to_uppercase()), &dest).unwrap();
        assert_eq!(actual, expected);
        assert_eq!(std::fs::read(&dest).unwrap(), b"hello");
    }

    #[test]
    fn refuses_a_mismatch_and_keeps_the_old_file() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("file.bin");
        std::fs::write(&dest, b"old").unwrap();
        let error = write_verified(b"new", Some(&sha256_hex(b"other")), &dest).unwrap_err();
        assert!(error.to_string().contains("checksum mismatch"));
        assert_eq!(std::fs::read(&dest).unwrap(), b"old");
        // Only the old file remains: no temporary file is left behind.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
