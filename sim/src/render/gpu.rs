//! The wgpu device, pipeline and readback.

use std::collections::BTreeMap;

use bytemuck::{Pod, Zeroable};
use nalgebra::Matrix4;
use wgpu::util::DeviceExt;

use super::camera::Camera;
use super::geometry::{build_meshes, drawables, normal, Drawable};
use crate::assets::SimAssets;
use crate::world::World;

/// Which graphics API to use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Backend {
    /// Vulkan if an adapter exists (lavapipe on CPU-only machines), else GL.
    #[default]
    Auto,
    /// Vulkan only.
    Vulkan,
    /// GL (EGL, llvmpipe on CPU-only machines) only.
    Gl,
}

impl std::str::FromStr for Backend {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "auto" => Ok(Backend::Auto),
            "vulkan" => Ok(Backend::Vulkan),
            "gl" => Ok(Backend::Gl),
            other => Err(format!("unknown backend `{other}` (auto, vulkan, gl)")),
        }
    }
}

/// Renderer options with documented defaults.
#[derive(Clone, Debug)]
pub struct RenderOptions {
    /// Graphics API (default auto).
    pub backend: Backend,
    /// Side of the square image policies get (default 256, bridge_orig).
    pub policy_size: u32,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            backend: Backend::Auto,
            policy_size: 256,
        }
    }
}

/// Rendering errors.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No adapter for the requested backend.
    #[error("no {backend:?} graphics adapter found\nhint: on a machine without a GPU, install Mesa's software drivers: `apt-get install mesa-vulkan-drivers` (Vulkan, lavapipe) or `libegl-mesa0 libgl1-mesa-dri` (GL, llvmpipe)")]
    NoAdapter {
        /// The backend asked for.
        backend: Backend,
    },
    /// The device could not be created.
    #[error("cannot open the graphics device {adapter}: {message}")]
    Device {
        /// Adapter name.
        adapter: String,
        /// The cause.
        message: String,
    },
    /// Reading the frame back failed.
    #[error("frame readback failed: {0}")]
    Readback(String),
    /// Assets for drawing failed to load.
    #[error(transparent)]
    Sim(#[from] crate::SimError),
}

/// One rendered view with its ground truth.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Full-size width and height (the camera's).
    pub width: u32,
    /// See `width`.
    pub height: u32,
    /// RGB, row-major, full size.
    pub rgb: Vec<u8>,
    /// Depth along the optical axis in metres, full size; infinity where nothing is.
    pub depth: Vec<f32>,
    /// Segmentation ids, full size: 0 background, [`super::ROBOT_ID`], [`super::FIXTURE_ID`],
    /// objects from [`super::OBJECT_ID0`] in world order.
    pub segmentation: Vec<u32>,
    /// Pixel count of each object drawn alone (same camera), for visible fractions.
    pub unoccluded: BTreeMap<u32, u32>,
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct DrawUniform {
    view_proj: [[f32; 4]; 4],
    model: [[f32; 4]; 4],
    colour: [f32; 4],
    light_dir: [f32; 4],
    camera_pos: [f32; 4],
    camera_fwd: [f32; 4],
    id: [u32; 4],
}

/// Read-back targets: RGB bytes, segmentation ids, depth.
type Targets = (Vec<u8>, Vec<u32>, Vec<f32>);

/// Uniform slots are 256-byte aligned for dynamic offsets.
const SLOT: u64 = 256;
const COLOUR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const ID_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;
/// Depth is written as f32 bits into an integer target: R32Float is not renderable on every
/// GL adapter (llvmpipe's among them).
const DEPTH_OUT_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;

struct GpuMesh {
    buffer: wgpu::Buffer,
    vertices: u32,
}

/// A headless renderer bound to one world's meshes.
pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    meshes: BTreeMap<String, GpuMesh>,
    /// Adapter name and backend, for manifests.
    pub adapter: String,
    options: RenderOptions,
    targets: std::sync::Mutex<BTreeMap<(u32, u32), TargetSet>>,
}

/// Render targets and readback buffers of one image size.
struct TargetSet {
    colour: wgpu::Texture,
    ids: wgpu::Texture,
    depth_out: wgpu::Texture,
    depth: wgpu::Texture,
    buffers: [wgpu::Buffer; 3],
    padded: u32,
}

