//! fg-exercise: runs a compiled schedule on raw Vulkan (ash) and lets the Khronos
//! validation layer's synchronization validation judge it, with the data checked too.
//!
//! - [`plan`]: GPU-free. Instances, barriers through the [`usage`] table, kernels per access,
//!   and the checksum the CPU expects of every read ([`pattern`]).
//! - [`gpu`]: the Vulkan 1.3 device with validation and synchronization validation.
//! - [`memory`]: one `VkDeviceMemory` per compiler heap, instances bound at its offsets; the
//!   driver's requirements beside the compiler's bytes.
//! - [`kernels`], [`pipelines`], [`record`]: the generic kernels (WGSL through naga to
//!   SPIR-V), their pipelines, and the recording of each submission: its barriers, then its
//!   declared accesses.
//!
//! The schedule runs on one queue in submission order, recorded into one command buffer so the
//! layer sees every hazard (it checks within a command buffer; cross-queue waits are then
//! implied by submission order, see ARCHITECTURE.md).

pub mod gpu;
pub mod kernels;
pub mod memory;
pub mod pattern;
pub mod pipelines;
pub mod plan;
pub mod record;
pub mod usage;

use ash::vk;
use fg_graph::{Graph, contract};
use serde::Serialize;

use gpu::Gpu;
use kernels::{Kernel, Params};
use memory::{HostBuffer, Requirement, Resources};

/// What a run found. `passed` is the verdict.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    pub frame: String,
    pub schedule_format: String,
    /// The target whose memory model planned the schedule (fgc-schedule/3), or None where its
    /// bytes follow the contract's formula.
    pub memory_model: Option<String>,
    pub device: String,
    /// The layer ran with synchronization validation and reported the positive control.
    pub sync_validation: bool,
    pub positive_control: String,
    pub validation_errors: Vec<String>,
    pub reads_checked: usize,
    pub reads_matched: usize,
    /// Reads of sub-resources nothing in the run wrote (frame 0's read of a History copy).
    pub reads_unchecked: usize,
    pub mismatches: Vec<String>,
    /// A hash of every checked read's measured checksum, in order: runs of one frame with
    /// and without aliasing must agree.
    pub read_digest: String,
    pub barriers: usize,
    pub submissions: usize,
    pub queues_used: usize,
    /// Cross-queue waits of the schedule; on one queue, submission order honours them.
    pub cross_queue_waits: usize,
    pub second_queue_available: bool,
    pub memory_errors: Vec<String>,
    pub resources: Vec<Requirement>,
}

impl Report {
    /// Zero errors, synchronization validation proven on, memory as planned, every read matched.
    pub fn passed(&self) -> bool {
        self.sync_validation
            && self.validation_errors.is_empty()
            && self.memory_errors.is_empty()
            && self.mismatches.is_empty()
            && self.reads_matched == self.reads_checked
    }
}

impl Report {
    /// Adds another run of the same schedule.
    pub fn absorb(&mut self, other: Report) {
        self.sync_validation &= other.sync_validation;
        self.validation_errors.extend(other.validation_errors);
        self.reads_checked += other.reads_checked;
        self.reads_matched += other.reads_matched;
        self.reads_unchecked += other.reads_unchecked;
        self.mismatches.extend(other.mismatches);
        self.barriers += other.barriers;
        self.submissions += other.submissions;
        self.cross_queue_waits += other.cross_queue_waits;
        self.memory_errors.extend(other.memory_errors);
    }

    /// What a person reads: the verdict, and every fault.
    pub fn summary(&self) -> String {
        let mut out = format!(
            "{}: {} on {}, memory planned {}: {} submissions, {} barriers, {} cross-queue waits on {} queue(s); reads matched {}/{} ({} unchecked); synchronization validation {}; {} validation error(s)\n",
            self.frame,
            if self.passed() { "PASS" } else { "FAIL" },
            self.device,
            match &self.memory_model {
                Some(target) => format!("with the memory model of {target}"),
                None => "by the contract's formula".to_string(),
            },
            self.submissions,
            self.barriers,
            self.cross_queue_waits,
            self.queues_used,
            self.reads_matched,
            self.reads_checked,
            self.reads_unchecked,
            if self.sync_validation {
                "on (positive control reported)"
            } else {
                "NOT PROVEN ON"
            },
            self.validation_errors.len(),
        );
        if !self.sync_validation {
            out += &format!("  positive control: {}\n", self.positive_control);
        }
        for line in self
            .memory_errors
            .iter()
            .chain(&self.mismatches)
            .chain(&self.validation_errors)
        {
            out += &format!("  {line}\n");
        }
        out
    }
}

