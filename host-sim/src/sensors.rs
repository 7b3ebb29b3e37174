//! The sensors as the TCU sees them: a small layer between plant and controller, so that
//! quantisation, delay and faults can be added without touching either side.

use firmware::{Inputs, Selector};

use crate::plant::Plant;

/// How the TCU's view deviates from the plant's truth.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SensorModel {
    /// Relative error of the engine controller's torque estimate (0.1 = reads 10 % high).
    pub torque_estimate_error: f64,
}

impl Default for SensorModel {
    fn default() -> Self {
        SensorModel {
            torque_estimate_error: 0.0,
        }
    }
}

/// Driver commands of this instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Driver {
    pub throttle_pct: f64,
    pub brake: f64,
    pub selector: Selector,
    pub gear_request: Option<firmware::Gear>,
}

impl SensorModel {
    /// The controller's inputs from the plant's state.
    pub fn read(&self, plant: &Plant, d: &Driver) -> Inputs {
        Inputs {
            engine_speed_rpm: plant.engine_rpm() as f32,
            turbine_speed_rpm: plant.turbine_rpm() as f32,
            output_speed_rpm: plant.output_rpm() as f32,
            throttle_pct: d.throttle_pct as f32,
            brake: d.brake > 0.05,
            selector: d.selector,
            engine_torque_nm: (plant.engine_torque_nm() * (1.0 + self.torque_estimate_error))
                as f32,
            oil_temp_degc: plant.params().hydraulics.oil_temp_degc as f32,
            gear_request: d.gear_request,
        }
    }
}
