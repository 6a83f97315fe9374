//! The solver's state for a checkpoint (issue 14): the fields and the time-stepping
//! history (the Adams–Bashforth 2 advection terms of the last step and its length), so a
//! run resumed from it takes the same steps as the one that never stopped. The pressure
//! operator and the face void fractions are rebuilt from ε and the drag (they are functions
//! of them); the pressure departure φ and the one before it are kept, for the extrapolated
//! first guess of the next solve.
use super::FluidSolver;
use serde::{Deserialize, Serialize};

/// What a [`FluidSolver`] carries from one step to the next beyond its configuration.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SolverState {
    u: [Vec<f64>; 3],
    phi: Vec<f64>,
    eps: Vec<f64>,
    deps_dt: Vec<f64>,
    source: [Vec<f64>; 3],
    drag: [Vec<f64>; 3],
    time: f64,
    steps: u64,
    poisson_drag_dt: Option<f64>,
    adv_prev: Option<[Vec<f64>; 3]>,
    dt_prev: f64,
    /// φ of the step before the last (the extrapolated first guess, decision 69; checkpoint
    /// format 2).
    phi_prev: Option<Vec<f64>>,
}

impl FluidSolver {
    /// The state to checkpoint.
    pub fn state(&self) -> SolverState {
        SolverState {
            u: self.u.clone(),
            phi: self.phi.clone(),
            eps: self.eps.clone(),
            deps_dt: self.deps_dt.clone(),
            source: self.source.clone(),
            drag: self.drag.clone(),
            time: self.time,
            steps: self.steps,
            poisson_drag_dt: self.poisson_drag_dt,
            adv_prev: self.adv_prev.clone(),
            dt_prev: self.dt_prev,
            phi_prev: self.phi_prev.clone(),
        }
    }

    /// Take a checkpoint's state back into a solver built from the same scene; refused
    /// (naming the sizes) when the grid differs.
    pub fn restore(&mut self, s: SolverState) -> Result<(), String> {
        let (cells, have) = (self.cfg.grid.cells(), s.eps.len());
        let faces = [0, 1, 2].map(|a| self.u[a].len());
        let theirs = [0, 1, 2].map(|a| s.u[a].len());
        if have != cells || s.phi.len() != cells || faces != theirs {
            return Err(format!(
                "holds a grid of {have} cells and {theirs:?} faces, the scene's has {cells} and {faces:?}"
            ));
        }
        self.u = s.u;
        self.phi = s.phi;
        self.eps = s.eps;
        self.deps_dt = s.deps_dt;
        self.source = s.source;
        self.drag = s.drag;
        self.time = s.time;
        self.steps = s.steps;
        self.adv_prev = s.adv_prev;
        self.phi_prev = s.phi_prev;
        self.dt_prev = s.dt_prev;
        // The operator of the restored ε, not of one set before the restore.
        self.pending_beta = None;
        self.rebuild_pressure_operator(s.poisson_drag_dt);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::FluidConfig;

    /// A solver restored from the state of another after some steps takes the same next
    /// steps, bit for bit (the AB2 history and the warm start come along), from either
    /// first guess of the pressure solve (the extrapolated one needs φ of two steps).
    #[test]
    fn a_restored_solver_steps_on_in_the_same_bits() {
        for extrapolated_guess in [false, true] {
            restored_solver_steps_on_in_the_same_bits(extrapolated_guess);
        }
    }

    fn restored_solver_steps_on_in_the_same_bits(extrapolated_guess: bool) {
        let mut cfg = FluidConfig::default();
        cfg.grid.n = [8, 8, 8];
        cfg.poisson.extrapolated_guess = extrapolated_guess;
        let mut a = FluidSolver::new(cfg.clone()).expect("solver");
        // A cavity-like start: a shear in u_x, so advection and pressure both work.
        for (f, u) in a.u[0].iter_mut().enumerate() {
            *u = 0.01 * ((f % 9) as f64 - 4.0);
        }
        a.drag[2].iter_mut().for_each(|d| *d = 3.0);
        for _ in 0..5 {
            a.step().expect("step");
        }
        let mut b = FluidSolver::new(cfg).expect("solver");
        b.restore(
            postcard::from_bytes(&postcard::to_allocvec(&a.state()).expect("encode"))
                .expect("decode"),
        )
        .expect("restore");
        for _ in 0..5 {
            a.step().expect("step");
            b.step().expect("step");
        }
        assert_eq!(a.u, b.u, "guess extrapolated: {extrapolated_guess}");
        assert_eq!(a.phi, b.phi, "guess extrapolated: {extrapolated_guess}");
        assert_eq!((a.time, a.steps), (b.time, b.steps));
    }

    /// A void fraction set between steps builds the pressure operator once, at the next
    /// step, with its drag factors when there is drag (it was built twice then: when ε was
    /// set and again for the drag); and that step has the bits of a solver whose operator
    /// was built at once from the same ε (a restore builds it).
    #[test]
    fn a_new_void_fraction_builds_the_pressure_operator_once_in_the_same_bits() {
        for drag in [0.0, 3.0] {
            let mut cfg = FluidConfig::default();
            cfg.grid.n = [8, 8, 8];
            let mut a = FluidSolver::new(cfg.clone()).expect("solver");
            for (f, u) in a.u[0].iter_mut().enumerate() {
                *u = 0.01 * ((f % 9) as f64 - 4.0);
            }
            a.drag[2].iter_mut().for_each(|d| *d = drag);
            a.step().expect("step");
            let eps: Vec<f64> = (0..a.eps.len())
                .map(|c| 0.6 + 0.04 * ((c * 7 % 11) as f64))
                .collect();
            let before = a.pressure_builds;
            a.set_void_fraction(eps).expect("ε");
            assert_eq!(
                a.pressure_builds, before,
                "drag {drag}: built when ε was set"
            );
            let mut b = FluidSolver::new(cfg).expect("solver");
            b.restore(a.state()).expect("restore");
            a.step().expect("step");
            b.step().expect("step");
            assert_eq!(a.pressure_builds, before + 1, "drag {drag}");
            assert_eq!(a.u, b.u, "drag {drag}");
            assert_eq!(a.phi, b.phi, "drag {drag}");
        }
    }
}
