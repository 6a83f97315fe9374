//! `plunge foam-case`: an OpenFOAM case for plungeFoam (the OpenFOAM fluid participant,
//! `openfoam/plungeFoam`, docs/openfoam.md) from a coupled scene's `[fluid]` table: one
//! blockMesh hex block equal to the Plunge grid, the six faces as patches of the scene's
//! boundary kinds, the fields at rest, DPMFoam-like schemes and solvers, and
//! `constant/plungeDict` with the grid the solver announces on the link.
use fluid_node::bc::Bc;
use fluid_node::scene::{face_index, CoupledFluidScene, FluidSpec};
use fluid_node::solver::Advection;
use std::fmt::Write as _;
use std::path::Path;

/// The patch names of the faces x−, x+, y−, y+, z−, z+.
pub const PATCHES: [&str; 6] = ["xlo", "xhi", "ylo", "yhi", "zlo", "zhi"];

/// blockMesh's vertex quads of the six faces (outward normals), vertices numbered as in
/// the OpenFOAM user guide's hex (0 = lo corner, 1 = +x, 3 = +y, 4 = +z).
const FACE_QUADS: [&str; 6] = [
    "(0 4 7 3)",
    "(1 2 6 5)",
    "(0 1 5 4)",
    "(3 7 6 2)",
    "(0 3 2 1)",
    "(4 5 6 7)",
];

const HEADER: &str = "FoamFile\n{\n    version     2.0;\n    format      ascii;\n";

fn header(class: &str, object: &str) -> String {
    format!("{HEADER}    class       {class};\n    object      {object};\n}}\n\n")
}

/// The scene's six boundary conditions in x−, x+, y−, y+, z−, z+ order.
fn boundaries(f: &FluidSpec) -> [Bc; 6] {
    let b = &f.boundaries;
    [b.x_lo, b.x_hi, b.y_lo, b.y_hi, b.z_lo, b.z_hi]
}

fn vec3(v: [f64; 3]) -> String {
    format!("({:e} {:e} {:e})", v[0], v[1], v[2])
}

