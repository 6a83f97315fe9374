//! How a coupled run is cut into coupling steps: the one place that turns the DEM step and
//! `[coupling].substeps` into the coupling interval and the number of exchanges. The
//! particle side, the node's handshake, `plunge check`, the in-process port and the cost
//! study all read it from here (issue 12), so they cannot disagree.

/// The coupling steps of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CouplingPlan {
    /// DEM step (s).
    pub dem_dt: f64,
    /// DEM steps per coupling step (`[coupling].substeps`).
    pub substeps: u32,
    /// Coupling steps (exchanges) in the run.
    pub steps: u64,
}

impl CouplingPlan {
    /// The plan of a run of `dem_steps` DEM steps of `dem_dt`, `substeps` per exchange: the
    /// DEM steps rounded up to whole intervals.
    pub fn new(dem_dt: f64, substeps: u32, dem_steps: u64) -> Self {
        CouplingPlan {
            dem_dt,
            substeps,
            steps: coupling_steps(dem_steps, substeps),
        }
    }

    /// The coupling interval (s): `substeps` DEM steps.
    pub fn interval(&self) -> f64 {
        coupling_interval(self.dem_dt, self.substeps)
    }
}

/// The coupling interval (s) of `substeps` DEM steps of `dem_dt`.
pub fn coupling_interval(dem_dt: f64, substeps: u32) -> f64 {
    dem_dt * f64::from(substeps)
}

/// Coupling steps of a coupled run: the scene's DEM steps rounded up to whole intervals.
pub fn coupling_steps(dem_steps: u64, substeps: u32) -> u64 {
    dem_steps.div_ceil(u64::from(substeps.max(1)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_partial_last_interval_counts_as_a_step_and_the_interval_is_substeps_dem_steps() {
        let p = CouplingPlan::new(1e-5, 40, 81);
        assert_eq!(p.steps, 3);
        assert_eq!(p.interval(), 1e-5 * 40.0);
        assert_eq!(CouplingPlan::new(1e-5, 40, 80).steps, 2);
        assert_eq!(
            CouplingPlan::new(1e-5, 0, 5).steps,
            5,
            "0 substeps counts as 1"
        );
    }
}
