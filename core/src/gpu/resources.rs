/*!
Typed storage buffers, bind-group-layout and pipeline helpers, and blocking readback.
*/

use std::num::NonZeroU64;

use bytemuck::Pod;

use crate::error::SimError;
use crate::gpu::context::GpuContext;

/// How a shader binds a buffer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Bind {
    /// `var<uniform>`.
    Uniform,
    /// `var<storage, read>`.
    Read,
    /// `var<storage, read_write>`.
    ReadWrite,
}

/// One binding of a shader: its number, the shader's name for it, how it is bound.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Slot {
    /// `@binding(n)` of group 0.
    pub binding: u32,
    /// The shader's variable.
    pub name: &'static str,
    /// Uniform, or storage read or read-write.
    pub kind: Bind,
}

/// A slot.
pub const fn slot(binding: u32, name: &'static str, kind: Bind) -> Slot {
    Slot { binding, name, kind }
}

/// `a`'s slots then `b`'s, as one table's (an entry point that runs another stage's part too
/// binds both; `N` is `A + B`).
pub const fn joined<const A: usize, const B: usize, const N: usize>(a: [Slot; A], b: [Slot; B]) -> [Slot; N] {
    assert!(A + B == N, "N must be A + B");
    let mut out = [slot(0, "", Bind::Uniform); N];
    let mut k = 0;
    while k < N {
        out[k] = if k < A { a[k] } else { b[k - A] };
        k += 1;
    }
    out
}

/// The bindings of one bind group layout and the entry points that use it: the one table its
/// layout, its bind groups and the shader check (`tests/shaders.rs`) all read.
#[derive(Clone, Copy, Debug)]
pub struct Table {
    /// The entry points bound with it.
    pub entries: &'static [&'static str],
    /// Its slots, in the order a bind group's resources are given.
    pub slots: &'static [Slot],
}

impl Table {
    /// The layout of this table (compute stage).
    pub fn layout(&self, device: &wgpu::Device) -> wgpu::BindGroupLayout {
        let entries: Vec<(u32, Bind)> = self.slots.iter().map(|s| (s.binding, s.kind)).collect();
        layout_for(device, self.entries[0], wgpu::ShaderStages::COMPUTE, &entries)
    }

    /// A bind group of `bgl` (this table's layout) with one resource per slot, in the slots'
    /// order.
    pub fn bind(&self, device: &wgpu::Device, bgl: &wgpu::BindGroupLayout, resources: &[wgpu::BindingResource]) -> wgpu::BindGroup {
        assert_eq!(resources.len(), self.slots.len(), "bind group of {}: one resource per slot", self.entries[0]);
        let pairs: Vec<(u32, wgpu::BindingResource)> = self.slots.iter().map(|s| s.binding).zip(resources.iter().cloned()).collect();
        bind_group(device, self.entries[0], bgl, &pairs)
    }
}

/// A bind group layout of buffers seen by `visibility`.
pub fn layout_for(device: &wgpu::Device, label: &str, visibility: wgpu::ShaderStages, entries: &[(u32, Bind)]) -> wgpu::BindGroupLayout {
    let entries: Vec<_> = entries
        .iter()
        .map(|&(binding, kind)| wgpu::BindGroupLayoutEntry {
            binding,
            visibility,
            ty: wgpu::BindingType::Buffer {
                ty: match kind {
                    Bind::Uniform => wgpu::BufferBindingType::Uniform,
                    Bind::Read => wgpu::BufferBindingType::Storage { read_only: true },
                    Bind::ReadWrite => wgpu::BufferBindingType::Storage { read_only: false },
                },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        })
        .collect();
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some(label), entries: &entries })
}

/// A compute pipeline for one entry point with an explicit layout.
pub fn pipeline(device: &wgpu::Device, module: &wgpu::ShaderModule, entry: &str, bgl: &wgpu::BindGroupLayout) -> wgpu::ComputePipeline {
    pipeline_with(device, module, entry, bgl, &[])
}

/// [`pipeline`] with values for the shader's `override` constants. Workgroup memory is not
/// zeroed first: every stage writes its workgroup arrays before reading them.
pub fn pipeline_with(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    entry: &str,
    bgl: &wgpu::BindGroupLayout,
    constants: &[(&str, f64)],
) -> wgpu::ComputePipeline {
    let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(entry),
        bind_group_layouts: &[Some(bgl)],
        immediate_size: 0,
    });
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(entry),
        layout: Some(&pl),
        module,
        entry_point: Some(entry),
        compilation_options: wgpu::PipelineCompilationOptions { constants, zero_initialize_workgroup_memory: false },
        cache: None,
    })
}

/// A bind group from `(binding, buffer binding)` pairs.
pub fn bind_group(
    device: &wgpu::Device,
    label: &str,
    bgl: &wgpu::BindGroupLayout,
    entries: &[(u32, wgpu::BindingResource)],
) -> wgpu::BindGroup {
    let entries: Vec<_> =
        entries.iter().map(|(binding, resource)| wgpu::BindGroupEntry { binding: *binding, resource: resource.clone() }).collect();
    device.create_bind_group(&wgpu::BindGroupDescriptor { label: Some(label), layout: bgl, entries: &entries })
}

/// A storage buffer of `len` elements of `T`, checked against the device limits.
pub struct GpuVec<T> {
    /// The buffer.
    pub buffer: wgpu::Buffer,
    /// Number of elements.
    pub len: u64,
    _t: std::marker::PhantomData<T>,
}