/// Write the case for `scene_file` into `dir`; returns the files written. A scene the
/// participant cannot take (periodic faces, a moving lid, a body force, a prescribed
/// porous medium) is refused naming the key.
pub fn write_case(scene_file: &Path, dir: &Path) -> Result<Vec<String>, String> {
    let name = scene_file.display().to_string();
    let text = std::fs::read_to_string(scene_file).map_err(|e| format!("{name}: {e}"))?;
    let scene = CoupledFluidScene::parse(&text, &name)?;
    let f = &scene.fluid;
    let bcs = boundaries(f);
    for (i, bc) in bcs.iter().enumerate() {
        let key = format!(
            "fluid.boundaries.\"{}\"",
            ["x-", "x+", "y-", "y+", "z-", "z+"][i]
        );
        match bc {
            Bc::Periodic => {
                return Err(format!(
                    "{name}: `{key}`: periodic faces are not supported by plungeFoam (no_slip, slip, inflow, outflow are)"
                ))
            }
            Bc::NoSlip { velocity } if velocity.iter().any(|v| *v != 0.0) => {
                return Err(format!(
                    "{name}: `{key}`: a moving no-slip wall is not supported by plungeFoam (a fixed one is)"
                ))
            }
            _ => {}
        }
    }
    if f.body_force.iter().any(|v| *v != 0.0) {
        return Err(format!(
            "{name}: `fluid.body_force`: not supported by plungeFoam (must be [0, 0, 0])"
        ));
    }
    if f.void_fraction != 1.0 || f.porous_layer.is_some() || f.drag != 0.0 {
        return Err(format!(
            "{name}: `fluid.void_fraction`, `fluid.porous_layer`, `fluid.drag`: a prescribed porous medium is not supported by plungeFoam (the DEM node's void fraction is)"
        ));
    }
    // The momentum advection: fluid-node's central scheme is OpenFOAM's Gauss linear on
    // this uniform hex grid, its upwind scheme Gauss upwind.
    let advection = match f.advection {
        Advection::Central => "Gauss linear",
        Advection::Upwind => "Gauss upwind",
        Advection::CentralAdvective => {
            return Err(format!(
                "{name}: `fluid.advection`: \"central_advective\" (kept in fluid-node to compare against) has no plungeFoam counterpart; use \"central\" or \"upwind\""
            ))
        }
    };
    let ramp = match &f.inflow_ramp {
        Some(r) => {
            let Some((a, side)) = face_index(&r.face) else {
                return Err(format!(
                    "{name}: `fluid.inflow_ramp.face`: `{}` is not one of x-, x+, y-, y+, z-, z+",
                    r.face
                ));
            };
            Some((2 * a + side, r))
        }
        None => None,
    };
    let cfg = scene.config();
    let g = cfg.grid;
    let lo = g.origin;
    let hi = [0, 1, 2].map(|a| g.origin[a] + g.n[a] as f64 * g.h[a]);
    let mut files = Vec::new();
    let mut put = |rel: &str, body: String| -> Result<(), String> {
        let path = dir.join(rel);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(|e| format!("{}: {e}", parent.display()))?;
        }
        std::fs::write(&path, body).map_err(|e| format!("{}: {e}", path.display()))?;
        files.push(rel.to_string());
        Ok(())
    };

    // system/blockMeshDict: one hex block, uniform cells.
    let mut b = header("dictionary", "blockMeshDict");
    b += "convertToMeters 1;\n\nvertices\n(\n";
    for k in 0..2 {
        for (i, j) in [(0, 0), (1, 0), (1, 1), (0, 1)] {
            let x = if i == 0 { lo[0] } else { hi[0] };
            let y = if j == 0 { lo[1] } else { hi[1] };
            let z = if k == 0 { lo[2] } else { hi[2] };
            let _ = writeln!(b, "    ({x:e} {y:e} {z:e})");
        }
    }
    let _ = write!(
        b,
        ");\n\nblocks\n(\n    hex (0 1 2 3 4 5 6 7) ({} {} {}) simpleGrading (1 1 1)\n);\n\nboundary\n(\n",
        g.n[0], g.n[1], g.n[2]
    );
    for (i, bc) in bcs.iter().enumerate() {
        let ty = if matches!(bc, Bc::NoSlip { .. } | Bc::Slip) {
            "wall"
        } else {
            "patch"
        };
        let _ = writeln!(
            b,
            "    {} {{ type {ty}; faces ({}); }}",
            PATCHES[i], FACE_QUADS[i]
        );
    }
    b += ");\n";
    put("system/blockMeshDict", b)?;

    // 0/U and 0/p: at rest; the boundary conditions of each kind.
    let mut u = header("volVectorField", "U");
    u += "dimensions      [0 1 -1 0 0 0 0];\n\ninternalField   uniform (0 0 0);\n\nboundaryField\n{\n";
    let mut p = header("volScalarField", "p");
    p += "dimensions      [0 2 -2 0 0 0 0];\n\ninternalField   uniform 0;\n\nboundaryField\n{\n";
    for (i, bc) in bcs.iter().enumerate() {
        let ub = match (bc, &ramp) {
            (Bc::Inflow { .. }, Some((face, r))) if *face == i => format!(
                "type uniformFixedValue; uniformValue table ( ({:e} {}) ({:e} {}) );",
                r.start,
                vec3(r.from),
                r.end,
                vec3(r.to)
            ),
            (Bc::Inflow { velocity }, _) => {
                format!("type fixedValue; value uniform {};", vec3(*velocity))
            }
            (Bc::NoSlip { .. }, _) => "type noSlip;".to_string(),
            (Bc::Slip, _) => "type slip;".to_string(),
            (Bc::Outflow, _) => "type zeroGradient;".to_string(),
            (Bc::Periodic, _) => unreachable!("refused above"),
        };
        let pb = match bc {
            Bc::Outflow => "type fixedValue; value uniform 0;",
            _ => "type fixedFluxPressure; value uniform 0;",
        };
        let _ = writeln!(u, "    {} {{ {ub} }}", PATCHES[i]);
        let _ = writeln!(p, "    {} {{ {pb} }}", PATCHES[i]);
    }
    u += "}\n";
    p += "}\n";
    put("0/U", u)?;
    put("0/p", p)?;

    // constant/plungeDict: what the solver announces on the link.
    let mut d = header("dictionary", "plungeDict");
    let _ = write!(
        d,
        "// Written by `plunge foam-case {name}`.\ncells       ({} {} {});\norigin      {};\nspacing     {};\nboundaries  ({});\ndensity     {:e};\nkinematicViscosity {:e};\nmaxCo       {};\n",
        g.n[0],
        g.n[1],
        g.n[2],
        vec3(g.origin),
        vec3(g.h),
        bcs.iter().map(Bc::link_name).collect::<Vec<_>>().join(" "),
        f.density,
        f.viscosity,
        f.cfl
    );
    put("constant/plungeDict", d)?;

    // system/controlDict: the DEM node sets the step and the end (the handshake).
    let write_interval = f.snapshot_interval.unwrap_or(0.05);
    let mut c = header("dictionary", "controlDict");
    let _ = write!(
        c,
        "application     plungeFoam;\nstartFrom       startTime;\nstartTime       0;\nstopAt          endTime;\nendTime         1e9;\ndeltaT          1e-3;\nwriteControl    runTime;\nwriteInterval   {write_interval:e};\npurgeWrite      0;\nwriteFormat     ascii;\nwritePrecision  10;\nwriteCompression off;\ntimeFormat      general;\ntimePrecision   10;\nrunTimeModifiable false;\n"
    );
    put("system/controlDict", c)?;

    let mut s = header("dictionary", "fvSchemes");
    let _ = write!(
        s,
        "ddtSchemes {{ default Euler; }}\ngradSchemes {{ default Gauss linear; }}\n\
divSchemes\n{{\n    default Gauss linear;\n    div(alphaPhi,U) {advection};\n}}\n"
    );
    s += "laplacianSchemes { default Gauss linear corrected; }\ninterpolationSchemes { default linear; }\n\
snGradSchemes { default corrected; }\n";
    put("system/fvSchemes", s)?;

    let mut v = header("dictionary", "fvSolution");
    v += "solvers\n{\n    p { solver GAMG; smoother DIC; tolerance 1e-9; relTol 0.01; }\n\
    pFinal { $p; relTol 0; }\n    \"U.*\" { solver smoothSolver; smoother symGaussSeidel; tolerance 1e-9; relTol 0; }\n}\n\n\
PIMPLE\n{\n    momentumPredictor yes;\n    nOuterCorrectors 1;\n    nCorrectors 2;\n    nNonOrthogonalCorrectors 0;\n    pRefCell 0;\n    pRefValue 0;\n}\n";
    put("system/fvSolution", v)?;
    put("case.foam", String::new())?;
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn case_of(text: &str, tag: &str) -> Result<std::path::PathBuf, String> {
        let dir =
            std::env::temp_dir().join(format!("plunge-foam-case-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
        let scene = dir.join("scene.toml");
        std::fs::write(&scene, text).map_err(|e| e.to_string())?;
        write_case(&scene, &dir.join("case")).map(|_| dir.join("case"))
    }

    fn read(dir: &Path, rel: &str) -> String {
        std::fs::read_to_string(dir.join(rel)).expect("a file of the case")
    }

    fn shipped(name: &str) -> String {
        std::fs::read_to_string(crate::scenes_dir().join(name)).expect("shipped scene")
    }

    /// The wet dump's case: the grid of its [fluid] table in the mesh and in plungeDict,
    /// walls where it has walls, the slip lid, and the central scheme of fluid-node.
    #[test]
    fn the_wet_dump_case_is_its_fluid_table() {
        let c = case_of(&shipped("wet_dump.toml"), "wet").expect("case");
        let mesh = read(&c, "system/blockMeshDict");
        assert!(mesh.contains("(10 10 34) simpleGrading (1 1 1)"), "{mesh}");
        assert!(mesh.contains("(1.2e-1 1.2e-1 4.08e-1)"), "{mesh}");
        assert_eq!(mesh.matches("type wall;").count(), 6, "{mesh}");
        let d = read(&c, "constant/plungeDict");
        assert!(d.contains("cells       (10 10 34);"), "{d}");
        assert!(
            d.contains("boundaries  (no_slip no_slip no_slip no_slip no_slip slip);"),
            "{d}"
        );
        assert!(d.contains("density     9.982e2;"), "{d}");
        let spacing = d
            .lines()
            .find(|l| l.starts_with("spacing"))
            .expect("spacing");
        let h: Vec<f64> = spacing
            .trim_start_matches("spacing")
            .trim_matches(|c: char| c == ' ' || c == '(' || c == ')' || c == ';')
            .split(' ')
            .map(|x| x.parse().expect("a number"))
            .collect();
        for (a, n) in [10.0, 10.0, 34.0].iter().enumerate() {
            let size = [0.12, 0.12, 0.408][a];
            assert!((h[a] * n - size).abs() < 1e-15, "spacing {h:?}");
        }
        let u = read(&c, "0/U");
        assert_eq!(u.matches("type noSlip;").count(), 5, "{u}");
        assert!(u.contains("zhi { type slip; }"), "{u}");
        assert_eq!(read(&c, "0/p").matches("fixedFluxPressure").count(), 6);
        assert!(read(&c, "system/fvSchemes").contains("div(alphaPhi,U) Gauss linear;"));
    }

    /// The fluidised bed: the ramped inflow as a table of the ramp's two ends (held
    /// outside), the outflow at fixed pressure.
    #[test]
    fn the_bed_case_ramps_its_inflow_and_fixes_the_outflow_pressure() {
        let c = case_of(&shipped("fluidised_bed.toml"), "bed").expect("case");
        let u = read(&c, "0/U");
        assert!(
            u.contains("zlo { type uniformFixedValue; uniformValue table ( (2.5e-1 (0e0 0e0 0e0)) (1.25e0 (0e0 0e0 3e-2)) ); }"),
            "{u}"
        );
        assert!(u.contains("zhi { type zeroGradient; }"), "{u}");
        let p = read(&c, "0/p");
        assert!(
            p.contains("zhi { type fixedValue; value uniform 0; }"),
            "{p}"
        );
        // Two clear layers below the floor: the mesh starts at the scene's origin.
        let mesh = read(&c, "system/blockMeshDict");
        assert!(mesh.contains("(0e0 0e0 -4e-3)"), "{mesh}");
    }

    /// What plungeFoam cannot take is refused, naming the key.
    #[test]
    fn periodic_faces_and_the_comparison_scheme_are_refused_by_key() {
        let bead = shipped("bead_settling.toml");
        let periodic = bead
            .replace(
                "\"x-\" = { kind = \"no_slip\" }",
                "\"x-\" = { kind = \"periodic\" }",
            )
            .replace(
                "\"x+\" = { kind = \"no_slip\" }",
                "\"x+\" = { kind = \"periodic\" }",
            );
        assert_ne!(periodic, bead);
        let e = case_of(&periodic, "periodic").expect_err("refused");
        assert!(e.contains("`fluid.boundaries.\"x-\"`: periodic"), "{e}");
        let old = bead.replace("[fluid]\n", "[fluid]\nadvection = \"central_advective\"\n");
        assert_ne!(old, bead);
        let e = case_of(&old, "advective").expect_err("refused");
        assert!(e.contains("`fluid.advection`"), "{e}");
    }
}
