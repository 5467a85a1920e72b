//! Formation shapes: deterministic point sets for drone light shows.
//!
//! Every generator returns points in the shape's LOCAL frame, in metres; the caller
//! places, rotates and scales them into the show frame. Conventions:
//!
//! - Planar shapes ([`grid`], [`ring`], [`line()`], [`text`]) lie in the local x–y plane
//!   (z = 0), x to the right, y up, as a spectator facing the plane sees them.
//! - Lattices ([`grid`], [`cube`], [`line()`]) and [`text`] are centred on the centre of
//!   their bounding box; [`ring`] and [`sphere`] on the circle's / sphere's centre.
//! - Same input, same bits: the points are pure functions of the arguments (no RNG,
//!   no hashing, no clock), always in the order each function documents. [`ring`] and
//!   [`sphere`] use `f64::sin`/`cos`, so the bits are those of one build on one
//!   platform's libm; the lattices and the text use only exact integer-to-float
//!   conversions, one subtraction and one multiplication per coordinate.
//! - Degenerate input never panics. A count of 0, or a length (spacing, radius) that
//!   is not a finite number > 0, gives an empty `Vec`: the caller validates ranges and
//!   reports them; this module only keeps bad input from turning into NaN or
//!   coincident points. A point count whose `Vec` cannot be allocated (overflowing
//!   `usize` or `isize::MAX` bytes) also gives an empty `Vec` instead of a panic.
//!
//! [`text`] draws with a built-in 5×7 dot-matrix font in the style of the HD44780
//! character ROM; [`FONT_CHARS`] lists its glyphs.

use crate::Vec3;

/// Why a shape cannot be generated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ShapeError {
    /// The text holds a character the built-in font has no glyph for.
    #[error(
        "character {ch:?} at position {position} of the text {text:?} is not in the \
         built-in font, which has {FONT_CHARS:?}, lowercase letters and '\\n'"
    )]
    UnknownGlyph {
        /// The character without a glyph.
        ch: char,
        /// Its 0-based index among the text's `char`s (newlines count).
        position: usize,
        /// The whole text, for the message.
        text: String,
    },
    /// The pixel (dot) spacing of a text is not a finite number > 0.
    #[error("text pixel spacing {pixel_m} m is not a finite number > 0")]
    BadPixel {
        /// The pixel spacing given, metres.
        pixel_m: f64,
    },
    /// A line of the text is wider than `usize::MAX` pixels (only an absurd
    /// `letter_gap_px` can do that).
    #[error(
        "line {line} of the text is wider than usize::MAX pixels with letter_gap_px {letter_gap_px}"
    )]
    TooWide {
        /// 0-based index of the line.
        line: usize,
        /// The letter gap given, pixels.
        letter_gap_px: usize,
    },
}

/// Result of a shape generator.
pub type Result<T, E = ShapeError> = std::result::Result<T, E>;

/// True for a length the generators accept: finite and > 0.
fn usable_length(len_m: f64) -> bool {
    len_m.is_finite() && len_m > 0.0
}

/// An empty `Vec` with room for `n` points, or `None` when that cannot be allocated
/// (`Vec::with_capacity` would panic or abort instead).
fn points_with_capacity(n: usize) -> Option<Vec<Vec3>> {
    let mut pts = Vec::new();
    pts.try_reserve_exact(n).ok()?;
    Some(pts)
}

/// Coordinate of lattice index `i` of `n` (n ≥ 1) centred on 0, metres.
///
/// Both conversions are exact below 2^53 and the subtraction is exact for such
/// halves, so the only rounding is the one multiplication.
fn centred(i: usize, n: usize, spacing_m: f64) -> f64 {
    (i as f64 - (n - 1) as f64 / 2.0) * spacing_m
}

/// A `rows × cols` rectangular grid in the x–y plane, `spacing_m` metres between
/// neighbours (2.0), centred on its bounding box.
///
/// Row-major: row 0 is the top row (max y), column 0 the leftmost (min x); point
/// `r * cols + c` is row `r`, column `c`. Empty when `rows` or `cols` is 0 or
/// `spacing_m` is not finite and > 0.
pub fn grid(rows: usize, cols: usize, spacing_m: f64) -> Vec<Vec3> {
    let Some(n) = rows.checked_mul(cols) else {
        return Vec::new();
    };
    if n == 0 || !usable_length(spacing_m) {
        return Vec::new();
    }
    let Some(mut pts) = points_with_capacity(n) else {
        return Vec::new();
    };
    for r in 0..rows {
        // Index counted from the bottom, so row 0 gets max y without a negation
        // (which would turn the middle row's 0.0 into -0.0).
        let y = centred(rows - 1 - r, rows, spacing_m);
        for c in 0..cols {
            pts.push(Vec3::new(centred(c, cols, spacing_m), y, 0.0));
        }
    }
    pts
}

/// `count` points evenly spaced on a circle of radius `radius_m` metres (10.0) in
/// the x–y plane, centred on the circle's centre.
///
/// Point `k` is at angle 2πk/`count` from +x, counter-clockwise (seen from +z), so
/// point 0 is (`radius_m`, 0, 0). Neighbours are 2·`radius_m`·sin(π/`count`) apart
/// (the chord), the minimum pairwise distance for `count` ≥ 2. Empty when `count`
/// is 0 or `radius_m` is not finite and > 0.
pub fn ring(count: usize, radius_m: f64) -> Vec<Vec3> {
    if count == 0 || !usable_length(radius_m) {
        return Vec::new();
    }
    let Some(mut pts) = points_with_capacity(count) else {
        return Vec::new();
    };
    for k in 0..count {
        let angle = std::f64::consts::TAU * k as f64 / count as f64;
        pts.push(Vec3::new(
            radius_m * angle.cos(),
            radius_m * angle.sin(),
            0.0,
        ));
    }
    pts
}

