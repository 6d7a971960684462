//! Builds the native limit (`native/cycle2.c`): plain C at -O3, without floating-point
//! contraction (phri's Rust never fuses a multiply and an add either), for the target's
//! baseline instruction set like the Rust code it is compared with.

fn main() {
    println!("cargo:rerun-if-changed=native/cycle2.c");
    println!("cargo:rerun-if-changed=native/cycle2.h");
    cc::Build::new()
        .file("native/cycle2.c")
        .opt_level(3)
        .flag_if_supported("-ffp-contract=off")
        // No errno: sqrt becomes one instruction, as in Rust (results are unchanged).
        .flag_if_supported("-fno-math-errno")
        .warnings(true)
        .compile("phri_native_cycle2");
    println!("cargo:rustc-link-lib=m");
}
