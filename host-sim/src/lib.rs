//! Host side of the shift-calibration toolchain: the physical plant, the sensor layer, and (in
//! later modules) the model-in-the-loop harness, evaluation and search.
pub mod plant;
pub mod sensors;
