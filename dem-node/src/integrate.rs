//! Velocity Verlet for translation and rotation (second order; LAMMPS `nve/sphere` order:
//! half kick, drift, forces, half kick), with the coupling drag `β (u_f − v)` treated
//! implicitly in each half kick so that small, strongly dragged particles stay stable for
//! any step: `v ← (v + h/m (F + β u_f)) / (1 + h β/m)`, `h = Δt/2`.
use crate::particles::Particles;
use rayon::prelude::*;

/// First half kick and drift: `v += h a`, `ω += h α`, `x += Δt v`.
pub fn kick_drift(p: &mut Particles, dt: f64) {
    let h = 0.5 * dt;
    let Particles {
        x,
        v,
        omega,
        force,
        torque,
        mass,
        inertia,
        drag_coeff,
        fluid_velocity,
        ..
    } = p;
    x.par_iter_mut()
        .zip(v.par_iter_mut())
        .zip(omega.par_iter_mut())
        .enumerate()
        .for_each(|(i, ((x, v), w))| {
            *v = half_kick(*v, force[i], mass[i], drag_coeff[i], fluid_velocity[i], h);
            *w += h / inertia[i] * torque[i];
            *x += dt * *v;
        });
}

/// Second half kick with the forces of the new positions.
pub fn kick(p: &mut Particles, dt: f64) {
    let h = 0.5 * dt;
    let Particles {
        v,
        omega,
        force,
        torque,
        mass,
        inertia,
        drag_coeff,
        fluid_velocity,
        ..
    } = p;
    v.par_iter_mut()
        .zip(omega.par_iter_mut())
        .enumerate()
        .for_each(|(i, (v, w))| {
            *v = half_kick(*v, force[i], mass[i], drag_coeff[i], fluid_velocity[i], h);
            *w += h / inertia[i] * torque[i];
        });
}

#[inline(always)]
fn half_kick(
    v: crate::Vec3,
    f: crate::Vec3,
    m: f64,
    beta: f64,
    u: crate::Vec3,
    h: f64,
) -> crate::Vec3 {
    if beta == 0.0 {
        v + (h / m) * f
    } else {
        (v + (h / m) * (f + beta * u)) / (1.0 + h * beta / m)
    }
}
