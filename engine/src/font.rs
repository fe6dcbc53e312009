//! A built-in 5×7 bitmap font for titles and credits, drawn with exact
//! box-filter coverage (anti-aliased at any size) and a soft drop shadow.
//! Lower case is shown as upper case; unknown characters as `?`.

use crate::color::{pack, unpack};

/// Glyph cells: 5 columns of ink and 1 of spacing, 7 rows.
pub const GLYPH_W: u32 = 5;
pub const GLYPH_H: u32 = 7;
pub const ADVANCE: u32 = GLYPH_W + 1;

/// The glyphs as pictures, `#` for ink; compiled to bit rows at build time.
const ART: &[(u8, [&str; 7])] = &[
    (b'A', [".###.", "#...#", "#...#", "#####", "#...#", "#...#", "#...#"]),
    (b'B', ["####.", "#...#", "#...#", "####.", "#...#", "#...#", "####."]),
    (b'C', [".###.", "#...#", "#....", "#....", "#....", "#...#", ".###."]),
    (b'D', ["####.", "#...#", "#...#", "#...#", "#...#", "#...#", "####."]),
    (b'E', ["#####", "#....", "#....", "####.", "#....", "#....", "#####"]),
    (b'F', ["#####", "#....", "#....", "####.", "#....", "#....", "#...."]),
    (b'G', [".###.", "#...#", "#....", "#.###", "#...#", "#...#", ".####"]),
    (b'H', ["#...#", "#...#", "#...#", "#####", "#...#", "#...#", "#...#"]),
    (b'I', [".###.", "..#..", "..#..", "..#..", "..#..", "..#..", ".###."]),
    (b'J', ["..###", "...#.", "...#.", "...#.", "...#.", "#..#.", ".##.."]),
    (b'K', ["#...#", "#..#.", "#.#..", "##...", "#.#..", "#..#.", "#...#"]),
    (b'L', ["#....", "#....", "#....", "#....", "#....", "#....", "#####"]),
    (b'M', ["#...#", "##.##", "#.#.#", "#.#.#", "#...#", "#...#", "#...#"]),
    (b'N', ["#...#", "#...#", "##..#", "#.#.#", "#..##", "#...#", "#...#"]),
    (b'O', [".###.", "#...#", "#...#", "#...#", "#...#", "#...#", ".###."]),
    (b'P', ["####.", "#...#", "#...#", "####.", "#....", "#....", "#...."]),
    (b'Q', [".###.", "#...#", "#...#", "#...#", "#.#.#", "#..#.", ".##.#"]),
    (b'R', ["####.", "#...#", "#...#", "####.", "#.#..", "#..#.", "#...#"]),
    (b'S', [".####", "#....", "#....", ".###.", "....#", "....#", "####."]),
    (b'T', ["#####", "..#..", "..#..", "..#..", "..#..", "..#..", "..#.."]),
    (b'U', ["#...#", "#...#", "#...#", "#...#", "#...#", "#...#", ".###."]),
    (b'V', ["#...#", "#...#", "#...#", "#...#", "#...#", ".#.#.", "..#.."]),
    (b'W', ["#...#", "#...#", "#...#", "#.#.#", "#.#.#", "#.#.#", ".#.#."]),
    (b'X', ["#...#", "#...#", ".#.#.", "..#..", ".#.#.", "#...#", "#...#"]),
    (b'Y', ["#...#", "#...#", ".#.#.", "..#..", "..#..", "..#..", "..#.."]),
    (b'Z', ["#####", "....#", "...#.", "..#..", ".#...", "#....", "#####"]),
    (b'0', [".###.", "#...#", "#..##", "#.#.#", "##..#", "#...#", ".###."]),
    (b'1', ["..#..", ".##..", "..#..", "..#..", "..#..", "..#..", ".###."]),
    (b'2', [".###.", "#...#", "....#", "...#.", "..#..", ".#...", "#####"]),
    (b'3', ["####.", "....#", "....#", ".###.", "....#", "....#", "####."]),
    (b'4', ["...#.", "..##.", ".#.#.", "#..#.", "#####", "...#.", "...#."]),
    (b'5', ["#####", "#....", "####.", "....#", "....#", "#...#", ".###."]),
    (b'6', ["..##.", ".#...", "#....", "####.", "#...#", "#...#", ".###."]),
    (b'7', ["#####", "....#", "...#.", "..#..", ".#...", ".#...", ".#..."]),
    (b'8', [".###.", "#...#", "#...#", ".###.", "#...#", "#...#", ".###."]),
    (b'9', [".###.", "#...#", "#...#", ".####", "....#", "...#.", ".##.."]),
    (b'.', [".....", ".....", ".....", ".....", ".....", ".##..", ".##.."]),
    (b',', [".....", ".....", ".....", ".....", ".##..", "..#..", ".#..."]),
    (b':', [".....", ".##..", ".##..", ".....", ".##..", ".##..", "....."]),
    (b'-', [".....", ".....", ".....", "#####", ".....", ".....", "....."]),
    (b'!', ["..#..", "..#..", "..#..", "..#..", "..#..", ".....", "..#.."]),
    (b'?', [".###.", "#...#", "....#", "...#.", "..#..", ".....", "..#.."]),
    (b'\'', ["..#..", "..#..", ".#...", ".....", ".....", ".....", "....."]),
    (b'"', [".#.#.", ".#.#.", ".....", ".....", ".....", ".....", "....."]),
    (b'(', ["...#.", "..#..", ".#...", ".#...", ".#...", "..#..", "...#."]),
    (b')', [".#...", "..#..", "...#.", "...#.", "...#.", "..#..", ".#..."]),
    (b'/', [".....", "....#", "...#.", "..#..", ".#...", "#....", "....."]),
    (b'&', [".##..", "#..#.", "#.#..", ".#...", "#.#.#", "#..#.", ".##.#"]),
    (b'+', [".....", "..#..", "..#..", "#####", "..#..", "..#..", "....."]),
    (b'*', [".....", "#.#.#", ".###.", "#####", ".###.", "#.#.#", "....."]),
    (b'=', [".....", ".....", "#####", ".....", "#####", ".....", "....."]),
    (b' ', [".....", ".....", ".....", ".....", ".....", ".....", "....."]),
];

