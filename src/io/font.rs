//! A 5×7 bitmap font (with two rows for descenders) for the preview's labels: lower-case
//! letters, digits and a little punctuation; upper case is drawn as lower case. Small enough to
//! own instead of a font crate.

/// Glyph rows, `#` set: 5 columns, 7 rows above the baseline and 2 below.
#[rustfmt::skip]
fn glyph(c: char) -> Option<[&'static str; 9]> {
    const NONE: &str = ".....";
    let descending = match c.to_ascii_lowercase() {
        'g' => Some([".....", ".....", ".####", "#...#", "#...#", "#...#", ".####", "....#", ".###."]),
        'j' => Some(["...#.", ".....", "..##.", "...#.", "...#.", "...#.", "...#.", "#..#.", ".##.."]),
        'p' => Some([".....", ".....", "####.", "#...#", "#...#", "#...#", "####.", "#....", "#...."]),
        'q' => Some([".....", ".....", ".####", "#...#", "#...#", "#...#", ".####", "....#", "....#"]),
        'y' => Some([".....", ".....", "#...#", "#...#", "#...#", "#...#", ".####", "....#", ".###."]),
        _ => None,
    };
    descending.or_else(|| {
        let r = upper_glyph(c)?;
        Some([r[0], r[1], r[2], r[3], r[4], r[5], r[6], NONE, NONE])
    })
}

/// Glyphs that stay above the baseline, 7 rows.
#[rustfmt::skip]
fn upper_glyph(c: char) -> Option<[&'static str; 7]> {
    Some(match c.to_ascii_lowercase() {
        'a' => [".....", ".....", ".###.", "....#", ".####", "#...#", ".####"],
        'b' => ["#....", "#....", "#.##.", "##..#", "#...#", "#...#", "####."],
        'c' => [".....", ".....", ".###.", "#....", "#....", "#...#", ".###."],
        'd' => ["....#", "....#", ".##.#", "#..##", "#...#", "#...#", ".####"],
        'e' => [".....", ".....", ".###.", "#...#", "#####", "#....", ".###."],
        'f' => ["..##.", ".#..#", ".#...", "###..", ".#...", ".#...", ".#..."],
        'h' => ["#....", "#....", "#.##.", "##..#", "#...#", "#...#", "#...#"],
        'i' => ["..#..", ".....", ".##..", "..#..", "..#..", "..#..", ".###."],
        'k' => ["#....", "#....", "#..#.", "#.#..", "##...", "#.#..", "#..#."],
        'l' => [".##..", "..#..", "..#..", "..#..", "..#..", "..#..", ".###."],
        'm' => [".....", ".....", "##.#.", "#.#.#", "#.#.#", "#...#", "#...#"],
        'n' => [".....", ".....", "#.##.", "##..#", "#...#", "#...#", "#...#"],
        'o' => [".....", ".....", ".###.", "#...#", "#...#", "#...#", ".###."],
        'r' => [".....", ".....", "#.##.", "##..#", "#....", "#....", "#...."],
        's' => [".....", ".....", ".###.", "#....", ".###.", "....#", "####."],
        't' => [".#...", ".#...", "###..", ".#...", ".#...", ".#..#", "..##."],
        'u' => [".....", ".....", "#...#", "#...#", "#...#", "#..##", ".##.#"],
        'v' => [".....", ".....", "#...#", "#...#", "#...#", ".#.#.", "..#.."],
        'w' => [".....", ".....", "#...#", "#...#", "#.#.#", "#.#.#", ".#.#."],
        'x' => [".....", ".....", "#...#", ".#.#.", "..#..", ".#.#.", "#...#"],
        'z' => [".....", ".....", "#####", "...#.", "..#..", ".#...", "#####"],
        '0' => [".###.", "#...#", "#..##", "#.#.#", "##..#", "#...#", ".###."],
        '1' => ["..#..", ".##..", "..#..", "..#..", "..#..", "..#..", ".###."],
        '2' => [".###.", "#...#", "....#", "...#.", "..#..", ".#...", "#####"],
        '3' => ["#####", "...#.", "..#..", "...#.", "....#", "#...#", ".###."],
        '4' => ["...#.", "..##.", ".#.#.", "#..#.", "#####", "...#.", "...#."],
        '5' => ["#####", "#....", "####.", "....#", "....#", "#...#", ".###."],
        '6' => ["..##.", ".#...", "#....", "####.", "#...#", "#...#", ".###."],
        '7' => ["#####", "....#", "...#.", "..#..", ".#...", ".#...", ".#..."],
        '8' => [".###.", "#...#", "#...#", ".###.", "#...#", "#...#", ".###."],
        '9' => [".###.", "#...#", "#...#", ".####", "....#", "...#.", ".##.."],
        '.' => [".....", ".....", ".....", ".....", ".....", ".##..", ".##.."],
        ',' => [".....", ".....", ".....", ".....", ".##..", "..#..", ".#..."],
        '-' => [".....", ".....", ".....", "#####", ".....", ".....", "....."],
        '+' => [".....", "..#..", "..#..", "#####", "..#..", "..#..", "....."],
        ':' => [".....", ".##..", ".##..", ".....", ".##..", ".##..", "....."],
        '(' => ["...#.", "..#..", ".#...", ".#...", ".#...", "..#..", "...#."],
        ')' => [".#...", "..#..", "...#.", "...#.", "...#.", "..#..", ".#..."],
        '/' => [".....", "....#", "...#.", "..#..", ".#...", "#....", "....."],
        '%' => ["##...", "##..#", "...#.", "..#..", ".#...", "#..##", "...##"],
        '=' => [".....", ".....", "#####", ".....", "#####", ".....", "....."],
        '!' => ["..#..", "..#..", "..#..", "..#..", "..#..", ".....", "..#.."],
        _ => return None,
    })
}

