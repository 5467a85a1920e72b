//! The data embedded in the page: a [`Scene`] quantised, delta-coded across frames,
//! deflated and written as base64, and the decoder of the same bytes (the page's
//! JavaScript does the same steps; the tests hold both to the samples).
//!
//! Layout of the inflated blob, little-endian:
//!
//! | bytes | what |
//! |---|---|
//! | 8 | magic `SWVIEW1\0` |
//! | 4 | u32: length L of the header |
//! | L | header, JSON: names, times, quantiser, world, events, violations, charts, failsafe changes, and the offset and length of every section |
//! | … | sections, each starting on a 4-byte boundary |
//!
//! Sections:
//!
//! - `positions` (and `ghosts`, the designed positions, when the scene has them): u16
//!   per coordinate, frame-major, each frame x of every drone, then y, then z. The value
//!   is q = round((p − origin) / step) on each axis, with origin and step fitted to the
//!   extent of every position of the scene: step = extent / 65535, so the error of a
//!   decoded coordinate is at most step / 2 (plus the f32 rounding of the scene, 8 µm
//!   at 100 m). Frame 0 holds q itself; frame 1 the difference q₁ − q₀; every later
//!   frame the second difference q_k − 2 q_{k−1} + q_{k−2} (all mod 2¹⁶): a drone at
//!   rest or at constant velocity codes as zeros, which deflate shrinks to almost
//!   nothing. A non-finite coordinate codes as 0 (the origin).
//! - `colours`: u8 R, G, B per drone, frame-major; frame 0 itself, later frames the
//!   difference from the previous frame (mod 2⁸).
//! - `flag_index` (u32 × frames + 1), `flag_drone` (u32), `flag_bits` (u8): the drones
//!   breaking a check in frame k are `flag_drone[flag_index[k]..flag_index[k+1]]`.
//! - `pair_index` (u32 × frames + 1), `pair_ij` (u32 pairs): the close pairs of each
//!   frame the same way.
//!
//! The header's `failsafe` is the scene's failsafe changes as `[frame, drone, action]`
//! triples (`msg::failsafe::ACTION_*` codes), frame order, and `failsafe_actions` the
//! names of the codes: a drone's action changes a few times in a flight at most, so
//! the changes are smaller than any per-frame section.
//!
//! The blob is compressed with raw deflate (RFC 1951), which every current browser
//! inflates natively (`DecompressionStream("deflate-raw")`), so the page needs no
//! library and no network.

use std::io::{Read, Write};

use serde_json::{Value, json};

use swarmshow_core::msg::failsafe as fs;

use super::ViewError;
use super::scene::Scene;

/// First bytes of the inflated blob.
pub const MAGIC: &[u8; 8] = b"SWVIEW1\0";

/// Largest value of a quantised coordinate.
const Q_MAX: f64 = 65535.0;

/// Maps a coordinate to u16 and back on each axis: p ≈ origin + q · step.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Quantiser {
    /// Lowest coordinate per axis, m.
    pub origin: [f64; 3],
    /// One quantisation step per axis, m (extent / 65535; 1 mm for an empty extent).
    pub step: [f64; 3],
}

impl Quantiser {
    /// The quantiser covering every finite coordinate of `points`.
    pub fn fit<'a>(points: impl Iterator<Item = &'a [f32; 3]>) -> Self {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in points {
            for c in 0..3 {
                let x = p[c] as f64;
                if x.is_finite() {
                    lo[c] = lo[c].min(x);
                    hi[c] = hi[c].max(x);
                }
            }
        }
        let mut origin = [0.0; 3];
        let mut step = [1e-3; 3];
        for c in 0..3 {
            if lo[c] <= hi[c] {
                origin[c] = lo[c];
                let extent = hi[c] - lo[c];
                if extent > 0.0 {
                    step[c] = extent / Q_MAX;
                }
            }
        }
        Self { origin, step }
    }

    /// Quantised coordinate `c` of `x`.
    pub fn q(&self, c: usize, x: f32) -> u16 {
        let x = x as f64;
        if !x.is_finite() {
            return 0;
        }
        ((x - self.origin[c]) / self.step[c])
            .round()
            .clamp(0.0, Q_MAX) as u16
    }

    /// The coordinate `c` that `q` stands for, m.
    pub fn dq(&self, c: usize, q: u16) -> f64 {
        self.origin[c] + q as f64 * self.step[c]
    }

    /// The largest error of a decoded coordinate of a finite sample inside the
    /// extent, m: half the largest step.
    pub fn max_error_m(&self) -> f64 {
        0.5 * self.step.iter().copied().fold(0.0, f64::max)
    }
}

