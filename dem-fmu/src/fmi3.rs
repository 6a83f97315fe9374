//! The DEM model behind the FMI 3.0 C API: [`FmuModel`] dispatches the getters and setters
//! on the value-reference table, and [`fmu_kit::export_fmi3!`] exports the 75 functions
//! (the state machine, the panic guard and the argument checks live in `fmu_kit::fmi3`).
use crate::description::INSTANTIATION_TOKEN;
use crate::model::{Exchange, FacesIn, Model, ModelError};
use crate::variables::{self as v, Var};
use fmu_kit::FmuModel;
use std::path::{Path, PathBuf};

impl FmuModel for Model {
    const TOKEN: &'static str = INSTANTIATION_TOKEN;

    fn variables() -> &'static [Var] {
        &v::VARIABLES
    }

    fn new(resources: PathBuf) -> Self {
        let dims = crate::packaged_dims(&resources);
        Model::new(resources, dims)
    }

    fn resources(&self) -> &Path {
        &self.resources
    }

    fn reset(&self) -> Self {
        Model::new(self.resources.clone(), self.params.dims)
    }

    fn structural(&self, vr: u32) -> Option<u64> {
        v::structural(vr, self.params.dims)
    }

    fn set_structural(&mut self, vr: u32, x: u64) -> Result<(), ModelError> {
        fmu_kit::grid::set_structural(&mut self.params.dims, vr, x)?;
        let dims = self.params.dims;
        self.fluid_velocity = vec![0.0; v::size(var(v::FLUID_VELOCITY)?, dims)];
        self.faces_in = FacesIn::zeros(dims);
        Ok(())
    }

    fn is_built(&self) -> bool {
        self.sim.is_some()
    }

    fn build(&mut self) -> Result<(), ModelError> {
        Model::build(self)
    }

    fn do_step(&mut self, t: f64, h: f64) -> Result<(), ModelError> {
        Model::do_step(self, t, h)
    }

    fn time(&self) -> Option<f64> {
        self.sim.as_ref().map(|s| s.world.time)
    }

    fn get_f64(&self, vr: u32, dst: &mut [f64]) -> Result<(), ModelError> {
        let sim = self.sim.as_ref().ok_or("not initialized")?;
        let out = sim.faces_out.as_ref();
        let axis = |table: [u32; 3]| table.iter().position(|&x| x == vr);
        // An output of a dry scene (no particle fields) reads as zeros.
        let or_zero = |dst: &mut [f64], src: Option<&Vec<f64>>| match src {
            Some(x) => dst.copy_from_slice(x),
            None => dst.fill(0.0),
        };
        if let Some(a) = axis(v::FACE_VELOCITY) {
            dst.copy_from_slice(&self.faces_in.velocity[a]);
        } else if let Some(a) = axis(v::PRESSURE_GRADIENT) {
            dst.copy_from_slice(&self.faces_in.pressure_gradient[a]);
        } else if let Some(a) = axis(v::FACE_MOMENTUM_SOURCE) {
            or_zero(dst, out.map(|f| &f.momentum_source[a]));
        } else if let Some(a) = axis(v::DRAG_COEFFICIENT) {
            or_zero(
                dst,
                out.and_then(|f| f.drag_coefficient.as_ref()).map(|k| &k[a]),
            );
        } else {
            match vr {
                v::VOID_FRACTION => dst.copy_from_slice(&sim.void_fraction),
                v::MOMENTUM_SOURCE => dst.copy_from_slice(&sim.momentum_source),
                v::FLUID_VELOCITY => dst.copy_from_slice(&self.fluid_velocity),
                v::VOID_FRACTION_RATE => or_zero(dst, out.map(|f| &f.void_fraction_rate)),
                _ => dst[0] = self.scalar(vr)?,
            }
        }
        Ok(())
    }

    fn set_f64(&mut self, vr: u32, src: &[f64]) -> Result<bool, ModelError> {
        let axis = |table: [u32; 3]| table.iter().position(|&x| x == vr);
        match vr {
            v::FLUID_VELOCITY => self.fluid_velocity.copy_from_slice(src),
            v::FLUID_DENSITY => {
                self.params.fluid_density = src[0];
                return Ok(true);
            }
            v::FLUID_VISCOSITY => {
                self.params.fluid_viscosity = src[0];
                return Ok(true);
            }
            _ => match (axis(v::FACE_VELOCITY), axis(v::PRESSURE_GRADIENT)) {
                (Some(a), _) => self.faces_in.velocity[a].copy_from_slice(src),
                (_, Some(a)) => self.faces_in.pressure_gradient[a].copy_from_slice(src),
                _ => return Err(format!("{} cannot be set", var(vr)?.name)),
            },
        }
        Ok(false)
    }

    fn get_u64(&self, vr: u32) -> Result<u64, ModelError> {
        match vr {
            v::PARTICLE_COUNT => Ok(self
                .sim
                .as_ref()
                .map_or(0, |s| s.world.particles.len() as u64)),
            _ => Err(format!("value reference {vr} is not a UInt64")),
        }
    }

    fn get_string(&self, vr: u32) -> Result<String, ModelError> {
        match vr {
            v::SCENE => Ok(self.params.scene.clone()),
            v::EXCHANGE => Ok(self.params.exchange.name().to_string()),
            _ => Err(format!("value reference {vr} is not a String")),
        }
    }

    fn set_string(&mut self, vr: u32, value: &str) -> Result<(), ModelError> {
        match vr {
            v::SCENE => self.params.scene = value.to_string(),
            v::EXCHANGE => self.params.exchange = Exchange::parse(value)?,
            _ => return Err(format!("value reference {vr} cannot be set")),
        }
        Ok(())
    }

    fn serialize(&self) -> Result<Vec<u8>, ModelError> {
        Model::serialize(self)
    }

    fn deserialize(bytes: &[u8], resources: PathBuf) -> Result<Self, ModelError> {
        Model::deserialize(bytes, resources)
    }
}

fn var(vr: u32) -> Result<&'static Var, ModelError> {
    v::var(vr).ok_or_else(|| format!("no variable has value reference {vr}"))
}

fmu_kit::export_fmi3!(Model);
