use super::*;
use crate::rng::SplitMix64;

/// A standard normal from the test's own portable generator (Box–Muller).
fn normal(r: &mut SplitMix64) -> f64 {
    let u1 = 1.0 - r.uniform();
    let u2 = r.uniform();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

fn rtk_float() -> ErrorModel {
    let axis = |s: f64| AxisErrorModel {
        common: GaussMarkov {
            sigma_m: 0.2 * s,
            tau_s: 120.0,
        },
        drone: GaussMarkov {
            sigma_m: 0.1 * s,
            tau_s: 30.0,
        },
        white_m: 0.02 * s,
    };
    ErrorModel {
        horizontal: axis(1.0),
        vertical: axis(1.7),
        velocity_mps: 0.05,
    }
}

fn accel() -> AccelModel {
    AccelModel {
        noise_density: 0.004,
        bias_random_walk: 0.006,
        initial_bias_sigma: 0.05,
    }
}

/// One exact Gauss–Markov step of `x` over `dt`.
fn gm(x: f64, g: GaussMarkov, dt: f64, r: &mut SplitMix64) -> f64 {
    let phi = (-dt / g.tau_s).exp();
    phi * x + g.sigma_m * (1.0 - phi * phi).sqrt() * normal(r)
}

struct Flight {
    nees: Vec<f64>,
    est_rms: f64,
    gnss_rms: f64,
}

/// A drone on a known trajectory (a different sine per axis), its accelerometer with
/// white noise and a bias random walk at 500 Hz, its receiver at 10 Hz with 0.1 s of
/// latency and the errors of `errors`, for `seconds`: the filter's NEES at every fix
/// after 20 s, and the RMS position error of the estimate and of the raw fixes.
fn fly(seconds: f64, errors: ErrorModel, seed: u64) -> Flight {
    let mut r = SplitMix64(seed);
    let (dt, latency) = (0.002, 0.1);
    let w = Vec3::new(0.21, 0.13, 0.08);
    let amp = Vec3::new(20.0, 15.0, 8.0);
    let truth = |t: f64| {
        let p = Vec3::from_fn(|k, _| amp[k] * (w[k] * t).sin());
        let v = Vec3::from_fn(|k, _| amp[k] * w[k] * (w[k] * t).cos());
        let a = Vec3::from_fn(|k, _| -amp[k] * w[k] * w[k] * (w[k] * t).sin());
        (p, v, a)
    };
    let am = accel();
    let mut bias = Vec3::from_fn(|_, _| am.initial_bias_sigma * normal(&mut r));
    let axis = |k: usize| {
        if k == 2 {
            errors.vertical
        } else {
            errors.horizontal
        }
    };
    let mut e_c = Vec3::from_fn(|k, _| axis(k).common.sigma_m * normal(&mut r));
    let mut e_d = Vec3::from_fn(|k, _| axis(k).drone.sigma_m * normal(&mut r));
    let (p0, v0, _) = truth(0.0);
    let mut f = NavFilter::new(p0, v0, 0.5, 0.2, am, errors);
    let steps = (seconds / dt).round() as usize;
    let every = (0.1 / dt).round() as usize;
    let lag = (latency / dt).round() as usize;
    let mut pending: std::collections::VecDeque<(usize, Vec3)> = Default::default();
    let (mut nees, mut se, mut sg, mut n) = (Vec::new(), 0.0, 0.0, 0usize);
    for step in 1..=steps {
        let t = step as f64 * dt;
        let (_, _, a) = truth(t - 0.5 * dt);
        for k in 0..3 {
            bias[k] += am.bias_random_walk * dt.sqrt() * normal(&mut r);
        }
        let noise = Vec3::from_fn(|_, _| am.noise_density / dt.sqrt() * normal(&mut r));
        f.predict(a + bias + noise, dt);
        if step % every == 0 {
            // The receiver measures now; the fix arrives `latency` later.
            for k in 0..3 {
                e_c[k] = gm(e_c[k], axis(k).common, 0.1, &mut r);
                e_d[k] = gm(e_d[k], axis(k).drone, 0.1, &mut r);
            }
            let (p, _, _) = truth(t);
            let white = Vec3::from_fn(|k, _| axis(k).white_m * normal(&mut r));
            pending.push_back((step + lag, p + e_c + e_d + white));
        }
        if let Some(&(due, z)) = pending.front()
            && due == step
        {
            pending.pop_front();
            f.update_position(z, latency);
            let (p, v, _) = truth(t);
            if t > 20.0 {
                nees.push(f.nees(p, v));
                se += (f.position() - p).norm_squared();
                // The raw fix taken as the position now (what a drone without a
                // filter would fly on).
                sg += (z - p).norm_squared();
                n += 1;
            }
        }
    }
    Flight {
        nees,
        est_rms: (se / n as f64).sqrt(),
        gnss_rms: (sg / n as f64).sqrt(),
    }
}

/// The 0.5 % and 99.5 % points of χ² with 6 degrees of freedom.
const CHI2_6_LOW: f64 = 0.676;
const CHI2_6_HIGH: f64 = 18.548;

/// Consistency: over 20 minutes on RTK float, the NEES of position and velocity lies
/// within the two-sided 99 % χ²(6) bounds for at least 95 % of the fixes, and its mean
/// is within 15 % of 6 (a filter twice too confident puts ~16 % of the samples above
/// the upper bound and doubles the mean; twice too cautious halves it).
#[test]
fn the_filter_is_consistent_with_its_covariance() {
    for seed in [1u64, 2, 3] {
        let f = fly(1200.0, rtk_float(), seed);
        let inside = f
            .nees
            .iter()
            .filter(|&&x| (CHI2_6_LOW..=CHI2_6_HIGH).contains(&x))
            .count() as f64
            / f.nees.len() as f64;
        let mean = f.nees.iter().sum::<f64>() / f.nees.len() as f64;
        eprintln!(
            "seed {seed}: {inside:.4} of {} fixes inside, mean NEES {mean:.3}",
            f.nees.len()
        );
        assert!(
            inside >= 0.95,
            "seed {seed}: {inside:.3} inside, mean {mean:.2}"
        );
        assert!(
            (mean - 6.0).abs() <= 0.9,
            "seed {seed}: mean NEES {mean:.2}"
        );
    }
}

/// The estimate beats flying on the raw fixes: the white noise is filtered and the
/// 0.1 s of latency (2 m at 20 m/s… here up to 4 m/s: 0.4 m) is made up.
#[test]
fn the_estimate_beats_the_raw_fixes() {
    let f = fly(600.0, rtk_float(), 7);
    eprintln!(
        "estimate RMS {:.4} m, raw fixes {:.4} m",
        f.est_rms, f.gnss_rms
    );
    assert!(
        f.est_rms < 0.9 * f.gnss_rms,
        "estimate {:.4} m, raw {:.4} m",
        f.est_rms,
        f.gnss_rms
    );
}

/// A mode change restarts the error states from the new mode's prior, and a fix that
/// jumps with the mode does not drag the estimate with it.
#[test]
fn a_mode_change_restarts_the_gnss_error_states() {
    let mut f = NavFilter::new(Vec3::zeros(), Vec3::zeros(), 0.1, 0.1, accel(), rtk_float());
    for _ in 0..500 {
        f.predict(Vec3::zeros(), 0.002);
    }
    f.update_position(Vec3::new(0.3, -0.2, 0.1), 0.1);
    let mut fix = rtk_float();
    fix.horizontal.common.sigma_m = 1.5;
    fix.vertical.common.sigma_m = 2.5;
    f.set_mode(fix);
    for k in 0..3 {
        let want = if k == 2 { 2.5f64 } else { 1.5 };
        assert_eq!(f.axes[k].p[(3, 3)], want * want);
        assert_eq!(f.axes[k].x[3], 0.0);
        assert_eq!(f.axes[k].p[(0, 3)], 0.0);
    }
    // A fix 1 m off right after the change is taken as the new mode's error, not as
    // a jump of the drone: the estimate moves by a few percent of it.
    let before = f.position();
    f.update_position(before + Vec3::new(1.0, 0.0, 0.0), 0.1);
    let moved = (f.position() - before).norm();
    assert!(moved < 0.05, "{moved}");
}

/// The filter on the sensor models themselves (`crate::sensors`: the default receiver
/// with its field-common and per-drone errors and 0.12 s latency, the iris IMU at
/// 500 Hz with a tilting body), through a correction outage: RTK fixed, corrections
/// lost at 200 s (float at 215 s, plain fix at 260 s), back at 400 s (fixed again at
/// 410 s). The filter follows the receiver's mode; its NEES stays within the χ²(6)
/// bounds for at least 95 % of the fixes after the first 20 s, and it beats the raw
/// fixes in every mode.
#[test]
fn the_filter_flies_on_the_sensor_models_through_an_outage() {
    use crate::sensors::gnss::{GnssCommon, GnssConfig, GnssMode, GnssReceiver};
    use crate::sensors::imu::{Imu, ImuConfig, ImuTruth, attitude_from_euler};
    let (seed, drone) = (11u64, 3u32);
    let gnss = GnssConfig::default();
    let imu_cfg = ImuConfig::default();
    let dt = 0.002;
    let w = Vec3::new(0.21, 0.13, 0.08);
    let amp = Vec3::new(20.0, 15.0, 8.0);
    let truth = |t: f64| {
        let p = Vec3::from_fn(|k, _| amp[k] * (w[k] * t).sin() + if k == 2 { 30.0 } else { 0.0 });
        let v = Vec3::from_fn(|k, _| amp[k] * w[k] * (w[k] * t).cos());
        let a = Vec3::from_fn(|k, _| -amp[k] * w[k] * w[k] * (w[k] * t).sin());
        let tilt = Vec3::new(0.05 * (0.3 * t).sin(), 0.04 * (0.2 * t).cos(), 0.0);
        (p, v, a, tilt)
    };
    let mut common = GnssCommon::new(&gnss, seed);
    let mut receiver = GnssReceiver::new(&gnss, seed, drone, GnssMode::RtkFixed);
    let mut imu = Imu::new(&imu_cfg, seed, drone);
    let (p0, v0, _, _) = truth(0.0);
    let mut mode = GnssMode::RtkFixed;
    let mut f = NavFilter::new(
        p0,
        v0,
        0.3,
        0.1,
        AccelModel::from_imu(&imu_cfg.accelerometer),
        ErrorModel::from_gnss(gnss.errors(mode)),
    );
    let every = (gnss.period_s() / dt).round() as u64;
    let mut pending = std::collections::VecDeque::new();
    let (mut inside, mut count) = (0usize, 0usize);
    // Per mode: Σ squared error of the estimate, of the raw fix, fixes.
    let mut err = [[0.0f64; 2]; 3];
    let mut fixes = [0usize; 3];
    let ticks = (600.0 / dt) as u64;
    for tick in 0..ticks {
        let t = tick as f64 * dt;
        if tick % every == 0 {
            if tick > 0 {
                common.step();
            }
            let corrections = !(200.0..400.0).contains(&t);
            let (p, v, _, _) = truth(t);
            let fix = receiver.step(&common, corrections, p, v);
            pending.push_back(fix);
        }
        // Deliver what is due (latency after its time of validity).
        while let Some(fix) = pending.front().copied() {
            if gnss.delivery_time_s(&fix) > t + 1e-9 {
                break;
            }
            pending.pop_front();
            if fix.mode != mode {
                mode = fix.mode;
                f.set_mode(ErrorModel::from_gnss(gnss.errors(mode)));
            }
            f.update_position(fix.position, t - fix.t_valid_s);
            let (p, v, _, _) = truth(t);
            if t > 20.0 {
                let x = f.nees(p, v);
                inside += usize::from((CHI2_6_LOW..=CHI2_6_HIGH).contains(&x));
                count += 1;
                let m = mode.index();
                err[m][0] += (f.position() - p).norm_squared();
                err[m][1] += (fix.position - p).norm_squared();
                fixes[m] += 1;
            }
        }
        let (_, _, a, tilt) = truth(t + 0.5 * dt);
        let attitude = attitude_from_euler(tilt);
        let sample = imu.step(
            tick,
            dt,
            &ImuTruth {
                accel_world_mps2: a,
                attitude,
                omega_body_radps: Vec3::zeros(),
            },
        );
        let accel_world =
            attitude * sample.specific_force_mps2 + Vec3::new(0.0, 0.0, -imu_cfg.gravity_mps2);
        f.predict(accel_world, dt);
    }
    let share = inside as f64 / count as f64;
    eprintln!("NEES inside the 99 % bounds for {share:.4} of {count} fixes");
    assert!(share >= 0.95, "{share}");
    for m in 0..3 {
        assert!(fixes[m] > 100, "mode {m}: {} fixes", fixes[m]);
        let (est, raw) = (
            (err[m][0] / fixes[m] as f64).sqrt(),
            (err[m][1] / fixes[m] as f64).sqrt(),
        );
        eprintln!(
            "mode {m}: estimate RMS {est:.4} m, raw fixes {raw:.4} m over {} fixes",
            fixes[m]
        );
        assert!(est < raw, "mode {m}: estimate {est} m, raw {raw} m");
    }
}
