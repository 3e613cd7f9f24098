//! Bakes an rpath to libtorch into every binary of the crate, so `bbsea` and the test binaries
//! run without LD_LIBRARY_PATH. torch-sys exports its library directory to direct dependents.
fn main() {
    println!("cargo:rerun-if-env-changed=DEP_TCH_LIBTORCH_LIB");
    if let Ok(dir) = std::env::var("DEP_TCH_LIBTORCH_LIB") {
        println!("cargo:rustc-link-arg=-Wl,-rpath,{dir}");
    }
}
