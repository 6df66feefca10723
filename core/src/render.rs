/*!
Offscreen rendering of the particles (and every collider sphere and the box outline) with wgpu: no window,
so it works on servers, on lavapipe and on the lent GPUs. Particles are depth-correct sphere
impostors (`shaders/render.wgsl`), coloured by speed or with a fixed colour, read straight from the
GPU engine's buffers (no CPU round trip of the particles).
*/

use std::sync::{Arc, Mutex};

use glam::Vec3;

pub use crate::camera::{Camera, CameraView, Coloring};
use crate::error::SimError;
use crate::gpu::context::GpuContext;
use crate::gpu::resources::{self, Bind};
use crate::layout::{Collider, RenderUniforms};
use crate::params::SimParams;
use crate::particles::Particles;

/// Colour format of the image (RGBA8, read back as RGB8).
const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Format of the depth image: each pixel's z in the camera frame, metres (0: no surface).
const RANGE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
/// Colour of the box's faces: a shade off the background, so that a floor shows and an image
/// of the box alone still reads as empty.
pub const FACES: [f64; 3] = [0.11, 0.12, 0.14];
/// Background colour, 0..1 (the corners of an empty view).
pub const BACKGROUND: [f64; 3] = [0.08, 0.09, 0.11];

/// What is drawn besides the particles.
#[derive(Clone, Copy, Debug)]
pub struct SceneView {
    /// Particle radius, m.
    pub radius: f32,
    /// Box outline (None: not drawn).
    pub world: Option<(Vec3, Vec3)>,
    /// Colour by speed, with this speed at the top of the map (None: fixed colour).
    pub color_by_speed: Option<f32>,
}

impl SceneView {
    /// From the parameters; colours by speed up to `max_speed` when given.
    pub fn of(p: &SimParams, max_speed: Option<f32>) -> Self {
        Self {
            radius: p.particle_radius,
            world: Some((p.world_min, p.world_max)),
            color_by_speed: max_speed.filter(|s| *s > 0.0 && s.is_finite()),
        }
    }
}

/// An RGB8 image, rows from the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// `width * height * 3` bytes.
    pub rgb: Vec<u8>,
    /// Per pixel, rows from the top: the depth of the nearest surface on its ray (a particle, a
    /// collider sphere, a face of the box seen from inside), the z coordinate in the camera's
    /// optical frame (REP 103/118: z forward), metres; NaN where the ray meets none.
    pub depth: Vec<f32>,
}

impl Frame {
    /// The pixel at (column, row).
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 3] {
        let i = 3 * (y * self.width + x) as usize;
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    /// The registered cloud of this frame through `cam` (its camera), as an RGB-D driver
    /// writes one: per pixel, rows from the top, x y z in the camera's optical frame (m; NaN
    /// where there is no depth) and the pixel's colour packed as PCL's `rgb` (0x00RRGGBB in a
    /// float's bits), 16 bytes a point, little-endian.
    pub fn registered_points(&self, cam: &Camera) -> Vec<u8> {
        let (fx, fy, cx, cy) = cam.intrinsics();
        let mut out = Vec::with_capacity(self.depth.len() * 16);
        for (i, d) in self.depth.iter().enumerate() {
            let (u, v) = ((i as u32 % self.width) as f64, (i as u32 / self.width) as f64);
            let z = *d as f64;
            let (x, y) = ((u - cx) * z / fx, (v - cy) * z / fy);
            let c = &self.rgb[3 * i..3 * i + 3];
            let rgb = f32::from_bits((c[0] as u32) << 16 | (c[1] as u32) << 8 | c[2] as u32);
            for f in [x as f32, y as f32, *d, rgb] {
                out.extend_from_slice(&f.to_le_bytes());
            }
        }
        out
    }

    /// The depth at (column, row), m (NaN: no surface).
    pub fn depth_at(&self, x: u32, y: u32) -> f32 {
        self.depth[(y * self.width + x) as usize]
    }

    /// Whether a pixel differs from the background by more than `tol` (0..255).
    pub fn is_lit(&self, x: u32, y: u32, tol: u8) -> bool {
        let p = self.pixel(x, y);
        p.iter().zip(BACKGROUND).any(|(c, b)| (*c as f64 - b * 255.0).abs() > tol as f64)
    }

    /// Writes a PNG file.
    pub fn save_png(&self, path: &std::path::Path) -> Result<(), SimError> {
        // Written beside the destination, then renamed over it: a cut run leaves no half image.
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let tmp = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
        let bad = |e: &dyn std::fmt::Display| SimError::State(format!("{}: {e}", path.display()));
        let write = || -> Result<(), SimError> {
            let file = std::fs::File::create(&tmp).map_err(|e| bad(&e))?;
            let mut enc = png::Encoder::new(std::io::BufWriter::new(file), self.width, self.height);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut w = enc.write_header().map_err(|e| bad(&e))?;
            w.write_image_data(&self.rgb).map_err(|e| bad(&e))?;
            w.finish().map_err(|e| bad(&e))?;
            std::fs::rename(&tmp, path).map_err(|e| bad(&e))
        };
        let r = write();
        if r.is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
        r
    }
}