/// Quantise and delta-code frames of positions (module docs).
pub fn encode_positions(frames: &[Vec<[f32; 3]>], q: &Quantiser) -> Vec<u8> {
    let n = frames.first().map_or(0, Vec::len);
    let mut out = Vec::with_capacity(frames.len() * n * 6);
    let mut prev: Vec<u16> = vec![0; 3 * n];
    let mut prev2: Vec<u16> = vec![0; 3 * n];
    let mut cur: Vec<u16> = vec![0; 3 * n];
    for (k, f) in frames.iter().enumerate() {
        for c in 0..3 {
            for (i, p) in f.iter().enumerate() {
                cur[c * n + i] = q.q(c, p[c]);
            }
        }
        for j in 0..3 * n {
            let v = match k {
                0 => cur[j],
                1 => cur[j].wrapping_sub(prev[j]),
                _ => cur[j]
                    .wrapping_sub(prev[j].wrapping_mul(2))
                    .wrapping_add(prev2[j]),
            };
            out.extend_from_slice(&v.to_le_bytes());
        }
        std::mem::swap(&mut prev2, &mut prev);
        prev.copy_from_slice(&cur);
    }
    out
}

/// Undo [`encode_positions`]: quantised values per frame, `[c * n + i]`.
pub fn decode_positions(bytes: &[u8], frames: usize, n: usize) -> Result<Vec<Vec<u16>>, ViewError> {
    if bytes.len() != frames * n * 6 {
        return Err(ViewError::Decode(format!(
            "positions: {} bytes for {frames} frames of {n} drones",
            bytes.len()
        )));
    }
    let mut out: Vec<Vec<u16>> = Vec::with_capacity(frames);
    for k in 0..frames {
        let row = &bytes[k * n * 6..(k + 1) * n * 6];
        let d = row
            .chunks_exact(2)
            .map(|b| u16::from_le_bytes([b[0], b[1]]));
        let q: Vec<u16> = match k {
            0 => d.collect(),
            1 => d.zip(&out[0]).map(|(d, p)| d.wrapping_add(*p)).collect(),
            _ => d
                .zip(out[k - 1].iter().zip(&out[k - 2]))
                .map(|(d, (p, p2))| d.wrapping_add(p.wrapping_mul(2)).wrapping_sub(*p2))
                .collect(),
        };
        out.push(q);
    }
    Ok(out)
}

fn encode_colours(frames: &[Vec<[u8; 3]>]) -> Vec<u8> {
    let n = frames.first().map_or(0, Vec::len);
    let mut out = Vec::with_capacity(frames.len() * n * 3);
    for (k, f) in frames.iter().enumerate() {
        for (i, c) in f.iter().enumerate() {
            for (ch, &v) in c.iter().enumerate() {
                out.push(if k == 0 {
                    v
                } else {
                    v.wrapping_sub(frames[k - 1][i][ch])
                });
            }
        }
    }
    out
}

/// Undo the colour coding: RGB per frame, `[3 i + channel]`.
pub fn decode_colours(bytes: &[u8], frames: usize, n: usize) -> Result<Vec<Vec<u8>>, ViewError> {
    if bytes.len() != frames * n * 3 {
        return Err(ViewError::Decode(format!(
            "colours: {} bytes for {frames} frames of {n} drones",
            bytes.len()
        )));
    }
    let mut out: Vec<Vec<u8>> = Vec::with_capacity(frames);
    for k in 0..frames {
        let row = &bytes[k * n * 3..(k + 1) * n * 3];
        let c: Vec<u8> = if k == 0 {
            row.to_vec()
        } else {
            row.iter()
                .zip(&out[k - 1])
                .map(|(d, p)| d.wrapping_add(*p))
                .collect()
        };
        out.push(c);
    }
    Ok(out)
}

/// Per-frame index of a frame-ordered list: entries of frame k are `idx[k]..idx[k+1]`.
fn frame_index(frames: usize, frame_of: impl Iterator<Item = u32>) -> Vec<u32> {
    let mut counts = vec![0u32; frames + 1];
    for f in frame_of {
        counts[f as usize + 1] += 1;
    }
    for k in 1..=frames {
        counts[k] += counts[k - 1];
    }
    counts
}

