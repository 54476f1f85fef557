//! Built-in 5×7 bitmap font (plus one descender row) for ASCII 32–126 and `°`.
//!
//! The glyphs were drawn by hand for this module. Each glyph is 8 rows of 5
//! bits (bit 4 is the leftmost column); rows 0–6 hold capitals and digits,
//! row 7 is only used by descenders (`g j p q y , ;`) and `_`.

use crate::render::image::Image;

/// Width of a glyph in font pixels (before scaling).
pub const GLYPH_WIDTH: u32 = 5;
/// Height of a glyph cell in font pixels, including the descender row.
pub const GLYPH_HEIGHT: u32 = 8;
/// Horizontal advance per character in font pixels (glyph plus 1 px gap).
pub const ADVANCE: u32 = 6;
/// Vertical advance per text line (`'\n'`) in font pixels.
pub const LINE_HEIGHT: u32 = 10;

/// Glyphs for ASCII 32 (space) to 126 (`~`), in order.
#[rustfmt::skip]
const ASCII: [[u8; 8]; 95] = [
    [0, 0, 0, 0, 0, 0, 0, 0],                                    // ' '
    [0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0, 0b00100, 0], // !
    [0b01010, 0b01010, 0b01010, 0, 0, 0, 0, 0],                    // "
    [0b01010, 0b01010, 0b11111, 0b01010, 0b11111, 0b01010, 0b01010, 0], // #
    [0b00100, 0b01111, 0b10100, 0b01110, 0b00101, 0b11110, 0b00100, 0], // $
    [0b11000, 0b11001, 0b00010, 0b00100, 0b01000, 0b10011, 0b00011, 0], // %
    [0b01100, 0b10010, 0b10100, 0b01000, 0b10101, 0b10010, 0b01101, 0], // &
    [0b00100, 0b00100, 0b01000, 0, 0, 0, 0, 0],                    // '
    [0b00010, 0b00100, 0b01000, 0b01000, 0b01000, 0b00100, 0b00010, 0], // (
    [0b01000, 0b00100, 0b00010, 0b00010, 0b00010, 0b00100, 0b01000, 0], // )
    [0, 0b00100, 0b10101, 0b01110, 0b10101, 0b00100, 0, 0],        // *
    [0, 0b00100, 0b00100, 0b11111, 0b00100, 0b00100, 0, 0],        // +
    [0, 0, 0, 0, 0, 0b01100, 0b00100, 0b01000],                    // ,
    [0, 0, 0, 0b11111, 0, 0, 0, 0],                                // -
    [0, 0, 0, 0, 0, 0b01100, 0b01100, 0],                          // .
    [0, 0b00001, 0b00010, 0b00100, 0b01000, 0b10000, 0, 0],        // /
    [0b01110, 0b10001, 0b10011, 0b10101, 0b11001, 0b10001, 0b01110, 0], // 0
    [0b00100, 0b01100, 0b00100, 0b00100, 0b00100, 0b00100, 0b01110, 0], // 1
    [0b01110, 0b10001, 0b00001, 0b00010, 0b00100, 0b01000, 0b11111, 0], // 2
    [0b11111, 0b00010, 0b00100, 0b00010, 0b00001, 0b10001, 0b01110, 0], // 3
    [0b00010, 0b00110, 0b01010, 0b10010, 0b11111, 0b00010, 0b00010, 0], // 4
    [0b11111, 0b10000, 0b11110, 0b00001, 0b00001, 0b10001, 0b01110, 0], // 5
    [0b00110, 0b01000, 0b10000, 0b11110, 0b10001, 0b10001, 0b01110, 0], // 6
    [0b11111, 0b00001, 0b00010, 0b00100, 0b01000, 0b01000, 0b01000, 0], // 7
    [0b01110, 0b10001, 0b10001, 0b01110, 0b10001, 0b10001, 0b01110, 0], // 8
    [0b01110, 0b10001, 0b10001, 0b01111, 0b00001, 0b00010, 0b01100, 0], // 9
    [0, 0b01100, 0b01100, 0, 0b01100, 0b01100, 0, 0],              // :
    [0, 0b01100, 0b01100, 0, 0b01100, 0b00100, 0b01000, 0],        // ;
    [0b00010, 0b00100, 0b01000, 0b10000, 0b01000, 0b00100, 0b00010, 0], // <
    [0, 0, 0b11111, 0, 0b11111, 0, 0, 0],                          // =
    [0b01000, 0b00100, 0b00010, 0b00001, 0b00010, 0b00100, 0b01000, 0], // >
    [0b01110, 0b10001, 0b00001, 0b00010, 0b00100, 0, 0b00100, 0],  // ?
    [0b01110, 0b10001, 0b00001, 0b01101, 0b10101, 0b10101, 0b01110, 0], // @
    [0b01110, 0b10001, 0b10001, 0b11111, 0b10001, 0b10001, 0b10001, 0], // A
    [0b11110, 0b10001, 0b10001, 0b11110, 0b10001, 0b10001, 0b11110, 0], // B
    [0b01110, 0b10001, 0b10000, 0b10000, 0b10000, 0b10001, 0b01110, 0], // C
    [0b11100, 0b10010, 0b10001, 0b10001, 0b10001, 0b10010, 0b11100, 0], // D
    [0b11111, 0b10000, 0b10000, 0b11110, 0b10000, 0b10000, 0b11111, 0], // E
    [0b11111, 0b10000, 0b10000, 0b11110, 0b10000, 0b10000, 0b10000, 0], // F
    [0b01110, 0b10001, 0b10000, 0b10111, 0b10001, 0b10001, 0b01111, 0], // G
    [0b10001, 0b10001, 0b10001, 0b11111, 0b10001, 0b10001, 0b10001, 0], // H
    [0b01110, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b01110, 0], // I
    [0b00111, 0b00010, 0b00010, 0b00010, 0b00010, 0b10010, 0b01100, 0], // J
    [0b10001, 0b10010, 0b10100, 0b11000, 0b10100, 0b10010, 0b10001, 0], // K
    [0b10000, 0b10000, 0b10000, 0b10000, 0b10000, 0b10000, 0b11111, 0], // L
    [0b10001, 0b11011, 0b10101, 0b10101, 0b10001, 0b10001, 0b10001, 0], // M
    [0b10001, 0b10001, 0b11001, 0b10101, 0b10011, 0b10001, 0b10001, 0], // N
    [0b01110, 0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b01110, 0], // O
    [0b11110, 0b10001, 0b10001, 0b11110, 0b10000, 0b10000, 0b10000, 0], // P
    [0b01110, 0b10001, 0b10001, 0b10001, 0b10101, 0b10010, 0b01101, 0], // Q
    [0b11110, 0b10001, 0b10001, 0b11110, 0b10100, 0b10010, 0b10001, 0], // R
    [0b01111, 0b10000, 0b10000, 0b01110, 0b00001, 0b00001, 0b11110, 0], // S
    [0b11111, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0], // T
    [0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b01110, 0], // U
    [0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b01010, 0b00100, 0], // V
    [0b10001, 0b10001, 0b10001, 0b10101, 0b10101, 0b10101, 0b01010, 0], // W
    [0b10001, 0b10001, 0b01010, 0b00100, 0b01010, 0b10001, 0b10001, 0], // X
    [0b10001, 0b10001, 0b01010, 0b00100, 0b00100, 0b00100, 0b00100, 0], // Y
    [0b11111, 0b00001, 0b00010, 0b00100, 0b01000, 0b10000, 0b11111, 0], // Z
    [0b01110, 0b01000, 0b01000, 0b01000, 0b01000, 0b01000, 0b01110, 0], // [
    [0, 0b10000, 0b01000, 0b00100, 0b00010, 0b00001, 0, 0],        // \
    [0b01110, 0b00010, 0b00010, 0b00010, 0b00010, 0b00010, 0b01110, 0], // ]
    [0b00100, 0b01010, 0b10001, 0, 0, 0, 0, 0],                    // ^
    [0, 0, 0, 0, 0, 0, 0, 0b11111],                                // _
    [0b01000, 0b00100, 0b00010, 0, 0, 0, 0, 0],                    // `
    [0, 0, 0b01110, 0b00001, 0b01111, 0b10001, 0b01111, 0],        // a
    [0b10000, 0b10000, 0b10110, 0b11001, 0b10001, 0b10001, 0b11110, 0], // b
    [0, 0, 0b01110, 0b10000, 0b10000, 0b10001, 0b01110, 0],        // c
    [0b00001, 0b00001, 0b01101, 0b10011, 0b10001, 0b10001, 0b01111, 0], // d
    [0, 0, 0b01110, 0b10001, 0b11111, 0b10000, 0b01110, 0],        // e
    [0b00110, 0b01001, 0b01000, 0b11100, 0b01000, 0b01000, 0b01000, 0], // f
    [0, 0, 0b01111, 0b10001, 0b10001, 0b01111, 0b00001, 0b01110],  // g
    [0b10000, 0b10000, 0b10110, 0b11001, 0b10001, 0b10001, 0b10001, 0], // h
    [0b00100, 0, 0b01100, 0b00100, 0b00100, 0b00100, 0b01110, 0],  // i
    [0b00010, 0, 0b00110, 0b00010, 0b00010, 0b00010, 0b10010, 0b01100], // j
    [0b10000, 0b10000, 0b10010, 0b10100, 0b11000, 0b10100, 0b10010, 0], // k
    [0b01100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b01110, 0], // l
    [0, 0, 0b11010, 0b10101, 0b10101, 0b10101, 0b10101, 0],        // m
    [0, 0, 0b10110, 0b11001, 0b10001, 0b10001, 0b10001, 0],        // n
    [0, 0, 0b01110, 0b10001, 0b10001, 0b10001, 0b01110, 0],        // o
    [0, 0, 0b11110, 0b10001, 0b10001, 0b11110, 0b10000, 0b10000],  // p
    [0, 0, 0b01111, 0b10001, 0b10001, 0b01111, 0b00001, 0b00001],  // q
    [0, 0, 0b10110, 0b11001, 0b10000, 0b10000, 0b10000, 0],        // r
    [0, 0, 0b01111, 0b10000, 0b01110, 0b00001, 0b11110, 0],        // s
    [0b01000, 0b01000, 0b11100, 0b01000, 0b01000, 0b01001, 0b00110, 0], // t
    [0, 0, 0b10001, 0b10001, 0b10001, 0b10011, 0b01101, 0],        // u
    [0, 0, 0b10001, 0b10001, 0b10001, 0b01010, 0b00100, 0],        // v
    [0, 0, 0b10001, 0b10001, 0b10101, 0b10101, 0b01010, 0],        // w
    [0, 0, 0b10001, 0b01010, 0b00100, 0b01010, 0b10001, 0],        // x
    [0, 0, 0b10001, 0b10001, 0b10001, 0b01111, 0b00001, 0b01110],  // y
    [0, 0, 0b11111, 0b00010, 0b00100, 0b01000, 0b11111, 0],        // z
    [0b00010, 0b00100, 0b00100, 0b01000, 0b00100, 0b00100, 0b00010, 0], // {
    [0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0], // |
    [0b01000, 0b00100, 0b00100, 0b00010, 0b00100, 0b00100, 0b01000, 0], // }
    [0, 0, 0b01000, 0b10101, 0b00010, 0, 0, 0],                    // ~
];

