//! With the `system-openblas` feature, link the system's libopenblas (which
//! carries LAPACK too) instead of exporting the faer-based symbols.
fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    if std::env::var_os("CARGO_FEATURE_SYSTEM_OPENBLAS").is_some() {
        println!("cargo:rustc-link-lib=openblas");
    }
}
