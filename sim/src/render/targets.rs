//! Render targets and readback buffers of one image size, reused from frame to frame.
//!
//! Where it sits in the data flow: a [`super::Renderer`] takes a [`TargetSet`] out of its cache
//! for each frame (so that two threads drawing at once each get their own), draws into it and
//! reads it back.

use super::shadow::ShadowMap;

/// Colour of the policy's image.
pub const COLOUR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// The ground truth in one target: the segmentation id, and the depth as f32 bits (float
/// targets are not renderable on every GL adapter, llvmpipe's among them).
pub const TRUTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rg32Uint;

/// Render targets and readback buffers of one image size.
pub struct TargetSet {
    pub shadow: ShadowMap,
    pub colour: wgpu::Texture,
    pub truth: wgpu::Texture,
    pub depth: wgpu::Texture,
    /// Readback of colour (4 bytes a pixel) and truth (8 bytes), with their padded row sizes.
    pub buffers: [(wgpu::Buffer, u32); 2],
}

impl TargetSet {
    /// Targets of `w` x `h` pixels, drawing shadows from `shadow`.
    pub fn new(dev: &wgpu::Device, w: u32, h: u32, shadow: ShadowMap) -> Self {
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
        let buffer = |bytes_per_pixel: u32| {
            // Rows padded to 256 bytes (224 x 4 = 896 is not a multiple of 256).
            let padded = (w * bytes_per_pixel).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
                * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
            let b = dev.create_buffer(&wgpu::BufferDescriptor {
                label: None,
                size: (padded * h) as u64,
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                mapped_at_creation: false,
            });
            (b, padded)
        };
        Self {
            shadow,
            colour: make(COLOUR_FORMAT, out_usage),
            truth: make(TRUTH_FORMAT, out_usage),
            depth: make(
                wgpu::TextureFormat::Depth32Float,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
            ),
            buffers: [buffer(4), buffer(8)],
        }
    }
}
