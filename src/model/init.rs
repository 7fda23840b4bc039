//! Initializations tch lacks, as PyTorch defines them.
use tch::nn::Init;

/// `nn.init.xavier_uniform_` for a weight with these fans (DETR's transformer init).
pub fn xavier_uniform(fan_in: i64, fan_out: i64) -> Init {
    let bound = (6.0 / (fan_in + fan_out) as f64).sqrt();
    Init::Uniform {
        lo: -bound,
        up: bound,
    }
}

/// PyTorch's default `nn.Linear` / `nn.Conv2d` bias init: U(−1/√fan_in, 1/√fan_in).
pub fn default_bias(fan_in: i64) -> Init {
    let bound = 1.0 / (fan_in as f64).sqrt();
    Init::Uniform {
        lo: -bound,
        up: bound,
    }
}

/// The logit of a probability: the bias that makes a sigmoid output start at `p`.
pub fn prior_logit(p: f64) -> f64 {
    -((1.0 - p) / p).ln()
}
