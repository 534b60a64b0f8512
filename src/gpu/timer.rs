//! Per-pass GPU times from timestamp queries, with a CPU wall-clock fallback when the adapter
//! has none. One place feeds frame.json, `ibl bench` and the app's frame-time graph.

use serde::Serialize;

const MAX_PASSES: u32 = 256;

/// Records a GPU timestamp pair around each labelled pass of a frame (up to 256 passes) and
/// reads the times back; without adapter timestamp support it records nothing.
pub struct PassTimer {
    query: Option<(wgpu::QuerySet, wgpu::Buffer, wgpu::Buffer)>,
    period_ns: f32,
    labels: Vec<&'static str>,
}

/// One frame's (or the setup's) pass times.
#[derive(Debug, Clone, Default, Serialize)]
pub struct PassTimes {
    /// "gpu-timestamps" or "cpu-wall-clock"
    pub source: &'static str,
    /// (pass, milliseconds), in submission order
    pub passes: Vec<(String, f64)>,
}

impl PassTimes {
    /// Sum of the pass times, milliseconds.
    pub fn total_ms(&self) -> f64 {
        self.passes.iter().map(|p| p.1).sum()
    }
}

impl PassTimer {
    /// A timer with timestamp queries when the adapter has them ([`super::Gpu::timestamps`]).
    pub fn new(gpu: &super::Gpu) -> PassTimer {
        let query = gpu.timestamps.then(|| {
            let set = gpu.device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("pass timestamps"),
                ty: wgpu::QueryType::Timestamp,
                count: MAX_PASSES * 2,
            });
            let size = (MAX_PASSES * 2) as u64 * 8;
            let resolve = gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("timestamp resolve"),
                size,
                usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            });
            let read = gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("timestamp readback"),
                size,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            (set, resolve, read)
        });
        PassTimer { query, period_ns: gpu.queue.get_timestamp_period(), labels: Vec::new() }
    }

    /// A timer that records nothing (one-off work that is not reported).
    pub fn disabled() -> PassTimer {
        PassTimer { query: None, period_ns: 1.0, labels: Vec::new() }
    }

    /// Whether timestamp queries are recorded.
    pub fn enabled(&self) -> bool {
        self.query.is_some()
    }

    /// Start a new frame's list of passes.
    pub fn reset(&mut self) {
        self.labels.clear();
    }

    fn next(&mut self, label: &'static str) -> Option<(&wgpu::QuerySet, u32)> {
        let (set, _, _) = self.query.as_ref()?;
        let i = self.labels.len() as u32;
        if i >= MAX_PASSES {
            return None;
        }
        self.labels.push(label);
        Some((set, i * 2))
    }

    /// Timestamp writes for a render pass called `label` (passes with the same label are summed);
    /// `None` when disabled or past 256 passes.
    pub fn render_pass(&mut self, label: &'static str) -> Option<wgpu::RenderPassTimestampWrites<'_>> {
        self.next(label).map(|(query_set, i)| wgpu::RenderPassTimestampWrites {
            query_set,
            beginning_of_pass_write_index: Some(i),
            end_of_pass_write_index: Some(i + 1),
        })
    }

    /// Timestamp writes for a compute pass called `label` (passes with the same label are summed);
    /// `None` when disabled or past 256 passes.
    pub fn compute_pass(&mut self, label: &'static str) -> Option<wgpu::ComputePassTimestampWrites<'_>> {
        self.next(label).map(|(query_set, i)| wgpu::ComputePassTimestampWrites {
            query_set,
            beginning_of_pass_write_index: Some(i),
            end_of_pass_write_index: Some(i + 1),
        })
    }

    /// Encode the resolve of this frame's timestamps (call once, after the last pass).
    pub fn resolve(&self, encoder: &mut wgpu::CommandEncoder) {
        if let Some((set, resolve, read)) = &self.query {
            let n = self.labels.len() as u32 * 2;
            if n > 0 {
                encoder.resolve_query_set(set, 0..n, resolve, 0);
                encoder.copy_buffer_to_buffer(resolve, 0, read, 0, n as u64 * 8);
            }
        }
    }

    /// Read back the times after the frame's submission finished. `cpu_ms` is the wall clock of
    /// the whole submission, used when there are no timestamps.
    pub fn read(&self, gpu: &super::Gpu, cpu_ms: f64) -> crate::error::Result<PassTimes> {
        let Some((_, _, read)) = &self.query else {
            return Ok(PassTimes { source: "cpu-wall-clock", passes: vec![("frame".into(), cpu_ms)] });
        };
        if self.labels.is_empty() {
            return Ok(PassTimes { source: "gpu-timestamps", passes: vec![] });
        }
        let bytes = gpu.read_buffer(read)?;
        let ticks: &[u64] = bytemuck::cast_slice(&bytes[..self.labels.len() * 16]);
        // passes with the same label (e.g. the six faces of every capture) are summed
        let mut passes: Vec<(String, f64)> = Vec::new();
        for (i, l) in self.labels.iter().enumerate() {
            let dt = ticks[2 * i + 1].saturating_sub(ticks[2 * i]) as f64 * self.period_ns as f64 * 1e-6;
            match passes.iter_mut().find(|p| p.0 == *l) {
                Some(p) => p.1 += dt,
                None => passes.push((l.to_string(), dt)),
            }
        }
        Ok(PassTimes { source: "gpu-timestamps", passes })
    }
}
