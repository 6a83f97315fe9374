//! Velocity Verlet for translation and rotation (second order; LAMMPS `nve/sphere` order:
//! half kick, drift, forces, half kick), with the coupling drag `β (u_f − v)` treated
//! implicitly in each half kick so that small, strongly dragged particles stay stable for
//! any step: `v ← (v + h/m (F + β u_f)) / (1 + h β/m)`, `h = Δt/2`, where m includes the
//! added mass `C_m ρ_f V` when the scene turns it on (still fluid: `(m + m_a) dv/dt = F`).
use crate::particles::Particles;
use rayon::prelude::*;

/// First half kick and drift: `v += h a`, `ω += h α`, `x += Δt v`. Returns true when a
/// particle has moved more than `√lim2` from `x_ref` (the neighbour-list positions; an
/// empty `x_ref` means "rebuild"), fused into the same pass.
pub fn kick_drift(p: &mut Particles, dt: f64, x_ref: &[crate::Vec3], lim2: f64) -> bool {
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
        added_mass,
        drag_impulse,
        ..
    } = p;
    if x_ref.len() != x.len() {
        x.par_iter_mut()
            .zip(v.par_iter_mut())
            .zip(omega.par_iter_mut().zip(drag_impulse.par_iter_mut()))
            .enumerate()
            .for_each(|(i, ((x, v), (w, imp)))| {
                *v = half_kick(
                    *v,
                    force[i],
                    mass[i] + added_mass[i],
                    drag_coeff[i],
                    fluid_velocity[i],
                    h,
                );
                record_drag(imp, drag_coeff[i], fluid_velocity[i], *v, h);
                *w += h / inertia[i] * torque[i];
                *x += dt * *v;
            });
        return true;
    }
    x.par_iter_mut()
        .zip(v.par_iter_mut())
        .zip(omega.par_iter_mut().zip(drag_impulse.par_iter_mut()))
        .enumerate()
        .map(|(i, ((x, v), (w, imp)))| {
            *v = half_kick(
                *v,
                force[i],
                mass[i] + added_mass[i],
                drag_coeff[i],
                fluid_velocity[i],
                h,
            );
            record_drag(imp, drag_coeff[i], fluid_velocity[i], *v, h);
            *w += h / inertia[i] * torque[i];
            *x += dt * *v;
            (*x - x_ref[i]).norm_squared() > lim2
        })
        .reduce(|| false, |a, b| a | b)
}

/// Second half kick with the forces of the new positions. Returns true when every particle
/// is finite and inside `[lo, hi]` (checked in the same pass; NaN fails every comparison).
pub fn kick(p: &mut Particles, dt: f64, lo: crate::Vec3, hi: crate::Vec3) -> bool {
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
        added_mass,
        drag_impulse,
        ..
    } = p;
    v.par_iter_mut()
        .zip(omega.par_iter_mut().zip(drag_impulse.par_iter_mut()))
        .enumerate()
        .map(|(i, (v, (w, imp)))| {
            *v = half_kick(
                *v,
                force[i],
                mass[i] + added_mass[i],
                drag_coeff[i],
                fluid_velocity[i],
                h,
            );
            record_drag(imp, drag_coeff[i], fluid_velocity[i], *v, h);
            *w += h / inertia[i] * torque[i];
            state_ok(x[i], *v, *w, lo, hi)
        })
        .reduce(|| true, |a, b| a & b)
}

/// Finite and inside the box.
#[inline(always)]
pub fn state_ok(
    x: crate::Vec3,
    v: crate::Vec3,
    w: crate::Vec3,
    lo: crate::Vec3,
    hi: crate::Vec3,
) -> bool {
    let inside =
        x.x >= lo.x && x.y >= lo.y && x.z >= lo.z && x.x <= hi.x && x.y <= hi.y && x.z <= hi.z;
    inside && (v.sum() + w.sum()).is_finite()
}

/// Add the drag impulse `h β (u_f − v_new)` of one implicit half kick to the ledger, so the
/// momentum handed to the fluid is exactly what the particle received.
#[inline(always)]
fn record_drag(imp: &mut crate::Vec3, beta: f64, u: crate::Vec3, v_new: crate::Vec3, h: f64) {
    if beta != 0.0 {
        *imp += (h * beta) * (u - v_new);
    }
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
