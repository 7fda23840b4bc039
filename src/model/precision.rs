//! The arithmetic the heavy layers (backbone, BEV encoder, dense head) run in at inference.
//! Geometry, sampling coordinates, the lift's camera average, the decoder and every score
//! sigmoid stay fp32: they are cheap, and bf16's 8-bit mantissa would move a sampling point
//! by a tenth of a feature cell.
use anyhow::{bail, Result};
use clap::ValueEnum;
use serde::{Deserialize, Serialize};
use tch::{Device, Kind};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    /// bf16 where the hardware computes it natively (AMX or AVX512-BF16 CPUs, CUDA), else fp32.
    #[default]
    Auto,
    Fp32,
    Bf16,
}

impl Precision {
    /// The compute kind on `device`. An explicit `bf16` on a CPU without bf16 units still
    /// runs (libtorch emulates it), but tens of times slower, so it is refused by name.
    pub fn resolve(self, device: Device) -> Result<Kind> {
        let native = bf16_is_native(device);
        match self {
            Precision::Fp32 => Ok(Kind::Float),
            Precision::Auto if native => Ok(Kind::BFloat16),
            Precision::Auto => Ok(Kind::Float),
            Precision::Bf16 if native => Ok(Kind::BFloat16),
            Precision::Bf16 => bail!(
                "precision `bf16`: this CPU has neither AMX nor AVX512-BF16, so libtorch would \
                 emulate bf16 far slower than fp32; use `auto` or `fp32`"
            ),
        }
    }
}

impl std::fmt::Display for Precision {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Precision::Auto => "auto",
            Precision::Fp32 => "fp32",
            Precision::Bf16 => "bf16",
        })
    }
}

/// The name a compute kind is reported under (`fp32`, `bf16`).
pub fn kind_name(kind: Kind) -> &'static str {
    match kind {
        Kind::BFloat16 => "bf16",
        _ => "fp32",
    }
}

/// Whether bf16 matmuls and convolutions run on native units of `device`.
pub fn bf16_is_native(device: Device) -> bool {
    match device {
        // Every CUDA GPU libtorch 2.15 supports (compute capability ≥ 7.5) runs bf16 kernels;
        // Ampere and later at full rate.
        Device::Cuda(_) => true,
        _ => cpu_has_bf16_units(),
    }
}

/// AMX-BF16 or AVX512-BF16, from the kernel's CPU flags (Linux); `false` where unknown.
pub fn cpu_has_bf16_units() -> bool {
    std::fs::read_to_string("/proc/cpuinfo")
        .map(|info| cpu_flags_have_bf16(&info))
        .unwrap_or(false)
}

fn cpu_flags_have_bf16(cpuinfo: &str) -> bool {
    cpuinfo
        .lines()
        .find(|line| line.starts_with("flags"))
        .is_some_and(|line| {
            line.split_whitespace()
                .any(|flag| flag == "amx_bf16" || flag == "avx512_bf16")
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bf16_units_are_read_from_the_cpu_flags() {
        assert!(cpu_flags_have_bf16(
            "flags\t: fpu avx2 avx512f avx512_bf16\n"
        ));
        assert!(cpu_flags_have_bf16("flags\t: fpu amx_bf16 amx_tile\n"));
        assert!(!cpu_flags_have_bf16("flags\t: fpu avx2 fma\n"));
        assert!(!cpu_flags_have_bf16(
            "model name\t: avx512_bf16 in a name\n"
        ));
    }

    #[test]
    fn fp32_is_always_fp32_and_auto_follows_the_hardware() {
        assert_eq!(Precision::Fp32.resolve(Device::Cpu).unwrap(), Kind::Float);
        let auto = Precision::Auto.resolve(Device::Cpu).unwrap();
        let expected = if cpu_has_bf16_units() {
            Kind::BFloat16
        } else {
            Kind::Float
        };
        assert_eq!(auto, expected);
        if !cpu_has_bf16_units() {
            let err = Precision::Bf16.resolve(Device::Cpu).unwrap_err();
            assert!(err.to_string().contains("precision `bf16`"), "{err}");
        }
    }
}
