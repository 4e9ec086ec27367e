//! Reading an rgba16float texture (the HDR L-buffer, or the `count` mode's counters) back to the
//! CPU as f32, for the image tests and the benches.

use fg_graph::schedule::InstanceCopy;

use crate::device::Gpu;
use crate::execute::Executor;

/// f16 bits to f32 (exact; the L-buffer holds no value f16 cannot).
pub fn f16_to_f32(bits: u16) -> f32 {
    let sign = if bits & 0x8000 != 0 { -1.0 } else { 1.0 };
    let exponent = ((bits >> 10) & 0x1f) as i32;
    let mantissa = (bits & 0x3ff) as f32;
    match exponent {
        0 => sign * mantissa * 2f32.powi(-24),
        31 if mantissa == 0.0 => sign * f32::INFINITY,
        31 => f32::NAN,
        e => sign * (1.0 + mantissa / 1024.0) * 2f32.powi(e - 15),
    }
}

/// An rgba16float image, row-major, 4 channels per pixel.
pub struct HdrImage {
    pub width: u32,
    pub height: u32,
    pub texels: Vec<[f32; 4]>,
}

/// Reads back the single-instance (Imported or Persistent) rgba16float texture `resource`.
pub fn read_hdr(gpu: &Gpu, executor: &Executor, resource: &str) -> Result<HdrImage, String> {
    read_hdr_instance(gpu, executor, resource, InstanceCopy::Single)
}

/// [`read_hdr`] of one instance of `resource`: `Single`, or one copy of a History pair.
pub fn read_hdr_instance(
    gpu: &Gpu,
    executor: &Executor,
    resource: &str,
    copy: InstanceCopy,
) -> Result<HdrImage, String> {
    let id = executor
        .graph
        .resource_by_name(resource)
        .ok_or_else(|| format!("no resource '{resource}'"))?;
    let instance = executor
        .schedule
        .instances
        .iter()
        .position(|i| i.resource == id && i.copy == copy)
        .ok_or_else(|| format!("'{resource}' has no instance {copy:?} (make it Imported)"))?;
    let index = executor.resources.plan.texture_of[instance]
        .ok_or_else(|| format!("'{resource}' is not a texture"))?;
    let texture = &executor.resources.textures[index];
    if texture.format() != wgpu::TextureFormat::Rgba16Float {
        return Err(format!(
            "'{resource}' is {:?}, not rgba16float",
            texture.format()
        ));
    }
    let (width, height) = (texture.width(), texture.height());
    let bytes = crate::readback::read_rows(&gpu.device, &gpu.queue, texture, 8)
        .map_err(|e| e.to_string())?;
    let texels = bytes
        .chunks_exact(8)
        .map(|texel| {
            let channel =
                |k: usize| f16_to_f32(u16::from_le_bytes([texel[2 * k], texel[2 * k + 1]]));
            [channel(0), channel(1), channel(2), channel(3)]
        })
        .collect();
    Ok(HdrImage {
        width,
        height,
        texels,
    })
}

#[cfg(test)]
mod tests {
    use super::f16_to_f32;

    #[test]
    fn f16_bits_convert_exactly() {
        assert_eq!(f16_to_f32(0x3c00), 1.0);
        assert_eq!(f16_to_f32(0xc000), -2.0);
        assert_eq!(f16_to_f32(0x3555), 0.333_251_95);
        assert_eq!(f16_to_f32(0x0001), 2f32.powi(-24));
        assert_eq!(f16_to_f32(0x7c00), f32::INFINITY);
        assert!(f16_to_f32(0x7e00).is_nan());
        assert_eq!(f16_to_f32(0x4b00), 14.0);
    }
}
