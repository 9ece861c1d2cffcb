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
}