/// The golden angle π(3 − √5) = 2.39996322972865332…, radians: the azimuth step of
/// the Fibonacci lattice (a literal, since `sqrt` is not `const`).
const GOLDEN_ANGLE: f64 = 2.399_963_229_728_653_3;

/// Offset ε of the Fibonacci lattice's heights for `count` points (see [`sphere`]).
fn sphere_offset(count: usize) -> f64 {
    // ε = 0.5 is the canonical lattice; ε = 1.33 (M. Roberts, "Evenly distributing
    // points on a sphere", extremelearning.com.au, 2018) pushes the first and last
    // points away from the poles, where the canonical lattice has its closest pair:
    // measured, the minimum spacing rises from 0.872 to 0.917–0.925 of the ideal for
    // N ≥ 100, and it leaves no visible hole at the poles (unlike Roberts' larger ε).
    // Below 24 points the canonical offset is the better one.
    if count < 24 { 0.5 } else { 1.33 }
}

/// `count` points on the surface of a sphere of radius `radius_m` metres (20.0),
/// centred on the sphere's centre: a Fibonacci (golden-angle) lattice.
///
/// Point `i` has height z = r·(1 − 2(i + ε)/(N − 1 + 2ε)) and azimuth i·π(3 − √5)
/// from +x, counter-clockwise seen from +z; so z decreases strictly with `i`
/// (point 0 nearest the +z pole). ε = 0.5 (the canonical lattice) for N < 24 and
/// ε = 1.33 for N ≥ 24, which spreads the points near the poles; a single point sits
/// at (r, 0, 0). Use [`sphere_min_spacing`] for the closest pair. Empty when `count`
/// is 0 or `radius_m` is not finite and > 0.
pub fn sphere(count: usize, radius_m: f64) -> Vec<Vec3> {
    if count == 0 || !usable_length(radius_m) {
        return Vec::new();
    }
    let Some(mut pts) = points_with_capacity(count) else {
        return Vec::new();
    };
    let eps = sphere_offset(count);
    let denom = (count - 1) as f64 + 2.0 * eps;
    for i in 0..count {
        let z = 1.0 - 2.0 * (i as f64 + eps) / denom;
        // max(0): keep rounding from giving a NaN when z is ±1 to the last bit.
        let rho = (1.0 - z * z).max(0.0).sqrt();
        let phi = GOLDEN_ANGLE * i as f64;
        pts.push(Vec3::new(
            radius_m * rho * phi.cos(),
            radius_m * rho * phi.sin(),
            radius_m * z,
        ));
    }
    pts
}

/// The exact minimum distance between two points of `sphere(count, radius_m)`,
/// metres, as `(a - b).norm()` of the very points [`sphere`] returns;
/// `f64::INFINITY` when it has fewer than two points (no pair to be too close).
///
/// Computed by a sweep over the points in their order (z strictly decreasing): a
/// pair further apart in z than the best distance so far is never measured. Cost
/// about 1.6·N^1.5 distances: measured in a release build on 2 vCPUs, 0.3 ms for
/// 2000 points, 21 ms for 20 000, 0.21 s for 100 000.
///
/// As a rule, with the ideal spacing s = √(4πr²/N) (the side of one point's share
/// of the surface), measured for every N from 2 to 20 000:
/// d_min ≥ 0.757·s for N ≥ 2 (the worst is N = 2), ≥ 0.882·s for N ≥ 24,
/// ≥ 0.916·s for N ≥ 100; for N = 100, 500, 2000 the ratio is 0.917, 0.923, 0.924.
/// So a show with minimum distance d fits N points on a sphere of radius
/// r ≥ d·√N / (0.916·√(4π)) ≈ 0.308·d·√N for N ≥ 100.
pub fn sphere_min_spacing(count: usize, radius_m: f64) -> f64 {
    let pts = sphere(count, radius_m);
    let mut best = f64::INFINITY;
    for (i, a) in pts.iter().enumerate() {
        for b in &pts[i + 1..] {
            // |a - b| ≥ |a.z - b.z|, and z only decreases further on.
            if a.z - b.z > best {
                break;
            }
            let d = (a - b).norm();
            if d < best {
                best = d;
            }
        }
    }
    best
}

/// A `counts[0] × counts[1] × counts[2]` (nx × ny × nz) cubic lattice, `spacing_m`
/// metres between neighbours (2.0), centred on its bounding box.
///
/// x varies fastest, then y, then z, each from its minimum: point
/// `i + nx·(j + ny·k)` is at x index `i`, y index `j`, z index `k`. Empty when any
/// count is 0 or `spacing_m` is not finite and > 0.
pub fn cube(counts: [usize; 3], spacing_m: f64) -> Vec<Vec3> {
    let [nx, ny, nz] = counts;
    let Some(n) = nx.checked_mul(ny).and_then(|n| n.checked_mul(nz)) else {
        return Vec::new();
    };
    if n == 0 || !usable_length(spacing_m) {
        return Vec::new();
    }
    let Some(mut pts) = points_with_capacity(n) else {
        return Vec::new();
    };
    for k in 0..nz {
        let z = centred(k, nz, spacing_m);
        for j in 0..ny {
            let y = centred(j, ny, spacing_m);
            for i in 0..nx {
                pts.push(Vec3::new(centred(i, nx, spacing_m), y, z));
            }
        }
    }
    pts
}

