//! Text drawn into the window's frame: a status line (fps, resolution, samples
//! accumulated) in the top-left corner and, on `H`, the keys. A 3×5 pixel font (capitals,
//! digits, punctuation; lower case is drawn as capitals), each font pixel a square of
//! [`SCALE`]², white on the frame darkened behind the text so it reads over any image.

/// Window pixels per font pixel.
pub const SCALE: u32 = 2;
/// Width and height of one character cell in window pixels (a font pixel of space
/// between characters and two between lines).
pub const CELL_W: u32 = 4 * SCALE;
pub const CELL_H: u32 = 7 * SCALE;
/// Blank pixels around a block of text.
pub const MARGIN: u32 = 2 * SCALE;

/// The glyph of `c` in the 3×5 font ([`whitted::sampling::font`]), lower case drawn as
/// capitals; characters the font lacks are a hollow box.
pub fn glyph(c: char) -> [u8; 5] {
    whitted::sampling::font::glyph(c.to_ascii_uppercase()).unwrap_or([7, 5, 5, 5, 7])
}

/// A `0x00RRGGBB` frame to draw into.
pub struct Canvas<'a> {
    pub pixels: &'a mut [u32],
    pub width: u32,
    pub height: u32,
}

impl Canvas<'_> {
    /// Halves the brightness of the rectangle (clipped to the frame).
    fn darken(&mut self, x0: u32, y0: u32, w: u32, h: u32) {
        let (x1, y1) = ((x0 + w).min(self.width), (y0 + h).min(self.height));
        for y in y0.min(y1)..y1 {
            let row = (y * self.width) as usize;
            for p in &mut self.pixels[row + x0.min(x1) as usize..row + x1 as usize] {
                *p = (*p >> 1) & 0x007f_7f7f;
            }
        }
    }

    fn put(&mut self, x: u32, y: u32, c: u32) {
        if x < self.width && y < self.height {
            self.pixels[(y * self.width + x) as usize] = c;
        }
    }

    /// One line of text with its top-left corner at `(x, y)`.
    fn text(&mut self, x: u32, y: u32, s: &str, color: u32) {
        for (k, ch) in s.chars().enumerate() {
            let cx = x + k as u32 * CELL_W;
            if cx >= self.width {
                break;
            }
            for (row, bits) in glyph(ch).iter().enumerate() {
                for col in 0..3 {
                    if bits & (4 >> col) == 0 {
                        continue;
                    }
                    for dy in 0..SCALE {
                        for dx in 0..SCALE {
                            self.put(cx + col * SCALE + dx, y + row as u32 * SCALE + dy, color);
                        }
                    }
                }
            }
        }
    }

    /// Lines of text in a darkened box whose top-left corner is `(x, y)`.
    pub fn block(&mut self, x: u32, y: u32, lines: &[&str]) {
        let cols = lines.iter().map(|l| l.chars().count()).max().unwrap_or(0) as u32;
        if cols == 0 {
            return;
        }
        let w = cols * CELL_W - SCALE + 2 * MARGIN;
        let h = lines.len() as u32 * CELL_H - 2 * SCALE + 2 * MARGIN;
        self.darken(x, y, w, h);
        for (i, line) in lines.iter().enumerate() {
            self.text(
                x + MARGIN,
                y + MARGIN + i as u32 * CELL_H,
                line,
                0x00ff_ffff,
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn glyphs_are_three_columns_and_case_blind() {
        for c in (' '..='~').chain(['·', '°', '—']) {
            assert!(glyph(c).iter().all(|&r| r < 8), "{c:?}");
        }
        assert_eq!(glyph('h'), glyph('H'));
        assert_eq!(glyph('H'), [5, 5, 7, 5, 5]);
        assert_ne!(glyph('0'), glyph('O'));
    }

    #[test]
    fn a_block_darkens_its_box_and_draws_white_glyphs() {
        // 40 × 20 frame of one grey; "H1" at (1, 1).
        let mut px = vec![0x0080_8080u32; 40 * 20];
        let mut c = Canvas {
            pixels: &mut px,
            width: 40,
            height: 20,
        };
        c.block(1, 1, &["H1"]);
        // The box: 2 cells of 8 pixels less the last gap of 2, plus margins of 4 each
        // side: 22 wide; one line of 14 less the line gap of 4, plus margins: 18 high.
        let at = |x: u32, y: u32| px[(y * 40 + x) as usize];
        assert_eq!(at(1, 1), 0x0040_4040, "darkened margin");
        assert_eq!(at(22, 18), 0x0040_4040, "the box's far corner");
        assert_eq!(at(23, 1), 0x0080_8080, "right of the box");
        assert_eq!(at(1, 19), 0x0080_8080, "below the box");
        // H's top-left font pixel is set: window pixels (5..7, 5..7).
        assert_eq!(at(5, 5), 0x00ff_ffff);
        assert_eq!(at(6, 6), 0x00ff_ffff);
        // H's top-middle font pixel is clear.
        assert_eq!(at(7, 5), 0x0040_4040);
        // '1': [2, 6, 2, 2, 7]; its first row's middle pixel at x = 5 + 8 + 2.
        assert_eq!(at(15, 5), 0x00ff_ffff);
        assert_eq!(at(13, 5), 0x0040_4040);
    }

    #[test]
    fn text_is_clipped_at_the_frame() {
        let mut px = vec![0u32; 20 * 8];
        let mut c = Canvas {
            pixels: &mut px,
            width: 20,
            height: 8,
        };
        // Larger than the frame: no panic, only what fits is drawn (the first W's top
        // rows, from (10, 6)).
        c.block(6, 2, &["WWWW", "WWWW"]);
        assert_eq!(px[6 * 20 + 10], 0x00ff_ffff);
        assert!(px.contains(&0x00ff_ffff));
    }
}
