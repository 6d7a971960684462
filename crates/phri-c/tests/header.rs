//! The committed header is what cbindgen generates from this crate now: a stale header fails
//! here. `PHRI_BLESS=1 cargo test -p phri-c --test header` rewrites it.

use std::path::Path;

#[test]
fn committed_header_is_current() {
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(crate_dir.join("cbindgen.toml")).expect("config");
    let bindings = cbindgen::Builder::new()
        .with_crate(crate_dir)
        .with_config(config)
        .generate()
        .expect("cbindgen generates the header");
    let mut generated = Vec::new();
    bindings.write(&mut generated);
    let path = crate_dir.join("include/phri.h");
    if std::env::var_os("PHRI_BLESS").is_some() {
        std::fs::write(&path, &generated).expect("write include/phri.h");
        return;
    }
    let committed = std::fs::read(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "include/phri.h is stale; regenerate it with PHRI_BLESS=1 cargo test -p phri-c --test header"
    );
}
