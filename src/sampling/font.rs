//! The 3×5 pixel font of the AOV legends and the viewer's overlay: capitals, digits,
//! punctuation, and a small `e` for numbers such as `1.25e-3`. A glyph is five rows, one
//! byte each, bit 2 the left column.

/// The glyph of `c`, or `None` for a character the font does not have (lower case
/// letters but `e`: callers that want capitals ask for `c.to_ascii_uppercase()`).
pub fn glyph(c: char) -> Option<[u8; 5]> {
    Some(match c {
        'A' => [2, 5, 7, 5, 5],
        'B' => [6, 5, 6, 5, 6],
        'C' => [3, 4, 4, 4, 3],
        'D' => [6, 5, 5, 5, 6],
        'E' => [7, 4, 6, 4, 7],
        'F' => [7, 4, 6, 4, 4],
        'G' => [3, 4, 5, 5, 3],
        'H' => [5, 5, 7, 5, 5],
        'I' => [7, 2, 2, 2, 7],
        'J' => [1, 1, 1, 5, 2],
        'K' => [5, 5, 6, 5, 5],
        'L' => [4, 4, 4, 4, 7],
        'M' => [5, 7, 7, 5, 5],
        'N' => [6, 5, 5, 5, 5],
        'O' => [2, 5, 5, 5, 2],
        'P' => [6, 5, 6, 4, 4],
        'Q' => [2, 5, 5, 6, 3],
        'R' => [6, 5, 6, 5, 5],
        'S' => [3, 4, 2, 1, 6],
        'T' => [7, 2, 2, 2, 2],
        'U' => [5, 5, 5, 5, 7],
        'V' => [5, 5, 5, 5, 2],
        'W' => [5, 5, 7, 7, 5],
        'X' => [5, 5, 2, 5, 5],
        'Y' => [5, 5, 2, 2, 2],
        'Z' => [7, 1, 2, 4, 7],
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 1, 1],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        ' ' => [0; 5],
        '.' => [0, 0, 0, 0, 2],
        ',' => [0, 0, 0, 2, 4],
        ':' => [0, 2, 0, 2, 0],
        ';' => [0, 2, 0, 2, 4],
        '-' | '—' | '–' => [0, 0, 7, 0, 0],
        '+' => [0, 2, 7, 2, 0],
        '/' => [1, 1, 2, 4, 4],
        '(' => [2, 4, 4, 4, 2],
        ')' => [2, 1, 1, 1, 2],
        '[' => [6, 4, 4, 4, 6],
        ']' => [3, 1, 1, 1, 3],
        '%' => [5, 1, 2, 4, 5],
        '=' => [0, 7, 0, 7, 0],
        '<' => [1, 2, 4, 2, 1],
        '>' => [4, 2, 1, 2, 4],
        '?' => [6, 1, 2, 0, 2],
        '\'' => [2, 2, 0, 0, 0],
        '_' => [0, 0, 0, 0, 7],
        '|' => [2, 2, 2, 2, 2],
        '·' => [0, 0, 2, 0, 0],
        '*' => [5, 2, 5, 0, 0],
        '°' => [2, 5, 2, 0, 0],
        'e' => [0, 7, 7, 4, 7],
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn glyphs_are_three_columns() {
        for c in (' '..='~').chain(['·', '°', '—']) {
            assert!(glyph(c).is_none_or(|g| g.iter().all(|&r| r < 8)), "{c:?}");
        }
        assert_eq!(glyph('H'), Some([5, 5, 7, 5, 5]));
        assert_ne!(glyph('0'), glyph('O'));
        // The legends' exponent is a small e, not a capital.
        assert_eq!(glyph('e'), Some([0, 7, 7, 4, 7]));
        assert_eq!(glyph('E'), Some([7, 4, 6, 4, 7]));
        assert_eq!(glyph('h'), None);
    }
}
