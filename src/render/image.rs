//! Plain 8-bit RGB image buffer with PNG output and blitting.

/// An 8-bit sRGB image, row-major, 3 bytes per pixel, top row first.
///
/// `rgb.len()` is expected to be `width * height * 3`; methods never panic if
/// it is not, they just skip pixels that fall outside the buffer.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Pixel data, `[r, g, b]` per pixel, row-major from the top-left corner.
    pub rgb: Vec<u8>,
}

impl Image {
    /// Creates a `width` × `height` image filled with `background`.
    pub fn new(width: u32, height: u32, background: [u8; 3]) -> Image {
        let n = width as usize * height as usize;
        let mut rgb = Vec::with_capacity(n * 3);
        for _ in 0..n {
            rgb.extend_from_slice(&background);
        }
        Image { width, height, rgb }
    }

    /// Byte offset of pixel `(x, y)` if it lies inside the image and buffer.
    pub(crate) fn offset(&self, x: u32, y: u32) -> Option<usize> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = (y as usize * self.width as usize + x as usize) * 3;
        (i + 3 <= self.rgb.len()).then_some(i)
    }

    /// Returns the pixel at `(x, y)`, or `None` outside the image.
    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 3]> {
        self.offset(x, y).map(|i| [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]])
    }

    /// Sets the pixel at `(x, y)`; does nothing outside the image.
    pub fn set_pixel(&mut self, x: u32, y: u32, color: [u8; 3]) {
        if let Some(i) = self.offset(x, y) {
            self.rgb[i..i + 3].copy_from_slice(&color);
        }
    }

    /// Fills the rectangle at `(x, y)` of size `w` × `h` (clipped to the image).
    pub fn fill_rect(&mut self, x: u32, y: u32, w: u32, h: u32, color: [u8; 3]) {
        let x1 = x.saturating_add(w).min(self.width);
        let y1 = y.saturating_add(h).min(self.height);
        for yy in y.min(y1)..y1 {
            for xx in x.min(x1)..x1 {
                self.set_pixel(xx, yy, color);
            }
        }
    }

    /// Encodes the image as an 8-bit RGB PNG into `w`.
    pub fn write_png(&self, w: impl std::io::Write) -> Result<(), png::EncodingError> {
        let mut encoder = png::Encoder::new(w, self.width, self.height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header()?;
        writer.write_image_data(&self.rgb)?;
        writer.finish()
    }

    /// Copies `src` into this image with its top-left corner at `(x, y)`,
    /// clipping whatever falls outside.
    pub fn blit(&mut self, src: &Image, x: u32, y: u32) {
        let w = src.width.min(self.width.saturating_sub(x));
        let h = src.height.min(self.height.saturating_sub(y));
        if w == 0 {
            return;
        }
        for row in 0..h {
            let (Some(s), Some(d)) = (src.offset(0, row), self.offset(x, y + row)) else {
                continue;
            };
            let n = (w as usize * 3).min(src.rgb.len() - s).min(self.rgb.len() - d);
            self.rgb[d..d + n].copy_from_slice(&src.rgb[s..s + n]);
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::render::Image;

    #[test]
    fn png_round_trip() {
        let mut img = Image::new(7, 5, [10, 20, 30]);
        img.set_pixel(3, 2, [200, 100, 50]);
        let mut bytes = Vec::new();
        img.write_png(&mut bytes).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");

        let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (7, 5));
        assert_eq!(info.color_type, png::ColorType::Rgb);
        assert_eq!(info.bit_depth, png::BitDepth::Eight);
        let at = |x: usize, y: usize| {
            let i = y * info.line_size + x * 3;
            [buf[i], buf[i + 1], buf[i + 2]]
        };
        assert_eq!(at(3, 2), [200, 100, 50]);
        assert_eq!(at(0, 0), [10, 20, 30]);
        assert_eq!(at(6, 4), [10, 20, 30]);
    }

    #[test]
    fn blit_clips() {
        let mut dst = Image::new(4, 4, [0, 0, 0]);
        let src = Image::new(3, 3, [9, 9, 9]);
        dst.blit(&src, 2, 2);
        assert_eq!(dst.pixel(1, 1), Some([0, 0, 0]));
        assert_eq!(dst.pixel(2, 2), Some([9, 9, 9]));
        assert_eq!(dst.pixel(3, 3), Some([9, 9, 9]));
        dst.blit(&src, 100, 100); // entirely outside: no-op, no panic
        assert_eq!(dst.pixel(1, 1), Some([0, 0, 0]));
    }
}