/// A device, with the positive control already run on it.
pub struct Session {
    pub gpu: Gpu,
    /// Pipelines, kept across runs (lavapipe compiles each with LLVM).
    kernels: std::cell::RefCell<record::Kernels>,
    /// The control's hazard message, or why it was not reported.
    pub control: Result<String, String>,
}

impl Drop for Session {
    fn drop(&mut self) {
        self.kernels.borrow().destroy(&self.gpu);
    }
}

impl Session {
    pub fn new() -> Result<Session, String> {
        let gpu = Gpu::new()?;
        let mut kernels = record::Kernels::new();
        let control = positive_control(&gpu, &mut kernels)?;
        Ok(Session {
            gpu,
            kernels: std::cell::RefCell::new(kernels),
            control,
        })
    }

    /// The driver's memory model for `graph` ([`memory::query_model`]): what a compile needs
    /// so that every instance fits as planned.
    pub fn memory_model(
        &self,
        graph: &Graph,
    ) -> Result<fg_graph::memory_model::MemoryModel, String> {
        memory::query_model(&self.gpu, graph)
    }

    /// Runs `schedule` (of `graph`) once, all its unrolled frames.
    pub fn run(&self, graph: &Graph, schedule: &contract::Schedule) -> Result<Report, String> {
        let gpu = &self.gpu;
        let plan = plan::plan(graph, schedule)?;
        gpu.take_messages();
        let resources = Resources::new(gpu, &plan)?;
        let mut report = Report {
            frame: plan.name.clone(),
            schedule_format: plan.format.clone(),
            memory_model: schedule.memory_model.as_ref().map(|m| m.target.clone()),
            device: gpu.device_name.clone(),
            sync_validation: self.control.is_ok(),
            positive_control: match &self.control {
                Ok(m) | Err(m) => m.clone(),
            },
            validation_errors: Vec::new(),
            reads_checked: 0,
            reads_matched: 0,
            reads_unchecked: plan.reads.iter().filter(|r| r.expected.is_none()).count(),
            mismatches: Vec::new(),
            read_digest: String::new(),
            barriers: plan.submissions.iter().map(|s| s.barriers.len()).sum(),
            submissions: plan.submissions.len(),
            queues_used: 1,
            cross_queue_waits: plan.submissions.iter().map(|s| s.waits.len()).sum(),
            second_queue_available: gpu.second_queue_available,
            memory_errors: resources.errors.clone(),
            resources: resources.requirements.clone(),
        };
        if report.memory_errors.is_empty() {
            let mut kernels = self.kernels.borrow_mut();
            let result = execute(gpu, &plan, &resources, &mut kernels, &mut report);
            if let Err(e) = result {
                resources.destroy(gpu);
                return Err(e);
            }
        }
        report.validation_errors.extend(errors(gpu.take_messages()));
        resources.destroy(gpu);
        Ok(report)
    }
}

fn errors(messages: Vec<gpu::Message>) -> Vec<String> {
    messages
        .into_iter()
        .filter(|m| m.error)
        .map(|m| format!("{}: {}", m.id, m.text))
        .collect()
}

