//! The wgpu device, pipelines, the draw of a frame and its readback.

use std::collections::BTreeMap;

use bytemuck::{Pod, Zeroable};
use nalgebra::Matrix4;
use wgpu::util::DeviceExt;

use super::camera::Camera;
use super::geometry::{build_meshes, drawables, Drawable};
use super::look::Look;
use super::options::{Backend, Frame, RenderError, RenderOptions};
use super::pipelines::Pipelines;
use super::shadow::{light_view_proj, ShadowMap};
use super::targets::TargetSet;
use super::texture;
use crate::assets::SimAssets;
use crate::world::World;

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct DrawUniform {
    view_proj: [[f32; 4]; 4],
    light_view_proj: [[f32; 4]; 4],
    model: [[f32; 4]; 4],
    colour: [f32; 4],
    light_dir: [f32; 4],
    camera_pos: [f32; 4],
    camera_fwd: [f32; 4],
    id: [u32; 4],
}

/// Read-back targets: RGB bytes, segmentation ids, depth.
type Targets = (Vec<u8>, Vec<u32>, Vec<f32>);

/// What a draw produces.
#[derive(Clone, Copy)]
enum Pass {
    /// Colour and truth; with the light's shadows when `shadows` (`centre` is the middle of
    /// the workspace the shadow map covers).
    Full {
        shadows: bool,
        centre: nalgebra::Point3<f64>,
    },
    /// Segmentation and depth only.
    Truth,
}

/// Uniform slots: dynamic offsets are multiples of 256 bytes, and a draw's uniform is 272.
const SLOT: u64 = 512;

impl GpuMesh {
    /// Draws this mesh as item `k` of the frame (its uniform slot in `bind`).
    fn draw(&self, pass: &mut wgpu::RenderPass<'_>, bind: &wgpu::BindGroup, k: usize) {
        pass.set_bind_group(0, bind, &[(k as u64 * SLOT) as u32]);
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..self.index_count, 0, 0..1);
    }
}

struct GpuMesh {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
    /// Its texture (group 2) and texture coordinates (vertex buffer 1), if textured.
    texture: Option<(wgpu::BindGroup, wgpu::Buffer)>,
    /// Centre of the mesh's bounding box, in its frame: draws go nearest first, so that the
    /// depth test rejects hidden fragments before they are shaded.
    centre: nalgebra::Point3<f64>,
}

