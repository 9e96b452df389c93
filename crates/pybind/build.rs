//! Builds the FMU binary (`crates/fmu` as a cdylib, no Python inside) so that the extension module
//! can write it into an exported FMU (`include_bytes!` in `src/fmu.rs`): after `pip install`,
//! `cohydra export-fmu` needs no Rust toolchain of its own.
//!
//! The nested build uses a target folder of its own under OUT_DIR (no lock shared with this
//! build), the workspace's lock file, and `--offline`: every crate it needs is a dependency of
//! this one, already fetched.

use std::path::PathBuf;
use std::process::Command;

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let workspace = manifest.parent().and_then(|p| p.parent()).expect("crates/pybind is two levels down").to_path_buf();
    let target = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join("fmu-target");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Command::new(cargo)
        .args(["build", "--release", "--offline", "--lib", "-p", "cohydra-fmu", "--manifest-path"])
        .arg(workspace.join("Cargo.toml"))
        .env("CARGO_TARGET_DIR", &target)
        .env_remove("CARGO_ENCODED_RUSTFLAGS") // the extension module's link flags are not the FMU's
        .env("CARGO_PROFILE_RELEASE_DEBUG", "0") // a shipped binary: no debug information,
        .env("CARGO_PROFILE_RELEASE_STRIP", "symbols") // no static symbol table (the fmi2 exports stay)
        .status()
        .expect("cannot run cargo to build the FMU binary");
    assert!(status.success(), "building the FMU binary (cargo build -p cohydra-fmu) failed");
    let binary = target.join("release").join("libcohydra_fmu.so");
    assert!(binary.exists(), "the FMU binary {} was not built", binary.display());
    println!("cargo:rustc-env=COHYDRA_FMU_BINARY={}", binary.display());
    for dir in ["crates/fmu/src", "crates/core/src", "crates/fmu/Cargo.toml", "crates/core/Cargo.toml", "Cargo.lock"] {
        println!("cargo:rerun-if-changed={}", workspace.join(dir).display());
    }
}
