//! Where the model, its inputs, the scene caches and the trackers' tensors live: `auto`,
//! `cpu`, `cuda` or `cuda:N`. The CPU is the tested default; a CUDA device is checked to
//! exist before anything is loaded onto it.
use anyhow::{bail, Result};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::str::FromStr;
use tch::Device;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DeviceSpec {
    /// The first CUDA device where libtorch sees one, else the CPU.
    #[default]
    Auto,
    Cpu,
    Cuda(usize),
}

impl DeviceSpec {
    pub fn resolve(self) -> Result<Device> {
        self.resolve_with(tch::Cuda::device_count().max(0) as usize)
    }

    /// `resolve` with libtorch's CUDA device count given (tests).
    pub fn resolve_with(self, cuda_devices: usize) -> Result<Device> {
        match self {
            DeviceSpec::Auto if cuda_devices > 0 => Ok(Device::Cuda(0)),
            DeviceSpec::Auto | DeviceSpec::Cpu => Ok(Device::Cpu),
            DeviceSpec::Cuda(index) if index < cuda_devices => Ok(Device::Cuda(index)),
            DeviceSpec::Cuda(index) => bail!(
                "device `{self}`: libtorch sees {cuda_devices} CUDA device(s), so cuda:{index} is \
                 absent; use `cpu` or `auto`"
            ),
        }
    }
}

impl FromStr for DeviceSpec {
    type Err = anyhow::Error;

    fn from_str(text: &str) -> Result<Self> {
        match text {
            "auto" => Ok(DeviceSpec::Auto),
            "cpu" => Ok(DeviceSpec::Cpu),
            "cuda" => Ok(DeviceSpec::Cuda(0)),
            _ => match text.strip_prefix("cuda:").map(str::parse::<usize>) {
                Some(Ok(index)) => Ok(DeviceSpec::Cuda(index)),
                _ => bail!("device `{text}`: expected `auto`, `cpu`, `cuda` or `cuda:N`"),
            },
        }
    }
}

impl std::fmt::Display for DeviceSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DeviceSpec::Auto => f.write_str("auto"),
            DeviceSpec::Cpu => f.write_str("cpu"),
            DeviceSpec::Cuda(index) => write!(f, "cuda:{index}"),
        }
    }
}

impl Serialize for DeviceSpec {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for DeviceSpec {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let text = String::deserialize(deserializer)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_every_form_and_names_a_bad_one() {
        assert_eq!("auto".parse::<DeviceSpec>().unwrap(), DeviceSpec::Auto);
        assert_eq!("cpu".parse::<DeviceSpec>().unwrap(), DeviceSpec::Cpu);
        assert_eq!("cuda".parse::<DeviceSpec>().unwrap(), DeviceSpec::Cuda(0));
        assert_eq!("cuda:3".parse::<DeviceSpec>().unwrap(), DeviceSpec::Cuda(3));
        for bad in ["gpu", "cuda:", "cuda:-1", "CPU"] {
            let err = bad.parse::<DeviceSpec>().unwrap_err().to_string();
            assert!(err.contains(&format!("`{bad}`")), "{err}");
        }
    }

    #[test]
    fn an_absent_cuda_device_is_an_error_that_names_it() {
        assert_eq!(DeviceSpec::Auto.resolve_with(0).unwrap(), Device::Cpu);
        assert_eq!(DeviceSpec::Auto.resolve_with(2).unwrap(), Device::Cuda(0));
        assert_eq!(
            DeviceSpec::Cuda(1).resolve_with(2).unwrap(),
            Device::Cuda(1)
        );
        let err = DeviceSpec::Cuda(2).resolve_with(2).unwrap_err().to_string();
        assert!(err.contains("cuda:2"), "{err}");
        let err = DeviceSpec::Cuda(0).resolve_with(0).unwrap_err().to_string();
        assert!(err.contains("cuda:0"), "{err}");
    }
}
