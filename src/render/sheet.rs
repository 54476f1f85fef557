//! Grid layout of labelled preview tiles.

use crate::render::font::{text_width, GLYPH_HEIGHT, GLYPH_WIDTH};
use crate::render::image::Image;

/// Gap between tiles and around the sheet border, in pixels.
const PAD: u32 = 12;
/// Gap between a tile and its label, in pixels.
const LABEL_GAP: u32 = 6;
const BACKGROUND: [u8; 3] = [26, 26, 30];
const LABEL_COLOR: [u8; 3] = [225, 225, 225];
const TITLE_COLOR: [u8; 3] = [255, 255, 255];

/// Lay out labelled tiles in a grid (cols columns), label under each tile, optional title on top.
///
/// Every cell is as large as the largest tile; smaller tiles are centred in
/// their cell. Labels are centred under their tile and shortened with `..`
/// if they do not fit the cell. An empty `title` takes no space; `cols` of 0
/// is treated as 1.
pub fn contact_sheet(tiles: &[(String, Image)], cols: usize, title: &str) -> Image {
    let cols = cols.max(1).min(tiles.len().max(1));
    let rows = tiles.len().div_ceil(cols);
    let cell_w = tiles.iter().map(|(_, t)| t.width).max().unwrap_or(0);
    let cell_h = tiles.iter().map(|(_, t)| t.height).max().unwrap_or(0);

    let label_scale = if cell_w >= 160 { 2 } else { 1 };
    let has_labels = tiles.iter().any(|(l, _)| !l.trim().is_empty());
    let label_h = if has_labels { LABEL_GAP + GLYPH_HEIGHT * label_scale } else { 0 };

    let width = (cols as u32).saturating_mul(cell_w.saturating_add(PAD)).saturating_add(PAD);
    let title = title.replace('\n', " ");
    let title_scale = (1..=3u32).rev().find(|&s| text_width(&title, s) + 2 * PAD <= width).unwrap_or(1);
    let title_h = if title.is_empty() { 0 } else { GLYPH_HEIGHT * title_scale + PAD };
    let width = if title.is_empty() { width } else { width.max(text_width(&title, 1) + 2 * PAD) };
    let height = (PAD + title_h)
        .saturating_add((rows as u32).saturating_mul(cell_h.saturating_add(label_h).saturating_add(PAD)));

    let mut sheet = Image::new(width, height, BACKGROUND);
    if !title.is_empty() {
        let tx = (width.saturating_sub(text_width(&title, title_scale))) / 2;
        sheet.draw_text(tx, PAD, title_scale, TITLE_COLOR, &title);
    }
    let grid_w = (cols as u32) * (cell_w + PAD) + PAD;
    let grid_x = (width - grid_w.min(width)) / 2;
    for (i, (label, tile)) in tiles.iter().enumerate() {
        let (c, r) = ((i % cols) as u32, (i / cols) as u32);
        let cell_x = grid_x + PAD + c * (cell_w + PAD);
        let cell_y = PAD + title_h + r * (cell_h + label_h + PAD);
        sheet.blit(tile, cell_x + (cell_w - tile.width) / 2, cell_y + (cell_h - tile.height) / 2);
        if has_labels {
            let text = fit_label(label, cell_w, label_scale);
            let lx = cell_x + (cell_w.saturating_sub(text_width(&text, label_scale))) / 2;
            sheet.draw_text(lx, cell_y + cell_h + LABEL_GAP, label_scale, LABEL_COLOR, &text);
        }
    }
    sheet
}

/// Shortens `label` (single line) so it fits in `max_w` pixels at `scale`.
fn fit_label(label: &str, max_w: u32, scale: u32) -> String {
    let label = label.replace('\n', " ");
    if text_width(&label, scale) <= max_w {
        return label;
    }
    let mut out: String = label.chars().collect();
    while !out.is_empty() && text_width(&format!("{out}.."), scale) > max_w {
        out.pop();
    }
    if out.is_empty() && GLYPH_WIDTH * scale > max_w {
        return String::new();
    }
    out + ".."
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Bounding box (x0, y0, x1, y1) inclusive of all pixels equal to `c`.
    fn find(img: &Image, c: [u8; 3]) -> Option<(u32, u32, u32, u32)> {
        let mut bb: Option<(u32, u32, u32, u32)> = None;
        for y in 0..img.height {
            for x in 0..img.width {
                if img.pixel(x, y) == Some(c) {
                    bb = Some(match bb {
                        None => (x, y, x, y),
                        Some((a, b, cc, d)) => (a.min(x), b.min(y), cc.max(x), d.max(y)),
                    });
                }
            }
        }
        bb
    }

    #[test]
    fn six_tiles_three_columns() {
        let (tw, th) = (100u32, 80u32);
        let colors: Vec<[u8; 3]> = (0..6).map(|i| [200, 40 * i as u8, 7]).collect();
        let tiles: Vec<(String, Image)> =
            colors.iter().enumerate().map(|(i, &c)| (format!("tile {i}"), Image::new(tw, th, c))).collect();
        let sheet = contact_sheet(&tiles, 3, "Title");
        assert_eq!(sheet.rgb.len(), (sheet.width * sheet.height * 3) as usize);
        // 3 tiles side by side and 2 rows (+ labels + title) must fit, with
        // only modest padding around them.
        assert!(sheet.width >= 3 * tw && sheet.width <= 3 * tw + 100, "width {}", sheet.width);
        assert!(sheet.height >= 2 * th + 2 * 7 + 7 && sheet.height <= 2 * th + 150, "height {}", sheet.height);

        // Every tile appears once, unscaled, in row-major 3×2 order.
        let boxes: Vec<_> = colors.iter().map(|&c| find(&sheet, c).expect("tile missing")).collect();
        for &(x0, y0, x1, y1) in &boxes {
            assert_eq!((x1 - x0 + 1, y1 - y0 + 1), (tw, th));
        }
        for r in 0..2 {
            let row = &boxes[r * 3..r * 3 + 3];
            assert!(row.iter().all(|b| b.1 == row[0].1), "row {r} not aligned");
            assert!(row[0].2 < row[1].0 && row[1].2 < row[2].0, "row {r} overlaps");
        }
        assert!(boxes[3].1 > boxes[0].3 + 7, "no room for the first row's labels");
        assert_eq!(boxes[3].0, boxes[0].0);
        // Labels are drawn under each tile.
        for &(x0, _, x1, y1) in &boxes {
            let mut found = false;
            for y in y1 + 1..(y1 + 1 + LABEL_GAP + GLYPH_HEIGHT).min(sheet.height) {
                for x in x0..=x1 {
                    found |= sheet.pixel(x, y) == Some(LABEL_COLOR);
                }
            }
            assert!(found, "label missing under tile at x={x0}");
        }
        // Title pixels above the first row.
        assert!(find(&sheet, TITLE_COLOR).is_some_and(|b| b.3 < boxes[0].1));
    }

    #[test]
    fn degenerate_sheets() {
        let s = contact_sheet(&[], 0, "");
        assert_eq!(s.rgb.len(), (s.width * s.height * 3) as usize);
        let s = contact_sheet(&[("a very long label that will not fit".into(), Image::new(20, 10, [1, 1, 1]))], 4, "t");
        assert!(s.width >= 20 && s.height >= 10);
        assert_eq!(fit_label("abcdef", 6 * 4 + 5, 1), "abc..");
    }
}