/// Degree sign `°`.
const DEGREE: [u8; 8] = [0b01100, 0b10010, 0b10010, 0b01100, 0, 0, 0, 0];

/// Shown for characters the font does not cover: a hollow box.
const UNKNOWN: [u8; 8] = [0b11111, 0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b11111, 0];

/// Bitmap of `c`, falling back to a hollow box for unsupported characters.
fn glyph(c: char) -> &'static [u8; 8] {
    match c {
        ' '..='~' => &ASCII[c as usize - 32],
        '°' => &DEGREE,
        _ => &UNKNOWN,
    }
}

/// Width in pixels of the widest line of `text` drawn at `scale`
/// (trailing inter-character gap excluded).
pub fn text_width(text: &str, scale: u32) -> u32 {
    let scale = scale.max(1);
    text.split('\n')
        .map(|line| {
            let n = line.chars().count() as u32;
            (n.saturating_mul(ADVANCE).saturating_sub(ADVANCE - GLYPH_WIDTH)).saturating_mul(scale)
        })
        .max()
        .unwrap_or(0)
}

impl Image {
    /// Draws `text` with the built-in bitmap font, top-left corner at `(x, y)`.
    ///
    /// Each font pixel becomes a `scale` × `scale` block (`scale` 0 is treated
    /// as 1). `'\n'` starts a new line; characters outside ASCII 32–126 and
    /// `°` are drawn as a hollow box. Text is clipped at the image border.
    pub fn draw_text(&mut self, x: u32, y: u32, scale: u32, color: [u8; 3], text: &str) {
        let s = u64::from(scale.max(1));
        let (mut cx, mut cy) = (u64::from(x), u64::from(y));
        for c in text.chars() {
            if c == '\n' {
                cx = u64::from(x);
                cy += u64::from(LINE_HEIGHT) * s;
                continue;
            }
            if cx >= u64::from(self.width) || cy >= u64::from(self.height) {
                cx += u64::from(ADVANCE) * s;
                continue;
            }
            for (row, bits) in glyph(c).iter().enumerate() {
                for col in 0..GLYPH_WIDTH {
                    if bits & (0b10000 >> col) != 0 {
                        let px = cx + u64::from(col) * s;
                        let py = cy + row as u64 * s;
                        if px < u64::from(self.width) && py < u64::from(self.height) {
                            self.fill_rect(px as u32, py as u32, s as u32, s as u32, color);
                        }
                    }
                }
            }
            cx += u64::from(ADVANCE) * s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_printable_glyphs_defined_and_fit() {
        for c in '!'..='~' {
            let g = glyph(c);
            assert!(g.iter().any(|&r| r != 0), "glyph {c:?} is empty");
            assert!(g.iter().all(|&r| r < 32), "glyph {c:?} wider than 5");
        }
        assert!(glyph(' ').iter().all(|&r| r == 0));
        // Spot-check a few glyph identities that must differ.
        assert_ne!(glyph('O'), glyph('0'));
        assert_ne!(glyph('l'), glyph('1'));
        assert_ne!(glyph('°'), glyph('o'));
    }

    #[test]
    fn draw_text_marks_expected_pixels() {
        let mut img = Image::new(40, 20, [0, 0, 0]);
        // 'L' at scale 2: the left column is set on all 7 rows, the bottom row
        // is set across all 5 columns, the top-right is empty.
        img.draw_text(1, 1, 2, [255, 255, 255], "L");
        assert_eq!(img.pixel(1, 1), Some([255, 255, 255]));
        assert_eq!(img.pixel(2, 14), Some([255, 255, 255]));
        assert_eq!(img.pixel(10, 13), Some([255, 255, 255]));
        assert_eq!(img.pixel(10, 1), Some([0, 0, 0]));
        assert_eq!(text_width("L", 2), 10);
        assert_eq!(text_width("ab\nabc", 1), 17);
        // Off-image text must not panic.
        img.draw_text(39, 19, 5, [1, 2, 3], "offscreen ° ∑");
        img.draw_text(u32::MAX, u32::MAX, u32::MAX, [1, 2, 3], "x\ny");
    }
}