/// A headless renderer bound to one world's meshes.
pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    pipelines: Pipelines,
    /// Scene textures by file, loaded when a look first asks for them.
    planar_textures: std::sync::Mutex<BTreeMap<std::path::PathBuf, wgpu::BindGroup>>,
    meshes: BTreeMap<String, GpuMesh>,
    /// Adapter name and backend, for manifests.
    pub adapter: String,
    options: RenderOptions,
    targets: std::sync::Mutex<BTreeMap<(u32, u32), TargetSet>>,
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

        let pipelines = Pipelines::new(&device, std::mem::size_of::<DrawUniform>() as u64);
        let mut renderer = Self {
            pipelines,
            planar_textures: Default::default(),
            device,
            queue,
            meshes: BTreeMap::new(),
            adapter: name,
            options,
            targets: Default::default(),
        };
        renderer.prepare(assets, world)?;
        Ok(renderer)
    }

    /// Uploads the meshes `world` needs that this renderer does not have yet (a renderer
    /// reused for another trial's world builds only what is new there).
    pub fn prepare(&mut self, assets: &SimAssets, world: &World) -> Result<(), RenderError> {
        for (key, draw) in build_meshes(assets, world, |k| self.meshes.contains_key(k))? {
            let m = &draw.mesh;
            if m.is_empty() {
                continue;
            }
            let vertices = self
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(&key),
                    contents: bytemuck::cast_slice(&m.positions),
                    usage: wgpu::BufferUsages::VERTEX,
                });
            let texture = match &draw.texture {
                Some(path) if draw.uvs.len() == m.positions.len() => {
                    let bind = self.load_texture(path)?;
                    let uvs = self
                        .device
                        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                            label: Some(&key),
                            contents: bytemuck::cast_slice(&draw.uvs),
                            usage: wgpu::BufferUsages::VERTEX,
                        });
                    Some((bind, uvs))
                }
                _ => None,
            };
            let indices = self
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(&key),
                    contents: bytemuck::cast_slice(&m.indices),
                    usage: wgpu::BufferUsages::INDEX,
                });
            self.meshes.insert(
                key,
                GpuMesh {
                    vertices,
                    indices,
                    index_count: m.indices.len() as u32,
                    texture,
                    centre: m.centre(),
                },
            );
        }
        Ok(())
    }

    /// Triangles drawn per frame for `world` (all of its meshes, as uploaded).
    pub fn triangles(&self, assets: &SimAssets, world: &World) -> usize {
        drawables(assets, world, &Look::default())
            .iter()
            .filter_map(|d| self.meshes.get(&d.key))
            .map(|m| m.index_count as usize / 3)
            .sum()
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
        let items = drawables(assets, world, look);
        let (w, h) = (camera.width, camera.height);
        // The shadow map's centre: between the robot's base and the sink's basin.
        let base = world.base_pose().translation.vector;
        let [bx, by] = crate::scene::SINK_BASIN_CENTER;
        let centre = nalgebra::Point3::new(
            (base.x + bx) / 2.0,
            (base.y + by) / 2.0,
            crate::scene::COUNTER_HEIGHT,
        );
        let full = self.draw(
            camera,
            look,
            &items,
            Pass::Full {
                shadows: self.options.shadows,
                centre,
            },
        )?;
        let mut unoccluded = BTreeMap::new();
        for it in items
            .iter()
            .filter(|d| visibility && d.id >= super::OBJECT_ID0)
        {
            let alone = self.draw(camera, look, std::slice::from_ref(it), Pass::Truth)?;
            unoccluded.insert(
                it.id,
                alone.1.iter().filter(|v| **v == it.id).count() as u32,
            );
        }
        let mut frame = Frame {
            width: w,
            height: h,
            rgb: full.0,
            segmentation: full.1,
            depth: full.2,
            unoccluded,
        };
        if let Some(o) = &look.overlay {
            o.composite(&mut frame);
        }
        Ok(frame)
    }

    /// The ground truth of `world` from `camera` without the picture: segmentation and depth
    /// (the same bytes [`Renderer::render_with`] gives), an empty `rgb`, and no visible
    /// fractions. One cheap pass, for policies that do not look but whose reasoning is scored.
    pub fn render_truth(
        &self,
        assets: &SimAssets,
        world: &World,
        camera: &Camera,
    ) -> Result<Frame, RenderError> {
        let items = drawables(assets, world, &Look::default());
        let (_, segmentation, depth) = self.draw(camera, &Look::default(), &items, Pass::Truth)?;
        Ok(Frame {
            width: camera.width,
            height: camera.height,
            rgb: Vec::new(),
            segmentation,
            depth,
            unoccluded: BTreeMap::new(),
        })
    }

    /// A surface texture from `path`, bound for drawing.
    fn load_texture(&self, path: &std::path::Path) -> Result<wgpu::BindGroup, RenderError> {
        texture::load(
            &self.device,
            &self.queue,
            &self.pipelines.texture_layout,
            &self.pipelines.texture_sampler,
            path,
        )
    }

    /// The scene-texture bind group of each item (loaded on first use), or none.
    fn planar_binds(
        &self,
        items: &[Drawable],
    ) -> Result<Vec<Option<wgpu::BindGroup>>, RenderError> {
        let mut cache = self
            .planar_textures
            .lock()
            .map_err(|_| RenderError::Readback("texture cache poisoned".into()))?;
        items
            .iter()
            .map(|d| {
                let Some(path) = &d.planar_texture else {
                    return Ok(None);
                };
                if !cache.contains_key(path) {
                    let bind = self.load_texture(path)?;
                    cache.insert(path.clone(), bind);
                }
                Ok(cache.get(path).cloned())
            })
            .collect()
    }

    /// Draws `items` and reads the targets back (`rgb` empty for [`Pass::Truth`]).
    fn draw(
        &self,
        camera: &Camera,
        look: &Look,
        items: &[Drawable],
        pass_kind: Pass,
    ) -> Result<Targets, RenderError> {
        let (colour_wanted, shadows, centre) = match pass_kind {
            Pass::Full { shadows, centre } => (true, shadows, centre),
            Pass::Truth => (false, false, nalgebra::Point3::origin()),
        };
        let (w, h) = (camera.width, camera.height);
        let dev = &self.device;
        // Targets and readback buffers are reused per size; a set is taken out of the cache
        // while in use, so two threads drawing at once each get their own.
        let set = self
            .targets
            .lock()
            .map_err(|_| RenderError::Readback("target cache poisoned".into()))?
            .remove(&(w, h))
            .unwrap_or_else(|| {
                let shadow = ShadowMap::new(
                    dev,
                    &self.pipelines.shadow_layout,
                    &self.pipelines.shadow_sampler,
                );
                TargetSet::new(dev, w, h, shadow)
            });
        let (colour, truth, depth) = (&set.colour, &set.truth, &set.depth);

        let vp = mat(&camera.view_proj());
        let lvp = mat(&light_view_proj(look, centre));
        let cam_pos = camera.pose.translation.vector;
        let fwd = camera.pose.rotation * nalgebra::Vector3::z();
        let light = look.light_direction();
        let uniforms: Vec<u8> = items
            .iter()
            .flat_map(|d| {
                let u = DrawUniform {
                    view_proj: vp,
                    light_view_proj: lvp,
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
                    id: [d.id, shadows as u32, 0, 0],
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
            layout: &self.pipelines.layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &ubuf,
                    offset: 0,
                    size: wgpu::BufferSize::new(std::mem::size_of::<DrawUniform>() as u64),
                }),
            }],
        });
        let planar = if colour_wanted {
            self.planar_binds(items)?
        } else {
            Vec::new()
        };
        let mut enc = dev.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        if shadows {
            // The shadow map: cleared, then every mesh that casts shadows, from the light.
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("shadow"),
                color_attachments: &[],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &set.shadow.view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&self.pipelines.shadow);
            for (k, d) in items.iter().enumerate().filter(|(_, d)| d.casts_shadow) {
                let Some(m) = self.meshes.get(&d.key) else {
                    continue;
                };
                m.draw(&mut pass, &bind, k);
            }
        }
        {
            let colour_view = colour.create_view(&Default::default());
            let truth_view = truth.create_view(&Default::default());
            let sky = wgpu::Color {
                r: 0.80,
                g: 0.82,
                b: 0.85,
                a: 1.0,
            };
            let attach = |view, clear| {
                Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(clear),
                        store: wgpu::StoreOp::Store,
                    },
                })
            };
            // Background: id 0 at the depth whose bits are f32 infinity.
            let far = wgpu::Color {
                r: 0.0,
                g: f32::INFINITY.to_bits() as f64,
                b: 0.0,
                a: 0.0,
            };
            let both = [attach(&colour_view, sky), attach(&truth_view, far)];
            let depth_view = depth.create_view(&Default::default());
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("scene"),
                color_attachments: if colour_wanted { &both } else { &both[1..] },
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
            let inverse = camera.pose.inverse();
            let mut order: Vec<(f64, usize, &GpuMesh)> = items
                .iter()
                .enumerate()
                .filter_map(|(k, d)| {
                    let m = self.meshes.get(&d.key)?;
                    Some(((inverse * d.pose * m.centre).z, k, m))
                })
                .collect();
            order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            if colour_wanted {
                self.draw_lit(&mut pass, &set, &bind, &planar, &order);
            } else {
                pass.set_pipeline(&self.pipelines.truth);
                for (_, k, m) in order {
                    m.draw(&mut pass, &bind, k);
                }
            }
        }
        let copies: &[(&wgpu::Texture, &(wgpu::Buffer, u32))] = if colour_wanted {
            &[(colour, &set.buffers[0]), (truth, &set.buffers[1])]
        } else {
            &[(truth, &set.buffers[1])]
        };
        for (tex, (buf, padded)) in copies {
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
                        bytes_per_row: Some(*padded),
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
        // Map all, wait once.
        let (tx, rx) = std::sync::mpsc::channel();
        for (_, (b, _)) in copies {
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
        for _ in copies {
            rx.recv()
                .map_err(|e| RenderError::Readback(e.to_string()))?
                .map_err(|e| RenderError::Readback(e.to_string()))?;
        }
        // Each buffer's pixels, row by row without the padding.
        let read =
            |(b, padded): &(wgpu::Buffer, u32), bytes: usize, each: &mut dyn FnMut(&[u8])| {
                let view = b
                    .slice(..)
                    .get_mapped_range()
                    .map_err(|e| RenderError::Readback(e.to_string()))?;
                for row in view.chunks(*padded as usize).take(h as usize) {
                    row[..w as usize * bytes]
                        .chunks_exact(bytes)
                        .for_each(&mut *each);
                }
                drop(view);
                b.unmap();
                Ok::<(), RenderError>(())
            };
        let n = (w * h) as usize;
        let mut rgb = Vec::with_capacity(if colour_wanted { n * 3 } else { 0 });
        let mut seg = Vec::with_capacity(n);
        let mut dep = Vec::with_capacity(n);
        if colour_wanted {
            read(&set.buffers[0], 4, &mut |p| rgb.extend_from_slice(&p[..3]))?;
        }
        read(&set.buffers[1], 8, &mut |p| {
            seg.push(u32::from_le_bytes([p[0], p[1], p[2], p[3]]));
            dep.push(f32::from_le_bytes([p[4], p[5], p[6], p[7]]));
        })?;
        if let Ok(mut cache) = self.targets.lock() {
            cache.insert((w, h), set);
        }
        Ok((rgb, seg, dep))
    }
    /// The lit scene pass's draws, nearest first, switching pipelines only where the
    /// texturing changes.
    fn draw_lit(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        set: &TargetSet,
        bind: &wgpu::BindGroup,
        planar: &[Option<wgpu::BindGroup>],
        order: &[(f64, usize, &GpuMesh)],
    ) {
        pass.set_pipeline(&self.pipelines.plain);
        pass.set_bind_group(1, &set.shadow.bind, &[]);
        let mut mode = 0u8;
        for &(_, k, m) in order {
            let want = match (&planar[k], &m.texture) {
                (Some(_), _) => 2,
                (None, Some(_)) => 1,
                (None, None) => 0,
            };
            if want != mode {
                mode = want;
                pass.set_pipeline(match mode {
                    2 => &self.pipelines.planar,
                    1 => &self.pipelines.textured,
                    _ => &self.pipelines.plain,
                });
                pass.set_bind_group(1, &set.shadow.bind, &[]);
            }
            if let Some(b) = &planar[k] {
                pass.set_bind_group(2, b, &[]);
            } else if let Some((b, uvs)) = &m.texture {
                pass.set_bind_group(2, b, &[]);
                pass.set_vertex_buffer(1, uvs.slice(..));
            }
            m.draw(pass, bind, k);
        }
    }
}
