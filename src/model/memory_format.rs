//! Channels-last (NHWC strides behind NCHW shapes): oneDNN's preferred layout for CPU
//! convolutions; `make bench` measured the `small` step ~10% faster with it.
use tch::{nn, Tensor};

/// The same values with channels-last strides (a no-op view change for anything not 4-D).
pub fn to_channels_last(x: &Tensor) -> Tensor {
    if x.dim() == 4 {
        x.permute([0, 2, 3, 1]).contiguous().permute([0, 3, 1, 2])
    } else {
        x.shallow_clone()
    }
}

/// Re-lays every 4-D variable (the convolution weights) in place, so modules holding them see
/// the new layout; values, names and shapes are unchanged.
pub fn convert_var_store(vs: &nn::VarStore) {
    tch::no_grad(|| {
        for (_, mut variable) in vs.variables() {
            if variable.dim() == 4 {
                let relaid = to_channels_last(&variable);
                variable.set_data(&relaid);
            }
        }
    });
}

/// Converts in place every variable whose name starts with one of `prefixes` to `kind`, so
/// the modules holding them compute in it.
pub fn convert_kind(vs: &nn::VarStore, prefixes: &[&str], kind: tch::Kind) {
    tch::no_grad(|| {
        for (name, mut variable) in vs.variables() {
            if prefixes.iter().any(|p| name.starts_with(p)) && variable.is_floating_point() {
                let converted = variable.to_kind(kind);
                variable.set_data(&converted);
            }
        }
    });
}
