//! Build script: embeds an rpath to the libtorch library directory into every binary of this
//! package (the `setpoint` command, tests, benches), so they run without `LD_LIBRARY_PATH`.
//!
//! torch-sys declares `links = "tch"` and publishes the directory it linked against as
//! `cargo:libtorch_lib=...`, which cargo hands to direct dependents as `DEP_TCH_LIBTORCH_LIB`.

fn main() {
    println!("cargo:rerun-if-env-changed=DEP_TCH_LIBTORCH_LIB");
    match std::env::var("DEP_TCH_LIBTORCH_LIB") {
        Ok(lib_dir) if !lib_dir.is_empty() => {
            // Windows has no rpath; there the DLL directory must be on PATH instead.
            if std::env::var("CARGO_CFG_TARGET_OS").as_deref() != Ok("windows") {
                println!("cargo:rustc-link-arg=-Wl,-rpath,{lib_dir}");
            }
        }
        _ => println!(
            "cargo:warning=torch-sys did not report its libtorch lib dir; binaries will need LD_LIBRARY_PATH"
        ),
    }
}