/// `count` points along the x axis, `spacing_m` metres apart (2.0), centred on the
/// origin, from min x to max x. Empty when `count` is 0 or `spacing_m` is not finite
/// and > 0.
pub fn line(count: usize, spacing_m: f64) -> Vec<Vec3> {
    if count == 0 || !usable_length(spacing_m) {
        return Vec::new();
    }
    let Some(mut pts) = points_with_capacity(count) else {
        return Vec::new();
    };
    for i in 0..count {
        pts.push(Vec3::new(centred(i, count, spacing_m), 0.0, 0.0));
    }
    pts
}

/// Every character the built-in font has a glyph for, in the font table's order.
/// [`text`] also takes lowercase ASCII letters (drawn as their uppercase glyph) and
/// `'\n'` (a new line).
pub const FONT_CHARS: &str = "ABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789 .,!?-+=:'/#&();";

/// Rows of a glyph, pixels.
const GLYPH_ROWS: usize = 7;
/// Columns of a glyph bitmap, pixels.
const GLYPH_COLS: usize = 5;
/// Advance of the space, pixels: narrower than a letter so that, with the usual
/// 1-pixel letter gap, words are 5 empty columns apart rather than 7.
const SPACE_WIDTH_PX: usize = 3;
/// Empty rows between two lines of text.
const LINE_GAP_PX: usize = 2;

/// One glyph of the built-in font: `'#'` a lit dot, `'.'` a dark one; row 0 is the
/// top row, column 0 the leftmost.
struct Glyph {
    /// The character drawn.
    ch: char,
    /// The bitmap, `GLYPH_ROWS` strings of `GLYPH_COLS` characters.
    rows: [&'static str; GLYPH_ROWS],
}

impl Glyph {
    /// Horizontal advance, pixels (the letter gap comes on top).
    fn width_px(&self) -> usize {
        if self.ch == ' ' {
            SPACE_WIDTH_PX
        } else {
            GLYPH_COLS
        }
    }

