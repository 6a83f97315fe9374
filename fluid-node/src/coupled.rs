//! The fluid side of a coupling step, independent of the transport: announce the grid,
//! take the particle fields (ε, ∂ε/∂t, momentum source), advance one coupling interval in
//! as many equal sub-steps as stability needs, and return the face velocities. The node
//! binary wraps this with the Zenoh link; tests run it in-process.
use crate::solver::{FluidError, FluidSolver};
use plunge_proto::{FluidFields, GridSpec, ParticleFields};

/// The grid as the handshake announces it (its id: [`GridSpec::grid_id`]).
pub fn grid_spec(s: &FluidSolver) -> GridSpec {
    let g = s.cfg.grid;
    let b = &s.cfg.boundaries.0;
    GridSpec {
        cells: g.n,
        origin: g.origin,
        spacing: g.h,
        boundaries: [0, 1, 2, 3, 4, 5].map(|k| crate::Bc::link_name(&b[k / 2][k % 2])),
    }
}

/// Load a particle frame into the solver: ε, ∂ε/∂t and the source (N/m³ → per unit mass).
/// With a drag coefficient K (semi-implicit exchange) the fluid's implicit per-face drag
/// becomes K/(ρ ε_face), so that its momentum equation carries `(K v_p − K u)/(ρ ε)`.
pub fn apply(s: &mut FluidSolver, p: ParticleFields, density: f64) -> Result<(), FluidError> {
    s.set_void_fraction(p.void_fraction)?;
    s.deps_dt = p.void_fraction_rate;
    for (a, src) in p.momentum_source.into_iter().enumerate() {
        s.source[a] = src.into_iter().map(|f| f / density).collect();
    }
    for a in 0..3 {
        fold_periodic(s, a, Which::Source);
    }
    if let Some(k) = p.drag_coefficient {
        for (a, mut ka) in k.into_iter().enumerate() {
            fold_periodic_values(s, a, &mut ka);
            let ef = s.face_void_fraction(a);
            s.drag[a] = ka.iter().zip(ef).map(|(k, e)| k / (density * e)).collect();
        }
    }
    Ok(())
}

enum Which {
    Source,
}

fn fold_periodic(s: &mut FluidSolver, a: usize, which: Which) {
    let mut v = match which {
        Which::Source => std::mem::take(&mut s.source[a]),
    };
    fold_periodic_values(s, a, &mut v);
    match which {
        Which::Source => s.source[a] = v,
    }
}

/// On a periodic axis the faces at index 0 and n are one face: a particle next to either
/// copy may have loaded the other, so add the two and give both the sum (the solver reads
/// face 0 and copies it to face n).
fn fold_periodic_values(s: &FluidSolver, a: usize, v: &mut [f64]) {
    if !s.cfg.boundaries.periodic(a) {
        return;
    }
    let g = s.cfg.grid;
    let d = g.face_dims(a);
    for k in 0..d[2] {
        for j in 0..d[1] {
            for i in 0..d[0] {
                let idx = [i, j, k];
                if idx[a] != 0 {
                    continue;
                }
                let mut top = idx;
                top[a] = g.n[a];
                let (f0, f1) = (g.f(a, i, j, k), g.f(a, top[0], top[1], top[2]));
                let sum = v[f0] + v[f1];
                v[f0] = sum;
                v[f1] = sum;
            }
        }
    }
}

/// Most fluid steps one coupling interval may take: a flow that needs more has diverged
/// (at the default CFL 0.5 this is a water speed of 1000 cells per interval).
pub const MAX_SUBSTEPS: u32 = 2000;

