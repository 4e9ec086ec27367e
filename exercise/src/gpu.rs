//! The Vulkan device the exercise runs on: Vulkan 1.3 (synchronization2,
//! timeline semaphores), the Khronos validation layer with synchronization
//! validation switched on through `VkValidationFeaturesEXT`, and every message it sends
//! collected by a debug-utils messenger.

use std::ffi::{CStr, CString, c_void};
use std::sync::Mutex;

use ash::vk;

/// One message of the validation layer.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Message {
    pub error: bool,
    /// `SYNC-HAZARD-READ-AFTER-WRITE`, `VUID-...`.
    pub id: String,
    pub text: String,
}

pub struct Gpu {
    _entry: ash::Entry,
    pub instance: ash::Instance,
    debug: ash::ext::debug_utils::Instance,
    messenger: vk::DebugUtilsMessengerEXT,
    /// Where the messenger puts messages; boxed so its address is stable for the callback.
    messages: Box<Mutex<Vec<Message>>>,
    pub physical: vk::PhysicalDevice,
    pub device: ash::Device,
    pub names: ash::ext::debug_utils::Device,
    pub queue: vk::Queue,
    pub family: u32,
    pub device_name: String,
    pub memory: vk::PhysicalDeviceMemoryProperties,
    pub limits: vk::PhysicalDeviceLimits,
    /// Compute-capable queue families other than `family`, and queues beyond the first in it.
    pub second_queue_available: bool,
}

const VALIDATION: &CStr = c"VK_LAYER_KHRONOS_validation";

unsafe extern "system" fn collect(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    // SAFETY: the layer passes valid callback data, and `user` is the Mutex that
    // `Gpu::new` boxed and that outlives the messenger.
    unsafe {
        let data = &*data;
        let text = |p: *const std::ffi::c_char| {
            if p.is_null() {
                String::new()
            } else {
                CStr::from_ptr(p).to_string_lossy().into_owned()
            }
        };
        let messages = &*(user as *const Mutex<Vec<Message>>);
        if let Ok(mut list) = messages.lock() {
            list.push(Message {
                error: severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR),
                id: text(data.p_message_id_name),
                text: text(data.p_message),
            });
        }
    }
    vk::FALSE
}

/// The messenger: errors and warnings of every type, into `user`'s list.
fn messenger(user: *mut c_void) -> vk::DebugUtilsMessengerCreateInfoEXT<'static> {
    vk::DebugUtilsMessengerCreateInfoEXT::default()
        .message_severity(
            vk::DebugUtilsMessageSeverityFlagsEXT::ERROR
                | vk::DebugUtilsMessageSeverityFlagsEXT::WARNING,
        )
        .message_type(
            vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
        )
        .pfn_user_callback(Some(collect))
        .user_data(user)
}