/// Records every submission into one command buffer, runs it, and compares every read.
fn execute(
    gpu: &Gpu,
    plan: &plan::Plan,
    resources: &Resources,
    kernels: &mut record::Kernels,
    report: &mut Report,
) -> Result<(), String> {
    let (out, into) = record::host_bytes(plan);
    let mut sums = HostBuffer::new(
        gpu,
        4 * plan.reads.len() as u64,
        vk::BufferUsageFlags::STORAGE_BUFFER,
        "checksums",
    )?;
    let readback = HostBuffer::new(gpu, out, vk::BufferUsageFlags::TRANSFER_DST, "readback")?;
    let mut staging = HostBuffer::new(gpu, into, vk::BufferUsageFlags::TRANSFER_SRC, "staging")?;
    sums.bytes_mut().fill(0);
    let pool = CommandPool::new(gpu)?;
    let mut recorder = record::Recorder::new(
        gpu,
        plan,
        resources,
        kernels,
        &sums,
        &readback,
        &mut staging,
    );
    let recorded = (0..plan.submissions.len()).try_for_each(|s| recorder.submission(pool.cb, s));
    let result = recorded.and_then(|()| {
        host_barrier(gpu, pool.cb);
        pool.submit_and_wait(gpu)
    });
    if result.is_ok() {
        let checksums = recorder.checksums(sums.bytes());
        let digest = plan
            .reads
            .iter()
            .zip(&checksums)
            .filter(|(r, _)| r.expected.is_some())
            .fold(0u32, |h, (_, &c)| pattern::mix(h ^ c));
        report.read_digest = format!("{digest:08x}");
        for (slot, read) in plan.reads.iter().enumerate() {
            let Some(expected) = read.expected else {
                continue;
            };
            report.reads_checked += 1;
            if checksums[slot] == expected {
                report.reads_matched += 1;
            } else {
                let s = &plan.submissions[read.submission];
                report.mismatches.push(format!(
                    "{} read by {}@{} (submission {}, {:?}): checksum {:#010x}, expected {:#010x} from its last writer",
                    plan.instances[read.instance].id, s.pass, s.frame, s.index, read.usage, checksums[slot], expected
                ));
            }
        }
    }
    // SAFETY: the device is idle (or never got the work); the recorder's own objects.
    unsafe {
        for &v in &recorder.views {
            gpu.device.destroy_image_view(v, None);
        }
        for &p in &recorder.pools {
            gpu.device.destroy_descriptor_pool(p, None);
        }
        for &f in &recorder.framebuffers {
            gpu.device.destroy_framebuffer(f, None);
        }
    }
    drop(recorder);
    pool.destroy(gpu);
    for b in [&sums, &readback, &staging] {
        b.destroy(gpu);
    }
    result
}

/// Makes the checksums and readbacks (the exercise's own buffers) visible to the host.
fn host_barrier(gpu: &Gpu, cb: vk::CommandBuffer) {
    let barrier = [vk::MemoryBarrier2::default()
        .src_stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)
        .src_access_mask(vk::AccessFlags2::MEMORY_WRITE)
        .dst_stage_mask(vk::PipelineStageFlags2::HOST)
        .dst_access_mask(vk::AccessFlags2::HOST_READ)];
    // SAFETY: recording state.
    unsafe {
        gpu.device
            .cmd_pipeline_barrier2(cb, &vk::DependencyInfo::default().memory_barriers(&barrier));
    }
}

/// A pool with one primary command buffer, begun.
struct CommandPool {
    pool: vk::CommandPool,
    cb: vk::CommandBuffer,
}

impl CommandPool {
    fn new(gpu: &Gpu) -> Result<CommandPool, String> {
        // SAFETY: valid create infos; destroyed in `destroy`.
        unsafe {
            let pool = gpu
                .device
                .create_command_pool(
                    &vk::CommandPoolCreateInfo::default().queue_family_index(gpu.family),
                    None,
                )
                .map_err(|e| format!("cannot create a command pool: {e}"))?;
            let cb = gpu
                .device
                .allocate_command_buffers(
                    &vk::CommandBufferAllocateInfo::default()
                        .command_pool(pool)
                        .level(vk::CommandBufferLevel::PRIMARY)
                        .command_buffer_count(1),
                )
                .map_err(|e| format!("cannot allocate a command buffer: {e}"))?[0];
            gpu.name(cb, "schedule");
            gpu.device
                .begin_command_buffer(
                    cb,
                    &vk::CommandBufferBeginInfo::default()
                        .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
                )
                .map_err(|e| format!("cannot begin the command buffer: {e}"))?;
            Ok(CommandPool { pool, cb })
        }
    }

