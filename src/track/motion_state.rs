//! What a session keeps of the model from one step to the next: the motion features of its
//! last step (`AssociationMaps::motion_features`), which the motion head compares the next
//! step with. Plain floats, so a session snapshot and `state_dir` carry them.
use serde::{Deserialize, Serialize};
use tch::{Device, Kind, Tensor};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotionState {
    /// [1, m, rows, columns].
    pub shape: Vec<i64>,
    pub values: Vec<f32>,
}

impl MotionState {
    pub fn from_tensor(features: &Tensor) -> Self {
        let features = features
            .to_kind(Kind::Float)
            .to_device(Device::Cpu)
            .contiguous();
        Self {
            shape: features.size(),
            values: Vec::try_from(features.flatten(0, -1)).expect("flat floats"),
        }
    }

    pub fn to_tensor(&self, device: Device) -> Tensor {
        Tensor::from_slice(&self.values)
            .view(self.shape.as_slice())
            .to_device(device)
    }
}