/// Printable ASCII, 7 rows of 5 bits (bit 4 = leftmost column) per glyph;
/// characters without art hold the `?` glyph, so a look-up is one index.
static GLYPHS: [[u8; 7]; 96] = compile_art();

const fn compile_art() -> [[u8; 7]; 96] {
    let mut out = [[0u8; 7]; 96];
    let mut known = [false; 96];
    let mut g = 0;
    while g < ART.len() {
        let (ch, rows) = ART[g];
        let mut y = 0;
        while y < 7 {
            let row = rows[y].as_bytes();
            assert!(row.len() == 5, "glyph rows are 5 wide");
            let mut x = 0;
            while x < 5 {
                if row[x] == b'#' {
                    out[(ch - 32) as usize][y] |= 1 << (4 - x);
                }
                x += 1;
            }
            y += 1;
        }
        known[(ch - 32) as usize] = true;
        g += 1;
    }
    let unknown = out[(b'?' - 32) as usize];
    let mut i = 0;
    while i < 96 {
        if !known[i] {
            out[i] = unknown;
        }
        i += 1;
    }
    out
}

/// The bit rows of the glyph shown for byte `c`.
pub fn glyph(c: u8) -> &'static [u8; 7] {
    let i = (c.to_ascii_uppercase() as usize).wrapping_sub(32);
    GLYPHS.get(i).unwrap_or(&GLYPHS[(b'?' - 32) as usize])
}

/// A line of text placed on a frame, in pixels.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Layout<'a> {
    pub text: &'a str,
    /// Top-left corner of the first glyph cell.
    pub left: f32,
    pub top: f32,
    /// Side of one font pixel, in frame pixels.
    pub cell: f32,
    /// Encoded sRGB colour.
    pub rgb: [u8; 3],
    /// Opacity, 0 to 1.
    pub alpha: f32,
}