fn u32s(v: impl Iterator<Item = u32>) -> Vec<u8> {
    v.flat_map(u32::to_le_bytes).collect()
}

/// NaN as null (JSON has no NaN).
fn series(v: &[f32]) -> Value {
    Value::Array(
        v.iter()
            .map(|&x| {
                if x.is_finite() {
                    json!((x as f64 * 1e4).round() / 1e4)
                } else {
                    Value::Null
                }
            })
            .collect(),
    )
}

/// The inflated blob of a scene and its quantiser (module docs).
pub fn blob(scene: &Scene) -> Result<(Vec<u8>, Quantiser), ViewError> {
    let frames = scene.times.len();
    let n = scene.drones();
    let ghosts = scene.ghosts.iter().flatten();
    let q = Quantiser::fit(scene.positions.iter().chain(ghosts).flatten());
    let mut sections: Vec<(&str, Vec<u8>)> =
        vec![("positions", encode_positions(&scene.positions, &q))];
    if let Some(g) = &scene.ghosts {
        sections.push(("ghosts", encode_positions(g, &q)));
    }
    sections.push(("colours", encode_colours(&scene.colours)));
    sections.push((
        "flag_index",
        u32s(frame_index(frames, scene.flags.iter().map(|f| f.0)).into_iter()),
    ));
    sections.push(("flag_drone", u32s(scene.flags.iter().map(|f| f.1))));
    sections.push(("flag_bits", scene.flags.iter().map(|f| f.2).collect()));
    sections.push((
        "pair_index",
        u32s(frame_index(frames, scene.pairs.iter().map(|p| p.0)).into_iter()),
    ));
    sections.push(("pair_ij", u32s(scene.pairs.iter().flat_map(|p| [p.1, p.2]))));
    let c = &scene.charts;
    let mut header = json!({
        "format": "swarmshow-view",
        "version": 1,
        "name": scene.name,
        "kind": scene.kind,
        "drones": n,
        "frames": frames,
        "fps": scene.fps,
        "times_ms": scene.times.iter().map(|t| (t * 1000.0).round() as u64).collect::<Vec<_>>(),
        "names": scene.names,
        "quantiser": q,
        "lost_s": scene.lost_s,
        "homes": scene.homes,
        "obstacles": scene.obstacles,
        "airspace": scene.airspace,
        "leader": scene.leader,
        "timeline": scene.timeline,
        "events": scene.events,
        "violations": scene.violations,
        "limits": scene.limits,
        "failsafe": scene.failsafe.iter().map(|&(k, i, a)| [k, i, u32::from(a)]).collect::<Vec<_>>(),
        "failsafe_actions": (0..=fs::ACTION_LANDED).map(fs::action_name).collect::<Vec<_>>(),
        "charts": {
            "altitude_max_m": series(&c.altitude_max_m),
            "speed_xy_max_mps": series(&c.speed_xy_max_mps),
            "climb_max_mps": series(&c.climb_max_mps),
            "descent_max_mps": series(&c.descent_max_mps),
            "closest_m": series(&c.closest_m),
            "drift_max_m": series(&c.drift_max_m),
            "drift_rms_m": series(&c.drift_rms_m),
        },
    });
    // Section offsets depend on the header's length, which depends on the offsets:
    // lay the sections out after a header padded to a fixed size.
    let mut table = serde_json::Map::new();
    let mut offset = 0usize;
    for (name, bytes) in &sections {
        table.insert(
            (*name).to_string(),
            json!({ "offset": offset, "bytes": bytes.len() }),
        );
        offset += bytes.len().div_ceil(4) * 4;
    }
    header["sections"] = Value::Object(table);
    let text =
        serde_json::to_string(&header).map_err(|e| ViewError::Decode(format!("header: {e}")))?;
    let start = (12 + text.len()).div_ceil(4) * 4;
    let mut out = Vec::with_capacity(start + offset);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(text.as_bytes());
    out.resize(start, b' ');
    for (_, bytes) in &sections {
        out.extend_from_slice(bytes);
        out.resize(out.len().div_ceil(4) * 4, 0);
    }
    // Offsets in the header are relative to the end of the padded header.
    Ok((out, q))
}

/// Raw deflate of `bytes`.
pub fn deflate(bytes: &[u8]) -> Result<Vec<u8>, ViewError> {
    let mut enc = flate2::write::DeflateEncoder::new(
        Vec::with_capacity(bytes.len() / 8),
        flate2::Compression::new(6),
    );
    enc.write_all(bytes)
        .and_then(|_| enc.finish())
        .map_err(|e| ViewError::Decode(format!("deflate: {e}")))
}