impl Gpu {
    /// The device, with validation and synchronization validation requested; an error says
    /// what is missing (the Vulkan loader, the layer, a 1.3 device).
    pub fn new() -> Result<Gpu, String> {
        // SAFETY: loading the system's Vulkan loader; its entry points follow the spec.
        let entry = unsafe { ash::Entry::load() }
            .map_err(|e| format!("cannot load the Vulkan loader (libvulkan1): {e}"))?;
        // SAFETY: plain queries and creation calls with valid, fully initialised structs.
        unsafe {
            let layers = entry
                .enumerate_instance_layer_properties()
                .map_err(|e| format!("cannot list Vulkan layers: {e}"))?;
            if !layers
                .iter()
                .any(|l| l.layer_name_as_c_str() == Ok(VALIDATION))
            {
                return Err("the Khronos validation layer is not installed (apt-get install vulkan-validationlayers)".into());
            }
            let app = vk::ApplicationInfo::default()
                .application_name(c"fgc exercise")
                .api_version(vk::API_VERSION_1_3);
            let layer_names = [VALIDATION.as_ptr()];
            let extensions = [
                ash::ext::debug_utils::NAME.as_ptr(),
                ash::ext::validation_features::NAME.as_ptr(),
            ];
            let enabled = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
            let mut features =
                vk::ValidationFeaturesEXT::default().enabled_validation_features(&enabled);
            let messages: Box<Mutex<Vec<Message>>> = Box::default();
            let user = &*messages as *const Mutex<Vec<Message>> as *mut c_void;
            let mut messenger_info = messenger(user);
            let info = vk::InstanceCreateInfo::default()
                .application_info(&app)
                .enabled_layer_names(&layer_names)
                .enabled_extension_names(&extensions)
                .push_next(&mut features)
                .push_next(&mut messenger_info);
            let instance = entry
                .create_instance(&info, None)
                .map_err(|e| format!("cannot create a Vulkan 1.3 instance with validation: {e}"))?;
            let debug = ash::ext::debug_utils::Instance::new(&entry, &instance);
            let messenger = debug
                .create_debug_utils_messenger(&messenger(user), None)
                .map_err(|e| format!("cannot create the debug messenger: {e}"))?;

            let physicals = instance
                .enumerate_physical_devices()
                .map_err(|e| format!("cannot list Vulkan devices: {e}"))?;
            // A real GPU when there is one, lavapipe otherwise; Vulkan 1.3 either way.
            let physical = physicals
                .iter()
                .copied()
                .filter(|&p| {
                    instance.get_physical_device_properties(p).api_version >= vk::API_VERSION_1_3
                })
                .max_by_key(|&p| {
                    let t = instance.get_physical_device_properties(p).device_type;
                    (t == vk::PhysicalDeviceType::DISCRETE_GPU) as u8 * 2
                        + (t == vk::PhysicalDeviceType::INTEGRATED_GPU) as u8
                })
                .ok_or("no Vulkan 1.3 device (install mesa-vulkan-drivers for lavapipe)")?;
            let properties = instance.get_physical_device_properties(physical);
            let device_name = properties
                .device_name_as_c_str()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let families = instance.get_physical_device_queue_family_properties(physical);
            let both = vk::QueueFlags::GRAPHICS | vk::QueueFlags::COMPUTE;
            let family = families
                .iter()
                .position(|f| f.queue_flags.contains(both))
                .ok_or("the device has no graphics+compute queue")? as u32;
            let second_queue_available = families.iter().enumerate().any(|(i, f)| {
                f.queue_flags.contains(vk::QueueFlags::COMPUTE)
                    && (i as u32 != family || f.queue_count > 1)
            });
            let priorities = [1.0];
            let queues = [vk::DeviceQueueCreateInfo::default()
                .queue_family_index(family)
                .queue_priorities(&priorities)];
            let device_extensions: [*const std::ffi::c_char; 0] = [];
            let core = vk::PhysicalDeviceFeatures::default()
                .fragment_stores_and_atomics(true)
                .shader_storage_image_extended_formats(true);
            let mut v12 = vk::PhysicalDeviceVulkan12Features::default()
                .timeline_semaphore(true)
                .separate_depth_stencil_layouts(true);
            let mut v13 = vk::PhysicalDeviceVulkan13Features::default().synchronization2(true);
            let device_info = vk::DeviceCreateInfo::default()
                .queue_create_infos(&queues)
                .enabled_extension_names(&device_extensions)
                .enabled_features(&core)
                .push_next(&mut v12)
                .push_next(&mut v13);
            let device = instance
                .create_device(physical, &device_info, None)
                .map_err(|e| format!("cannot create a device on {device_name}: {e}"))?;
            let queue = device.get_device_queue(family, 0);
            Ok(Gpu {
                names: ash::ext::debug_utils::Device::new(&instance, &device),
                memory: instance.get_physical_device_memory_properties(physical),
                limits: properties.limits,
                _entry: entry,
                instance,
                debug,
                messenger,
                messages,
                physical,
                device,
                queue,
                family,
                device_name,
                second_queue_available,
            })
        }
    }

    /// Takes the messages collected so far.
    pub fn take_messages(&self) -> Vec<Message> {
        self.messages
            .lock()
            .map(|mut m| std::mem::take(&mut *m))
            .unwrap_or_default()
    }

    /// Gives a Vulkan object a name the layer's messages will print.
    pub fn name<H: vk::Handle>(&self, handle: H, name: &str) {
        let Ok(name) = CString::new(name) else { return };
        let info = vk::DebugUtilsObjectNameInfoEXT::default()
            .object_handle(handle)
            .object_name(&name);
        // SAFETY: `handle` is a live object of this device.
        unsafe {
            let _ = self.names.set_debug_utils_object_name(&info);
        }
    }

    /// A memory type with `required` properties among `bits`.
    pub fn memory_type(&self, bits: u32, required: vk::MemoryPropertyFlags) -> Option<u32> {
        (0..self.memory.memory_type_count).find(|&i| {
            bits & (1 << i) != 0
                && self.memory.memory_types[i as usize]
                    .property_flags
                    .contains(required)
        })
    }
}

impl Drop for Gpu {
    fn drop(&mut self) {
        // SAFETY: everything made on the device was destroyed by its owners first.
        unsafe {
            let _ = self.device.device_wait_idle();
            self.device.destroy_device(None);
            self.debug
                .destroy_debug_utils_messenger(self.messenger, None);
            self.instance.destroy_instance(None);
        }
    }
}
