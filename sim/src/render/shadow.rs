//! Shadows of the directional light: a depth map drawn from the light before each frame.
//!
//! Where it sits in the data flow: [`super::Renderer`] draws every mesh once into a
//! [`ShadowMap`] from the light's orthographic view of the workspace ([`light_view_proj`]),
//! then the main pass looks each fragment up in it: a fragment that the map shows something
//! nearer the light than is lit by ambient light only. The map covers a square around the
//! robot and the sink wide enough for everything a task places.

use nalgebra::{Matrix4, Point3, Vector3};

use super::camera::look_at;
use super::look::Look;

/// Shadow map side in texels (a texel spans about 2 mm of the workspace, a pixel of the 256x256
/// view; on lavapipe a 1024-texel map costs 3 ms more a frame for no visible gain).
pub const SHADOW_MAP_SIZE: u32 = 512;
/// Half the side of the square the light's view covers (m).
pub const LIGHT_HALF_EXTENT: f64 = 0.55;
/// Distance from the light's eye to the workspace centre (m); depth spans twice that.
const LIGHT_DISTANCE: f64 = 2.0;

/// World-to-clip matrix of the light's orthographic view, centred on `centre` (wgpu NDC:
/// x right, y up, depth 0..1 from the light).
pub fn light_view_proj(look: &Look, centre: Point3<f64>) -> Matrix4<f64> {
    let d = Vector3::from(look.light_direction()).normalize();
    let eye = centre - d * LIGHT_DISTANCE;
    let up = if d.cross(&Vector3::z()).norm() < 1e-6 {
        Vector3::x()
    } else {
        Vector3::z()
    };
    // OpenCV axes (x right, y down, z toward the workspace), as the cameras use.
    let view = look_at(eye, centre, up).inverse().to_homogeneous();
    let (r, far) = (LIGHT_HALF_EXTENT, 2.0 * LIGHT_DISTANCE);
    #[rustfmt::skip]
    let ortho = Matrix4::new(
        1.0 / r, 0.0, 0.0, 0.0,
        0.0, -1.0 / r, 0.0, 0.0,
        0.0, 0.0, 1.0 / far, 0.0,
        0.0, 0.0, 0.0, 1.0,
    );
    ortho * view
}

/// The depth map of one frame, and the bind group the main pass reads it through.
pub struct ShadowMap {
    /// Depth target of the shadow pass.
    pub view: wgpu::TextureView,
    /// Group 1 of the main pipeline: the map and its comparison sampler.
    pub bind: wgpu::BindGroup,
}

impl ShadowMap {
    /// A map of [`SHADOW_MAP_SIZE`] texels a side, bound for reading through `layout`.
    pub fn new(
        dev: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        sampler: &wgpu::Sampler,
    ) -> Self {
        let texture = dev.create_texture(&wgpu::TextureDescriptor {
            label: Some("shadow map"),
            size: wgpu::Extent3d {
                width: SHADOW_MAP_SIZE,
                height: SHADOW_MAP_SIZE,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Depth32Float,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        let view = texture.create_view(&Default::default());
        let bind = super::texture::bind_view(dev, layout, &view, sampler, "shadow map");
        Self { view, bind }
    }

    /// Group 1's layout: a depth texture and a comparison sampler, read by the fragment shader.
    pub fn layout(dev: &wgpu::Device) -> wgpu::BindGroupLayout {
        super::texture::texture_and_sampler_layout(
            dev,
            "shadow map",
            wgpu::TextureSampleType::Depth,
            wgpu::SamplerBindingType::Comparison,
        )
    }

    /// The comparison sampler: one depth test per lookup (bilinear filtering, four tests,
    /// cost 3.4 ms a 256x256 frame on lavapipe); outside the map everything is lit.
    pub fn sampler(dev: &wgpu::Device) -> wgpu::Sampler {
        dev.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("shadow map"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Nearest,
            min_filter: wgpu::FilterMode::Nearest,
            compare: Some(wgpu::CompareFunction::LessEqual),
            ..Default::default()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_workspace_centre_maps_to_the_middle_of_the_light_view_and_up_the_light_is_nearer() {
        let look = Look::default();
        let c = Point3::new(0.0, 0.1, 0.9);
        let m = light_view_proj(&look, c);
        let ndc = |p: Point3<f64>| {
            let v = m * p.to_homogeneous();
            Vector3::new(v.x / v.w, v.y / v.w, v.z / v.w)
        };
        let centre = ndc(c);
        assert!(centre.x.abs() < 1e-9 && centre.y.abs() < 1e-9);
        assert!((centre.z - 0.5).abs() < 1e-9, "{}", centre.z);
        // A point toward the light is nearer it (smaller depth); the workspace's corners fit.
        let d = Vector3::from(look.light_direction());
        assert!(ndc(c - d * 0.1).z < centre.z);
        for (dx, dy) in [(-0.5, -0.5), (0.5, -0.5), (-0.5, 0.5), (0.5, 0.5)] {
            let p = ndc(c + Vector3::new(dx, dy, 0.0) * 0.75);
            assert!(p.x.abs() <= 1.0 && p.y.abs() <= 1.0 && (0.0..1.0).contains(&p.z));
        }
    }
}
