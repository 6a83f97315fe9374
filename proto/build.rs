//! Compile `proto/plunge.proto` with protox (a Rust protobuf compiler): no system `protoc`.
fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("cargo:rerun-if-changed=proto/plunge.proto");
    let fds = protox::compile(["proto/plunge.proto"], ["proto"])?;
    prost_build::Config::new().compile_fds(fds)?;
    Ok(())
}