    fn submit_and_wait(&self, gpu: &Gpu) -> Result<(), String> {
        // SAFETY: a recorded command buffer of this device's queue family.
        unsafe {
            gpu.device
                .end_command_buffer(self.cb)
                .map_err(|e| format!("cannot end the command buffer: {e}"))?;
            let cbs = [vk::CommandBufferSubmitInfo::default().command_buffer(self.cb)];
            let submit = [vk::SubmitInfo2::default().command_buffer_infos(&cbs)];
            gpu.device
                .queue_submit2(gpu.queue, &submit, vk::Fence::null())
                .map_err(|e| format!("cannot submit: {e}"))?;
            gpu.device
                .queue_wait_idle(gpu.queue)
                .map_err(|e| format!("the device failed running the schedule: {e}"))
        }
    }

    fn destroy(&self, gpu: &Gpu) {
        // SAFETY: the queue is idle.
        unsafe { gpu.device.destroy_command_pool(self.pool, None) };
    }
}

/// The deliberate hazard: a buffer written by one dispatch and read by the next with no
/// barrier. Ok with the layer's message when it reported it; Err when it did not (then no
/// verdict of this session counts as clean).
fn positive_control(
    gpu: &Gpu,
    kernels: &mut record::Kernels,
) -> Result<Result<String, String>, String> {
    let plan = plan::Plan {
        name: "positive control".into(),
        format: String::new(),
        instances: Vec::new(),
        heaps: Vec::new(),
        submissions: Vec::new(),
        reads: Vec::new(),
    };
    let resources = Resources {
        images: Vec::new(),
        buffers: Vec::new(),
        memories: Vec::new(),
        requirements: Vec::new(),
        errors: Vec::new(),
    };
    let target = HostBuffer::new(
        gpu,
        4096,
        vk::BufferUsageFlags::STORAGE_BUFFER,
        "positive-control (written, then read with no barrier)",
    )?;
    let sums = HostBuffer::new(
        gpu,
        16,
        vk::BufferUsageFlags::STORAGE_BUFFER,
        "positive-control checksum",
    )?;
    let readback = HostBuffer::new(
        gpu,
        16,
        vk::BufferUsageFlags::TRANSFER_DST,
        "positive-control readback",
    )?;
    let mut staging = HostBuffer::new(
        gpu,
        16,
        vk::BufferUsageFlags::TRANSFER_SRC,
        "positive-control staging",
    )?;
    gpu.take_messages();
    let pool = CommandPool::new(gpu)?;
    let mut recorder = record::Recorder::new(
        gpu,
        &plan,
        &resources,
        kernels,
        &sums,
        &readback,
        &mut staging,
    );
    let info = [vk::DescriptorBufferInfo {
        buffer: target.buffer,
        offset: 0,
        range: 4096,
    }];
    let words = 1024;
    for kernel in [Kernel::BufferWrite, Kernel::BufferRead] {
        recorder.dispatch_buffer(
            pool.cb,
            kernel,
            &info,
            Params {
                seed: 1,
                width: words,
                ..Params::default()
            },
            words,
        )?;
    }
    let result = pool.submit_and_wait(gpu);
    // SAFETY: the queue is idle.
    unsafe {
        for &p in &recorder.pools {
            gpu.device.destroy_descriptor_pool(p, None);
        }
    }
    drop(recorder);
    pool.destroy(gpu);
    for b in [&target, &sums, &readback, &staging] {
        b.destroy(gpu);
    }
    result?;
    let messages = gpu.take_messages();
    Ok(
        match messages
            .iter()
            .find(|m| m.error && m.id.starts_with("SYNC-HAZARD"))
        {
            Some(m) => Ok(format!("{}: {}", m.id, m.text)),
            None => Err(format!(
                "the deliberate hazard was not reported ({} other messages): synchronization validation is off, so no run can be called clean",
                messages.len()
            )),
        },
    )
}