    /// Lit dots as (row, column), row by row from the top, left to right in a row.
    fn dots(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.rows.iter().enumerate().flat_map(|(r, row)| {
            row.bytes()
                .enumerate()
                .filter(|&(_, b)| b == b'#')
                .map(move |(c, _)| (r, c))
        })
    }
}

/// Shorthand that keeps the table below readable.
const fn g(ch: char, rows: [&'static str; GLYPH_ROWS]) -> Glyph {
    Glyph { ch, rows }
}

/// The built-in 5×7 font, drawn after the HD44780 character ROM (A00): '0' has its
/// diagonal so it never reads as 'O'. Order matches [`FONT_CHARS`].
#[rustfmt::skip]
const FONT: [Glyph; 52] = [
    g('A', [".###.", "#...#", "#...#", "#...#", "#####", "#...#", "#...#"]),
    g('B', ["####.", "#...#", "#...#", "####.", "#...#", "#...#", "####."]),
    g('C', [".###.", "#...#", "#....", "#....", "#....", "#...#", ".###."]),
    g('D', ["###..", "#..#.", "#...#", "#...#", "#...#", "#..#.", "###.."]),
    g('E', ["#####", "#....", "#....", "####.", "#....", "#....", "#####"]),
    g('F', ["#####", "#....", "#....", "####.", "#....", "#....", "#...."]),
    g('G', [".###.", "#...#", "#....", "#.###", "#...#", "#...#", ".####"]),
    g('H', ["#...#", "#...#", "#...#", "#####", "#...#", "#...#", "#...#"]),
    g('I', [".###.", "..#..", "..#..", "..#..", "..#..", "..#..", ".###."]),
    g('J', ["..###", "...#.", "...#.", "...#.", "...#.", "#..#.", ".##.."]),
    g('K', ["#...#", "#..#.", "#.#..", "##...", "#.#..", "#..#.", "#...#"]),
    g('L', ["#....", "#....", "#....", "#....", "#....", "#....", "#####"]),
    g('M', ["#...#", "##.##", "#.#.#", "#.#.#", "#...#", "#...#", "#...#"]),
    g('N', ["#...#", "#...#", "##..#", "#.#.#", "#..##", "#...#", "#...#"]),
    g('O', [".###.", "#...#", "#...#", "#...#", "#...#", "#...#", ".###."]),
    g('P', ["####.", "#...#", "#...#", "####.", "#....", "#....", "#...."]),
    g('Q', [".###.", "#...#", "#...#", "#...#", "#.#.#", "#..#.", ".##.#"]),
    g('R', ["####.", "#...#", "#...#", "####.", "#.#..", "#..#.", "#...#"]),
    g('S', [".####", "#....", "#....", ".###.", "....#", "....#", "####."]),
    g('T', ["#####", "..#..", "..#..", "..#..", "..#..", "..#..", "..#.."]),
    g('U', ["#...#", "#...#", "#...#", "#...#", "#...#", "#...#", ".###."]),
    g('V', ["#...#", "#...#", "#...#", "#...#", "#...#", ".#.#.", "..#.."]),
    g('W', ["#...#", "#...#", "#...#", "#.#.#", "#.#.#", "#.#.#", ".#.#."]),
    g('X', ["#...#", "#...#", ".#.#.", "..#..", ".#.#.", "#...#", "#...#"]),
    g('Y', ["#...#", "#...#", "#...#", ".#.#.", "..#..", "..#..", "..#.."]),
    g('Z', ["#####", "....#", "...#.", "..#..", ".#...", "#....", "#####"]),
    g('0', [".###.", "#...#", "#..##", "#.#.#", "##..#", "#...#", ".###."]),
    g('1', ["..#..", ".##..", "..#..", "..#..", "..#..", "..#..", ".###."]),
    g('2', [".###.", "#...#", "....#", "...#.", "..#..", ".#...", "#####"]),
    g('3', ["#####", "...#.", "..#..", "...#.", "....#", "#...#", ".###."]),
    g('4', ["...#.", "..##.", ".#.#.", "#..#.", "#####", "...#.", "...#."]),
    g('5', ["#####", "#....", "####.", "....#", "....#", "#...#", ".###."]),
    g('6', ["..##.", ".#...", "#....", "####.", "#...#", "#...#", ".###."]),
    g('7', ["#####", "....#", "...#.", "..#..", ".#...", ".#...", ".#..."]),
    g('8', [".###.", "#...#", "#...#", ".###.", "#...#", "#...#", ".###."]),
    g('9', [".###.", "#...#", "#...#", ".####", "....#", "...#.", ".##.."]),
    g(' ', [".....", ".....", ".....", ".....", ".....", ".....", "....."]),
    g('.', [".....", ".....", ".....", ".....", ".....", ".##..", ".##.."]),
    g(',', [".....", ".....", ".....", ".....", ".##..", "..#..", ".#..."]),
    g('!', ["..#..", "..#..", "..#..", "..#..", "..#..", ".....", "..#.."]),
    g('?', [".###.", "#...#", "....#", "...#.", "..#..", ".....", "..#.."]),
    g('-', [".....", ".....", ".....", "#####", ".....", ".....", "....."]),
    g('+', [".....", "..#..", "..#..", "#####", "..#..", "..#..", "....."]),
    g('=', [".....", ".....", "#####", ".....", "#####", ".....", "....."]),
    g(':', [".....", ".##..", ".##..", ".....", ".##..", ".##..", "....."]),
    g('\'', [".##..", "..#..", ".#...", ".....", ".....", ".....", "....."]),
    g('/', [".....", "....#", "...#.", "..#..", ".#...", "#....", "....."]),
    g('#', [".#.#.", ".#.#.", "#####", ".#.#.", "#####", ".#.#.", ".#.#."]),
    g('&', [".##..", "#..#.", "#.#..", ".#...", "#.#.#", "#..#.", ".##.#"]),
    g('(', ["...#.", "..#..", ".#...", ".#...", ".#...", "..#..", "...#."]),
    g(')', [".#...", "..#..", "...#.", "...#.", "...#.", "..#..", ".#..."]),
    g(';', [".....", ".##..", ".##..", ".....", ".##..", "..#..", ".#..."]),
];

/// The glyph drawing `ch`, if the font has one (lowercase ASCII as uppercase; no
/// Unicode case mapping, which could turn one character into several).
fn glyph(ch: char) -> Option<&'static Glyph> {
    let ch = ch.to_ascii_uppercase();
    FONT.iter().find(|g| g.ch == ch)
}

/// A text split into lines of glyphs, each line with its width in pixels.
struct TextLayout {
    /// Lines from the top: glyphs left to right, and the line's width, pixels.
    lines: Vec<(Vec<&'static Glyph>, usize)>,
    /// Width of the widest line, pixels.
    width_px: usize,
}

impl TextLayout {
    /// Splits `text` at `'\n'` and looks every other character up in the font.
    fn new(text: &str, letter_gap_px: usize) -> Result<Self> {
        let mut lines = Vec::new();
        let mut glyphs = Vec::new();
        for (position, ch) in text.chars().enumerate() {
            if ch == '\n' {
                lines.push(std::mem::take(&mut glyphs));
                continue;
            }
            let Some(g) = glyph(ch) else {
                return Err(ShapeError::UnknownGlyph {
                    ch,
                    position,
                    text: text.to_owned(),
                });
            };
            glyphs.push(g);
        }
        lines.push(glyphs);
        let mut sized = Vec::with_capacity(lines.len());
        let mut width_px = 0;
        for (line, glyphs) in lines.into_iter().enumerate() {
            let too_wide = ShapeError::TooWide {
                line,
                letter_gap_px,
            };
            let mut w: usize = 0;
            for (k, g) in glyphs.iter().enumerate() {
                let gap = if k == 0 { 0 } else { letter_gap_px };
                w = w
                    .checked_add(gap)
                    .and_then(|w| w.checked_add(g.width_px()))
                    .ok_or(too_wide.clone())?;
            }
            width_px = width_px.max(w);
            sized.push((glyphs, w));
        }
        Ok(Self {
            lines: sized,
            width_px,
        })
    }