/// Offset of the drop shadow, in font pixels, and its opacity.
const SHADOW_OFFSET: f32 = 0.35;
const SHADOW_ALPHA: f32 = 0.6;

impl<'a> Layout<'a> {
    /// A line centred on `(cx, cy)` with glyphs `height` pixels high. The
    /// corner snaps to whole pixels so that glyph edges stay crisp.
    pub fn centered(text: &'a str, cx: f32, cy: f32, height: f32, rgb: [u8; 3], alpha: f32) -> Self {
        let cell = height / GLYPH_H as f32;
        let width = (text.len() as u32 * ADVANCE).saturating_sub(1) as f32 * cell;
        let (left, top) = (libm::roundf(cx - width * 0.5), libm::roundf(cy - height * 0.5));
        Layout { text, left, top, cell, rgb, alpha }
    }

    /// Fraction of pixel `(x, y)` covered by ink, with the glyphs shifted by
    /// `shift` font pixels: the definition [`Layout::draw`] is tested against.
    #[cfg(test)]
    fn coverage(&self, x: u32, y: u32, shift: f32) -> f32 {
        let inv = 1.0 / self.cell;
        let (fx0, fy0) = ((x as f32 - self.left) * inv - shift, (y as f32 - self.top) * inv - shift);
        let (fx1, fy1) = (fx0 + inv, fy0 + inv);
        let bytes = self.text.as_bytes();
        let mut area = 0.0;
        let mut cy = fy0.max(0.0) as i32;
        while (cy as f32) < fy1 && cy < GLYPH_H as i32 {
            let oy = fy1.min(cy as f32 + 1.0) - fy0.max(cy as f32);
            let mut cx = fx0.max(0.0) as i32;
            while (cx as f32) < fx1 {
                let (ch, col) = ((cx as u32 / ADVANCE) as usize, cx as u32 % ADVANCE);
                if ch >= bytes.len() {
                    break;
                }
                if col < GLYPH_W && glyph(bytes[ch])[cy as usize] >> (GLYPH_W - 1 - col) & 1 != 0 {
                    area += oy * (fx1.min(cx as f32 + 1.0) - fx0.max(cx as f32));
                }
                cx += 1;
            }
            cy += 1;
        }
        // `area` is in font pixels; the pixel itself covers inv × inv of them.
        (area / (inv * inv)).min(1.0)
    }

    /// Draws the line over the rows `y0 ..` of a frame `width` pixels wide held
    /// in `rows` (a band), blending in encoded colour. The box filter is
    /// separable: a pixel's ink is the sum, over the font rows it overlaps,
    /// of that overlap times the font row's ink across the pixel, which is
    /// the same for every pixel of a column. So each font row's ink across
    /// the columns is found once per [`RUN`] columns of a band, and a pixel
    /// costs a multiply-add per font row it overlaps.
    pub fn draw(&self, rows: &mut [u32], width: u32, y0: u32) {
        if self.alpha <= 0.0 || self.cell <= 0.0 || width == 0 || self.text.is_empty() {
            return;
        }
        let height = rows.len() as u32 / width;
        let span_w = self.text.len() as f32 * ADVANCE as f32 * self.cell;
        let clip = |lo: f32, hi: f32, max: u32| ((lo.max(0.0) as u32).min(max), (libm::ceilf(hi.max(0.0)) as u32).min(max));
        let (x_lo, x_hi) = clip(self.left, self.left + span_w + self.cell, width);
        let (y_lo, y_hi) = clip(self.top - y0 as f32, self.top - y0 as f32 + (GLYPH_H as f32 + 1.0) * self.cell, height);
        let inv = 1.0 / self.cell;
        // The shadow's layer, then the ink's: shift and opacity.
        let layers = [(SHADOW_OFFSET, SHADOW_ALPHA * self.alpha), (0.0, self.alpha)];
        let mut x0 = x_lo;
        while x0 < x_hi {
            let n = ((x_hi - x0) as usize).min(RUN);
            let mut across = [[[0.0f32; RUN]; GLYPH_H as usize]; 2];
            let mut found = [[false; GLYPH_H as usize]; 2];
            for y in y_lo..y_hi {
                let mut opacity = [[0.0f32; RUN]; 2];
                for (k, &(shift, alpha)) in layers.iter().enumerate() {
                    let fy0 = (y0 as f32 + y as f32 - self.top) * inv - shift;
                    let fy1 = fy0 + inv;
                    let mut cy = fy0.max(0.0) as usize;
                    while (cy as f32) < fy1 && cy < GLYPH_H as usize {
                        if !found[k][cy] {
                            self.ink_across(cy, x0, shift, &mut across[k][cy][..n]);
                            found[k][cy] = true;
                        }
                        let oy = fy1.min(cy as f32 + 1.0) - fy0.max(cy as f32);
                        for (o, a) in opacity[k][..n].iter_mut().zip(&across[k][cy][..n]) {
                            *o += oy * a;
                        }
                        cy += 1;
                    }
                    // Area in font pixels over the pixel's own area in them.
                    for o in &mut opacity[k][..n] {
                        *o = (*o * self.cell * self.cell).min(1.0) * alpha;
                    }
                }
                let row = (y * width + x0) as usize;
                for (i, p) in rows[row..row + n].iter_mut().enumerate() {
                    let (shadow, ink) = (opacity[0][i], opacity[1][i]);
                    if shadow > 0.0 || ink > 0.0 {
                        *p = blend(*p, self.rgb, shadow, ink);
                    }
                }
            }
            x0 += n as u32;
        }
    }

