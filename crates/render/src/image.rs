//! [`Image`]: an RGBA8 pixel buffer, its PNG encoding and side-by-side composition.

use std::io::Write;

use crate::Error;

/// An sRGB image with straight (not premultiplied) 8-bit alpha, rows top to bottom.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Image {
    width: u32,
    height: u32,
    rgba: Vec<u8>,
}

impl Image {
    /// A `width x height` image filled with `color`.
    pub fn filled(width: u32, height: u32, color: [u8; 4]) -> Self {
        let n = width as usize * height as usize;
        Self { width, height, rgba: color.repeat(n) }
    }

    /// Wraps a buffer of `4 * width * height` bytes, or `None` when the length does not match.
    pub fn from_rgba(width: u32, height: u32, rgba: Vec<u8>) -> Option<Self> {
        (rgba.len() == 4 * width as usize * height as usize).then_some(Self { width, height, rgba })
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The pixels, 4 bytes each, row-major from the top-left corner.
    pub fn rgba(&self) -> &[u8] {
        &self.rgba
    }

    /// Gives the pixel buffer back.
    pub fn into_rgba(self) -> Vec<u8> {
        self.rgba
    }

    /// The pixel at column `x`, row `y` (row 0 at the top), or `None` outside the image.
    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 4]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = 4 * (y as usize * self.width as usize + x as usize);
        let p = self.rgba.get(i..i + 4)?;
        Some([p[0], p[1], p[2], p[3]])
    }

    /// Encodes the image as an 8-bit RGBA PNG tagged sRGB. The bytes depend only on the pixels.
    ///
    /// # Errors
    /// [`Error::Png`] when the writer fails or the image is empty (PNG has no 0-pixel images).
    pub fn write_png(&self, w: impl Write) -> Result<(), Error> {
        let mut encoder = png::Encoder::new(w, self.width, self.height);
        encoder.set_color(png::ColorType::Rgba);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        // Previews are mostly flat colour; `Fast` compresses them well at a fraction of the
        // time of `Balanced` (an 800x800 render encodes in a few milliseconds).
        encoder.set_compression(png::Compression::Fast);
        let mut writer = encoder.write_header()?;
        writer.write_image_data(&self.rgba)?;
        writer.finish()?;
        Ok(())
    }

    /// The images left to right with `gap` pixels between them, vertically centred on a canvas
    /// as tall as the tallest, the rest filled with `background`.
    pub fn side_by_side(images: &[Image], gap: u32, background: [u8; 4]) -> Image {
        let height = images.iter().map(|im| im.height).max().unwrap_or(0);
        let width = images.iter().map(|im| im.width).sum::<u32>()
            + gap.saturating_mul(images.len().saturating_sub(1) as u32);
        let mut out = Image::filled(width, height, background);
        let stride = 4 * width as usize;
        let mut x0 = 0usize;
        for im in images {
            let y0 = ((height - im.height) / 2) as usize;
            let row_bytes = 4 * im.width as usize;
            for (y, row) in im.rgba.chunks_exact(row_bytes.max(1)).enumerate() {
                let start = (y0 + y) * stride + 4 * x0;
                out.rgba[start..start + row_bytes].copy_from_slice(row);
            }
            x0 += im.width as usize + gap as usize;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn side_by_side_places_each_image() {
        let a = Image::filled(2, 3, [1, 1, 1, 255]);
        let b = Image::filled(3, 1, [2, 2, 2, 255]);
        let c = Image::side_by_side(&[a, b], 1, [0, 0, 0, 0]);
        assert_eq!((c.width(), c.height()), (6, 3));
        assert_eq!(c.pixel(1, 2), Some([1, 1, 1, 255]));
        assert_eq!(c.pixel(2, 1), Some([0, 0, 0, 0]));
        assert_eq!(c.pixel(3, 0), Some([0, 0, 0, 0]));
        assert_eq!(c.pixel(3, 1), Some([2, 2, 2, 255]));
        assert_eq!(c.pixel(6, 0), None);
        assert_eq!(Image::side_by_side(&[], 4, [0; 4]).rgba().len(), 0);
    }

    #[test]
    fn empty_image_is_an_error_not_a_panic() {
        let mut out = Vec::new();
        assert!(Image::filled(0, 0, [0; 4]).write_png(&mut out).is_err());
    }
}
