//! Generate `include/plunge_link.h` from the `extern "C"` declarations with cbindgen, so
//! the header can never drift from the library (CI checks it is the committed one).
fn main() {
    let dir = std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR");
    println!("cargo:rerun-if-changed=src/lib.rs");
    println!("cargo:rerun-if-changed=src/observer.rs");
    println!("cargo:rerun-if-changed=cbindgen.toml");
    let config = cbindgen::Config::from_file(format!("{dir}/cbindgen.toml"))
        .expect("link-c/cbindgen.toml is readable");
    match cbindgen::Builder::new()
        .with_crate(&dir)
        .with_config(config)
        .generate()
    {
        Ok(b) => {
            b.write_to_file(format!("{dir}/include/plunge_link.h"));
        }
        // A header that cannot be generated must not pass silently.
        Err(e) => panic!("cbindgen: {e}"),
    }
}
