//! `package-fmu`: build the FMI 3.0 co-simulation FMU of the DEM node for one scene:
//! `modelDescription.xml` (from the value-reference table), the shared object under
//! `binaries/x86_64-linux/PlungeDEM.so` and the scene as `resources/scene.toml`.
//!
//!     cargo build --release -p dem-fmu && target/release/package-fmu --scene launch/scenes/bead_settling.toml --out target/fmu/PlungeDEM.fmu
use clap::Parser;
use dem_fmu::description::{model_description, Packaged, MODEL_IDENTIFIER};
use dem_node::scene::LoadedScene;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "package-fmu",
    version,
    about = "Package the Plunge DEM node as an FMI 3.0 co-simulation FMU"
)]
struct Cli {
    /// Scene to package as resources/scene.toml (its [fluid] grid sets nx, ny, nz).
    #[arg(long)]
    scene: PathBuf,
    /// The .fmu to write.
    #[arg(long)]
    out: PathBuf,
    /// The shared object (default: libdem_fmu.so next to this program).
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

fn run(cli: Cli) -> Result<String, String> {
    let scene = LoadedScene::load(&cli.scene).map_err(|e| e.to_string())?;
    let (_, info) = scene.build().map_err(|e| e.to_string())?;
    let dims = scene
        .expected_fluid_grid()
        .map_or([1, 1, 1], |g| g.n.map(|n| n as u64));
    let fluid = scene.scene.fluid.as_ref();
    let num = |k: &str| fluid.and_then(|f| f.get(k)).and_then(|x| x.as_float());
    let density = num("density").unwrap_or(998.2);
    let viscosity = num("viscosity").map_or(1.0016e-3, |nu| nu * density);
    let xml = model_description(&Packaged {
        dims,
        dem_step: info.step.dt,
        stop_time: scene.scene.run.duration,
        fluid_density: density,
        fluid_viscosity: viscosity,
    });
    let lib = match cli.library {
        Some(l) => l,
        None => std::env::current_exe()
            .map_err(|e| e.to_string())?
            .with_file_name("libdem_fmu.so"),
    };
    let so = std::fs::read(&lib).map_err(|e| {
        format!(
            "cannot read {} ({e}); build it with `cargo build --release -p dem-fmu`",
            lib.display()
        )
    })?;
    let scene_text = std::fs::read(&cli.scene).map_err(|e| e.to_string())?;
    let so_name = format!("binaries/x86_64-linux/{MODEL_IDENTIFIER}.so");
    let bytes = dem_fmu::zip::zip(&[
        ("modelDescription.xml", xml.as_bytes()),
        (&so_name, &so),
        ("resources/scene.toml", &scene_text),
    ]);
    if let Some(dir) = cli.out.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    std::fs::write(&cli.out, &bytes).map_err(|e| format!("{}: {e}", cli.out.display()))?;
    Ok(format!(
        "wrote {} ({} bytes): grid {dims:?}, DEM step {:.4e} s",
        cli.out.display(),
        bytes.len(),
        info.step.dt
    ))
}
