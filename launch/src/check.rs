//! `plunge check`: validate a scene for both nodes and print what will run: the effects in
//! the loop, the DEM step and the Hertz contact time it came from, the fluid grid and its
//! step limit, the coupling interval, and warnings (MODEL.md §3 rules of thumb).
use dem_node::scene::LoadedScene;
use fluid_node::scene::CoupledFluidScene;
use fluid_node::solver::FluidSolver;
use std::path::Path;

/// What `check` found: lines to print and warnings.
#[derive(Debug, Default)]
pub struct CheckReport {
    /// What will run, one line each.
    pub lines: Vec<String>,
    /// Warnings (the scene runs, but see them).
    pub warnings: Vec<String>,
    /// The scene needs a fluid node.
    pub coupled: bool,
    /// The poured fills the check poured, for the DEM node (`dem-node couple --fill`), so
    /// that it does not pour them again.
    pub poured: Option<dem_node::pour::SavedFills>,
}

/// Check `path`; an error names the file, the key and what is allowed.
pub fn check(path: &Path) -> Result<CheckReport, String> {
    let loaded = LoadedScene::load(path).map_err(|e| e.to_string())?;
    let (world, info) = loaded.build().map_err(|e| e.to_string())?;
    let mut r = CheckReport::default();
    if !info.poured.is_empty() {
        r.poured = Some(dem_node::pour::SavedFills {
            scene_hash: format!(
                "{:016x}",
                plunge_proto::checkpoint::scene_hash(&loaded.source)
            ),
            sets: info.poured.clone(),
        });
    }
    let s = &loaded.scene;
    r.lines.push(format!("scene: {}", path.display()));
    r.lines.extend(info.set_lines());
    r.lines
        .push(format!("contact model: {}", loaded.describe_model()));
    r.lines.push(format!(
        "effects: {}{}",
        dem_node::effects::resolved(s).join(", "),
        if s.effects.is_some() {
            " (from the scene's effects list)"
        } else {
            " (from the tables; an `effects = [...]` list would name them)"
        }
    ));
    r.lines.push(format!("DEM time step: {}", info.step));
    r.lines.push(format!("DEM steps: {}", info.steps));
    let (Some(c), Some(_)) = (&s.coupling, &s.fluid) else {
        r.lines
            .push("fluid: none (dry scene: only the DEM node runs)".into());
        impact_speed_warning(&mut r, &loaded, &world, info.step.impact_speed, None);
        return Ok(r);
    };
    r.coupled = true;
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    let fluid = CoupledFluidScene::parse(&text, &path.display().to_string())?;
    let mut cfg = fluid.config();
    cfg.dt = None;
    let solver = FluidSolver::new(cfg).map_err(|e| format!("{}: [fluid]: {e}", path.display()))?;
    let g = solver.cfg.grid;
    if let Some(grid) = loaded.expected_fluid_grid() {
        dem_node::run::check_particles_fit_the_grid(&loaded, &grid)?;
    }
    let plan = dem_node::coupling::CouplingPlan::new(info.step.dt, c.substeps, info.steps);
    let interval = plan.interval();
    let diffusion = solver.diffusion_limit();
    r.lines.push(format!(
        "fluid: {:?} cells of {:.3e} x {:.3e} x {:.3e} m, nu = {:.4e} m²/s, rho = {} kg/m³; diffusion step limit {:.4e} s",
        g.n, g.h[0], g.h[1], g.h[2], fluid.fluid.viscosity, fluid.fluid.density, diffusion
    ));
    // The fluid step at a flow speed of twice the largest terminal speed (a chosen margin;
    // grid-scale jets ahead of tall clouds reach 3x in the paper study, docs/paper-study.md,
    // and the fluid node then takes more CFL sub-steps by itself).
    let p = &world.particles;
    let g_abs = (s.domain.gravity.iter().map(|x| x * x).sum::<f64>()).sqrt();
    let u_expected = (0..p.len())
        .map(|i| {
            let rho_p = p.mass[i] / p.volume(i);
            2.0 * terminal_speed(
                2.0 * p.radius[i],
                rho_p,
                fluid.fluid.density,
                fluid.fluid.viscosity,
                g_abs,
            )
        })
        .fold(0.0f64, f64::max);
    let h_min = g.h.iter().copied().fold(f64::INFINITY, f64::min);
    if u_expected > 0.0 {
        let cfl_step = fluid.fluid.cfl * h_min / u_expected;
        let step = cfl_step.min(diffusion);
        r.lines.push(format!(
            "fluid step: {step:.4e} s at the expected flow speed {u_expected:.3} m/s (CFL {} on {h_min:.3e} m cells; diffusion limit {diffusion:.4e} s): {} fluid steps per exchange",
            fluid.fluid.cfl,
            (interval / step).ceil().max(1.0)
        ));
    }
    r.lines.push(format!(
        "coupling: {} scheme, {} DEM steps per exchange = {:.4e} s, {} exchanges; fluid sub-steps per exchange ≥ {} (more if the CFL number {} asks)",
        c.scheme.name(),
        c.substeps,
        interval,
        plan.steps,
        (interval / diffusion).ceil().max(1.0),
        fluid.fluid.cfl
    ));
    let forces: Vec<String> = dem_node::effects::EFFECTS
        .iter()
        .filter(|e| e.through_fluid)
        .map(|e| format!("{} {}", e.name.replace('_', " "), e.state(s)))
        .collect();
    r.lines.push(format!(
        "fluid forces: {}, void fraction {:?} (min {}), evaluated {}",
        forces.join(", "),
        c.void_fraction,
        c.min_void_fraction,
        c.fluid_forces.describe()
    ));
    if let Some(sigma) = c.kernel.and_then(|k| k.sigma) {
        let reach = 2.0 * 3f64.sqrt() * sigma;
        r.lines.push(format!(
            "exchange kernel: σ = {sigma:.4e} m ({:.2} largest diameters, support ±{reach:.3e} m; σ = {:.2} of the smallest cell side): ε, momentum source and the fluid the particles see pass through it; `void_fraction` is not used",
            sigma / loaded.largest_nominal_diameter(),
            sigma / g.h.iter().copied().fold(f64::INFINITY, f64::min).max(1e-300)
        ));
    }
    // Warnings.
    impact_speed_warning(
        &mut r,
        &loaded,
        &world,
        info.step.impact_speed,
        Some((fluid.fluid.density, fluid.fluid.viscosity)),
    );
    let cell = g.h[0] * g.h[1] * g.h[2];
    let p = &world.particles;
    let (mut vmax, mut tau_min, mut tau_terminal_min) = (0.0f64, f64::INFINITY, f64::INFINITY);
    let gravity = s.domain.gravity.iter().map(|x| x * x).sum::<f64>().sqrt();
    let mu = fluid.fluid.viscosity * fluid.fluid.density;
    for i in 0..p.len() {
        let v = p.volume(i);
        vmax = vmax.max(v);
        let d = 2.0 * p.radius[i];
        let rho_p = p.mass[i] / v;
        let tau = (rho_p + c.added_mass * fluid.fluid.density) * d * d / (18.0 * mu);
        tau_min = tau_min.min(tau);
        // At the terminal speed w the drag β w carries the weight in the fluid, so the
        // relaxation time m*/β is (ρ_p + C_m ρ_f) w / ((ρ_p − ρ_f) g).
        let rho_f = fluid.fluid.density;
        if rho_p > rho_f {
            let w = terminal_speed(d, rho_p, rho_f, fluid.fluid.viscosity, gravity);
            tau_terminal_min = tau_terminal_min
                .min((rho_p + c.added_mass * rho_f) * w / ((rho_p - rho_f) * gravity));
        }
    }
    if c.fluid_forces == dem_node::coupling::spec::ForceUpdate::PerExchange
        && interval > 0.1 * tau_terminal_min
    {
        r.warnings.push(format!(
            "coupling.fluid_forces = \"per_exchange\" holds each particle's drag coefficient over the {interval:.3e} s interval, more than 1/10 of the drag relaxation time at the terminal speed ({tau_terminal_min:.3e} s): the drag lags the slip by a noticeable part of it; use \"every_step\" or a shorter interval (decision 74)"
        ));
    }
    let h_max = g.h.iter().copied().fold(0.0f64, f64::max);
    match c.kernel.and_then(|k| k.sigma) {
        // The kernel is the averaging volume: the cell size only samples it.
        // The poured 3 cm box cloud agrees within 3 % on cells of 2.5σ, 2σ and 1.67σ
        // (tests/tests/kernel_grid_independence.rs); at 3σ its spread was 6 % off.
        Some(sigma) if h_max > 2.55 * sigma => r.warnings.push(format!(
            "fluid cells of up to {h_max:.3e} m are wider than 2.5 × the kernel's σ = {sigma:.3e} m: grid independence is shown up to 2.5σ (docs/cloud-physics.md); use cells ≤ {:.3e} m",
            2.5 * sigma
        )),
        Some(_) => {}
        None if vmax > 0.0 && cell < 3.0 * vmax => r.warnings.push(format!(
            "fluid cell {cell:.3e} m³ is smaller than 3 particle volumes ({:.3e} m³): the void fraction is noisy and may clip; use larger cells, the divided method or `coupling.kernel`",
            3.0 * vmax
        )),
        None => {}
    }
    if tau_min.is_finite() && interval > tau_min {
        r.warnings.push(format!(
            "coupling interval {interval:.3e} s is {:.1}× the Stokes relaxation time of the smallest particles ({tau_min:.3e} s): drag is implicit so it stays stable, but the fluid sees the drag one interval late",
            interval / tau_min
        ));
    }
    let rho_p_max = (0..p.len())
        .map(|i| p.mass[i] / p.volume(i))
        .fold(0.0f64, f64::max);
    if c.momentum == dem_node::coupling::spec::MomentumExchange::Explicit
        && rho_p_max > 50.0 * fluid.fluid.density
    {
        r.warnings.push(format!(
            "the particles are {:.0}× denser than the fluid: the explicit exchange turns unstable in dense regions of so light a fluid; use coupling.momentum = \"semi_implicit\" (docs/coupling-stability.md)",
            rho_p_max / fluid.fluid.density
        ));
    }
    let lo = s.domain.lo;
    let hi = s.domain.hi;
    for a in 0..3 {
        let glo = g.origin[a];
        let ghi = g.origin[a] + g.h[a] * g.n[a] as f64;
        if glo > lo[a] + 1e-12 || ghi < hi[a] - 1e-12 {
            r.warnings.push(format!(
                "the fluid grid spans [{glo}, {ghi}] m on axis {a}, the DEM domain [{}, {}] m: particles outside load the boundary cells",
                lo[a], hi[a]
            ));
        }
    }
    Ok(r)
}