    /// Height of the block, pixels (saturating: no text has that many lines).
    fn height_px(&self) -> usize {
        let n = self.lines.len();
        n.saturating_mul(GLYPH_ROWS + LINE_GAP_PX)
            .saturating_sub(LINE_GAP_PX)
    }
}

/// The lit dots of `text` in the built-in 5×7 dot font, `pixel_m` metres between
/// neighbouring dots (3.0), in the x–y plane.
///
/// Layout: glyphs 5 pixels wide (the space 3), `letter_gap_px` empty columns between
/// neighbouring glyphs of a line (1); `'\n'` starts a new line, 2 empty rows below the
/// previous one; each line is centred horizontally. The block is centred on the
/// bounding box of its glyph cells (7 rows per line, the full advance of every glyph,
/// spaces included), not of its lit dots, so a line keeps its place when a letter
/// changes and '-' stays on the mid-line. A line of even width is centred exactly,
/// so its dots sit half a pixel off those of a line of odd width.
///
/// Order: line by line from the top, glyph by glyph from the left, and within a glyph
/// row by row from the top, left to right in a row. All dots are distinct and at least
/// `pixel_m` apart. Lowercase ASCII letters draw as uppercase; an empty text or one of
/// spaces gives no points.
///
/// Errors: [`ShapeError::UnknownGlyph`] for the first character without a glyph,
/// [`ShapeError::BadPixel`] when `pixel_m` is not finite and > 0,
/// [`ShapeError::TooWide`] for a line wider than `usize::MAX` pixels.
pub fn text(text: &str, pixel_m: f64, letter_gap_px: usize) -> Result<Vec<Vec3>> {
    let layout = TextLayout::new(text, letter_gap_px)?;
    if !usable_length(pixel_m) {
        return Err(ShapeError::BadPixel { pixel_m });
    }
    // f64 from here on: exact for any text that fits in memory, and no overflow.
    let half_height = (layout.height_px() as f64 - 1.0) / 2.0;
    let mut pts = Vec::new();
    for (line, (glyphs, line_width)) in layout.lines.iter().enumerate() {
        let half_width = (*line_width as f64 - 1.0) / 2.0;
        let top_row = line as f64 * (GLYPH_ROWS + LINE_GAP_PX) as f64;
        let mut left_col = 0.0;
        for g in glyphs {
            for (r, c) in g.dots() {
                let x = (left_col + c as f64 - half_width) * pixel_m;
                let y = (half_height - (top_row + r as f64)) * pixel_m;
                pts.push(Vec3::new(x, y, 0.0));
            }
            left_col += g.width_px() as f64 + letter_gap_px as f64;
        }
    }
    Ok(pts)
}

/// The number of points `text(text, _, _)` gives, without generating them (the
/// pixel size and letter gap do not change it).
///
/// Errors: [`ShapeError::UnknownGlyph`] for the first character without a glyph.
pub fn glyph_count(text: &str) -> Result<usize> {
    let mut n = 0;
    for (position, ch) in text.chars().enumerate() {
        if ch == '\n' {
            continue;
        }
        let Some(g) = glyph(ch) else {
            return Err(ShapeError::UnknownGlyph {
                ch,
                position,
                text: text.to_owned(),
            });
        };
        n += g.dots().count();
    }
    Ok(n)
}

/// Size of the glyph-cell block of `text`, `(columns, rows)` in pixels: the box
/// [`text`] centres on. Its dot centres span at most `(columns − 1)·pixel_m` by
/// `(rows − 1)·pixel_m` metres. Errors as [`text`] (no pixel size here).
pub fn text_size_px(text: &str, letter_gap_px: usize) -> Result<(usize, usize)> {
    let layout = TextLayout::new(text, letter_gap_px)?;
    Ok((layout.width_px, layout.height_px()))
}

#[cfg(test)]
mod tests {
    //! Contract: every shape has the documented count, order, centre and spacing;
    //! the sphere's documented spacing rule holds and `sphere_min_spacing` equals the
    //! brute-force minimum; text dots match `glyph_count`, are distinct and a pixel
    //! apart; the font table is well formed; bad input gives empty or an error, never
    //! a panic; same input gives the same bits.

    use super::*;
    use proptest::prelude::*;

    /// Minimum distance over all pairs, by brute force (∞ for fewer than 2 points).
    fn min_pairwise(pts: &[Vec3]) -> f64 {
        let mut best = f64::INFINITY;
        for (i, a) in pts.iter().enumerate() {
            for b in &pts[i + 1..] {
                best = best.min((a - b).norm());
            }
        }
        best
    }

    /// Asserts every point's nearest neighbour is `spacing` away (relative 1e-12).
    fn assert_nearest_neighbour(pts: &[Vec3], spacing: f64) {
        for (i, a) in pts.iter().enumerate() {
            let nearest = pts
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, b)| (a - b).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(
                (nearest - spacing).abs() <= 1e-12 * spacing,
                "point {i}: nearest {nearest} != {spacing}"
            );
        }
    }

