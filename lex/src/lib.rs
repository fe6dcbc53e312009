//! What the two text formats share (the timeline, `docs/timeline.md`, and
//! the song, `docs/song.md`): their decimal numbers and the line and column
//! of a byte, so both parse and locate errors alike; and the times of both
//! builds' command lines, read as those numbers. `no_std`, no
//! dependencies, no allocator.

#![no_std]

/// A finite decimal number: `[+-]digits[.digits][(e|E)[+-]digits]` with at
/// least one digit before the exponent. Small on purpose: `str::parse::<f32>`
/// brings in more code than the whole parser, and the 64 KiB build has
/// room for neither.
pub fn decimal(s: &str) -> Option<f32> {
    let b = s.as_bytes();
    let mut i = 0;
    let negative = matches!(b.first(), Some(b'-'));
    if matches!(b.first(), Some(b'-' | b'+')) {
        i = 1;
    }
    // Up to 19 significant digits in an integer; more only move the exponent.
    let (mut mantissa, mut exponent, mut digits, mut seen_dot) = (0u64, 0i32, 0, false);
    while i < b.len() {
        match b[i] {
            c @ b'0'..=b'9' => {
                if mantissa < 1_000_000_000_000_000_000 {
                    mantissa = mantissa * 10 + (c - b'0') as u64;
                    exponent -= seen_dot as i32;
                } else {
                    exponent += !seen_dot as i32;
                }
                digits += 1;
            }
            b'.' if !seen_dot => seen_dot = true,
            _ => break,
        }
        i += 1;
    }
    if digits == 0 {
        return None;
    }
    if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
        let (e, end) = exponent_at(b, i + 1)?;
        exponent += e;
        i = end;
    }
    if i != b.len() {
        return None;
    }
    let v = scale(mantissa as f64, exponent);
    let v = if negative { -v } else { v } as f32;
    v.is_finite().then_some(v)
}

/// The exponent's digits from byte `i` on (after the `e`): its value,
/// capped, and where it ends; `None` when it has no digits.
fn exponent_at(b: &[u8], mut i: usize) -> Option<(i32, usize)> {
    let sign = match b.get(i) {
        Some(b'-') => -1,
        Some(b'+') => 1,
        _ => 0,
    };
    i += (sign != 0) as usize;
    let start = i;
    let mut e = 0i32;
    while i < b.len() && b[i].is_ascii_digit() {
        e = (e * 10 + (b[i] - b'0') as i32).min(10_000);
        i += 1;
    }
    if i == start {
        return None;
    }
    Some((if sign < 0 { -e } else { e }, i))
}

/// `v` × 10^`e`, in steps of powers of ten up to 1e22 (exact in f64).
fn scale(mut v: f64, mut e: i32) -> f64 {
    while e > 0 {
        let step = e.min(22);
        v *= POW10[step as usize];
        e -= step;
    }
    while e < 0 && v != 0.0 {
        let step = (-e).min(22);
        v /= POW10[step as usize];
        e += step;
    }
    v
}

/// Why a text is not a time (see [`seconds`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NotSeconds {
    /// Not a number [`decimal`] reads.
    NotANumber,
    /// A number below zero.
    Negative,
}

/// A time in seconds as every command line reads it (`--start`, `--hold`,
/// `--time`, `--frame`, in both builds): a [`decimal`] number, not negative.
pub fn seconds(text: &str) -> Result<f32, NotSeconds> {
    match decimal(text) {
        Some(t) if t < 0.0 => Err(NotSeconds::Negative),
        Some(t) => Ok(t),
        None => Err(NotSeconds::NotANumber),
    }
}

const POW10: [f64; 23] = {
    let mut t = [1.0; 23];
    let mut i = 1;
    while i < 23 {
        t[i] = t[i - 1] * 10.0;
        i += 1;
    }
    t
};

/// The 1-based line and column of byte `at` of `src` (clamped to its end),
/// which need not be valid UTF-8: the column counts the characters (the
/// bytes that start one) before it on its line.
pub fn line_column(src: &[u8], at: usize) -> (u32, u32) {
    let before = &src[..at.min(src.len())];
    let line_start = before.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let line = before.iter().filter(|&&b| b == b'\n').count() as u32 + 1;
    let column = before[line_start..].iter().filter(|&&b| b & 0xc0 != 0x80).count() as u32 + 1;
    (line, column)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimal_agrees_with_the_standard_parser() {
        for s in ["0", "-0", "1", "+2.5", "-0.125", ".5", "5.", "3.14159265358979", "1e3", "2.5E-3", "-7e+2", "0.1", "0.2", "0.3",
            "6400000", "1e-30", "123456789012345678901234", "0.000000000000000000000000000001234", "1e38", "3.4e38"] {
            let want: f32 = s.parse().unwrap();
            let got = decimal(s).unwrap_or_else(|| panic!("`{s}` did not parse"));
            // f64 arithmetic then one rounding to f32: at most one ulp off.
            let ulps = (got.to_bits() as i64 - want.to_bits() as i64).abs();
            assert!(ulps <= 1, "`{s}`: {got} vs {want} ({ulps} ulps)");
        }
    }

    #[test]
    fn seconds_are_decimals_that_are_not_negative() {
        assert_eq!(seconds("1e1"), Ok(10.0));
        assert_eq!(seconds(".5"), Ok(0.5));
        assert_eq!(seconds("-0"), Ok(-0.0));
        assert_eq!(seconds("-1"), Err(NotSeconds::Negative));
        for s in ["", "abc", "nan", "inf", "1e39", "-x"] {
            assert_eq!(seconds(s), Err(NotSeconds::NotANumber), "`{s}`");
        }
    }

    #[test]
    fn decimal_rejects_what_is_not_a_number() {
        for s in ["", "-", "+", ".", "e5", "1e", "1e+", "1.2.3", "abc", "1x", "--1", "nan", "inf", "1e39", "0x10", "1,5"] {
            assert_eq!(decimal(s), None, "`{s}` should not parse");
        }
    }

    #[test]
    fn line_column_counts_lines_and_characters() {
        let src = "ab\ncé d\n";
        assert_eq!(line_column(src.as_bytes(), 0), (1, 1));
        assert_eq!(line_column(src.as_bytes(), 2), (1, 3));
        assert_eq!(line_column(src.as_bytes(), 3), (2, 1));
        // `é` is two bytes and one column; `d` is byte 7.
        assert_eq!(line_column(src.as_bytes(), 7), (2, 4));
        // Past the end: the end.
        assert_eq!(line_column(src.as_bytes(), 100), (3, 1));
        // Not UTF-8: a stray continuation byte starts no character.
        assert_eq!(line_column(b"a\x80\xffb", 3), (1, 3));
    }
}
