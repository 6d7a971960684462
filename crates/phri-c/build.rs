//! Gives the shared library the SONAME (ELF) or install name (Mach-O) of its installed file, so
//! that a program linked against it records `libphri.so.0.1`, not the path of the build tree.
//!
//! The names follow cargo-c's convention: the library is installed as `libphri` (not the crate's
//! `libphri_c`), and the version in the SONAME is the part of the crate version within which
//! releases are ABI-compatible under semver: the major for 1.0 and later, `0.minor` before
//! that (0.1.x keeps the ABI, 0.2.0 may break it), `0.0.patch` for 0.0.x. `install.sh` names
//! the installed files after it (`libphri.so.0.1.0`, `libphri.so.0.1`, `libphri.so`).

use std::env;

fn main() {
    let major: u64 = version_part("CARGO_PKG_VERSION_MAJOR");
    let minor: u64 = version_part("CARGO_PKG_VERSION_MINOR");
    let patch: u64 = version_part("CARGO_PKG_VERSION_PATCH");
    let compat = match (major, minor) {
        (0, 0) => format!("0.0.{patch}"),
        (0, minor) => format!("0.{minor}"),
        (major, _) => major.to_string(),
    };
    let os = env::var("CARGO_CFG_TARGET_OS").unwrap_or_default();
    match os.as_str() {
        "linux" | "freebsd" | "netbsd" | "openbsd" | "dragonfly" | "android" => {
            println!("cargo:rustc-cdylib-link-arg=-Wl,-soname,libphri.so.{compat}");
        }
        "macos" | "ios" => {
            println!("cargo:rustc-cdylib-link-arg=-Wl,-install_name,@rpath/libphri.{compat}.dylib");
        }
        // Windows DLLs have no SONAME: the import library names the DLL.
        _ => {}
    }
    println!("cargo:rerun-if-changed=build.rs");
}

fn version_part(name: &str) -> u64 {
    env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("{name} is not a number"))
}