/// The render pipelines (stateless but for the uniform buffer).
pub struct Renderer {
    particles: wgpu::RenderPipeline,
    spheres: wgpu::RenderPipeline,
    outline: wgpu::RenderPipeline,
    faces: wgpu::RenderPipeline,
    bgl: wgpu::BindGroupLayout,
    uniforms: wgpu::Buffer,
}

/// A pipeline drawing into the colour and depth images; `surface`: its fragments are surfaces
/// (written to the depth image), not lines.
fn render_pipeline(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    layout: &wgpu::PipelineLayout,
    (vs, fs): (&str, &str),
    topology: wgpu::PrimitiveTopology,
    surface: bool,
) -> wgpu::RenderPipeline {
    let range_mask = if surface { wgpu::ColorWrites::ALL } else { wgpu::ColorWrites::empty() };
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(vs),
        layout: Some(layout),
        vertex: wgpu::VertexState { module, entry_point: Some(vs), compilation_options: Default::default(), buffers: &[] },
        primitive: wgpu::PrimitiveState { topology, ..Default::default() },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            // Lines write no depth: a surface behind one still gets its depth pixel.
            depth_write_enabled: Some(surface),
            // Lines are drawn over the faces they edge (at the same depth).
            depth_compare: Some(if surface { wgpu::CompareFunction::Less } else { wgpu::CompareFunction::LessEqual }),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some(fs),
            compilation_options: Default::default(),
            targets: &[
                Some(wgpu::ColorTargetState { format: COLOR_FORMAT, blend: None, write_mask: wgpu::ColorWrites::ALL }),
                Some(wgpu::ColorTargetState { format: RANGE_FORMAT, blend: None, write_mask: range_mask }),
            ],
        }),
        multiview_mask: None,
        cache: None,
    })
}

impl Renderer {
    /// Compiles the pipelines.
    pub fn new(device: &wgpu::Device) -> Self {
        let module = crate::gpu::shaders::module(device, "render", true);
        let bgl = resources::layout_for(
            device,
            "render",
            wgpu::ShaderStages::VERTEX_FRAGMENT,
            &[(0, Bind::Uniform), (1, Bind::Read), (2, Bind::Read), (3, Bind::Read)],
        );
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("render"),
            bind_group_layouts: &[Some(&bgl)],
            immediate_size: 0,
        });
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("render uniforms"),
            size: std::mem::size_of::<RenderUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        use wgpu::PrimitiveTopology::{LineList, TriangleList};
        Self {
            particles: render_pipeline(device, &module, &layout, ("vs_particle", "fs_sphere"), TriangleList, true),
            spheres: render_pipeline(device, &module, &layout, ("vs_collider", "fs_sphere"), TriangleList, true),
            outline: render_pipeline(device, &module, &layout, ("vs_box", "fs_line"), LineList, false),
            faces: render_pipeline(device, &module, &layout, ("vs_faces", "fs_face"), TriangleList, true),
            bgl,
            uniforms,
        }
    }

    /// Records and submits a frame of `src`'s particles and spheres and its readback; the image
    /// arrives later ([`PendingFrame::poll`]), so stepping is never stalled by it.
    pub fn submit(&self, ctx: &GpuContext, src: &Drawn, cam: &Camera, view: &SceneView) -> Result<PendingFrame, SimError> {
        cam.check(ctx.limits.max_texture_dimension_2d)?;
        ctx.queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&uniforms(cam, view, src.n, src.spheres_len)));
        let bg = resources::bind_group(
            &ctx.device,
            "render",
            &self.bgl,
            &[
                (0, self.uniforms.as_entire_binding()),
                (1, src.pos.as_entire_binding()),
                (2, src.vel.as_entire_binding()),
                (3, src.spheres.as_entire_binding()),
            ],
        );
        let target = Target::new(ctx, cam);
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        self.draw(&mut enc, &target, &bg, src, view);
        target.copy_out(&mut enc);
        ctx.queue.submit([enc.finish()]);
        Ok(target.read_back(ctx))
    }

    /// The frame's one render pass: the box, the particles, the collider spheres.
    fn draw(&self, enc: &mut wgpu::CommandEncoder, target: &Target, bg: &wgpu::BindGroup, src: &Drawn, view: &SceneView) {
        let n = src.n;
        let [r, g, b] = BACKGROUND;
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("frame"),
            color_attachments: &[
                Some(wgpu::RenderPassColorAttachment {
                    view: &target.color_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations { load: wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a: 1.0 }), store: wgpu::StoreOp::Store },
                }),
                Some(wgpu::RenderPassColorAttachment {
                    view: &target.range_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations { load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT), store: wgpu::StoreOp::Store },
                }),
            ],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &target.depth_view,
                depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Store }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, bg, &[]);
        if view.world.is_some() {
            pass.set_pipeline(&self.faces);
            pass.draw(0..36, 0..1);
        }
        if n > 0 {
            pass.set_pipeline(&self.particles);
            pass.draw(0..6, 0..n);
        }
        if src.spheres_len > 0 {
            pass.set_pipeline(&self.spheres);
            pass.draw(0..6, 0..src.spheres_len);
        }
        if view.world.is_some() {
            // The outline last, over the surfaces it is in front of (and over the faces' edges
            // it lies on); it writes neither depth nor the depth image.
            pass.set_pipeline(&self.outline);
            pass.draw(0..24, 0..1);
        }
    }
}