    /// Centre of the axis-aligned bounding box.
    fn bbox_centre(pts: &[Vec3]) -> Vec3 {
        let mut lo = Vec3::repeat(f64::INFINITY);
        let mut hi = Vec3::repeat(f64::NEG_INFINITY);
        for p in pts {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        (lo + hi) / 2.0
    }

    fn bits(pts: &[Vec3]) -> Vec<[u64; 3]> {
        pts.iter()
            .map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
            .collect()
    }

    #[test]
    fn counts_of_every_shape() {
        assert_eq!(grid(3, 4, 2.0).len(), 12);
        assert_eq!(ring(7, 10.0).len(), 7);
        assert_eq!(sphere(100, 20.0).len(), 100);
        assert_eq!(cube([2, 3, 4], 2.0).len(), 24);
        assert_eq!(line(5, 2.0).len(), 5);
        assert_eq!(text("SWARM", 3.0, 1).map(|p| p.len()), glyph_count("SWARM"));
        assert_eq!(grid(1, 1, 2.0), vec![Vec3::zeros()]);
        assert_eq!(line(1, 2.0), vec![Vec3::zeros()]);
        assert_eq!(ring(1, 5.0), vec![Vec3::new(5.0, 0.0, 0.0)]);
        assert_eq!(sphere(1, 5.0), vec![Vec3::new(5.0, 0.0, 0.0)]);
    }

    #[test]
    fn degenerate_input_gives_empty() {
        assert!(grid(0, 4, 2.0).is_empty());
        assert!(grid(4, 0, 2.0).is_empty());
        assert!(ring(0, 10.0).is_empty());
        assert!(sphere(0, 10.0).is_empty());
        assert!(cube([2, 0, 2], 2.0).is_empty());
        assert!(line(0, 2.0).is_empty());
        for bad in [0.0, -1.0, -0.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert!(grid(2, 2, bad).is_empty(), "{bad}");
            assert!(ring(4, bad).is_empty(), "{bad}");
            assert!(sphere(4, bad).is_empty(), "{bad}");
            assert!(cube([2, 2, 2], bad).is_empty(), "{bad}");
            assert!(line(4, bad).is_empty(), "{bad}");
            assert_eq!(sphere_min_spacing(4, bad), f64::INFINITY);
            assert_eq!(
                text("A", bad, 1).map_err(|e| matches!(e, ShapeError::BadPixel { .. })),
                Err(true)
            );
        }
        // Counts too large to allocate: overflowing usize, or isize::MAX bytes.
        assert!(grid(usize::MAX, 2, 1.0).is_empty());
        assert!(grid(1 << 31, 1 << 31, 1.0).is_empty());
        assert!(cube([1 << 22, 1 << 22, 1 << 22], 1.0).is_empty());
        assert!(line(usize::MAX, 1.0).is_empty());
        assert!(ring(usize::MAX, 1.0).is_empty());
        assert!(sphere(usize::MAX, 1.0).is_empty());
        assert_eq!(sphere_min_spacing(0, 1.0), f64::INFINITY);
        assert_eq!(sphere_min_spacing(1, 1.0), f64::INFINITY);
    }

    #[test]
    fn grid_order_and_centre() {
        let pts = grid(3, 4, 2.0);
        assert_eq!(pts[0], Vec3::new(-3.0, 2.0, 0.0), "row 0 top, col 0 left");
        assert_eq!(pts[3], Vec3::new(3.0, 2.0, 0.0));
        assert_eq!(pts[4], Vec3::new(-3.0, 0.0, 0.0));
        assert_eq!(pts[11], Vec3::new(3.0, -2.0, 0.0));
        assert_eq!(bbox_centre(&pts), Vec3::zeros());
        // The middle row is +0.0, not -0.0.
        assert!(pts.iter().all(|p| p.y.to_bits() != (-0.0f64).to_bits()));
    }

    #[test]
    fn cube_and_line_order_and_centre() {
        let pts = cube([2, 3, 4], 1.5);
        assert_eq!(pts[0], Vec3::new(-0.75, -1.5, -2.25));
        assert_eq!(pts[1], Vec3::new(0.75, -1.5, -2.25), "x fastest");
        assert_eq!(pts[2], Vec3::new(-0.75, 0.0, -2.25), "then y");
        assert_eq!(pts[6], Vec3::new(-0.75, -1.5, -0.75), "then z");
        assert_eq!(bbox_centre(&pts), Vec3::zeros());
        let pts = line(4, 2.0);
        let xs: Vec<f64> = pts.iter().map(|p| p.x).collect();
        assert_eq!(xs, [-3.0, -1.0, 1.0, 3.0]);
        assert!(pts.iter().all(|p| p.y == 0.0 && p.z == 0.0));
    }

    #[test]
    fn lattice_nearest_neighbour_is_spacing() {
        for s in [0.7, 2.0, 3.3] {
            assert_nearest_neighbour(&grid(5, 7, s), s);
            assert_nearest_neighbour(&grid(1, 9, s), s);
            assert_nearest_neighbour(&cube([4, 3, 5], s), s);
            assert_nearest_neighbour(&line(11, s), s);
        }
    }

    #[test]
    fn ring_points_on_circle_counter_clockwise() {
        let r = 12.5;
        let pts = ring(13, r);
        assert_eq!(pts[0], Vec3::new(r, 0.0, 0.0));
        assert!(pts[1].y > 0.0, "counter-clockwise from +x");
        for (k, p) in pts.iter().enumerate() {
            assert!((p.norm() - r).abs() <= 1e-12 * r, "point {k}");
            assert_eq!(p.z, 0.0);
            let angle = p.y.atan2(p.x).rem_euclid(std::f64::consts::TAU);
            let want = std::f64::consts::TAU * k as f64 / 13.0;
            assert!((angle - want).abs() < 1e-12, "point {k}: {angle} vs {want}");
        }
        let chord = 2.0 * r * (std::f64::consts::PI / 13.0).sin();
        assert!((min_pairwise(&pts) - chord).abs() < 1e-12 * r);
    }

    #[test]
    fn sphere_points_on_surface_z_decreasing() {
        // The literal is π(3 − √5) correctly rounded; the f64 expression is 1 ulp off.
        assert!((GOLDEN_ANGLE - std::f64::consts::PI * (3.0 - 5f64.sqrt())).abs() < 1e-15);
        for n in [2, 3, 23, 24, 100, 2000] {
            let r = 20.0;
            let pts = sphere(n, r);
            for (i, p) in pts.iter().enumerate() {
                assert!((p.norm() - r).abs() <= 1e-12 * r, "n {n} point {i}");
            }
            assert!(pts.windows(2).all(|w| w[0].z > w[1].z), "n {n}");
            // Symmetric heights, so the centroid's z is 0 up to rounding.
            let mean_z = pts.iter().map(|p| p.z).sum::<f64>() / n as f64;
            assert!(mean_z.abs() < 1e-12 * r, "n {n}: {mean_z}");
        }
    }

    /// Measured ratio d_min / √(4πr²/N) of the sphere lattice.
    fn sphere_ratio(n: usize, r: f64) -> f64 {
        sphere_min_spacing(n, r) / (4.0 * std::f64::consts::PI * r * r / n as f64).sqrt()
    }

    /// The bound the docs of `sphere_min_spacing` state for `n` points.
    fn documented_bound(n: usize) -> f64 {
        if n >= 100 {
            0.916
        } else if n >= 24 {
            0.882
        } else {
            0.757
        }
    }

    #[test]
    fn sphere_spacing_against_ideal() {
        for (n, want) in [(100, 0.917), (500, 0.923), (2000, 0.924)] {
            let ratio = sphere_ratio(n, 20.0);
            println!("sphere N = {n}: d_min / sqrt(4 pi r^2 / N) = {ratio:.4}");
            assert!(ratio >= documented_bound(n), "N {n}: {ratio}");
            assert!(
                (ratio - want).abs() < 0.0005,
                "N {n}: {ratio} vs documented {want}"
            );
        }
    }

    #[test]
    fn sphere_min_spacing_is_brute_force_min() {
        for n in (2..=80).chain([100, 257, 500, 2000]) {
            for r in [1.0, 17.3] {
                let exact = min_pairwise(&sphere(n, r));
                assert_eq!(sphere_min_spacing(n, r), exact, "n {n} r {r}");
                assert!(sphere_ratio(n, r) >= documented_bound(n), "n {n} r {r}");
            }
        }
    }

    /// Re-measures the documented rule for every N up to 20 000 (about three minutes
    /// on 2 vCPUs at opt-level 2): `cargo test -- --ignored`.
    #[test]
    #[ignore]
    fn sphere_rule_every_count_to_20000() {
        let mut worst = [(f64::INFINITY, 0); 3];
        for n in 2..=20_000 {
            let ratio = sphere_ratio(n, 1.0);
            assert!(ratio >= documented_bound(n), "N {n}: {ratio}");
            for (slot, from) in worst.iter_mut().zip([2, 24, 100]) {
                if n >= from && ratio < slot.0 {
                    *slot = (ratio, n);
                }
            }
        }
        println!("worst (ratio, N) for N >= 2, 24, 100: {worst:?}");
    }

    #[test]
    fn text_swarm_dots() {
        let p = 3.0;
        let pts = text("SWARM", p, 1).unwrap();
        assert_eq!(pts.len(), glyph_count("SWARM").unwrap());
        assert_eq!(pts.len(), 86);
        let d = min_pairwise(&pts);
        assert!((d - p).abs() <= 1e-12 * p, "min spacing {d}");
        assert!(pts.iter().all(|q| q.z == 0.0));
        // Glyph cells span 29 columns (5·5 + 4 gaps) and 7 rows, centred.
        assert_eq!(text_size_px("SWARM", 1), Ok((29, 7)));
        assert_eq!(bbox_centre(&pts), Vec3::zeros());
        // First dot: 'S' row 0 column 1 (".####"), top-left of the block.
        assert_eq!(pts[0], Vec3::new((1.0 - 14.0) * p, 3.0 * p, 0.0));
    }

    #[test]
    fn glyph_counts_of_sample_texts() {
        for (s, n) in [
            ("SWARM", 86),
            ("SWARMSHOW", 151),
            ("HELLO", 73),
            ("2026", 62),
        ] {
            println!("glyph_count({s:?}) = {:?}", glyph_count(s));
            assert_eq!(glyph_count(s), Ok(n), "{s}");
        }
        assert_eq!(glyph_count(""), Ok(0));
        assert_eq!(glyph_count(" \n "), Ok(0));
        assert_eq!(text("", 3.0, 1), Ok(vec![]));
    }

    #[test]
    fn unknown_glyph_names_char_and_position() {
        let err = text("HI~", 3.0, 1).unwrap_err();
        assert_eq!(
            err,
            ShapeError::UnknownGlyph {
                ch: '~',
                position: 2,
                text: "HI~".to_owned()
            }
        );
        assert_eq!(glyph_count("HI~"), Err(err.clone()));
        assert!(err.to_string().contains("'~' at position 2"), "{err}");
        // Positions count chars (not bytes) and newlines.
        let e = glyph_count("A\nÉ").unwrap_err();
        assert!(matches!(
            e,
            ShapeError::UnknownGlyph {
                ch: 'É',
                position: 2,
                ..
            }
        ));
        let e = text("AB\té", 3.0, 1).unwrap_err();
        assert!(matches!(
            e,
            ShapeError::UnknownGlyph {
                ch: '\t',
                position: 2,
                ..
            }
        ));
        // No Unicode case mapping: 'é' has no glyph even though 'E' has.
        assert!(glyph_count("é").is_err());
    }

    #[test]
    fn lowercase_equals_uppercase() {
        let lower = text("swarm show 2026!", 3.0, 1).unwrap();
        let upper = text("SWARM SHOW 2026!", 3.0, 1).unwrap();
        assert_eq!(bits(&lower), bits(&upper));
        let all_lower = FONT_CHARS.to_ascii_lowercase();
        assert_eq!(text(&all_lower, 2.0, 0), text(FONT_CHARS, 2.0, 0));
    }

    #[test]
    fn font_table_is_well_formed() {
        let chars: String = FONT.iter().map(|g| g.ch).collect();
        assert_eq!(chars, FONT_CHARS);
        for g in &FONT {
            assert_eq!(g.rows.len(), GLYPH_ROWS, "{:?}", g.ch);
            for row in g.rows {
                assert_eq!(row.len(), GLYPH_COLS, "{:?} row {row:?}", g.ch);
                assert!(row.bytes().all(|b| b == b'#' || b == b'.'), "{:?}", g.ch);
            }
            // Only the space is blank, and no dot falls outside a glyph's advance.
            assert_eq!(g.dots().next().is_none(), g.ch == ' ', "{:?}", g.ch);
            assert!(g.dots().all(|(_, c)| c < g.width_px()), "{:?}", g.ch);
        }
        for (i, a) in FONT.iter().enumerate() {
            for b in &FONT[i + 1..] {
                assert_ne!(a.ch, b.ch);
                assert_ne!(a.rows, b.rows, "{:?} and {:?} look the same", a.ch, b.ch);
            }
        }
        assert_eq!(glyph(' ').map(Glyph::width_px), Some(SPACE_WIDTH_PX));
    }

    #[test]
    fn lines_are_stacked_and_centred() {
        let p = 2.0;
        // 'H' lights its full cell, so dot boxes equal cell boxes.
        let pts = text("HHH\nH", p, 1).unwrap();
        assert_eq!(text_size_px("HHH\nH", 1), Ok((17, 16)));
        assert_eq!(bbox_centre(&pts), Vec3::zeros());
        let (top, bottom): (Vec<Vec3>, Vec<Vec3>) = pts.iter().partition(|q| q.y > 0.0);
        assert_eq!((top.len(), bottom.len()), (51, 17));
        assert_eq!(bbox_centre(&bottom).x, 0.0, "second line centred");
        let gap = top.iter().map(|q| q.y).fold(f64::INFINITY, f64::min)
            - bottom.iter().map(|q| q.y).fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(gap, 3.0 * p, "two empty rows between lines");
        // A trailing newline adds an empty line below, which moves the text up.
        let up = text("H\n", p, 1).unwrap();
        assert_eq!(bbox_centre(&up), Vec3::new(0.0, 4.5 * p, 0.0));
        // Spaces count in the width that is centred.
        assert_eq!(text_size_px("H ", 1), Ok((9, 7)));
        assert_eq!(bbox_centre(&text("H ", p, 1).unwrap()).x, -2.0 * p);
    }

    #[test]
    fn too_wide_line_is_an_error() {
        let e = text("AB\nCD", 3.0, usize::MAX).unwrap_err();
        assert_eq!(
            e,
            ShapeError::TooWide {
                line: 0,
                letter_gap_px: usize::MAX
            }
        );
        // A single glyph per line has no gap, so this one is fine.
        assert_eq!(
            text("A\nB", 3.0, usize::MAX).map(|p| p.len()),
            glyph_count("A\nB")
        );
        assert_eq!(
            text_size_px("A\nBC", usize::MAX - 10).map(|s| s.0),
            Ok(usize::MAX)
        );
    }

    #[test]
    fn same_input_same_bits() {
        assert_eq!(bits(&sphere(777, 13.0)), bits(&sphere(777, 13.0)));
        assert_eq!(bits(&ring(50, 9.0)), bits(&ring(50, 9.0)));
        let a = text("SWARM\nSHOW", 3.0, 1).unwrap();
        let b = text("SWARM\nSHOW", 3.0, 1).unwrap();
        assert_eq!(bits(&a), bits(&b));
    }

    /// Characters `text` accepts, for the property tests.
    fn text_strategy() -> impl Strategy<Value = String> {
        let accepted: Vec<char> = FONT_CHARS.chars().chain('a'..='z').chain(['\n']).collect();
        proptest::collection::vec(proptest::sample::select(accepted), 0..14)
            .prop_map(|cs| cs.into_iter().collect())
    }

    proptest! {
        /// Property "text is sound": for any accepted text, `text` gives
        /// `glyph_count` points, all in the plane, pairwise at least a pixel apart,
        /// the same bits on a second call, and a block centred on the origin.
        #[test]
        fn text_is_sound(s in text_strategy(), pixel in 0.5f64..10.0, gap in 0usize..4) {
            let pts = text(&s, pixel, gap).unwrap();
            prop_assert_eq!(Ok(pts.len()), glyph_count(&s));
            prop_assert!(pts.iter().all(|q| q.z == 0.0));
            prop_assert!(min_pairwise(&pts) >= pixel * (1.0 - 1e-12));
            prop_assert_eq!(bits(&pts), bits(&text(&s, pixel, gap).unwrap()));
            let (w, h) = text_size_px(&s, gap).unwrap();
            for q in &pts {
                prop_assert!(q.x.abs() <= (w as f64 - 1.0) / 2.0 * pixel * (1.0 + 1e-12));
                prop_assert!(q.y.abs() <= (h as f64 - 1.0) / 2.0 * pixel * (1.0 + 1e-12));
            }
        }

        /// Property "any text, no panic": `text` and `glyph_count` agree, and an
        /// `UnknownGlyph` names the first char without a glyph and its index.
        #[test]
        fn any_text_no_panic(s in ".{0,12}") {
            let drawn = text(&s, 3.0, 1).map(|p| p.len());
            prop_assert_eq!(&drawn, &glyph_count(&s));
            let first_bad = s.chars().enumerate().find(|&(_, c)| c != '\n' && glyph(c).is_none());
            match (drawn, first_bad) {
                (Ok(_), None) => {}
                (Err(ShapeError::UnknownGlyph { ch, position, .. }), Some((i, c))) => {
                    prop_assert_eq!((ch, position), (c, i));
                }
                (other, bad) => prop_assert!(false, "{:?} vs {:?}", other, bad),
            }
        }

        /// Property "lattices are sized and centred": grid, cube and line have the
        /// product of their counts and their bounding box centred on the origin.
        #[test]
        fn lattices_sized_and_centred(
            nx in 1usize..7, ny in 1usize..7, nz in 1usize..7, s in 0.1f64..10.0,
        ) {
            let g = grid(nx, ny, s);
            let c = cube([nx, ny, nz], s);
            let l = line(nx, s);
            prop_assert_eq!((g.len(), c.len(), l.len()), (nx * ny, nx * ny * nz, nx));
            for pts in [&g, &c, &l] {
                prop_assert!(bbox_centre(pts).norm() <= 1e-12 * s);
            }
        }
    }
}
