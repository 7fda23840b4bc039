//! The machine's matmul peak through the same libtorch and thread count as the model, in
//! fp32 and in bf16: the ceilings any model step's GFLOP/s is read against.
use super::timing::Timings;
use tch::{Device, Kind, Tensor};

/// Square size: large enough to reach BLAS's steady state, small enough for a few seconds.
const SIZE: i64 = 1536;
/// Where bf16 is emulated (no AMX or AVX512-BF16) it runs ~100× slower than fp32: a smaller
/// product still shows the rate without taking minutes.
const EMULATED_SIZE: i64 = 256;

/// GFLOP/s of the fastest of `runs` square products in `kind` (2 FLOPs per multiply-add, as
/// FLOP counters count them).
pub fn matmul_gflops(
    runs: usize,
    kind: Kind,
    device: Device,
    bf16_native: bool,
) -> anyhow::Result<f64> {
    let size = if kind == Kind::BFloat16 && !bf16_native {
        EMULATED_SIZE
    } else {
        SIZE
    };
    let a = Tensor::randn([size, size], (kind, device));
    let b = Tensor::randn([size, size], (kind, device));
    let mut out = Tensor::empty([size, size], (kind, device));
    let timings = Timings::measure(2, runs, || {
        out = a.matmul(&b);
        // CUDA kernels are queued: reading one value waits for the product.
        let _ = out.double_value(&[0, 0]);
        Ok(())
    })?;
    let flops = 2.0 * (size as f64).powi(3);
    Ok(flops / (timings.min_ms * 1e-3) / 1e9)
}
