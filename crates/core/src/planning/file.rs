//! Plan files (docs/design.md §8: "the leader's B-spline (control points, degree, knot
//! vector, timing) and the planner's statistics; bincode with a versioned header, plus
//! CSV export").
//!
//! Binary layout: the 8 bytes [`MAGIC`], the format version as a little-endian `u32`
//! ([`FORMAT_VERSION`]), then the [`Plan`] encoded by bincode 2's serde layer with
//! `bincode::config::standard()`. f64 values are stored bit-exactly, so save → load →
//! save reproduces the file byte for byte. This module only encodes and decodes; the
//! file I/O (`Plan::save`, `Plan::load`, written whole) is the runtime's (`swarmshow_runtime::files::PlanFile`).
//!
//! JSON export (for other tools) with the keys `degree`, `knots`, `control_points`,
//! `duration_s`, `time_map`, `waypoints`, `stats`; its `time_map.formula` states u(t).

use std::path::{Path, PathBuf};

use super::{Plan, PlanError, Result};

/// First bytes of every plan file.
pub const MAGIC: [u8; 8] = *b"SWSHPLAN";
/// Version of the binary layout; bump it when [`Plan`] changes shape.
pub const FORMAT_VERSION: u32 = 1;

/// How another program rebuilds P_0(t) from the JSON, word for word.
pub const TIME_MAP_FORMULA: &str = "P_0(t) = P(u(t)) where P is the clamped B-spline of `degree` over \
`knots` and `control_points` (de Boor / Cox-de Boor), u in [knots[degree], knots[len-degree-1]] = [0, u_max]. \
u(t) is a chain of phases [t0, duration, u0, rate0, rate1]; for t <= 0: u = 0; for t >= duration_s: u = u_max; \
otherwise take the last phase with t0 <= t, tau = t - t0, w = pi / duration, dr = rate1 - rate0: \
u = u0 + rate0 tau + dr/2 (tau - sin(w tau)/w), du/dt = rate0 + dr/2 (1 - cos(w tau)), \
d2u/dt2 = dr w/2 sin(w tau). Velocity = P'(u) du/dt, acceleration = P''(u) (du/dt)^2 + P'(u) d2u/dt2; \
both are 0 outside [0, duration_s].";

