//! The render pipelines of a device: the scene drawn plain, textured by coordinates or by a
//! planar projection, the shadow map's depth pass, and the ground-truth-only pass.
//!
//! Where it sits in the data flow: [`super::gpu::Renderer`] makes one [`Pipelines`] when it
//! opens its device and picks among them per mesh while drawing a frame.

use super::shadow::ShadowMap;
use super::targets::{COLOUR_FORMAT, TRUTH_FORMAT};
use super::texture;

/// The pipelines, bind group layouts and samplers of one device.
pub struct Pipelines {
    /// Untextured meshes, lit, into colour and truth.
    pub plain: wgpu::RenderPipeline,
    /// Meshes with texture coordinates.
    pub textured: wgpu::RenderPipeline,
    /// Scene surfaces textured by a planar projection (counter, wall).
    pub planar: wgpu::RenderPipeline,
    /// Depth from the light, into the shadow map.
    pub shadow: wgpu::RenderPipeline,
    /// Segmentation and depth only, every mesh alike.
    pub truth: wgpu::RenderPipeline,
    /// Group 0: the draw's uniform.
    pub layout: wgpu::BindGroupLayout,
    /// Group 1: the shadow map.
    pub shadow_layout: wgpu::BindGroupLayout,
    pub shadow_sampler: wgpu::Sampler,
    /// Group 2: a surface texture.
    pub texture_layout: wgpu::BindGroupLayout,
    pub texture_sampler: wgpu::Sampler,
}

/// The depth test of the scene passes: nearer wins, and is written.
fn depth_state() -> wgpu::DepthStencilState {
    wgpu::DepthStencilState {
        format: wgpu::TextureFormat::Depth32Float,
        depth_write_enabled: Some(true),
        depth_compare: Some(wgpu::CompareFunction::Less),
        stencil: Default::default(),
        bias: Default::default(),
    }
}

impl Pipelines {
    /// Compiles the shader and builds every pipeline on `device`.
    pub fn new(device: &wgpu::Device, uniform_size: u64) -> Self {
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
                    min_binding_size: wgpu::BufferSize::new(uniform_size),
                },
                count: None,
            }],
        });
        let shadow_layout = ShadowMap::layout(device);
        let texture_layout = texture::layout(device);
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("draw"),
            bind_group_layouts: &[Some(&layout), Some(&shadow_layout)],
            immediate_size: 0,
        });
        let shadow_pipeline_layout =
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("shadow"),
                bind_group_layouts: &[Some(&layout)],
                immediate_size: 0,
            });
        let vertex_layout = wgpu::VertexBufferLayout {
            array_stride: 12,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3],
        };
        let target = |format| {
            Some(wgpu::ColorTargetState {
                format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })
        };
        // Untextured meshes read positions only; textured ones also their coordinates, from a
        // second buffer (one interpolated value less per fragment for most of the scene).
        let textured_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("draw textured"),
            bind_group_layouts: &[Some(&layout), Some(&shadow_layout), Some(&texture_layout)],
            immediate_size: 0,
        });
        let uv_layout = wgpu::VertexBufferLayout {
            array_stride: 8,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![1 => Float32x2],
        };
        let both = [target(COLOUR_FORMAT), target(TRUTH_FORMAT)];
        let scene_pipeline =
            |label,
             layout: &wgpu::PipelineLayout,
             vs,
             fs,
             buffers: &[_],
             targets: &[Option<wgpu::ColorTargetState>]| {
                device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                    label: Some(label),
                    layout: Some(layout),
                    vertex: wgpu::VertexState {
                        module: &shader,
                        entry_point: Some(vs),
                        compilation_options: Default::default(),
                        buffers,
                    },
                    primitive: wgpu::PrimitiveState {
                        cull_mode: Some(wgpu::Face::Back),
                        ..Default::default()
                    },
                    depth_stencil: Some(depth_state()),
                    multisample: Default::default(),
                    fragment: Some(wgpu::FragmentState {
                        module: &shader,
                        entry_point: Some(fs),
                        compilation_options: Default::default(),
                        targets,
                    }),
                    multiview_mask: None,
                    cache: None,
                })
            };
        let pipeline = scene_pipeline(
            "draw",
            &pipeline_layout,
            "vs_main",
            "fs_main",
            &[Some(vertex_layout.clone())],
            &both,
        );
        let planar_pipeline = scene_pipeline(
            "draw planar-textured",
            &textured_layout,
            "vs_main",
            "fs_planar",
            &[Some(vertex_layout.clone())],
            &both,
        );
        let textured_pipeline = scene_pipeline(
            "draw textured",
            &textured_layout,
            "vs_textured",
            "fs_textured",
            &[Some(vertex_layout.clone()), Some(uv_layout)],
            &both,
        );

        let shadow_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("shadow"),
            layout: Some(&shadow_pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_shadow"),
                compilation_options: Default::default(),
                buffers: &[Some(vertex_layout.clone())],
            },
            primitive: wgpu::PrimitiveState {
                cull_mode: Some(wgpu::Face::Back),
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: wgpu::TextureFormat::Depth32Float,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                // Slope-scaled, so that surfaces lit at a grazing angle do not shadow
                // themselves.
                bias: wgpu::DepthBiasState {
                    constant: 2,
                    slope_scale: 1.5,
                    clamp: 0.0,
                },
            }),
            multisample: Default::default(),
            fragment: None,
            multiview_mask: None,
            cache: None,
        });
        // Ground truth only (segmentation and depth, no colour): for frames nobody looks at.
        let truth_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("truth"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let truth = scene_pipeline(
            "truth",
            &truth_layout,
            "vs_main",
            "fs_truth",
            &[Some(vertex_layout.clone())],
            &[target(TRUTH_FORMAT)],
        );
        let shadow_sampler = ShadowMap::sampler(device);
        let texture_sampler = texture::sampler(device);
        Self {
            plain: pipeline,
            textured: textured_pipeline,
            planar: planar_pipeline,
            shadow: shadow_pipeline,
            truth,
            layout,
            shadow_layout,
            shadow_sampler,
            texture_layout,
            texture_sampler,
        }
    }
}
