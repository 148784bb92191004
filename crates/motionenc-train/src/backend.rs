//! The one place that chooses where training runs: burn's flex backend on the CPU, or, in
//! builds with the `gpu` feature, its wgpu backend on the machine's default GPU. The loops
//! take their device from here and never name a backend.

use burn::tensor::Device;

use crate::train::TrainError;

/// Where this build trains, for `motionenc train --help`.
#[cfg(not(feature = "gpu"))]
pub const BACKEND: &str = "Trains on the CPU (burn's flex backend). For a GPU (wgpu: Vulkan, \
    Metal, DX12 or OpenGL), build with `cargo build --release -p motionenc-cli --features gpu`.";

/// Where this build trains, for `motionenc train --help`.
#[cfg(feature = "gpu")]
pub const BACKEND: &str = "Trains on the GPU (burn's wgpu backend: Vulkan, Metal, DX12 or \
    OpenGL), on the default adapter, never a software renderer unless CUBECL_WGPU_DEFAULT_DEVICE \
    names one (e.g. `DiscreteGpu(1)`, `Cpu`). Builds without the `gpu` feature train on the CPU.";

/// The device training runs on, without autodiff: the loops add autodiff for their steps and
/// run validation and encoding on this one.
#[cfg(not(feature = "gpu"))]
pub fn device() -> Result<Device, TrainError> {
    Ok(Device::flex())
}

/// The device training runs on, without autodiff: the loops add autodiff for their steps and
/// run validation and encoding on this one.
///
/// The adapter is opened once per process (wgpu's runtime can be initialised only once), here
/// rather than at the first tensor, so that a machine without a usable GPU gets an error
/// instead of a panic.
#[cfg(feature = "gpu")]
pub fn device() -> Result<Device, TrainError> {
    static DEVICE: std::sync::OnceLock<Result<Device, String>> = std::sync::OnceLock::new();
    DEVICE
        .get_or_init(open_gpu)
        .clone()
        .map_err(TrainError::Gpu)
}

/// Opens wgpu's default adapter and says which it is. A software renderer (llvmpipe and the
/// like, what wgpu finds on a machine without a GPU) is refused: it trains far slower than the
/// CPU build. Naming an adapter in `CUBECL_WGPU_DEFAULT_DEVICE` takes it as it is.
#[cfg(feature = "gpu")]
fn open_gpu() -> Result<Device, String> {
    use burn::tensor::wgpu::wgpu::DeviceType;
    let (device, setup) = Device::wgpu_options()
        .init_with_setup()
        .map_err(|e| e.to_string())?;
    let info = setup.adapter.get_info();
    let chosen = std::env::var_os("CUBECL_WGPU_DEFAULT_DEVICE").is_some();
    if info.device_type == DeviceType::Cpu && !chosen {
        return Err(format!(
            "wgpu found no GPU, only the software renderer {} ({}); a build without the `gpu` \
             feature trains faster here",
            info.name, info.backend
        ));
    }
    eprintln!("training on {} ({})", info.name, info.backend);
    Ok(device)
}