/// What a frame draws: storage buffers of `n` particles' positions and velocities (vec4) and
/// of `spheres_len` collider spheres (`layout::Collider`).
pub struct Drawn<'a> {
    /// Positions.
    pub pos: &'a wgpu::Buffer,
    /// Velocities.
    pub vel: &'a wgpu::Buffer,
    /// Particles.
    pub n: u32,
    /// Collider spheres.
    pub spheres: &'a wgpu::Buffer,
    /// How many.
    pub spheres_len: u32,
}

/// The uniforms of one frame of `n` particles and `spheres` collider spheres.
fn uniforms(cam: &Camera, view: &SceneView, n: u32, spheres: u32) -> RenderUniforms {
    let (right, up) = cam.axes();
    let light = (cam.eye - cam.target).normalize() + up * 0.8 - right * 0.4;
    RenderUniforms {
        view_proj: cam.view_proj(),
        camera_right: right,
        radius: view.radius,
        camera_up: up,
        max_speed: view.color_by_speed.unwrap_or(0.0),
        camera_pos: cam.eye,
        num_particles: n,
        light_dir: light.normalize(),
        color_mode: view.color_by_speed.is_some() as u32,
        box_min: view.world.map(|w| w.0).unwrap_or(Vec3::ZERO),
        num_spheres: spheres,
        box_max: view.world.map(|w| w.1).unwrap_or(Vec3::ZERO),
        _pad1: 0.0,
    }
}

/// One frame's colour and depth textures and the buffer its image is read back through.
struct Target {
    color: wgpu::Texture,
    color_view: wgpu::TextureView,
    /// The depth image (z in the camera frame, m).
    range: wgpu::Texture,
    range_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    /// The colour rows, then the depth rows.
    staging: wgpu::Buffer,
    size: wgpu::Extent3d,
    /// Bytes per row of either image in `staging` (4 a pixel, rows padded to 256 bytes, as
    /// copies need).
    bpr: u32,
}