impl<T: Pod> GpuVec<T> {
    /// Allocates `len` (at least 1) zeroed elements; refuses sizes beyond the binding limit.
    pub fn new(ctx: &GpuContext, label: &'static str, len: u64) -> Result<Self, SimError> {
        let len = len.max(1);
        let size = len * std::mem::size_of::<T>() as u64;
        if size > ctx.max_binding() {
            return Err(SimError::TooLarge {
                what: label,
                value: size,
                limit: ctx.max_binding(),
                why: format!("bytes in one storage buffer on {}", ctx.info.name),
            });
        }
        let buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Ok(Self { buffer, len, _t: Default::default() })
    }

    /// Binding of the whole buffer (so `arrayLength` is `len`).
    pub fn bind(&self) -> wgpu::BindingResource<'_> {
        self.bind_len(self.len)
    }

    /// Binding of the first `len` elements.
    pub fn bind_len(&self, len: u64) -> wgpu::BindingResource<'_> {
        wgpu::BindingResource::Buffer(wgpu::BufferBinding {
            buffer: &self.buffer,
            offset: 0,
            size: NonZeroU64::new(len.max(1) * std::mem::size_of::<T>() as u64),
        })
    }

    /// Size in bytes.
    pub fn bytes(&self) -> u64 {
        self.len * std::mem::size_of::<T>() as u64
    }

    /// Writes `data` at element `start`.
    pub fn write(&self, ctx: &GpuContext, start: u64, data: &[T]) {
        ctx.queue.write_buffer(&self.buffer, start * std::mem::size_of::<T>() as u64, bytemuck::cast_slice(data));
    }

    /// Reads the whole buffer back, blocking (tests and one-off reads only).
    pub fn read(&self, ctx: &GpuContext) -> Result<Vec<T>, SimError> {
        self.read_range(ctx, 0, self.len)
    }

    /// Reads elements `start..start + len` back, blocking.
    pub fn read_range(&self, ctx: &GpuContext, start: u64, len: u64) -> Result<Vec<T>, SimError> {
        let size = std::mem::size_of::<T>() as u64;
        if len == 0 {
            return Ok(Vec::new());
        }
        // (Collected, not cast: a Vec<u8> need not be aligned for T.)
        read_buffer_at(ctx, &self.buffer, start * size, len * size).map(|b| bytemuck::pod_collect_to_vec(&b))
    }
}

/// Copies `size` bytes of `src` into a fresh staging buffer and maps it, blocking.
pub fn read_buffer(ctx: &GpuContext, src: &wgpu::Buffer, size: u64) -> Result<Vec<u8>, SimError> {
    read_buffer_at(ctx, src, 0, size)
}

/// [`read_buffer`] from byte `offset` of `src`.
fn read_buffer_at(ctx: &GpuContext, src: &wgpu::Buffer, offset: u64, size: u64) -> Result<Vec<u8>, SimError> {
    let staging = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    enc.copy_buffer_to_buffer(src, offset, &staging, 0, size);
    let copied = ctx.queue.submit([enc.finish()]);
    map_blocking(ctx, staging, copied)
}

/// The bytes of MAP_READ buffer `staging` once submission `after` (which filled it) has run,
/// waiting for them.
pub fn map_blocking(ctx: &GpuContext, staging: wgpu::Buffer, after: wgpu::SubmissionIndex) -> Result<Vec<u8>, SimError> {
    let out = PendingRead::new(ctx, staging, after).wait()?;
    ctx.take_error()?;
    Ok(out)
}

/// A readback on its way: `staging` mapped once submission `after` (which copied into it) is done.
pub struct PendingRead {
    device: wgpu::Device,
    staging: wgpu::Buffer,
    after: wgpu::SubmissionIndex,
    done: std::sync::mpsc::Receiver<Result<(), wgpu::BufferAsyncError>>,
}

impl PendingRead {
    /// Maps `staging` when submission `after` has run (returns at once).
    pub fn new(ctx: &GpuContext, staging: wgpu::Buffer, after: wgpu::SubmissionIndex) -> Self {
        let (tx, done) = std::sync::mpsc::channel();
        staging.map_async(wgpu::MapMode::Read, .., move |r| {
            let _ = tx.send(r);
        });
        Self { device: ctx.device.clone(), staging, after, done }
    }

    /// The bytes, waiting for the copy's submission only (not for what was queued after it).
    pub fn wait(self) -> Result<Vec<u8>, SimError> {
        let gpu = |e: String| SimError::Gpu(e);
        self.device.poll(wgpu::PollType::Wait { submission_index: Some(self.after), timeout: None }).map_err(|e| gpu(e.to_string()))?;
        self.done.recv().map_err(|_| gpu("map callback dropped".into()))?.map_err(|e| gpu(e.to_string()))?;
        let out = self.staging.get_mapped_range(..).map_err(|e| gpu(e.to_string()))?.to_vec();
        self.staging.unmap();
        Ok(out)
    }
}

/// Workgroup counts for `threads` threads of 256, split over x and y when x would exceed the
/// 65,535 limit (shaders rebuild the flat index with `flat_index`).
pub fn groups(threads: u64, per_group: u64) -> (u32, u32) {
    let g = threads.div_ceil(per_group).max(1);
    let x = g.min(65_535);
    (x as u32, g.div_ceil(x) as u32)
}
