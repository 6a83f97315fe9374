//! Compile `proto/plunge.proto` with protox (a Rust protobuf compiler): no system `protoc`.
//! Only with the `wire` feature; without it the crate has no generated code.
#[cfg(feature = "wire")]
fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("cargo:rerun-if-changed=proto/plunge.proto");
    let fds = protox::compile(["proto/plunge.proto"], ["proto"])?;
    // The descriptor set, embedded in protocol recordings as their protobuf schema.
    let out = std::path::PathBuf::from(std::env::var("OUT_DIR")?);
    std::fs::write(
        out.join("plunge.fds.bin"),
        prost::Message::encode_to_vec(&fds),
    )?;
    // `bytes` fields as `bytes::Bytes`: decoding a frame slices the received buffer instead
    // of copying every field (measured: prost's Vec<u8> path ran at ~1 GB/s).
    prost_build::Config::new().bytes(["."]).compile_fds(fds)?;
    Ok(())
}

#[cfg(not(feature = "wire"))]
fn main() {}
