//! Reading a texture back to the CPU as 8-bit RGBA, writing PNGs, and comparing images with FLIP.

#[derive(Debug, thiserror::Error)]
pub enum ReadbackError {
    #[error(
        "'{0}' is not a texture the schedule keeps (read back an Imported or Persistent texture)"
    )]
    NoSuchOutput(String),
    #[error(
        "cannot turn a {0:?} texture into a PNG (use rgba8unorm, rgba8unorm-srgb or bgra8unorm)"
    )]
    Format(wgpu::TextureFormat),
    #[error("the readback buffer could not be mapped: {0}")]
    Map(String),
    #[error("cannot write {path}: {message}")]
    Write { path: String, message: String },
    #[error("cannot read {path}: {message}")]
    Read { path: String, message: String },
    #[error("images differ in size: {0}x{1} and {2}x{3}")]
    Size(u32, u32, u32, u32),
}

#[derive(Clone, Debug, PartialEq)]
pub struct RgbaImage {
    pub width: u32,
    pub height: u32,
    /// Rows top to bottom, 4 bytes per pixel.
    pub pixels: Vec<u8>,
}

impl RgbaImage {
    pub fn save_png(&self, path: &std::path::Path) -> Result<(), ReadbackError> {
        image::save_buffer(
            path,
            &self.pixels,
            self.width,
            self.height,
            image::ExtendedColorType::Rgba8,
        )
        .map_err(|e| ReadbackError::Write {
            path: path.display().to_string(),
            message: e.to_string(),
        })
    }

    pub fn load_png(path: &std::path::Path) -> Result<RgbaImage, ReadbackError> {
        let img = image::open(path).map_err(|e| ReadbackError::Read {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        let rgba = img.to_rgba8();
        Ok(RgbaImage {
            width: rgba.width(),
            height: rgba.height(),
            pixels: rgba.into_raw(),
        })
    }

    /// Mean FLIP error against `reference` (0: identical, 1: as different as can be).
    pub fn flip_mean(&self, reference: &RgbaImage) -> Result<f32, ReadbackError> {
        let map = self.flip_map(reference)?;
        Ok(map.iter().sum::<f32>() / map.len().max(1) as f32)
    }

    /// FLIP error per pixel against `reference`, rows top to bottom.
    pub fn flip_map(&self, reference: &RgbaImage) -> Result<Vec<f32>, ReadbackError> {
        Ok(self.flip_error(reference)?.to_vec())
    }

    /// The FLIP error map against `reference` in FLIP's magma colours (black: no error).
    pub fn flip_heatmap(&self, reference: &RgbaImage) -> Result<RgbaImage, ReadbackError> {
        let rgb = self
            .flip_error(reference)?
            .apply_color_lut(&nv_flip::magma_lut())
            .to_vec();
        Ok(RgbaImage {
            width: self.width,
            height: self.height,
            pixels: rgb
                .chunks_exact(3)
                .flat_map(|p| [p[0], p[1], p[2], 255])
                .collect(),
        })
    }

    fn flip_error(&self, reference: &RgbaImage) -> Result<nv_flip::FlipImageFloat, ReadbackError> {
        if (self.width, self.height) != (reference.width, reference.height) {
            return Err(ReadbackError::Size(
                self.width,
                self.height,
                reference.width,
                reference.height,
            ));
        }
        let rgb = |image: &RgbaImage| -> Vec<u8> {
            image
                .pixels
                .chunks_exact(4)
                .flat_map(|p| [p[0], p[1], p[2]])
                .collect()
        };
        let reference_image =
            nv_flip::FlipImageRgb8::with_data(reference.width, reference.height, &rgb(reference));
        let test_image = nv_flip::FlipImageRgb8::with_data(self.width, self.height, &rgb(self));
        Ok(nv_flip::flip(
            reference_image,
            test_image,
            nv_flip::DEFAULT_PIXELS_PER_DEGREE,
        ))
    }
}

/// Copies mip 0, layer 0 of `texture` to the CPU and waits for it.
pub fn read_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
) -> Result<RgbaImage, ReadbackError> {
    let format = texture.format();
    let swap_red_blue = match format {
        wgpu::TextureFormat::Rgba8Unorm | wgpu::TextureFormat::Rgba8UnormSrgb => false,
        wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Bgra8UnormSrgb => true,
        other => return Err(ReadbackError::Format(other)),
    };
    let (width, height) = (texture.width(), texture.height());
    let mut pixels = read_rows(device, queue, texture, 4)?;
    if swap_red_blue {
        pixels.chunks_exact_mut(4).for_each(|p| p.swap(0, 2));
    }
    Ok(RgbaImage {
        width,
        height,
        pixels,
    })
}

/// The texels of mip 0, layer 0 of `texture`, rows packed tightly (`bytes_per_texel` each),
/// copied through a mapped buffer with wgpu's row alignment; waits for the GPU.
pub fn read_rows(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
    bytes_per_texel: u32,
) -> Result<Vec<u8>, ReadbackError> {
    let (width, height) = (texture.width(), texture.height());
    let row = width * bytes_per_texel;
    let padded_row =
        row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: padded_row as u64 * height as u64,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("readback"),
    });
    encoder.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded_row),
                rows_per_image: Some(height),
            },
        },
        wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
    );
    queue.submit([encoder.finish()]);
    let slice = buffer.slice(..);
    let (sender, receiver) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |result| {
        let _ = sender.send(result);
    });
    crate::device::wait_until_idle(device);
    receiver
        .recv()
        .map_err(|e| ReadbackError::Map(e.to_string()))?
        .map_err(|e| ReadbackError::Map(e.to_string()))?;
    let mut rows = Vec::with_capacity((row * height) as usize);
    {
        let bytes = slice
            .get_mapped_range()
            .map_err(|e| ReadbackError::Map(e.to_string()))?;
        for y in 0..height as usize {
            let start = y * padded_row as usize;
            rows.extend_from_slice(&bytes[start..start + row as usize]);
        }
    }
    buffer.unmap();
    Ok(rows)
}
