//! The machine's fp32 matmul peak through the same libtorch and thread count as the model:
//! the ceiling any model step's GFLOP/s is read against.
use super::timing::Timings;
use tch::{Device, Kind, Tensor};

/// Square size: large enough to reach BLAS's steady state, small enough for a few seconds.
const SIZE: i64 = 1536;

/// GFLOP/s of the fastest of `runs` [SIZE × SIZE] · [SIZE × SIZE] products (2 FLOPs per
/// multiply-add, as FLOP counters count them).
pub fn matmul_gflops(runs: usize) -> anyhow::Result<f64> {
    let a = Tensor::randn([SIZE, SIZE], (Kind::Float, Device::Cpu));
    let b = Tensor::randn([SIZE, SIZE], (Kind::Float, Device::Cpu));
    let mut out = Tensor::empty([SIZE, SIZE], (Kind::Float, Device::Cpu));
    let timings = Timings::measure(2, runs, || {
        out = a.matmul(&b);
        Ok(())
    })?;
    let flops = 2.0 * (SIZE as f64).powi(3);
    Ok(flops / (timings.min_ms * 1e-3) / 1e9)
}
