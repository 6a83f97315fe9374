//! Time step from the Hertz contact time (paper eq. 27).
//!
//! `t_c = 2.94 (5√2 π ρ (1−ν²) / (4E))^{2/5} r v^{−1/5}` for two equal spheres of radius r,
//! density ρ, modulus E and Poisson ratio ν approaching at speed v. The default step is
//! `t_c / 10` (the paper's rule); a scene may change the fraction.

use std::f64::consts::PI;

/// Hertz contact time of two equal spheres (paper eq. 27).
pub fn hertz_contact_time(
    radius: f64,
    density: f64,
    youngs_modulus: f64,
    poisson: f64,
    speed: f64,
) -> f64 {
    let c = 5.0 * 2f64.sqrt() * PI * density / 4.0 * (1.0 - poisson * poisson) / youngs_modulus;
    2.94 * c.powf(0.4) * radius * speed.powf(-0.2)
}

/// The step a scene runs with, and where it came from (printed at start).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepChoice {
    /// Hertz contact time of the smallest, softest particles at the design speed (s).
    pub contact_time: f64,
    /// Impact speed the step was chosen for (m/s).
    pub impact_speed: f64,
    /// Fraction of the contact time.
    pub fraction: f64,
    /// The step (s).
    pub dt: f64,
    /// True when the scene fixed `dt` itself.
    pub fixed: bool,
}

impl std::fmt::Display for StepChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.fixed {
            write!(
                f,
                "dt = {:.4e} s (fixed in the scene; Hertz contact time t_c = {:.4e} s at {:.3} m/s, dt = t_c/{:.1})",
                self.dt,
                self.contact_time,
                self.impact_speed,
                self.contact_time / self.dt
            )?;
        } else {
            write!(
                f,
                "dt = {:.4e} s = {} x Hertz contact time t_c = {:.4e} s (paper eq. 27, impact speed {:.3} m/s)",
                self.dt, self.fraction, self.contact_time, self.impact_speed
            )?;
        }
        if self.dt > 0.5 * self.contact_time {
            write!(
                f,
                "; WARNING: {:.2} contact times, a contact at that speed is not resolved (at least 2 steps; the paper uses t_c/10)",
                self.dt / self.contact_time
            )?;
        }
        Ok(())
    }
}
