//! Surface textures: the images SimplerEnv's visual meshes are painted with.
//!
//! Where it sits in the data flow: when a renderer uploads a textured mesh it reads the image
//! here (at most [`MAX_TEXTURE_SIDE`] texels a side), and binds it as the mesh's group 2 for
//! the textured pipeline; untextured meshes are drawn by a pipeline without textures.

use std::path::Path;

use super::options::RenderError;

/// Longest side a texture is kept at: a toy covers at most a few dozen pixels of the 256x256
/// view, and the source images are up to 4096 texels wide.
pub const MAX_TEXTURE_SIDE: u32 = 512;

/// Group 2's layout: a colour texture and its filtering sampler, read by the fragment shader.
pub fn layout(dev: &wgpu::Device) -> wgpu::BindGroupLayout {
    texture_and_sampler_layout(
        dev,
        "surface texture",
        wgpu::TextureSampleType::Float { filterable: true },
        wgpu::SamplerBindingType::Filtering,
    )
}

/// A bind group layout of a 2D texture (binding 0) and its sampler (binding 1), both read by
/// fragment shaders.
pub fn texture_and_sampler_layout(
    dev: &wgpu::Device,
    label: &str,
    sample_type: wgpu::TextureSampleType,
    sampler: wgpu::SamplerBindingType,
) -> wgpu::BindGroupLayout {
    dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(label),
        entries: &[
            wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Texture {
                    sample_type,
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            },
            wgpu::BindGroupLayoutEntry {
                binding: 1,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Sampler(sampler),
                count: None,
            },
        ],
    })
}

/// Bilinear, repeating (texture coordinates of scanned meshes stray past 0..1).
pub fn sampler(dev: &wgpu::Device) -> wgpu::Sampler {
    dev.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("surface texture"),
        address_mode_u: wgpu::AddressMode::Repeat,
        address_mode_v: wgpu::AddressMode::Repeat,
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        ..Default::default()
    })
}

/// Uploads RGBA texels and binds them.
fn bind_rgba(
    dev: &wgpu::Device,
    queue: &wgpu::Queue,
    layout: &wgpu::BindGroupLayout,
    sampler: &wgpu::Sampler,
    image: &image::RgbaImage,
) -> wgpu::BindGroup {
    let (w, h) = image.dimensions();
    let size = wgpu::Extent3d {
        width: w,
        height: h,
        depth_or_array_layers: 1,
    };
    let texture = dev.create_texture(&wgpu::TextureDescriptor {
        label: Some("surface texture"),
        size,
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        // Texel values pass through as the catalog's colours do (sRGB numbers, unconverted).
        format: wgpu::TextureFormat::Rgba8Unorm,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    queue.write_texture(
        wgpu::TexelCopyTextureInfo {
            texture: &texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        image.as_raw(),
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(4 * w),
            rows_per_image: Some(h),
        },
        size,
    );
    let view = texture.create_view(&Default::default());
    bind_view(dev, layout, &view, sampler, "surface texture")
}

/// A bind group of a texture view (binding 0) and its sampler (binding 1), the layout both
/// the surface textures and the shadow map use.
pub fn bind_view(
    dev: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    view: &wgpu::TextureView,
    sampler: &wgpu::Sampler,
    label: &str,
) -> wgpu::BindGroup {
    dev.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(view),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::Sampler(sampler),
            },
        ],
    })
}

/// The texture at `path`, shrunk to at most [`MAX_TEXTURE_SIDE`] a side.
pub fn load(
    dev: &wgpu::Device,
    queue: &wgpu::Queue,
    layout: &wgpu::BindGroupLayout,
    sampler: &wgpu::Sampler,
    path: &Path,
) -> Result<wgpu::BindGroup, RenderError> {
    let image = image::open(path).map_err(|e| RenderError::Texture {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let image = if image.width().max(image.height()) > MAX_TEXTURE_SIDE {
        image.resize(
            MAX_TEXTURE_SIDE,
            MAX_TEXTURE_SIDE,
            image::imageops::FilterType::Triangle,
        )
    } else {
        image
    };
    Ok(bind_rgba(dev, queue, layout, sampler, &image.to_rgba8()))
}