/// Raw inflate of `bytes`.
pub fn inflate(bytes: &[u8]) -> Result<Vec<u8>, ViewError> {
    let mut out = Vec::new();
    flate2::read::DeflateDecoder::new(bytes)
        .read_to_end(&mut out)
        .map_err(|e| ViewError::Decode(format!("inflate: {e}")))?;
    Ok(out)
}

const B64: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

/// Standard base64 with padding (RFC 4648).
pub fn base64(bytes: &[u8]) -> String {
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let v = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= c.len() {
                out.push(B64[(v >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// Undo [`base64`] (whitespace and padding ignored).
pub fn unbase64(text: &str) -> Result<Vec<u8>, ViewError> {
    let mut out = Vec::with_capacity(text.len() / 4 * 3);
    let (mut acc, mut bits) = (0u32, 0u32);
    for ch in text.bytes() {
        let v = match ch {
            b'A'..=b'Z' => ch - b'A',
            b'a'..=b'z' => ch - b'a' + 26,
            b'0'..=b'9' => ch - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            b'=' | b' ' | b'\n' | b'\r' | b'\t' => continue,
            _ => return Err(ViewError::Decode(format!("base64: byte {ch:#x}"))),
        };
        acc = acc << 6 | v as u32;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Ok(out)
}

/// A blob read back: the header and the decoded positions and colours.
#[derive(Debug, Clone)]
pub struct Decoded {
    /// The header JSON.
    pub header: Value,
    /// Drones.
    pub drones: usize,
    /// Frames.
    pub frames: usize,
    /// The quantiser.
    pub quantiser: Quantiser,
    /// Positions per frame and drone, m (dequantised).
    pub positions: Vec<Vec<[f64; 3]>>,
    /// Ghosts per frame and drone, m.
    pub ghosts: Option<Vec<Vec<[f64; 3]>>>,
    /// Colours per frame and drone.
    pub colours: Vec<Vec<[u8; 3]>>,
    /// The failsafe changes (frame, drone, action), as [`Scene::failsafe`].
    pub failsafe: Vec<(u32, u32, u8)>,
}

/// The header's failsafe changes, each checked against the scene's size (absent: none).
fn decode_failsafe(
    v: &Value,
    frames: usize,
    drones: usize,
) -> Result<Vec<(u32, u32, u8)>, ViewError> {
    let bad = |m: String| ViewError::Decode(format!("failsafe: {m}"));
    let Some(list) = v.as_array() else {
        return if v.is_null() {
            Ok(Vec::new())
        } else {
            Err(bad("not a list".into()))
        };
    };
    list.iter()
        .map(|e| {
            let t = e
                .as_array()
                .filter(|t| t.len() == 3)
                .ok_or_else(|| bad(format!("{e} is not [frame, drone, action]")))?;
            let n = |j: usize| {
                t[j].as_u64()
                    .ok_or_else(|| bad(format!("{e}: not a number")))
            };
            let (k, i, a) = (n(0)?, n(1)?, n(2)?);
            if k as usize >= frames || i as usize >= drones || a > u64::from(u8::MAX) {
                return Err(bad(format!(
                    "{e} is outside {frames} frames of {drones} drones"
                )));
            }
            Ok((k as u32, i as u32, a as u8))
        })
        .collect()
}

/// Read an inflated blob back (what the page does, in Rust).
pub fn decode(blob: &[u8]) -> Result<Decoded, ViewError> {
    let bad = |m: &str| ViewError::Decode(m.to_string());
    if blob.len() < 12 || &blob[..8] != MAGIC {
        return Err(bad("not a swarmshow view blob"));
    }
    let len = u32::from_le_bytes([blob[8], blob[9], blob[10], blob[11]]) as usize;
    let text = blob
        .get(12..12 + len)
        .ok_or_else(|| bad("header runs past the end"))?;
    let header: Value =
        serde_json::from_slice(text).map_err(|e| ViewError::Decode(format!("header: {e}")))?;
    let start = (12 + len).div_ceil(4) * 4;
    let num = |v: &Value| v.as_u64().ok_or_else(|| bad("header: expected a number"));
    let section = |name: &str| -> Result<Option<&[u8]>, ViewError> {
        let Some(s) = header["sections"].get(name) else {
            return Ok(None);
        };
        let off = start + num(&s["offset"])? as usize;
        let bytes = num(&s["bytes"])? as usize;
        blob.get(off..off + bytes)
            .map(Some)
            .ok_or_else(|| bad("section runs past the end"))
    };
    let drones = num(&header["drones"])? as usize;
    let frames = num(&header["frames"])? as usize;
    let qv = &header["quantiser"];
    let arr = |v: &Value| -> Result<[f64; 3], ViewError> {
        let a = v.as_array().ok_or_else(|| bad("quantiser"))?;
        let g = |i: usize| {
            a.get(i)
                .and_then(Value::as_f64)
                .ok_or_else(|| bad("quantiser"))
        };
        Ok([g(0)?, g(1)?, g(2)?])
    };
    let quantiser = Quantiser {
        origin: arr(&qv["origin"])?,
        step: arr(&qv["step"])?,
    };
    let dq = |bytes: &[u8]| -> Result<Vec<Vec<[f64; 3]>>, ViewError> {
        Ok(decode_positions(bytes, frames, drones)?
            .into_iter()
            .map(|f| {
                (0..drones)
                    .map(|i| [0, 1, 2].map(|c| quantiser.dq(c, f[c * drones + i])))
                    .collect()
            })
            .collect())
    };
    let positions = dq(section("positions")?.ok_or_else(|| bad("no positions"))?)?;
    let ghosts = section("ghosts")?.map(dq).transpose()?;
    let colours = decode_colours(
        section("colours")?.ok_or_else(|| bad("no colours"))?,
        frames,
        drones,
    )?
    .into_iter()
    .map(|f| f.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
    .collect();
    let failsafe = decode_failsafe(&header["failsafe"], frames, drones)?;
    Ok(Decoded {
        header,
        drones,
        frames,
        quantiser,
        positions,
        ghosts,
        colours,
        failsafe,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_round_trips_every_length() {
        for n in 0..70usize {
            let bytes: Vec<u8> = (0..n).map(|i| (i * 37 + 11) as u8).collect();
            assert_eq!(unbase64(&base64(&bytes)).expect("decodes"), bytes);
        }
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
        assert_eq!(base64(b"fo"), "Zm8=");
    }

    #[test]
    fn positions_decode_within_half_a_step() {
        let frames: Vec<Vec<[f32; 3]>> = (0..50)
            .map(|k| {
                (0..7)
                    .map(|i| {
                        let t = k as f32 * 0.1;
                        [
                            i as f32 * 3.0 + t * t,
                            -20.0 + (t * 2.0).sin() * 5.0,
                            1.0 + t * 0.7,
                        ]
                    })
                    .collect()
            })
            .collect();
        let q = Quantiser::fit(frames.iter().flatten());
        let d = decode_positions(&encode_positions(&frames, &q), 50, 7).expect("decodes");
        for (k, f) in frames.iter().enumerate() {
            for (i, p) in f.iter().enumerate() {
                for c in 0..3 {
                    let x = q.dq(c, d[k][c * 7 + i]);
                    assert!((x - p[c] as f64).abs() <= q.step[c] / 2.0 + 1e-9);
                }
            }
        }
    }

    #[test]
    fn bad_failsafe_changes_are_refused_not_panicked_on() {
        let ok = serde_json::json!([[0, 1, 2], [3, 0, 5]]);
        assert_eq!(
            decode_failsafe(&ok, 4, 2).expect("valid"),
            [(0, 1, 2), (3, 0, 5)]
        );
        assert!(
            decode_failsafe(&Value::Null, 4, 2)
                .expect("absent")
                .is_empty()
        );
        for bad in [
            serde_json::json!([[4, 0, 2]]),
            serde_json::json!([[0, 2, 2]]),
            serde_json::json!([[0, 0, 256]]),
            serde_json::json!([[0, 0]]),
            serde_json::json!([[0, -1, 2]]),
            serde_json::json!("hold"),
        ] {
            let e = decode_failsafe(&bad, 4, 2).expect_err("refused");
            assert!(e.to_string().contains("failsafe"), "{e}");
        }
    }

    #[test]
    fn colours_round_trip_exactly() {
        let frames: Vec<Vec<[u8; 3]>> = (0..20u8)
            .map(|k| (0..5u8).map(|i| [k.wrapping_mul(13), i, 255 - k]).collect())
            .collect();
        let d = decode_colours(&encode_colours(&frames), 20, 5).expect("decodes");
        for k in 0..20 {
            assert_eq!(d[k], frames[k].concat());
        }
    }
}