/// Advance exactly `interval` seconds in equal sub-steps within the CFL and diffusion
/// limits; returns how many were taken. The count is planned from the flow at the start
/// and planned again for the rest of the interval whenever the flow has sped up past the
/// limit, so a flow that gets fast takes more, shorter steps instead of stopping. Only a
/// flow that needs more than [`MAX_SUBSTEPS`] (or goes non-finite) is an error, naming the
/// speed, where and when.
pub fn advance(s: &mut FluidSolver, interval: f64) -> Result<u32, FluidError> {
    // Equal steps over what is left of the interval: the fewest within the limit (a count
    // far beyond MAX_SUBSTEPS saturates and is caught below).
    let plan = |rest: f64, limit: f64| (rest / limit).ceil().max(1.0) as u32;
    let mut m = plan(interval, s.stable_dt());
    let (mut plan_start, mut k, mut taken) = (0.0, 0u32, 0u32);
    while k < m {
        let h = (interval - plan_start) / f64::from(m);
        if h > s.stable_dt() {
            plan_start += f64::from(k) * h;
            m = plan(interval - plan_start, s.stable_dt());
            k = 0;
            // A plan that saturates the count can never shorten h below the limit (issue
            // 14: a 1e300 s interval spun here); it is a runaway like any over the cap.
            if m < u32::MAX {
                continue;
            }
        }
        if taken >= MAX_SUBSTEPS || m == u32::MAX {
            let (speed, position) = s.fastest_face();
            return Err(FluidError::Runaway {
                speed,
                position,
                time: s.time,
                max_substeps: MAX_SUBSTEPS,
                interval,
            });
        }
        s.step_by(h)?;
        k += 1;
        taken += 1;
    }
    Ok(taken)
}

/// The frame of coupling step `step`: face velocities and the pressure gradient.
pub fn fields(s: &FluidSolver, step: u64, dt: f64, density: f64) -> FluidFields {
    FluidFields {
        step,
        time: s.time,
        dt,
        velocity: s.u.clone(),
        pressure_gradient: Some(s.pressure_gradient(density)),
    }
}

/// The fluid side of every coupling step, as `fluid-node couple` and the in-process port
/// both run it: load the particle fields, set a ramped inflow to its current velocity,
/// advance one interval.
#[derive(Debug, Clone)]
pub struct FluidSide {
    /// The fluid solver.
    pub solver: FluidSolver,
    /// Fluid density ρ_f (kg/m³), to turn forces per volume into accelerations.
    pub density: f64,
    /// Coupling interval (s).
    pub interval: f64,
    /// The inflow ramp, if the scene has one.
    pub ramp: Option<crate::scene::InflowRamp>,
}

impl FluidSide {
    /// Take particle frame `p` and advance one interval; returns the fluid sub-steps taken.
    pub fn take(&mut self, p: ParticleFields) -> Result<u32, FluidError> {
        apply(&mut self.solver, p, self.density)?;
        if let Some(r) = &self.ramp {
            r.apply(&mut self.solver);
        }
        advance(&mut self.solver, self.interval)
    }

    /// The velocity frame of step `k`.
    pub fn frame(&self, k: u64) -> FluidFields {
        fields(&self.solver, k, self.interval, self.density)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::FluidConfig;

    /// Issue 14: a 1e300 s interval spun forever re-planning a saturated step count.
    #[test]
    fn an_interval_no_step_count_can_cover_is_a_runaway_not_a_hang() {
        let mut s = FluidSolver::new(FluidConfig::default()).expect("valid");
        let t = std::time::Instant::now();
        match advance(&mut s, 1e300) {
            Err(FluidError::Runaway { max_substeps, .. }) => {
                assert_eq!(max_substeps, MAX_SUBSTEPS)
            }
            other => panic!("expected a runaway, got {other:?}"),
        }
        assert!(t.elapsed().as_secs_f64() < 5.0, "took {:?}", t.elapsed());
        // A sane interval still advances exactly.
        let mut s = FluidSolver::new(FluidConfig::default()).expect("valid");
        let taken = advance(&mut s, 0.01).expect("advances");
        assert!(
            taken >= 1 && (s.time - 0.01).abs() < 1e-12,
            "{taken} steps to {}",
            s.time
        );
    }
}