impl TargetSet {
    fn new(dev: &wgpu::Device, w: u32, h: u32) -> Self {
        let make = |format, usage| {
            dev.create_texture(&wgpu::TextureDescriptor {
                label: None,
                size: wgpu::Extent3d {
                    width: w,
                    height: h,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let out_usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
        let padded = (w * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let buffer = || {
            dev.create_buffer(&wgpu::BufferDescriptor {
                label: None,
                size: (padded * h) as u64,
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                mapped_at_creation: false,
            })
        };
        Self {
            colour: make(COLOUR_FORMAT, out_usage),
            ids: make(ID_FORMAT, out_usage),
            depth_out: make(DEPTH_OUT_FORMAT, out_usage),
            depth: make(
                wgpu::TextureFormat::Depth32Float,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
            ),
            buffers: [buffer(), buffer(), buffer()],
            padded,
        }
    }
}

fn mat(m: &Matrix4<f64>) -> [[f32; 4]; 4] {
    let mut out = [[0.0f32; 4]; 4];
    for c in 0..4 {
        for r in 0..4 {
            out[c][r] = m[(r, c)] as f32;
        }
    }
    out
}

impl Renderer {
    /// Opens a device and uploads the meshes `world` needs.
    pub fn new(
        assets: &SimAssets,
        world: &World,
        options: RenderOptions,
    ) -> Result<Self, RenderError> {
        let backends = match options.backend {
            Backend::Auto => wgpu::Backends::VULKAN | wgpu::Backends::GL,
            Backend::Vulkan => wgpu::Backends::VULKAN,
            Backend::Gl => wgpu::Backends::GL,
        };
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = backends;
        let instance = wgpu::Instance::new(desc);
        let mut adapters = pollster::block_on(instance.enumerate_adapters(backends));
        // Prefer Vulkan, then GL; among equals keep enumeration order.
        adapters.sort_by_key(|a| match a.get_info().backend {
            wgpu::Backend::Vulkan => 0,
            _ => 1,
        });
        let adapter = adapters.into_iter().next().ok_or(RenderError::NoAdapter {
            backend: options.backend,
        })?;
        let info = adapter.get_info();
        let name = format!("{} ({:?})", info.name, info.backend);
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("sinkbench"),
            required_features: wgpu::Features::empty(),
            required_limits: wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits()),
            ..Default::default()
        }))
        .map_err(|e| RenderError::Device {
            adapter: name.clone(),
            message: e.to_string(),
        })?;

        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("sinkbench shader"),
            source: wgpu::ShaderSource::Wgsl(include_str!("shader.wgsl").into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("draw"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: true,
                    min_binding_size: wgpu::BufferSize::new(
                        std::mem::size_of::<DrawUniform>() as u64
                    ),
                },
                count: None,
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("draw"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let vertex_layout = wgpu::VertexBufferLayout {
            array_stride: 24,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3],
        };
        let target = |format| {
            Some(wgpu::ColorTargetState {
                format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })
        };
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("draw"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(vertex_layout)],
            },
            primitive: wgpu::PrimitiveState {
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: wgpu::TextureFormat::Depth32Float,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[
                    target(COLOUR_FORMAT),
                    target(ID_FORMAT),
                    target(DEPTH_OUT_FORMAT),
                ],
            }),
            multiview_mask: None,
            cache: None,
        });

        let mut meshes = BTreeMap::new();
        for (key, m) in build_meshes(assets, world)? {
            if m.triangles.is_empty() {
                continue;
            }
            let mut data: Vec<f32> = Vec::with_capacity(m.triangles.len() * 18);
            for t in &m.triangles {
                let n = normal(t);
                for v in t {
                    data.extend_from_slice(v);
                    data.extend_from_slice(&n);
                }
            }
            let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(&key),
                contents: bytemuck::cast_slice(&data),
                usage: wgpu::BufferUsages::VERTEX,
            });
            meshes.insert(
                key,
                GpuMesh {
                    buffer,
                    vertices: (m.triangles.len() * 3) as u32,
                },
            );
        }
        Ok(Self {
            device,
            queue,
            pipeline,
            layout,
            meshes,
            adapter: name,
            options,
            targets: Default::default(),
        })
    }

    /// The options this renderer was made with.
    pub fn options(&self) -> &RenderOptions {
        &self.options
    }

    /// Renders `world` from `camera`; also counts each object's pixels when drawn alone, for
    /// the visible fractions of the annotations.
    pub fn render(
        &self,
        assets: &SimAssets,
        world: &World,
        camera: &Camera,
        look: &Look,
    ) -> Result<Frame, RenderError> {
        self.render_with(assets, world, camera, look, true)
    }

    /// As [`Renderer::render`]; without `visibility` the objects are not drawn alone (one pass
    /// instead of one per object, for policies that only need the image).
    pub fn render_with(
        &self,
        assets: &SimAssets,
        world: &World,
        camera: &Camera,
        look: &Look,
        visibility: bool,
    ) -> Result<Frame, RenderError> {
        let items = drawables(assets, world, look.counter_colour, look.wall_colour);
        let (w, h) = (camera.width, camera.height);
        let full = self.draw(camera, look, &items)?;
        let mut unoccluded = BTreeMap::new();
        for it in items
            .iter()
            .filter(|d| visibility && d.id >= super::OBJECT_ID0)
        {
            let alone = self.draw(camera, look, std::slice::from_ref(it))?;
            unoccluded.insert(
                it.id,
                alone.1.iter().filter(|v| **v == it.id).count() as u32,
            );
        }
        Ok(Frame {
            width: w,
            height: h,
            rgb: full.0,
            segmentation: full.1,
            depth: full.2,
            unoccluded,
        })
    }

    fn draw(
        &self,
        camera: &Camera,
        look: &Look,
        items: &[Drawable],
    ) -> Result<Targets, RenderError> {
        let (w, h) = (camera.width, camera.height);
        let dev = &self.device;
        // Targets and readback buffers are reused per size; a set is taken out of the cache
        // while in use, so two threads drawing at once each get their own.
        let set = self
            .targets
            .lock()
            .map_err(|_| RenderError::Readback("target cache poisoned".into()))?
            .remove(&(w, h))
            .unwrap_or_else(|| TargetSet::new(dev, w, h));
        let (colour, ids, depth_out, depth) = (&set.colour, &set.ids, &set.depth_out, &set.depth);

        let vp = mat(&camera.view_proj());
        let cam_pos = camera.pose.translation.vector;
        let fwd = camera.pose.rotation * nalgebra::Vector3::z();
        let light = look.light_direction();
        let uniforms: Vec<u8> = items
            .iter()
            .flat_map(|d| {
                let u = DrawUniform {
                    view_proj: vp,
                    model: mat(&d.pose.to_homogeneous()),
                    colour: [
                        d.colour[0] as f32,
                        d.colour[1] as f32,
                        d.colour[2] as f32,
                        1.0,
                    ],
                    light_dir: [
                        light[0] as f32,
                        light[1] as f32,
                        light[2] as f32,
                        0.75 * look.light_intensity as f32,
                    ],
                    camera_pos: [cam_pos.x as f32, cam_pos.y as f32, cam_pos.z as f32, 0.35],
                    camera_fwd: [fwd.x as f32, fwd.y as f32, fwd.z as f32, 0.0],
                    id: [d.id, 0, 0, 0],
                };
                let mut bytes = bytemuck::bytes_of(&u).to_vec();
                bytes.resize(SLOT as usize, 0);
                bytes
            })
            .collect();
        let ubuf = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("draws"),
            contents: if uniforms.is_empty() {
                &[0u8; SLOT as usize]
            } else {
                &uniforms
            },
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let bind = dev.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &self.layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &ubuf,
                    offset: 0,
                    size: wgpu::BufferSize::new(std::mem::size_of::<DrawUniform>() as u64),
                }),
            }],
        });
        let mut enc = dev.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        {
            let views = [
                colour.create_view(&Default::default()),
                ids.create_view(&Default::default()),
                depth_out.create_view(&Default::default()),
            ];
            let sky = wgpu::Color {
                r: 0.80,
                g: 0.82,
                b: 0.85,
                a: 1.0,
            };
            let clear = |c| {
                Some(wgpu::RenderPassColorAttachment {
                    view: c,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                        store: wgpu::StoreOp::Store,
                    },
                })
            };
            let mut first = clear(&views[0]);
            if let Some(a) = first.as_mut() {
                a.ops.load = wgpu::LoadOp::Clear(sky);
            }
            let mut far = clear(&views[2]);
            if let Some(a) = far.as_mut() {
                // Background depth: the bits of f32 infinity.
                a.ops.load = wgpu::LoadOp::Clear(wgpu::Color {
                    r: f32::INFINITY.to_bits() as f64,
                    g: 0.0,
                    b: 0.0,
                    a: 0.0,
                });
            }
            let depth_view = depth.create_view(&Default::default());
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("scene"),
                color_attachments: &[first, clear(&views[1]), far],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &depth_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Discard,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&self.pipeline);
            for (k, d) in items.iter().enumerate() {
                let Some(m) = self.meshes.get(&d.key) else {
                    continue;
                };
                pass.set_bind_group(0, &bind, &[(k as u64 * SLOT) as u32]);
                pass.set_vertex_buffer(0, m.buffer.slice(..));
                pass.draw(0..m.vertices, 0..1);
            }
        }
        // Readback: rows padded to 256 bytes (640 x 4 = 2560 is aligned; 224 x 4 = 896 is not).
        let padded = set.padded;
        for (tex, buf) in [colour, ids, depth_out].into_iter().zip(&set.buffers) {
            enc.copy_texture_to_buffer(
                wgpu::TexelCopyTextureInfo {
                    texture: tex,
                    mip_level: 0,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::TexelCopyBufferInfo {
                    buffer: buf,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(padded),
                        rows_per_image: Some(h),
                    },
                },
                wgpu::Extent3d {
                    width: w,
                    height: h,
                    depth_or_array_layers: 1,
                },
            );
        }
        self.queue.submit([enc.finish()]);
        // Map all three, wait once.
        let (tx, rx) = std::sync::mpsc::channel();
        for b in &set.buffers {
            let tx = tx.clone();
            b.slice(..).map_async(wgpu::MapMode::Read, move |r| {
                let _ = tx.send(r);
            });
        }
        self.device
            .poll(wgpu::PollType::Wait {
                submission_index: None,
                timeout: None,
            })
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        for _ in &set.buffers {
            rx.recv()
                .map_err(|e| RenderError::Readback(e.to_string()))?
                .map_err(|e| RenderError::Readback(e.to_string()))?;
        }
        let mut raw: Vec<Vec<u8>> = Vec::new();
        for b in &set.buffers {
            let slice = b.slice(..);
            let view = slice
                .get_mapped_range()
                .map_err(|e| RenderError::Readback(e.to_string()))?;
            let mut out = Vec::with_capacity((w * h * 4) as usize);
            for row in 0..h as usize {
                let start = row * padded as usize;
                out.extend_from_slice(&view[start..start + (w * 4) as usize]);
            }
            drop(view);
            b.unmap();
            raw.push(out);
        }
        if let Ok(mut cache) = self.targets.lock() {
            cache.insert((w, h), set);
        }
        let rgb = raw[0]
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect();
        let seg = bytemuck::cast_slice::<u8, u32>(&raw[1]).to_vec();
        let dep = bytemuck::cast_slice::<u8, u32>(&raw[2])
            .iter()
            .map(|b| f32::from_bits(*b))
            .collect();
        Ok((rgb, seg, dep))
    }
}

/// Appearance of a frame: the new-scene axis varies these.
#[derive(Clone, Debug, PartialEq)]
pub struct Look {
    /// Counter colour, sRGB 0..1.
    pub counter_colour: [f64; 3],
    /// Wall colour.
    pub wall_colour: [f64; 3],
    /// Light intensity (1 = default).
    pub light_intensity: f64,
    /// Light azimuth in degrees (about world z).
    pub light_azimuth: f64,
}

impl Default for Look {
    fn default() -> Self {
        Self {
            counter_colour: [0.76, 0.60, 0.42],
            wall_colour: [0.85, 0.85, 0.82],
            light_intensity: 1.0,
            light_azimuth: 30.0,
        }
    }
}

impl Look {
    /// Direction the light travels: from 50 degrees above the horizon at the azimuth.
    pub fn light_direction(&self) -> [f64; 3] {
        let (az, el) = (self.light_azimuth.to_radians(), 50f64.to_radians());
        [-az.cos() * el.cos(), -az.sin() * el.cos(), -el.sin()]
    }
}
