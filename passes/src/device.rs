//! The headless GPU: instance, adapter and device, with validation errors recorded instead of lost.
//!
//! `WGPU_BACKEND` picks the backends (`vulkan`, `gl`, ...), `WGPU_ADAPTER_NAME` an adapter by a
//! substring of its name; otherwise a real GPU before a software one, Vulkan before the other
//! backends. Timestamp queries and subgroup operations are enabled where the adapter has them;
//! without subgroups, the kinds that use them run their plain iteration.
//!
//! [`Gpu::dry_run`] is wgpu's noop backend: a device that validates every call (wgpu-core) and
//! executes nothing, so passes can be set up, params, scenes, shaders, pipelines and all, on a
//! machine with no GPU driver (`fgc check`).

use std::sync::{Arc, Mutex, OnceLock};

/// Why no device could be made.
#[derive(Debug, thiserror::Error)]
pub enum DeviceError {
    // The command on a line of its own, so that no terminal wraps it.
    #[error(
        "no GPU adapter found (backends {backends:?}); on a machine without a GPU driver, install \
         the software Vulkan driver (lavapipe):\n\n    apt-get install -y mesa-vulkan-drivers libvulkan1\n"
    )]
    NoAdapter { backends: wgpu::Backends },
    #[error("WGPU_ADAPTER_NAME={wanted:?} matches no adapter; adapters: {available}")]
    NoSuchAdapter { wanted: String, available: String },
    #[error("the adapter '{adapter}' refused to make a device: {source}")]
    Device {
        adapter: String,
        source: wgpu::RequestDeviceError,
    },
}

#[derive(Clone, Copy, Debug, Default)]
pub struct DeviceOptions {
    /// wgpu validation and the Vulkan validation layer (when installed).
    pub validation: bool,
    /// Leave subgroup operations off even where the adapter has them, as on an adapter without
    /// them (GL): the passes' plain iteration, the shaders' single-lane stand-ins.
    pub no_subgroups: bool,
    /// The backends to pick an adapter from; `None`: `WGPU_BACKEND`, else all of them.
    pub backends: Option<wgpu::Backends>,
}

/// What a report says about the adapter.
#[derive(Clone, Debug, serde::Serialize)]
pub struct AdapterSummary {
    pub name: String,
    pub backend: String,
    pub device_type: String,
    pub driver: String,
    pub timestamps: bool,
}

impl AdapterSummary {
    /// wgpu's GL backend (its `backend` is `Backend::Gl`'s Debug name).
    pub fn is_gl(&self) -> bool {
        self.backend == format!("{:?}", wgpu::Backend::Gl)
    }
}

/// A device and its queue, plus the record of every validation error it raised.
pub struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub adapter: AdapterSummary,
    /// Timestamp queries can be written between passes in an encoder.
    pub timestamps: bool,
    /// Subgroup operations (wgpu::Features::SUBGROUP) are enabled on the device.
    pub subgroups: bool,
    /// The adapter's subgroup size range (min, max).
    pub subgroup_sizes: (u32, u32),
    errors: Arc<Mutex<Vec<String>>>,
}

impl Gpu {
    pub fn new(options: &DeviceOptions) -> Result<Gpu, DeviceError> {
        let backends = options
            .backends
            .or_else(wgpu::Backends::from_env)
            .unwrap_or_default();
        let flags = if options.validation {
            wgpu::InstanceFlags::VALIDATION | wgpu::InstanceFlags::DEBUG
        } else {
            wgpu::InstanceFlags::DEBUG // labels reach captures either way
        }
        .with_env();
        let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle();
        descriptor.backends = backends;
        descriptor.flags = flags;
        descriptor.backend_options = descriptor.backend_options.clone().with_env();
        let instance = wgpu::Instance::new(descriptor);
        let adapter = pick_adapter(&instance, backends)?;
        Gpu::from_adapter(&adapter, options.no_subgroups)
    }

    /// A device of wgpu's noop backend: every call is validated, nothing runs, nothing is drawn.
    /// It has every feature, so a kind that needs subgroups is set up here even where `fgc run`'s
    /// adapter will refuse it.
    pub fn dry_run() -> Result<Gpu, DeviceError> {
        let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle();
        descriptor.backends = wgpu::Backends::NOOP;
        descriptor.flags = wgpu::InstanceFlags::VALIDATION;
        descriptor.backend_options.noop.enable = true;
        let instance = wgpu::Instance::new(descriptor);
        let adapter =
            pollster::block_on(instance.request_adapter(&Default::default())).map_err(|_| {
                DeviceError::NoAdapter {
                    backends: wgpu::Backends::NOOP,
                }
            })?;
        Gpu::from_adapter(&adapter, false)
    }

