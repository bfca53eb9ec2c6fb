//! From a camera image to each backbone's pixels: Prismatic's `resize-naive` (the whole image
//! resized to 224x224 with a bicubic filter, no crop, as Bridge needs), then the backbone's own
//! normalization: ImageNet mean/std for DINOv2, 0.5/0.5 for SigLIP.

use candle_core::{DType, Device, Tensor};
use image::imageops::FilterType;
use image::RgbImage;

use super::error::{ModelError, Result};

/// One backbone's input transform.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageTransform {
    /// Output side in pixels.
    pub size: usize,
    /// Per-channel mean.
    pub mean: [f32; 3],
    /// Per-channel standard deviation.
    pub std: [f32; 3],
}

impl ImageTransform {
    /// The transform timm's data config gives `timm_id`.
    pub fn for_timm_id(timm_id: &str, size: usize) -> Result<Self> {
        let (mean, std) = if timm_id.contains("siglip") {
            ([0.5; 3], [0.5; 3])
        } else if timm_id.contains("dinov2") {
            ([0.485, 0.456, 0.406], [0.229, 0.224, 0.225])
        } else {
            return Err(ModelError::Backbone {
                id: timm_id.into(),
                message: "no known image normalization (sinkbench knows DINOv2 and SigLIP)".into(),
            });
        };
        Ok(ImageTransform { size, mean, std })
    }

    /// Normalized pixels `[1, 3, size, size]` of an RGB image already `size` x `size`.
    pub fn apply(&self, rgb: &[u8], device: &Device, dtype: DType) -> Result<Tensor> {
        let n = self.size * self.size;
        if rgb.len() != 3 * n {
            return Err(ModelError::Image(format!(
                "{} bytes is not a {0}x{0} RGB image",
                rgb.len()
            )));
        }
        let mut planes = vec![0f32; 3 * n];
        for (i, px) in rgb.chunks_exact(3).enumerate() {
            for c in 0..3 {
                planes[c * n + i] = (f32::from(px[c]) / 255.0 - self.mean[c]) / self.std[c];
            }
        }
        Ok(Tensor::from_vec(planes, (1, 3, self.size, self.size), device)?.to_dtype(dtype)?)
    }
}

/// Resizes an RGB image to `size` x `size` with a bicubic (Catmull-Rom, a = -0.5) filter,
/// antialiased when shrinking, as PIL's `Image.BICUBIC` resize that Prismatic uses.
pub fn resize_rgb(rgb: &[u8], width: u32, height: u32, size: u32) -> Result<Vec<u8>> {
    let img = RgbImage::from_raw(width, height, rgb.to_vec()).ok_or_else(|| {
        ModelError::Image(format!(
            "{} bytes is not a {width}x{height} RGB image",
            rgb.len()
        ))
    })?;
    if width == size && height == size {
        return Ok(img.into_raw());
    }
    Ok(image::imageops::resize(&img, size, size, FilterType::CatmullRom).into_raw())
}