/// Terminal speed of a sphere of diameter `d` and density `rho_p` settling in a fluid
/// (`rho_f`, kinematic viscosity `nu`) with the Schiller–Naumann (1933) drag coefficient
/// `C_d = 24/Re (1 + 0.15 Re^0.687)` (Newton's 0.44 above Re = 1000), by fixed-point
/// iteration of `u = √(4 g d (ρ_p − ρ_f) / (3 ρ_f C_d))`.
pub fn terminal_speed(d: f64, rho_p: f64, rho_f: f64, nu: f64, g: f64) -> f64 {
    let reduced = (rho_p - rho_f).max(0.0) / rho_f;
    let mut u = reduced * g * d * d / (18.0 * nu); // Stokes
    for _ in 0..200 {
        let re = (u * d / nu).max(1e-12);
        let cd = if re < 1000.0 {
            24.0 / re * (1.0 + 0.15 * re.powf(0.687))
        } else {
            0.44
        };
        let next = (4.0 * g * d * reduced / (3.0 * cd)).sqrt();
        if (next - u).abs() <= 1e-12 * next {
            return next;
        }
        u = 0.5 * (u + next);
    }
    u
}

/// Warn when the particles can hit harder than the speed the DEM step was chosen for:
/// free fall from the highest particle to the floor (dry), or in a fluid the smaller of that
/// and twice the single-particle terminal speed (a chosen margin: dense clouds can sink
/// faster than one bead; the paper-study clouds here sink at 0.8–0.9 of it).
fn impact_speed_warning(
    r: &mut CheckReport,
    loaded: &LoadedScene,
    world: &dem_node::world::DemWorld,
    design: f64,
    fluid: Option<(f64, f64)>,
) {
    let s = &loaded.scene;
    let p = &world.particles;
    let g =
        (s.domain.gravity[0].powi(2) + s.domain.gravity[1].powi(2) + s.domain.gravity[2].powi(2))
            .sqrt();
    let floor = s.domain.lo[2];
    let mut expected = 0.0f64;
    for i in 0..p.len() {
        let fall = (2.0 * g * (p.x[i].z - p.radius[i] - floor).max(0.0)).sqrt();
        let v = (p.v[i].norm_squared() + fall * fall).sqrt();
        let v = match fluid {
            Some((rho_f, nu)) => {
                let rho_p = p.mass[i] / p.volume(i);
                v.min(2.0 * terminal_speed(2.0 * p.radius[i], rho_p, rho_f, nu, g) + p.v[i].norm())
            }
            None => v,
        };
        expected = expected.max(v);
    }
    if expected > design * 1.001 {
        r.warnings.push(format!(
            "the particles can hit at {expected:.3} m/s ({}), above the {design:.3} m/s the DEM step was chosen for (timestep.impact_speed): contacts may overlap more than the step resolves; raise timestep.impact_speed or lower timestep.fraction",
            if fluid.is_some() { "twice the terminal speed in the fluid, or free fall if less" } else { "free fall to the floor" }
        ));
    }
}

