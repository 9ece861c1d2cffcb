//! Finding the reference data sets (weather files, comfort records) that live beside the project.
//!
//! The data are never part of the repository. They are looked up in `$SETPOINT_DATA_DIR`, then in
//! `./data`, trying `data` in each directory from the current one upwards so that tests run from
//! a crate directory find them too.

use std::path::{Path, PathBuf};

/// Environment variable naming the data directory.
pub const DATA_DIR_ENV: &str = "SETPOINT_DATA_DIR";

/// The path of `relative` (for example `weather/SGP_Singapore.486980_IWEC.epw`) inside the first
/// data directory that holds it, or `None`.
pub fn find(relative: impl AsRef<Path>) -> Option<PathBuf> {
    let relative = relative.as_ref();
    candidates()
        .into_iter()
        .map(|dir| dir.join(relative))
        .find(|p| p.exists())
}

/// The Singapore IWEC weather file, when present.
pub fn singapore_epw() -> Option<PathBuf> {
    find("weather/SGP_Singapore.486980_IWEC.epw")
}

/// The prefix a data file is recorded with, so that a record reads the same on any machine.
const PORTABLE_PREFIX: &str = "$SETPOINT_DATA_DIR";

/// `path` as `$SETPOINT_DATA_DIR/<relative>` when it lies in a data directory, else unchanged:
/// how records (an experiment's `run.json`) name a data file.
pub fn portable(path: &Path) -> PathBuf {
    portable_in(path, &candidates())
}

/// The file a [`portable`] path names, found in the data directories (unchanged when it is not
/// portable, or when no data directory holds it).
pub fn resolve(path: &Path) -> PathBuf {
    match path.strip_prefix(PORTABLE_PREFIX) {
        Ok(relative) => find(relative).unwrap_or_else(|| path.to_path_buf()),
        Err(_) => path.to_path_buf(),
    }
}

fn portable_in(path: &Path, dirs: &[PathBuf]) -> PathBuf {
    dirs.iter()
        .flat_map(|dir| [dir.canonicalize().ok(), Some(dir.clone())])
        .flatten()
        .find_map(|dir| {
            path.strip_prefix(&dir)
                .ok()
                .map(|r| Path::new(PORTABLE_PREFIX).join(r))
        })
        .unwrap_or_else(|| path.to_path_buf())
}

fn candidates() -> Vec<PathBuf> {
    let mut dirs = Vec::new();
    if let Some(dir) = std::env::var_os(DATA_DIR_ENV) {
        dirs.push(PathBuf::from(dir));
    }
    if let Ok(cwd) = std::env::current_dir() {
        for ancestor in cwd.ancestors() {
            dirs.push(ancestor.join("data"));
        }
    }
    dirs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn looks_only_in_the_variable_and_in_data_from_here_upwards() {
        let cwd = std::env::current_dir().unwrap();
        let upwards: Vec<PathBuf> = cwd.ancestors().map(|dir| dir.join("data")).collect();
        let dirs = candidates();
        assert!(dirs.ends_with(&upwards), "{dirs:?}");
        let from_variable = usize::from(std::env::var_os(DATA_DIR_ENV).is_some());
        assert_eq!(dirs.len(), upwards.len() + from_variable, "{dirs:?}");
    }

    #[test]
    fn a_data_file_is_recorded_relative_to_the_data_directory() {
        let dirs = [PathBuf::from("/srv/setpoint-data")];
        let epw = Path::new("/srv/setpoint-data/weather/x.epw");
        let recorded = portable_in(epw, &dirs);
        assert_eq!(recorded, Path::new("$SETPOINT_DATA_DIR/weather/x.epw"));
        let elsewhere = Path::new("/home/me/x.epw");
        assert_eq!(portable_in(elsewhere, &dirs), elsewhere);
        assert_eq!(resolve(elsewhere), elsewhere);
    }
}
