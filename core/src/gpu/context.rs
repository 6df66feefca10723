/*!
Opening a GPU: instance, adapter choice (discrete first, then any, Mesa lavapipe included) and a
device with the adapter's full limits. Errors are typed, never panics.
*/

use std::sync::{Arc, Mutex, OnceLock};

use log::info;

use crate::error::SimError;

/// The process's one wgpu instance: every context opens its adapter from it, so a process that
/// opens many engines (a test binary) creates one Vulkan instance, not one per engine (on the
/// NVIDIA driver the thirteenth engine of a test binary found no adapter).
fn instance() -> &'static wgpu::Instance {
    static INSTANCE: OnceLock<wgpu::Instance> = OnceLock::new();
    INSTANCE.get_or_init(|| wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env()))
}

/// An open device with its queue and what we know of the adapter.
pub struct GpuContext {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// Adapter name, driver and type.
    pub info: wgpu::AdapterInfo,
    /// The limits the device was opened with (the adapter's own).
    pub limits: wgpu::Limits,
    /// Whether timestamp queries are available (per-stage timing in `bench`).
    pub timestamps: bool,
    /// Errors the device reported outside an error scope (validation, out of memory).
    pub errors: Arc<Mutex<Vec<String>>>,
}

impl GpuContext {
    /// Opens the best adapter: the first whose name contains `adapter` (any case) if given,
    /// else a discrete GPU, else any (integrated, virtual, CPU such as lavapipe). wgpu's own
    /// `WGPU_BACKEND` limits the backends.
    pub fn new(adapter: Option<&str>) -> Result<Self, SimError> {
        pollster::block_on(Self::open(false, adapter))
    }

    /// For tests: the fallback (software) adapter if there is one, else whatever [`Self::new`]
    /// would open. Logs the adapter.
    pub fn for_tests() -> Result<Self, SimError> {
        pollster::block_on(Self::open(true, None))
    }

    async fn open(prefer_software: bool, adapter: Option<&str>) -> Result<Self, SimError> {
        let mut adapters = instance().enumerate_adapters(wgpu::Backends::all()).await;
        if adapters.is_empty() {
            return Err(SimError::NoAdapter("no Vulkan, Metal or DX12 adapter".into()));
        }
        let wanted = adapter.map(str::to_lowercase);
        let rank = |a: &wgpu::Adapter| -> i32 {
            let i = a.get_info();
            if let Some(w) = &wanted {
                if i.name.to_lowercase().contains(w) {
                    return -10;
                }
            }
            use wgpu::DeviceType::*;
            let r = match i.device_type {
                DiscreteGpu => 0,
                IntegratedGpu => 1,
                VirtualGpu => 2,
                Other => 3,
                Cpu => 4,
            };
            if prefer_software {
                -r
            } else {
                r
            }
        };
        adapters.sort_by_key(rank);
        let adapter = adapters.remove(0);
        let info = adapter.get_info();
        let limits = adapter.limits();
        let timestamps = adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        let required_features = if timestamps { wgpu::Features::TIMESTAMP_QUERY } else { wgpu::Features::empty() };
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("particle_sim"),
                required_features,
                required_limits: limits.clone(),
                ..Default::default()
            })
            .await
            .map_err(|e| SimError::RequestDevice(e.to_string()))?;
        let errors: Arc<Mutex<Vec<String>>> = Arc::default();
        let sink = errors.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            log::error!("GPU error: {e}");
            if let Ok(mut v) = sink.lock() {
                v.push(e.to_string());
            }
        }));
        device.set_device_lost_callback(|reason, msg| log::error!("GPU device lost ({reason:?}): {msg}"));
        info!("GPU adapter: {} ({:?}, {:?}, driver {} {})", info.name, info.device_type, info.backend, info.driver, info.driver_info);
        Ok(Self { device, queue, info, limits, timestamps, errors })
    }

    /// Adapter name as shown to users.
    pub fn adapter_name(&self) -> String {
        format!("{} ({:?})", self.info.name, self.info.backend)
    }

    /// The first device error since the last call, as a typed error.
    pub fn take_error(&self) -> Result<(), SimError> {
        let mut v = self.errors.lock().map_err(|_| SimError::Gpu("error sink poisoned".into()))?;
        if v.is_empty() {
            Ok(())
        } else {
            Err(SimError::Gpu(v.drain(..).collect::<Vec<_>>().join("; ")))
        }
    }

    /// Largest storage binding in bytes.
    pub fn max_binding(&self) -> u64 {
        self.limits.max_storage_buffer_binding_size.min(self.limits.max_buffer_size)
    }
}