impl Target {
    fn new(ctx: &GpuContext, cam: &Camera) -> Self {
        let size = wgpu::Extent3d { width: cam.width, height: cam.height, depth_or_array_layers: 1 };
        let tex = |format, usage| {
            ctx.device.create_texture(&wgpu::TextureDescriptor {
                label: Some("frame"),
                size,
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let color = tex(COLOR_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC);
        let range = tex(RANGE_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC);
        let depth = tex(DEPTH_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT);
        let (color_view, depth_view) = (color.create_view(&Default::default()), depth.create_view(&Default::default()));
        let range_view = range.create_view(&Default::default());
        let bpr = (cam.width * 4).div_ceil(256) * 256;
        let staging = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame readback"),
            size: 2 * bpr as u64 * cam.height as u64,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self { color, color_view, range, range_view, depth_view, staging, size, bpr }
    }

    fn copy_out(&self, enc: &mut wgpu::CommandEncoder) {
        for (k, tex) in [&self.color, &self.range].into_iter().enumerate() {
            let offset = k as u64 * self.bpr as u64 * self.size.height as u64;
            enc.copy_texture_to_buffer(
                tex.as_image_copy(),
                wgpu::TexelCopyBufferInfo {
                    buffer: &self.staging,
                    layout: wgpu::TexelCopyBufferLayout { offset, bytes_per_row: Some(self.bpr), rows_per_image: Some(self.size.height) },
                },
                self.size,
            );
        }
    }

    /// Maps the readback once the submitted work is done; the frame polls for it.
    fn read_back(self, ctx: &GpuContext) -> PendingFrame {
        let done: Arc<Mutex<Option<Result<(), String>>>> = Arc::default();
        let flag = done.clone();
        self.staging.map_async(wgpu::MapMode::Read, .., move |r| {
            if let Ok(mut d) = flag.lock() {
                *d = Some(r.map_err(|e| e.to_string()));
            }
        });
        let (width, height) = (self.size.width, self.size.height);
        PendingFrame { device: ctx.device.clone(), staging: self.staging, done, bpr: self.bpr, width, height }
    }
}

/// A frame submitted to the GPU whose image is on its way back.
pub struct PendingFrame {
    device: wgpu::Device,
    staging: wgpu::Buffer,
    done: Arc<Mutex<Option<Result<(), String>>>>,
    bpr: u32,
    width: u32,
    height: u32,
}

impl PendingFrame {
    /// The image, waiting for the GPU (and for everything queued before the frame).
    pub fn wait(self) -> Result<Frame, SimError> {
        self.device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| SimError::Gpu(e.to_string()))?;
        self.poll()?.ok_or_else(|| SimError::Gpu("frame readback did not complete".into()))
    }

    /// The image, if its readback has completed (never blocks).
    pub fn poll(&self) -> Result<Option<Frame>, SimError> {
        self.device.poll(wgpu::PollType::Poll).map_err(|e| SimError::Gpu(e.to_string()))?;
        let state = self.done.lock().map_err(|_| SimError::Gpu("poisoned".into()))?.clone();
        match state {
            None => Ok(None),
            Some(Err(e)) => Err(SimError::Gpu(format!("frame readback failed: {e}"))),
            Some(Ok(())) => {
                let bytes = self.staging.get_mapped_range(..).map_err(|e| SimError::Gpu(e.to_string()))?.to_vec();
                self.staging.unmap();
                let (w, half) = (self.width as usize, self.bpr as usize * self.height as usize);
                let mut rgb = Vec::with_capacity(w * self.height as usize * 3);
                for row in bytes[..half].chunks_exact(self.bpr as usize) {
                    for px in row[..w * 4].chunks_exact(4) {
                        rgb.extend_from_slice(&px[..3]);
                    }
                }
                // Depth 0 is the clear value: no surface on that ray (NaN, as REP 118 has it).
                let mut depth = Vec::with_capacity(w * self.height as usize);
                for row in bytes[half..].chunks_exact(self.bpr as usize) {
                    depth.extend(row[..w * 4].chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).map(|d| {
                        if d > 0.0 {
                            d
                        } else {
                            f32::NAN
                        }
                    }));
                }
                Ok(Some(Frame { width: self.width, height: self.height, rgb, depth }))
            }
        }
    }
}

/// Speed at the top of the colour map: the speed of a fall from the top of the box to the
/// bottom, `sqrt(2 |g| h)` (1 m/s without gravity).
pub fn speed_scale(p: &SimParams) -> f32 {
    let (a, _) = p.up_axis();
    let h = p.world_max[a] - p.world_min[a];
    let v = (2.0 * p.gravity.length() * h).sqrt();
    if v > 0.0 && v.is_finite() {
        v
    } else {
        1.0
    }
}

/// A renderer on a device of its own, drawing particles from host memory: the path of an
/// engine that has no GPU buffers (the CPU backend). It needs a Vulkan, Metal or DX12 driver
/// all the same; a software one (Mesa lavapipe) does.
pub struct HostRenderer {
    ctx: GpuContext,
    renderer: Renderer,
}

impl HostRenderer {
    /// Opens a device for rendering, saying what to install when there is none.
    pub fn open() -> Result<Self, SimError> {
        let ctx = GpuContext::new(None).map_err(|e| {
            SimError::Render(format!(
                "rendering needs a Vulkan, Metal or DX12 driver, also on the CPU backend ({e}); on Debian or Ubuntu \
                 `apt install mesa-vulkan-drivers` gives a software one"
            ))
        })?;
        let renderer = Renderer::new(&ctx.device);
        Ok(Self { ctx, renderer })
    }

    /// Uploads the particles and the collider spheres and submits a frame of them.
    pub fn submit(&self, p: &Particles, spheres: &[Collider], cam: &Camera, view: &SceneView) -> Result<PendingFrame, SimError> {
        use wgpu::util::DeviceExt;
        let mk = |label, data: &[u8]| {
            let data: &[u8] = if data.is_empty() { &[0u8; 32] } else { data };
            self.ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: data,
                usage: wgpu::BufferUsages::STORAGE,
            })
        };
        let (pos, vel) = (mk("render pos", bytemuck::cast_slice(&p.pos)), mk("render vel", bytemuck::cast_slice(&p.vel)));
        let balls = mk("render spheres", bytemuck::cast_slice(spheres));
        let src = Drawn { pos: &pos, vel: &vel, n: p.len() as u32, spheres: &balls, spheres_len: spheres.len() as u32 };
        self.renderer.submit(&self.ctx, &src, cam, view)
    }
}
