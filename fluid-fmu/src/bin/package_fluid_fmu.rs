//! `package-fluid-fmu`: build the FMI 3.0 co-simulation FMU of the fluid node for one scene:
//! `modelDescription.xml` (from the value-reference table), the shared object under
//! `binaries/x86_64-linux/PlungeFluid.so` and the scene as `resources/scene.toml`.
//!
//!     cargo build --release -p fluid-fmu && target/release/package-fluid-fmu --scene launch/scenes/bead_settling.toml --out target/fmu/PlungeFluid.fmu
use clap::Parser;
use fluid_fmu::description::{model_description, MODEL_IDENTIFIER};
use fluid_node::scene::CoupledFluidScene;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "package-fluid-fmu",
    version,
    about = "Package the Plunge fluid node as an FMI 3.0 co-simulation FMU"
)]
struct Cli {
    /// Scene to package as resources/scene.toml (its [fluid] table is the fluid; its cells
    /// set nx, ny, nz).
    #[arg(long)]
    scene: PathBuf,
    /// The .fmu to write.
    #[arg(long)]
    out: PathBuf,
    /// The shared object (default: libfluid_fmu.so next to this program).
    #[arg(long)]
    library: Option<PathBuf>,
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(msg) => {
            eprintln!("{msg}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

/// The `[run].duration` of a scene (the FMU's default stop time; 1 s without one).
fn duration(text: &str) -> f64 {
    text.parse::<toml::Table>()
        .ok()
        .and_then(|t| t.get("run")?.get("duration")?.as_float())
        .unwrap_or(1.0)
}

fn run(cli: Cli) -> Result<String, String> {
    let file = cli.scene.display().to_string();
    let text = std::fs::read_to_string(&cli.scene).map_err(|e| format!("{file}: {e}"))?;
    let sc = CoupledFluidScene::parse(&text, &file)?;
    let dims = sc.fluid.cells.map(|n| n as u64);
    let xml = model_description(dims, duration(&text));
    let lib = match cli.library {
        Some(l) => l,
        None => std::env::current_exe()
            .map_err(|e| e.to_string())?
            .with_file_name("libfluid_fmu.so"),
    };
    let so = std::fs::read(&lib).map_err(|e| {
        format!(
            "cannot read {} ({e}); build it with `cargo build --release -p fluid-fmu`",
            lib.display()
        )
    })?;
    let so_name = format!("binaries/x86_64-linux/{MODEL_IDENTIFIER}.so");
    let bytes = fmu_kit::zip::zip(&[
        ("modelDescription.xml", xml.as_bytes()),
        (&so_name, &so),
        ("resources/scene.toml", text.as_bytes()),
    ]);
    if let Some(dir) = cli.out.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    std::fs::write(&cli.out, &bytes).map_err(|e| format!("{}: {e}", cli.out.display()))?;
    Ok(format!(
        "wrote {} ({} bytes): grid {dims:?}",
        cli.out.display(),
        bytes.len()
    ))
}
