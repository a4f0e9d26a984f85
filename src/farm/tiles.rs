//! Cutting an image into `N` tiles that cover it exactly once: a grid of `cols × rows =
//! N` rectangles, the grid whose tiles are closest to square, numbered 1 to N row by row.

use std::fmt;

/// `[x0, x1) × [y0, y1)` in image pixels.
pub type Rect = (u32, u32, u32, u32);

/// Tile `index` (1-based) of `count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TileSpec {
    pub index: u32,
    pub count: u32,
}

impl fmt::Display for TileSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// A tile spec or a tile layout that cannot be: the message, and the column (1-based, in
/// the text given) where the problem is.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct SpecError {
    pub message: String,
    pub column: usize,
}

impl TileSpec {
    /// Parses `I/N` with `1 ≤ I ≤ N`.
    pub fn parse(text: &str) -> Result<TileSpec, SpecError> {
        let err = |column: usize, message: String| SpecError { message, column };
        let Some(slash) = text.find('/') else {
            return Err(err(
                1,
                format!("expected I/N (tile I of N), found `{text}`"),
            ));
        };
        let (i, n) = (&text[..slash], &text[slash + 1..]);
        let index: u32 = i
            .trim()
            .parse()
            .map_err(|_| err(1, format!("`{i}` is not a tile number")))?;
        let count: u32 = n
            .trim()
            .parse()
            .map_err(|_| err(slash + 2, format!("`{n}` is not a tile count")))?;
        if count == 0 {
            return Err(err(slash + 2, "the tile count must be at least 1".into()));
        }
        if index == 0 || index > count {
            return Err(err(
                1,
                format!("tile {index} of {count}: tiles are numbered 1 to {count}"),
            ));
        }
        Ok(TileSpec { index, count })
    }

    /// This tile's rectangle in a `width × height` image.
    pub fn rect(&self, width: u32, height: u32) -> Result<Rect, SpecError> {
        Ok(layout(width, height, self.count)?[self.index as usize - 1])
    }
}

/// The grid `(cols, rows)` that cuts `width × height` into `count` non-empty tiles
/// closest to square.
pub fn grid(width: u32, height: u32, count: u32) -> Result<(u32, u32), SpecError> {
    let mut best: Option<((u32, u32), f64)> = None;
    for cols in 1..=count {
        if !count.is_multiple_of(cols) {
            continue;
        }
        let rows = count / cols;
        if cols > width || rows > height {
            continue;
        }
        let aspect = (width as f64 / cols as f64) / (height as f64 / rows as f64);
        let off = aspect.max(1.0 / aspect);
        if best.is_none_or(|(_, b)| off < b) {
            best = Some(((cols, rows), off));
        }
    }
    best.map(|(g, _)| g).ok_or_else(|| SpecError {
        message: format!(
            "a {width}x{height} image cannot be cut into {count} tiles (no grid of {count} fits)"
        ),
        column: 1,
    })
}

/// The `count` tiles of a `width × height` image, row by row: together they cover every
/// pixel exactly once.
pub fn layout(width: u32, height: u32, count: u32) -> Result<Vec<Rect>, SpecError> {
    let (cols, rows) = grid(width, height, count)?;
    let cut = |len: u32, parts: u32, k: u32| (len as u64 * k as u64 / parts as u64) as u32;
    let mut rects = Vec::with_capacity(count as usize);
    for r in 0..rows {
        for c in 0..cols {
            rects.push((
                cut(width, cols, c),
                cut(height, rows, r),
                cut(width, cols, c + 1),
                cut(height, rows, r + 1),
            ));
        }
    }
    Ok(rects)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse_and_refuse_with_columns() {
        assert_eq!(TileSpec::parse("3/7"), Ok(TileSpec { index: 3, count: 7 }));
        assert_eq!(TileSpec::parse("0/4").unwrap_err().column, 1);
        assert_eq!(TileSpec::parse("5/4").unwrap_err().column, 1);
        assert_eq!(TileSpec::parse("2/x").unwrap_err().column, 3);
        assert_eq!(TileSpec::parse("12/0").unwrap_err().column, 4);
        assert!(TileSpec::parse("3").is_err());
    }

    #[test]
    fn grids_are_closest_to_square() {
        assert_eq!(grid(64, 48, 1), Ok((1, 1)));
        assert_eq!(grid(64, 48, 2), Ok((2, 1)));
        assert_eq!(grid(64, 48, 16), Ok((4, 4)));
        assert_eq!(grid(64, 48, 7), Ok((7, 1)));
        assert_eq!(grid(48, 64, 7), Ok((1, 7)));
        // 12 on a 4:3 image: 4x3 gives square 16x16 tiles.
        assert_eq!(grid(64, 48, 12), Ok((4, 3)));
        assert!(grid(5, 5, 7).is_err());
    }

    #[test]
    fn tiles_cover_every_pixel_exactly_once() {
        for (w, h) in [(64u32, 48u32), (37, 5), (1, 16), (20, 21)] {
            for n in [1u32, 2, 3, 7, 16] {
                let Ok(rects) = layout(w, h, n) else {
                    continue;
                };
                assert_eq!(rects.len(), n as usize);
                let mut hits = vec![0u8; (w * h) as usize];
                for (x0, y0, x1, y1) in rects {
                    assert!(x0 < x1 && y0 < y1, "empty tile in {w}x{h}/{n}");
                    for y in y0..y1 {
                        for x in x0..x1 {
                            hits[(y * w + x) as usize] += 1;
                        }
                    }
                }
                assert!(hits.iter().all(|&k| k == 1), "{w}x{h} in {n}");
            }
        }
        // 37 columns in 7: cuts at ⌊37k/7⌋.
        let r = layout(37, 5, 7).unwrap();
        assert_eq!(r[0], (0, 0, 5, 5));
        assert_eq!(r[1], (5, 0, 10, 5));
        assert_eq!(r[6], (31, 0, 37, 5));
    }
}