impl Plan {
    /// The plan file's bytes: header, then the bincode payload.
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let payload =
            bincode::serde::encode_to_vec(self, bincode::config::standard()).map_err(|e| {
                PlanError::Format {
                    path: PathBuf::from("<plan>"),
                    reason: format!("cannot encode: {}", crate::codec::describe_encode(&e)),
                }
            })?;
        let mut out = Vec::with_capacity(12 + payload.len());
        out.extend_from_slice(&MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&payload);
        Ok(out)
    }

    /// A plan from a file's bytes; `path` only names the source in errors.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Self> {
        let bad = |reason: String| PlanError::Format {
            path: path.to_path_buf(),
            reason,
        };
        if bytes.len() < 12 || bytes[..8] != MAGIC {
            return Err(bad("not a swarmshow plan file (bad magic)".into()));
        }
        let version = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
        if version != FORMAT_VERSION {
            return Err(bad(format!(
                "plan format version {version}; this build reads version {FORMAT_VERSION}"
            )));
        }
        let (plan, used): (Plan, usize) =
            // Bounded: a damaged length prefix is an error, not a huge allocation.
            bincode::serde::decode_from_slice(
                &bytes[12..],
                bincode::config::standard().with_limit::<{ 1 << 30 }>(),
            )
                .map_err(|e| bad(format!("damaged plan: {}", crate::codec::describe_decode(&e))))?;
        if used != bytes.len() - 12 {
            return Err(bad(format!(
                "{} trailing bytes after the plan",
                bytes.len() - 12 - used
            )));
        }
        plan.check()
            .map_err(|e| bad(format!("inconsistent plan: {e}")))?;
        Ok(plan)
    }

    /// The JSON export as a value (see the module docs for the keys).
    pub fn to_json(&self) -> serde_json::Value {
        let tm = self.time_map();
        serde_json::json!({
            "format": "swarmshow-plan",
            "version": FORMAT_VERSION,
            "degree": self.spline().degree(),
            "knots": self.spline().knots(),
            "control_points": self.spline().control_points(),
            "duration_s": self.duration(),
            "time_map": {
                "kind": "cosine_blend_phases",
                "u_max": tm.u_max,
                "phases": tm
                    .phases
                    .iter()
                    .map(|p| [p.t0, p.duration, p.u0, p.rate0, p.rate1])
                    .collect::<Vec<_>>(),
                "formula": TIME_MAP_FORMULA,
            },
            "waypoints": self.waypoints(),
            "stats": self.stats(),
        })
    }

    /// Samples every `dt` seconds from 0 to the end (the end included) as CSV with the
    /// header `t,x,y,z,vx,vy,vz,ax,ay,az` (s, m, m/s, m/s²).
    pub fn to_csv(&self, dt: f64) -> Result<String> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(PlanError::invalid(
                "dt",
                format!("{dt} must be finite and > 0 s"),
            ));
        }
        let steps = (self.duration() / dt).ceil();
        if steps > 1e8 {
            return Err(PlanError::invalid(
                "dt",
                format!(
                    "{dt} s gives {steps} rows for a {:.1} s path; allowed at most 1e8",
                    self.duration()
                ),
            ));
        }
        let mut out = String::from("t,x,y,z,vx,vy,vz,ax,ay,az\n");
        let n = steps as u64;
        for i in 0..=n {
            let t = (i as f64 * dt).min(self.duration());
            let s = self.sample(t);
            out.push_str(&format!(
                "{t},{},{},{},{},{},{},{},{},{}\n",
                s.p.x, s.p.y, s.p.z, s.v.x, s.v.y, s.v.z, s.a.x, s.a.y, s.a.z
            ));
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Airspace;
    use crate::planning::{LeaderConfig, make_plan};

    fn plan() -> Plan {
        let leader = LeaderConfig {
            waypoints: vec![
                [0.0, 0.0, 2.0],
                [5.0, 1.0, 3.0],
                [8.0, 6.0, 3.0],
                [12.0, 6.0, 4.0],
                [14.0, 2.0, 4.0],
            ],
            ..LeaderConfig::default()
        };
        let air = Airspace {
            min: [-5.0, -5.0, 0.0],
            max: [20.0, 20.0, 10.0],
        };
        make_plan(&leader, None, &[], &air, 1, &mut |_, _| {}).unwrap()
    }

    #[test]
    fn bytes_round_trip_bit_for_bit() {
        let p = plan();
        let first = p.to_bytes().unwrap();
        let back = Plan::from_bytes(&first, Path::new("x.plan")).unwrap();
        assert_eq!(back, p);
        assert_eq!(back.to_bytes().unwrap(), first);
    }

    #[test]
    fn damaged_files_are_refused() {
        let p = plan();
        let bytes = p.to_bytes().unwrap();
        let path = Path::new("x.plan");
        let e = Plan::from_bytes(b"hello world!!", path)
            .unwrap_err()
            .to_string();
        assert!(e.contains("bad magic"), "{e}");
        let mut v2 = bytes.clone();
        v2[8] = 2;
        assert!(
            Plan::from_bytes(&v2, path)
                .unwrap_err()
                .to_string()
                .contains("version 2")
        );
        assert!(Plan::from_bytes(&bytes[..bytes.len() - 5], path).is_err());
        let mut extra = bytes;
        extra.push(0);
        assert!(
            Plan::from_bytes(&extra, path)
                .unwrap_err()
                .to_string()
                .contains("trailing")
        );
    }

    #[test]
    fn json_rebuilds_the_path() {
        let p = plan();
        let j = p.to_json();
        let degree = j["degree"].as_u64().unwrap() as usize;
        let knots: Vec<f64> = serde_json::from_value(j["knots"].clone()).unwrap();
        let ctrl: Vec<[f64; 3]> = serde_json::from_value(j["control_points"].clone()).unwrap();
        let tm = &j["time_map"];
        let phases: Vec<[f64; 5]> = serde_json::from_value(tm["phases"].clone()).unwrap();
        let u_max = tm["u_max"].as_f64().unwrap();
        let total = j["duration_s"].as_f64().unwrap();
        let last = phases.last().unwrap();
        assert!((total - (last[0] + last[1])).abs() < 1e-12);
        // An independent rebuild from the documented formula: u(t), then Cox–de Boor.
        let u_of = |t: f64| {
            if t <= 0.0 {
                return 0.0;
            }
            if t >= total {
                return u_max;
            }
            let ph = phases.iter().rev().find(|p| p[0] <= t).unwrap();
            let (tau, w, dr) = (t - ph[0], std::f64::consts::PI / ph[1], ph[4] - ph[3]);
            ph[2] + ph[3] * tau + dr / 2.0 * (tau - (w * tau).sin() / w)
        };
        fn basis(i: usize, l: usize, u: f64, t: &[f64], last: bool) -> f64 {
            if l == 0 {
                let inside = t[i] <= u && u < t[i + 1];
                let at_end = last
                    && u == t[i + 1]
                    && t[i] < t[i + 1]
                    && t[i + 1..].iter().all(|&k| k == t[i + 1]);
                return if inside || at_end { 1.0 } else { 0.0 };
            }
            let mut v = 0.0;
            if t[i + l] > t[i] {
                v += (u - t[i]) / (t[i + l] - t[i]) * basis(i, l - 1, u, t, last);
            }
            if t[i + l + 1] > t[i + 1] {
                v += (t[i + l + 1] - u) / (t[i + l + 1] - t[i + 1])
                    * basis(i + 1, l - 1, u, t, last);
            }
            v
        }
        for i in 0..=50 {
            let t = total * i as f64 / 50.0;
            let u = u_of(t);
            let mut x = [0.0; 3];
            for (m, cp) in ctrl.iter().enumerate() {
                let b = basis(m, degree, u, &knots, true);
                for k in 0..3 {
                    x[k] += b * cp[k];
                }
            }
            let s = p.sample(t);
            assert!(
                (s.p - crate::Vec3::from(x)).norm() < 1e-9,
                "t={t}: {:?} vs {x:?}",
                s.p
            );
        }
    }

    #[test]
    fn csv_has_the_header_and_ends_at_rest() {
        let p = plan();
        let csv = p.to_csv(0.1).unwrap();
        let mut lines = csv.lines();
        assert_eq!(lines.next(), Some("t,x,y,z,vx,vy,vz,ax,ay,az"));
        let last: Vec<f64> = csv
            .lines()
            .last()
            .unwrap()
            .split(',')
            .map(|v| v.parse().unwrap())
            .collect();
        assert_eq!(last.len(), 10);
        assert!((last[0] - p.duration()).abs() < 1e-12);
        assert!(last[4..].iter().all(|v| v.abs() < 1e-9));
        assert!(p.to_csv(0.0).unwrap_err().to_string().contains("dt"));
    }
}