/// Glyph height in font pixels, descenders included.
pub const HEIGHT: usize = 9;
/// Advance per character in font pixels (5 columns and a gap).
pub const ADVANCE: usize = 6;

/// The width `text` takes at `scale`.
pub fn text_width(text: &str, scale: usize) -> usize {
    (text.chars().count() * ADVANCE).saturating_sub(1) * scale
}

/// Draws `text` into an RGB8 canvas with its top-left corner at `(x, y)`; pixels outside the
/// canvas are skipped.
pub fn draw_text(
    canvas: &mut [u8],
    canvas_width: usize,
    (x, y): (usize, usize),
    text: &str,
    scale: usize,
    color: [u8; 3],
) {
    let canvas_height = canvas.len() / (canvas_width * 3).max(1);
    for (i, c) in text.chars().enumerate() {
        let Some(rows) = glyph(c) else { continue };
        for (gy, row) in rows.iter().enumerate() {
            for (gx, bit) in row.bytes().enumerate() {
                if bit != b'#' {
                    continue;
                }
                for dy in 0..scale {
                    for dx in 0..scale {
                        let px = x + (i * ADVANCE + gx) * scale + dx;
                        let py = y + gy * scale + dy;
                        if px < canvas_width && py < canvas_height {
                            let at = (py * canvas_width + px) * 3;
                            canvas[at..at + 3].copy_from_slice(&color);
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_glyph_is_five_by_seven() {
        for c in "abcdefghijklmnopqrstuvwxyz0123456789.,-+:()/%=!".chars() {
            let rows = glyph(c).unwrap_or_else(|| panic!("no glyph for {c:?}"));
            assert!(rows.iter().all(|r| r.len() == 5), "{c:?}");
            assert!(rows.iter().any(|r| r.contains('#')), "{c:?} is blank");
        }
    }

    #[test]
    fn text_is_drawn_inside_its_box_only() {
        let (w, h) = (40, 12);
        let mut canvas = vec![0u8; w * h * 3];
        draw_text(&mut canvas, w, (1, 2), "p1", 1, [255, 255, 255]);
        let lit: Vec<(usize, usize)> = (0..w * h)
            .filter(|i| canvas[i * 3] == 255)
            .map(|i| (i % w, i / w))
            .collect();
        assert!(!lit.is_empty());
        let width = text_width("p1", 1);
        assert!(lit
            .iter()
            .all(|&(x, y)| (1..1 + width).contains(&x) && (2..2 + HEIGHT).contains(&y)));
        // Clipped at the canvas edge without panicking.
        draw_text(&mut canvas, w, (35, 10), "wide text", 2, [1, 2, 3]);
    }
}