    /// The ink of font row `cy` across each column of pixels from `x0` on,
    /// one per entry of `out`, in font pixels, with the glyphs shifted by
    /// `shift` font pixels.
    fn ink_across(&self, cy: usize, x0: u32, shift: f32, out: &mut [f32]) {
        let inv = 1.0 / self.cell;
        let bytes = self.text.as_bytes();
        for (i, o) in out.iter_mut().enumerate() {
            let fx0 = (x0 as f32 + i as f32 - self.left) * inv - shift;
            let fx1 = fx0 + inv;
            let mut cx = fx0.max(0.0) as u32;
            let mut ink = 0.0;
            while (cx as f32) < fx1 {
                let (ch, col) = ((cx / ADVANCE) as usize, cx % ADVANCE);
                if ch >= bytes.len() {
                    break;
                }
                if col < GLYPH_W && glyph(bytes[ch])[cy] >> (GLYPH_W - 1 - col) & 1 != 0 {
                    ink += fx1.min(cx as f32 + 1.0) - fx0.max(cx as f32);
                }
                cx += 1;
            }
            *o = ink;
        }
    }
}

/// Columns of pixels a line is drawn in at a time: its font rows' ink
/// across them is kept on the stack (7 KB).
const RUN: usize = 128;

/// The encoded colour `bg` darkened by `shadow`, then covered by `ink` of `rgb`.
fn blend(bg: u32, rgb: [u8; 3], shadow: f32, ink: f32) -> u32 {
    let bg = unpack(bg);
    let c: [u32; 3] = core::array::from_fn(|k| {
        let v = bg[k] as f32 * (1.0 - shadow);
        (v + (rgb[k] as f32 - v) * ink + 0.5) as u32
    });
    pack(c[0].min(255), c[1].min(255), c[2].min(255))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn art_is_complete_and_distinct() {
        assert_eq!(glyph(b'a'), glyph(b'A'), "lower case maps to upper case");
        assert_eq!(glyph(b'~'), glyph(b'?'), "unknown maps to ?");
        for c in [0, 9, 31, 127, 128, 255] {
            assert_eq!(glyph(c), glyph(b'?'), "byte {c} maps to ?");
        }
        assert_eq!(glyph(b' '), &[0; 7]);
        for (i, (a, _)) in ART.iter().enumerate() {
            for (b, _) in &ART[i + 1..] {
                assert_ne!(glyph(*a), glyph(*b), "{} and {} look the same", *a as char, *b as char);
            }
        }
    }

    #[test]
    fn coverage_is_full_inside_ink_and_zero_outside() {
        // 'I' at 10 pixels per font pixel: its middle column is ink.
        let l = Layout { text: "I", left: 0.0, top: 0.0, cell: 10.0, rgb: [255; 3], alpha: 1.0 };
        assert!(l.coverage(25, 35, 0.0) > 0.9999, "inside: {}", l.coverage(25, 35, 0.0));
        assert_eq!(l.coverage(5, 35, 0.0), 0.0);
        // Half a pixel over the ink edge at x = 20.
        let half = Layout { left: 0.5, ..l };
        assert!((half.coverage(20, 35, 0.0) - 0.5).abs() < 1e-5);
    }

    #[test]
    fn coverage_sums_to_the_ink_area_at_any_size() {
        // From 2x2 font pixels per pixel (small text) to one font pixel over
        // many pixels (titles), at whole and fractional positions.
        let ink = glyph(b'H').iter().map(|r| r.count_ones()).sum::<u32>() as f32;
        for cell in [0.5, 1.0, 1.7, 3.0, 10.0] {
            for (left, top) in [(0.0, 0.0), (0.5, 0.25), (0.3, 0.9)] {
                let l = Layout { text: "H", left, top, cell, rgb: [255; 3], alpha: 1.0 };
                let (w, h) = ((6.0 * cell) as u32 + 2, (8.0 * cell) as u32 + 2);
                let total: f32 = (0..h).flat_map(|y| (0..w).map(move |x| (x, y))).map(|(x, y)| l.coverage(x, y, 0.0)).sum();
                let area = ink * cell * cell;
                assert!((total - area).abs() < 1e-3 * area, "cell {cell} at ({left}, {top}): coverage {total} vs ink area {area}");
            }
        }
    }

    #[test]
    fn drawn_pixels_blend_the_coverage() {
        // Small text (under a pixel per font pixel) to titles, at whole and
        // fractional positions, partly off the frame and wider than a run,
        // over a patterned background, drawn band by band: each pixel is the
        // blend of its coverage by the shadow and the ink, to a step.
        let (w, h): (u32, u32) = (300, 90);
        for cell in [0.3, 0.7, 1.0, 2.5, 3.7, 10.0, 24.7] {
            for (left, top) in [(3.0, 1.0), (-7.5, 2.25), (10.3, -4.9), (150.6, 40.0)] {
                let l = Layout { text: "RAYTRO 64K, a b?", left, top, cell, rgb: [250, 200, 30], alpha: 0.8 };
                let background: Vec<u32> = (0..w * h).map(|i| i.wrapping_mul(2_654_435_761) & 0x00ff_ffff).collect();
                let mut drawn = background.clone();
                for (band, rows) in drawn.chunks_mut(w as usize * 32).enumerate() {
                    l.draw(rows, w, band as u32 * 32);
                }
                for (i, (&bg, &p)) in background.iter().zip(&drawn).enumerate() {
                    let (x, y) = (i as u32 % w, i as u32 / w);
                    let shadow = l.coverage(x, y, SHADOW_OFFSET) * SHADOW_ALPHA * l.alpha;
                    let ink = l.coverage(x, y, 0.0) * l.alpha;
                    let want = if shadow > 0.0 || ink > 0.0 { blend(bg, l.rgb, shadow, ink) } else { bg };
                    let step = unpack(p).iter().zip(unpack(want)).map(|(&a, b)| (a as i32 - b as i32).abs()).max().unwrap();
                    assert!(step <= 1, "cell {cell} at ({left}, {top}), pixel ({x}, {y}): {p:06x} against {want:06x}");
                }
            }
        }
    }

    #[test]
    fn draw_stays_in_the_band_and_blends() {
        let mut band = [0u32; 40 * 10];
        let l = Layout::centered("HI", 20.0, 5.0, 7.0, [255, 255, 255], 1.0);
        l.draw(&mut band, 40, 0);
        assert!(band.contains(&0xffffff), "some pixel is full ink");
        let mut lower = [0u32; 40 * 10];
        l.draw(&mut lower, 40, 100);
        assert!(lower.iter().all(|&p| p == 0), "text outside the band draws nothing");
    }
}