#[cfg(test)]
mod tests {
    /// The fluid-forces line names every fluid force of `dem_node::effects::EFFECTS`
    /// with its state (issue 12: the pressure gradient had drifted out of it).
    #[test]
    fn the_fluid_forces_line_names_every_fluid_force_and_its_state() {
        let scene = crate::scenes_dir().join("wet_dump.toml");
        let line = |path: &std::path::Path| -> String {
            let r = super::check(path).expect("the scene checks");
            r.lines
                .iter()
                .find(|l| l.starts_with("fluid forces:"))
                .cloned()
                .expect("a fluid-forces line")
        };
        let on = line(&scene);
        for name in dem_node::effects::fluid_forces() {
            assert!(on.contains(&name.replace('_', " ")), "{name} missing: {on}");
        }
        assert!(on.contains("pressure gradient on"), "{on}");
        let text = std::fs::read_to_string(&scene).expect("scene");
        assert!(
            text.contains("[coupling]\n"),
            "wet dump has a [coupling] table"
        );
        let off = text.replacen("[coupling]\n", "[coupling]\npressure_gradient = false\n", 1);
        let dir = std::env::temp_dir().join(format!("plunge-check-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let path = dir.join("wet_no_pg.toml");
        std::fs::write(&path, off).expect("write");
        let l = line(&path);
        assert!(l.contains("pressure gradient off"), "{l}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// Decision 74: held fluid forces are named in the fluid-forces line, and warned about
    /// when the interval is more than 1/10 of the beads' drag relaxation time at their
    /// terminal speed (3 mm glass in water: w ≈ 0.36 m/s, τ ≈ 0.075 s).
    #[test]
    fn held_fluid_forces_are_named_and_warned_about_when_the_interval_is_not_short() {
        let text =
            std::fs::read_to_string(crate::scenes_dir().join("wet_dump.toml")).expect("scene");
        let dir = std::env::temp_dir().join(format!("plunge-check-held-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let report = |substeps: u32| {
            let held = text
                .lines()
                .filter(|l| !l.starts_with("fluid_forces"))
                .collect::<Vec<_>>()
                .join("\n")
                .replacen(
                    "[coupling]\n",
                    "[coupling]\nfluid_forces = \"per_exchange\"\n",
                    1,
                )
                .replacen("substeps = 40", &format!("substeps = {substeps}"), 1);
            assert!(
                held.contains(&format!("substeps = {substeps}")),
                "substeps replaced"
            );
            let path = dir.join(format!("held_{substeps}.toml"));
            std::fs::write(&path, held).expect("write");
            super::check(&path).expect("the scene checks")
        };
        let held_warning =
            |r: &super::CheckReport| r.warnings.iter().any(|w| w.contains("per_exchange"));
        // 40 steps: the scene's ~1 ms interval, far below 7.5 ms.
        let short = report(40);
        let line = short
            .lines
            .iter()
            .find(|l| l.starts_with("fluid forces:"))
            .expect("a fluid-forces line");
        assert!(line.contains("once per frame, held"), "{line}");
        assert!(!held_warning(&short), "{:?}", short.warnings);
        // 400 steps: an interval of ~10 ms, above τ/10.
        let long = report(400);
        assert!(held_warning(&long), "{:?}", long.warnings);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
