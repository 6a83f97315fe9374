//! The fluid model behind the FMI 3.0 C API: [`FmuModel`] dispatches the getters and
//! setters on the value-reference table, and [`fmu_kit::export_fmi3!`] exports the 75
//! functions (the state machine, the panic guard and the argument checks are `fmu_kit`'s,
//! shared with the DEM FMU).
use crate::description::INSTANTIATION_TOKEN;
use crate::model::{Model, ModelError, ParticleIn};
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
        Model::new(self.resources.clone(), self.dims)
    }

    fn structural(&self, vr: u32) -> Option<u64> {
        v::structural(vr, self.dims)
    }

    fn set_structural(&mut self, vr: u32, x: u64) -> Result<(), ModelError> {
        fmu_kit::grid::set_structural(&mut self.dims, vr, x)?;
        self.input = ParticleIn::clear(self.dims);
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
        self.sim.as_ref().map(|s| s.side.solver.time)
    }

    fn get_f64(&self, vr: u32, dst: &mut [f64]) -> Result<(), ModelError> {
        let sim = self.sim.as_ref().ok_or("not initialized")?;
        let s = &sim.side.solver;
        let i = &self.input;
        let axis = |table: [u32; 3]| table.iter().position(|&x| x == vr);
        if let Some(a) = axis(v::FACE_VELOCITY) {
            dst.copy_from_slice(&s.u[a]);
        } else if let Some(a) = axis(v::PRESSURE_GRADIENT) {
            dst.copy_from_slice(&s.pressure_gradient(sim.side.density)[a]);
        } else if let Some(a) = axis(v::FACE_MOMENTUM_SOURCE) {
            dst.copy_from_slice(&i.momentum_source[a]);
        } else if let Some(a) = axis(v::DRAG_COEFFICIENT) {
            dst.copy_from_slice(&i.drag_coefficient[a]);
        } else if vr == v::VOID_FRACTION {
            dst.copy_from_slice(&i.void_fraction);
        } else if vr == v::VOID_FRACTION_RATE {
            dst.copy_from_slice(&i.void_fraction_rate);
        } else {
            dst[0] = self.scalar(vr)?;
        }
        Ok(())
    }

    fn set_f64(&mut self, vr: u32, src: &[f64]) -> Result<bool, ModelError> {
        let i = &mut self.input;
        let axis = |table: [u32; 3]| table.iter().position(|&x| x == vr);
        if let Some(a) = axis(v::FACE_MOMENTUM_SOURCE) {
            i.momentum_source[a].copy_from_slice(src);
        } else if let Some(a) = axis(v::DRAG_COEFFICIENT) {
            i.drag_coefficient[a].copy_from_slice(src);
        } else if vr == v::VOID_FRACTION {
            if let Some(bad) = src.iter().find(|e| !(**e > 0.0 && **e <= 1.0)) {
                return Err(format!(
                    "void_fraction holds {bad}; each cell's must be in (0, 1]"
                ));
            }
            i.void_fraction.copy_from_slice(src);
        } else if vr == v::VOID_FRACTION_RATE {
            i.void_fraction_rate.copy_from_slice(src);
        } else {
            let name = v::var(vr).map_or("?", |x| x.name);
            return Err(format!("{name} cannot be set"));
        }
        Ok(false)
    }

    fn get_u64(&self, vr: u32) -> Result<u64, ModelError> {
        match vr {
            v::FLUID_SUBSTEPS => Ok(self.sim.as_ref().map_or(0, |s| u64::from(s.last_substeps))),
            _ => Err(format!("value reference {vr} is not a UInt64")),
        }
    }

    fn get_string(&self, vr: u32) -> Result<String, ModelError> {
        match vr {
            v::SCENE => Ok(self.scene.clone()),
            _ => Err(format!("value reference {vr} is not a String")),
        }
    }

    fn set_string(&mut self, vr: u32, value: &str) -> Result<(), ModelError> {
        match vr {
            v::SCENE => {
                self.scene = value.to_string();
                Ok(())
            }
            _ => Err(format!("value reference {vr} cannot be set")),
        }
    }

    fn serialize(&self) -> Result<Vec<u8>, ModelError> {
        Model::serialize(self)
    }

    fn deserialize(bytes: &[u8], resources: PathBuf) -> Result<Self, ModelError> {
        Model::deserialize(bytes, resources)
    }
}

fmu_kit::export_fmi3!(Model);
