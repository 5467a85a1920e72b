//! CSV cells and numbers, shared by the drone CSV and the static-formation CSV: the
//! non-blank lines of a text, a row split into (trimmed, maybe double-quoted) cells, and the
//! parsing of times, coordinates and colour channels with messages naming the bad cell.

use std::borrow::Cow;

use super::{Limit, MAX_ABS_COORD_M, MAX_TIME_MS, Result, SkybrushError};

/// The non-blank lines of a text: (1-based line number, line without `\r`).
/// Refuses a line over `max_line_bytes`.
pub(super) fn data_lines<'a>(
    file: &'a str,
    text: &'a str,
    max_line_bytes: usize,
) -> impl Iterator<Item = Result<(usize, &'a str)>> + 'a {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    text.split('\n')
        .enumerate()
        .filter_map(move |(index, raw)| {
            let line = raw.strip_suffix('\r').unwrap_or(raw);
            let number = index + 1;
            if line.len() > max_line_bytes {
                return Some(Err(SkybrushError::TooLarge {
                    file: file.to_owned(),
                    what: Limit::LineBytes { line: number },
                    found: line.len() as u64,
                    limit: max_line_bytes as u64,
                }));
            }
            if line.trim().is_empty() {
                None
            } else {
                Some(Ok((number, line)))
            }
        })
}

fn is_pad(c: char) -> bool {
    c == ' ' || c == '\t'
}

/// Splits one CSV line into `cells` (cleared first). Cells are trimmed of spaces and
/// tabs; a cell may be double-quoted (`"Drone, 1"`, `""` for a quote inside).
/// Quoted cells cannot span lines (no row of these formats needs that).
pub(super) fn split_cells<'a>(line: &'a str, cells: &mut Vec<Cow<'a, str>>) -> Result<(), String> {
    cells.clear();
    let mut rest = line;
    loop {
        let start = rest.trim_start_matches(is_pad);
        if let Some(quoted) = start.strip_prefix('"') {
            let mut value = String::new();
            let mut escaped = false;
            let mut tail = quoted;
            let content_end;
            loop {
                let Some(q) = tail.find('"') else {
                    return Err(format!("unterminated quoted cell in `{line}`"));
                };
                if tail[q + 1..].starts_with('"') {
                    value.push_str(&tail[..=q]);
                    tail = &tail[q + 2..];
                    escaped = true;
                } else {
                    value.push_str(&tail[..q]);
                    content_end = quoted.len() - tail.len() + q;
                    tail = &tail[q + 1..];
                    break;
                }
            }
            cells.push(if escaped {
                Cow::Owned(value)
            } else {
                Cow::Borrowed(&quoted[..content_end])
            });
            let after = tail.trim_start_matches(is_pad);
            if after.is_empty() {
                return Ok(());
            }
            match after.strip_prefix(',') {
                Some(next) => rest = next,
                None => return Err(format!("text after a closing quote in `{line}`")),
            }
        } else {
            match start.find(',') {
                Some(comma) => {
                    cells.push(Cow::Borrowed(start[..comma].trim_end_matches(is_pad)));
                    rest = &start[comma + 1..];
                }
                None => {
                    cells.push(Cow::Borrowed(start.trim_end_matches(is_pad)));
                    return Ok(());
                }
            }
        }
    }
}

/// A whole non-negative number: ASCII digits, optionally followed by `.` and zeros
/// (`250`, `250.0`), as tools that store times as floats print them.
fn parse_whole(cell: &str) -> Option<u64> {
    let (int, frac) = match cell.split_once('.') {
        Some((int, frac)) => (int, Some(frac)),
        None => (cell, None),
    };
    if int.is_empty() || !int.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    if frac.is_some_and(|f| !f.bytes().all(|b| b == b'0')) {
        return None;
    }
    int.parse().ok()
}

pub(super) fn parse_time(cell: &str) -> Result<u64, String> {
    let ms = parse_whole(cell).ok_or_else(|| {
        format!("time `{cell}` is not a whole, non-negative number of milliseconds")
    })?;
    if ms > MAX_TIME_MS {
        return Err(format!(
            "time {ms} ms is after the latest allowed sample time, {MAX_TIME_MS} ms (24 h)"
        ));
    }
    Ok(ms)
}

fn parse_coord(cell: &str, axis: &str) -> Result<f64, String> {
    let value: f64 = cell
        .parse()
        .map_err(|_| format!("{axis} `{cell}` is not a number (metres)"))?;
    if !value.is_finite() || value.abs() > MAX_ABS_COORD_M {
        return Err(format!(
            "{axis} `{cell}` is not a finite coordinate within ±{MAX_ABS_COORD_M} m"
        ));
    }
    // Adding +0.0 turns -0.0 into +0.0 and changes nothing else.
    Ok(value + 0.0)
}

fn parse_channel(cell: &str, channel: &str) -> Result<u8, String> {
    parse_whole(cell)
        .and_then(|v| u8::try_from(v).ok())
        .ok_or_else(|| format!("{channel} `{cell}` is not a whole number from 0 to 255"))
}

pub(super) fn parse_colour(cells: &[Cow<'_, str>]) -> Result<[u8; 3], String> {
    Ok([
        parse_channel(&cells[0], "Red")?,
        parse_channel(&cells[1], "Green")?,
        parse_channel(&cells[2], "Blue")?,
    ])
}

pub(super) fn parse_position(cells: &[Cow<'_, str>]) -> Result<[f64; 3], String> {
    Ok([
        parse_coord(&cells[0], "x")?,
        parse_coord(&cells[1], "y")?,
        parse_coord(&cells[2], "z")?,
    ])
}

/// Checks the column count of a row against 4 or 7 and the file's first data row.
pub(super) fn check_columns(
    found: usize,
    first: &mut Option<(usize, usize)>,
    line: usize,
    columns: &str,
) -> Result<(), String> {
    if found != 4 && found != 7 {
        return Err(format!(
            "expected 4 columns ({columns}) or 7 (with Red, Green, Blue), found {found}"
        ));
    }
    match *first {
        None => *first = Some((found, line)),
        Some((n, first_line)) if n != found => {
            return Err(format!(
                "{found} columns, but the first data row (line {first_line}) has {n}"
            ));
        }
        Some(_) => {}
    }
    Ok(())
}