    fn from_adapter(adapter: &wgpu::Adapter, no_subgroups: bool) -> Result<Gpu, DeviceError> {
        let info = adapter.get_info();
        let timestamp_features =
            wgpu::Features::TIMESTAMP_QUERY | wgpu::Features::TIMESTAMP_QUERY_INSIDE_ENCODERS;
        // Subgroup operations (the clustered pass's scalarised iteration and single-cell fast
        // path, shaders/clustered_lighting.wgsl) when the adapter has them.
        let subgroups = adapter.features().contains(wgpu::Features::SUBGROUP) && !no_subgroups;
        let subgroup_features = if subgroups {
            wgpu::Features::SUBGROUP
        } else {
            wgpu::Features::empty()
        };
        let features = adapter.features() & (timestamp_features | subgroup_features);
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("fgc device"),
            required_features: features,
            required_limits: adapter.limits(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|source| DeviceError::Device {
            adapter: info.name.clone(),
            source,
        })?;
        let errors = Arc::new(Mutex::new(Vec::new()));
        let sink = errors.clone();
        device.on_uncaptured_error(Arc::new(move |error| {
            if let Ok(mut errors) = sink.lock() {
                errors.push(error.to_string());
            }
        }));
        let timestamps = features.contains(timestamp_features);
        Ok(Gpu {
            device,
            queue,
            adapter: AdapterSummary {
                name: info.name.clone(),
                backend: format!("{:?}", info.backend),
                device_type: format!("{:?}", info.device_type),
                driver: format!("{} {}", info.driver, info.driver_info)
                    .trim()
                    .to_string(),
                timestamps,
            },
            timestamps,
            subgroups,
            subgroup_sizes: (info.subgroup_min_size, info.subgroup_max_size),
            errors,
        })
    }

    /// wgpu validation errors raised so far (uncaptured errors), oldest first.
    pub fn validation_errors(&self) -> Vec<String> {
        self.errors.lock().map(|e| e.clone()).unwrap_or_default()
    }

    /// Waits until the GPU has finished everything submitted.
    pub fn wait_idle(&self) {
        wait_until_idle(&self.device);
    }
}

/// Waits until `device` has finished everything submitted. wgpu's GL backend ends an
/// "indefinite" wait after u32::MAX ns (4.3 s) with a timeout, which llvmpipe reaches on a
/// loaded machine (a readback then waited forever for its map), so the wait is repeated until
/// it succeeds. A lost device shows up as a recorded error on the next call.
pub fn wait_until_idle(device: &wgpu::Device) {
    while let Err(wgpu::PollError::Timeout) = device.poll(wgpu::PollType::wait_indefinitely()) {}
}

fn pick_adapter(
    instance: &wgpu::Instance,
    backends: wgpu::Backends,
) -> Result<wgpu::Adapter, DeviceError> {
    if let Ok(wanted) = std::env::var("WGPU_ADAPTER_NAME") {
        let adapters = pollster::block_on(instance.enumerate_adapters(backends));
        let names: Vec<String> = adapters.iter().map(|a| a.get_info().name).collect();
        let needle = wanted.to_lowercase();
        return adapters
            .into_iter()
            .find(|a| a.get_info().name.to_lowercase().contains(&needle))
            .ok_or_else(|| DeviceError::NoSuchAdapter {
                wanted,
                available: names.join(", "),
            });
    }
    // Every adapter of the backends, best first: a real GPU before a software one, then Vulkan
    // before the others (GL, llvmpipe's only API, has no subgroups and one of everything else).
    let preference = |adapter: &wgpu::Adapter| {
        let info = adapter.get_info();
        let kind = match info.device_type {
            wgpu::DeviceType::DiscreteGpu => 0,
            wgpu::DeviceType::IntegratedGpu => 1,
            wgpu::DeviceType::VirtualGpu | wgpu::DeviceType::Other => 2,
            wgpu::DeviceType::Cpu => 3,
        };
        (kind, info.backend != wgpu::Backend::Vulkan)
    };
    pollster::block_on(instance.enumerate_adapters(backends))
        .into_iter()
        .min_by_key(preference)
        .ok_or(DeviceError::NoAdapter { backends })
}

/// Counts Vulkan validation-layer errors, which wgpu-hal reports through the `log` crate.
///
/// Installs a process-wide logger the first time it is called (tests call it; the CLI does not),
/// forwarding warnings and errors to stderr.
pub fn count_layer_errors() -> &'static LayerErrors {
    static LOGGER: OnceLock<&'static LayerErrors> = OnceLock::new();
    LOGGER.get_or_init(|| {
        let logger: &'static LayerErrors = Box::leak(Box::new(LayerErrors {
            messages: Mutex::new(Vec::new()),
        }));
        if log::set_logger(logger).is_ok() {
            log::set_max_level(log::LevelFilter::Warn);
        }
        logger
    })
}

/// The Vulkan validation-layer errors logged so far.
pub struct LayerErrors {
    messages: Mutex<Vec<String>>,
}

impl LayerErrors {
    pub fn messages(&self) -> Vec<String> {
        self.messages.lock().map(|m| m.clone()).unwrap_or_default()
    }
}

impl log::Log for LayerErrors {
    fn enabled(&self, metadata: &log::Metadata) -> bool {
        metadata.level() <= log::Level::Warn
    }

    fn log(&self, record: &log::Record) {
        if !self.enabled(record.metadata()) {
            return;
        }
        let text = record.args().to_string();
        eprintln!("[{} {}] {text}", record.level(), record.target());
        let from_layer = record.target().starts_with("wgpu_hal::vulkan");
        if record.level() == log::Level::Error
            && from_layer
            && text.starts_with("VALIDATION")
            && let Ok(mut messages) = self.messages.lock()
        {
            messages.push(text);
        }
    }

    fn flush(&self) {}
}
