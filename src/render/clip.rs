//! Clip previews: an animated PNG (APNG, one frame every 1/fps seconds, played at
//! the clip's real speed) and a strip of frames labelled with their times.

use crate::render::image::Image;
use crate::render::sheet::contact_sheet;

/// The frame times of a clip of `duration` seconds at `fps`: 0, 1/fps, …, and the
/// last frame at the end.
pub fn frame_times(duration: f64, fps: u32) -> Vec<f64> {
    let n = (duration * fps as f64).ceil().max(0.0) as usize;
    let mut t: Vec<f64> = (0..n).map(|i| i as f64 / fps as f64).collect();
    t.push(duration);
    t
}

/// Times of a strip of `count` frames from 0 to `duration`.
pub fn strip_times(duration: f64, count: usize) -> Vec<f64> {
    let count = count.max(2);
    (0..count).map(|i| duration * i as f64 / (count - 1) as f64).collect()
}

/// Writes `frames` (equal sizes) as an APNG that loops forever, each frame shown
/// for its time up to the next (`times`, seconds; the last frame for 1/fps).
pub fn write_apng(frames: &[Image], times: &[f64], fps: u32, w: impl std::io::Write) -> Result<(), png::EncodingError> {
    let (width, height) = frames.first().map_or((1, 1), |f| (f.width, f.height));
    let mut enc = png::Encoder::new(w, width, height);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Best);
    enc.set_animated(frames.len().max(1) as u32, 0)?;
    let mut writer = enc.write_header()?;
    for (i, f) in frames.iter().enumerate() {
        let shown = times.get(i + 1).map_or(1.0 / fps as f64, |next| next - times[i]);
        // Delay as a fraction over 1000 (milliseconds), at least 1 ms.
        writer.set_frame_delay(((shown * 1000.0).round() as u16).max(1), 1000)?;
        writer.write_image_data(&f.rgb)?;
    }
    writer.finish()
}

/// A strip: the frames side by side, each labelled with its time.
pub fn strip(frames: &[Image], times: &[f64], title: &str) -> Image {
    let tiles: Vec<(String, Image)> = frames.iter().zip(times).map(|(f, t)| (format!("{t:.2} s"), f.clone())).collect();
    contact_sheet(&tiles, tiles.len(), title)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_times_cover_the_clip_at_the_rate() {
        let t = frame_times(1.8, 10);
        assert_eq!(t.len(), 19);
        assert!((t[1] - 0.1).abs() < 1e-12 && *t.last().unwrap() == 1.8);
        assert_eq!(strip_times(2.0, 5), vec![0.0, 0.5, 1.0, 1.5, 2.0]);
    }

    /// An APNG read back by the png crate's decoder: frame count, size, delays that
    /// add up to the clip's length, and the frames' pixels.
    #[test]
    fn apng_round_trip() {
        let frames: Vec<Image> = (0..4).map(|i| Image::new(8, 6, [10 * i as u8, 50, 90])).collect();
        let times = frame_times(0.35, 10);
        assert_eq!(times.len(), 5);
        let mut bytes = Vec::new();
        write_apng(&frames, &times[..4], 10, &mut bytes).unwrap();
        let mut dec = png::Decoder::new(bytes.as_slice()).read_info().unwrap();
        let info = dec.info();
        let actl = info.animation_control.expect("acTL chunk");
        assert_eq!((actl.num_frames, actl.num_plays, info.width, info.height), (4, 0, 8, 6));
        let mut buf = vec![0; dec.output_buffer_size()];
        let mut total = 0.0;
        for f in &frames {
            dec.next_frame(&mut buf).unwrap();
            let fc = dec.info().frame_control.expect("fcTL chunk");
            total += fc.delay_num as f64 / fc.delay_den as f64;
            assert_eq!(&buf[..f.rgb.len()], f.rgb.as_slice());
        }
        assert!((total - 0.4).abs() < 1e-9, "delays add up to {total}");
    }
}
