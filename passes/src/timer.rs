//! Per-pass GPU time: a timestamp at every boundary between consecutive submissions in the
//! encoder (n + 1 for n submissions: one timestamp ends a span and starts the next), resolved
//! once per repetition and read back after the GPU finishes.
//!
//! Span k runs from timestamp k to k + 1, so it holds whatever the encoder holds between two
//! passes as well: with `--clobber`, the fills of the transients the later pass acquires.

pub struct Timer {
    queries: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    readback: wgpu::Buffer,
    /// Timestamps the query set holds.
    capacity: u32,
    period_ns: f64,
}

impl Timer {
    /// Room for `submissions` spans.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, submissions: usize) -> Timer {
        let capacity = submissions as u32 + 1;
        let bytes = capacity as u64 * 8;
        Timer {
            queries: device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("pass timestamps"),
                ty: wgpu::QueryType::Timestamp,
                count: capacity,
            }),
            resolve: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("pass timestamps resolve"),
                size: bytes,
                usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            }),
            readback: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("pass timestamps readback"),
                size: bytes,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            capacity,
            period_ns: queue.get_timestamp_period() as f64,
        }
    }

    /// Writes timestamp `index`: the start of span `index` and the end of span `index - 1`.
    pub fn write(&self, encoder: &mut wgpu::CommandEncoder, index: usize) {
        if (index as u32) < self.capacity {
            encoder.write_timestamp(&self.queries, index as u32);
        }
    }

    /// Copies the timestamps of `spans` spans into the readback buffer; call once at the end.
    pub fn resolve(&self, encoder: &mut wgpu::CommandEncoder, spans: usize) {
        let count = self.count(spans);
        if count == 0 {
            return;
        }
        encoder.resolve_query_set(&self.queries, 0..count, &self.resolve, 0);
        encoder.copy_buffer_to_buffer(&self.resolve, 0, &self.readback, 0, count as u64 * 8);
    }

    fn count(&self, spans: usize) -> u32 {
        if spans == 0 {
            0
        } else {
            (spans as u32 + 1).min(self.capacity)
        }
    }

    /// Milliseconds per span, after the submission that resolved them has finished.
    pub fn read(&self, device: &wgpu::Device, spans: usize) -> Vec<f64> {
        let count = self.count(spans) as usize;
        if count == 0 {
            crate::device::wait_until_idle(device);
            return Vec::new();
        }
        let slice = self.readback.slice(..count as u64 * 8);
        slice.map_async(wgpu::MapMode::Read, |_| {});
        crate::device::wait_until_idle(device);
        let ticks: Vec<u64> = match slice.get_mapped_range() {
            Ok(bytes) => bytemuck::cast_slice::<u8, u64>(&bytes).to_vec(),
            Err(_) => return vec![0.0; spans],
        };
        self.readback.unmap();
        ticks
            .windows(2)
            .map(|t| t[1].saturating_sub(t[0]) as f64 * self.period_ns / 1e6)
            .collect()
    }
}
