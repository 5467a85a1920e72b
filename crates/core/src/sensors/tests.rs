//! Sensor statistics and contracts: over long static runs the measured σ and correlation
//! time of every GNSS error part match the configured ones (10 %), the white noises
//! match their σ (5 %), the IMU's bias random walk grows as B² T (10 %); the outage
//! state machine switches modes at the configured times; the same (seed, drone, epoch)
//! gives the same bits whatever order drones are stepped in; validation names the field.

use super::imu::{attitude_from_euler, body_rates};
use super::*;
use crate::Vec3;

/// Sample σ and lag-1 correlation time τ̂ = −Δt / ln ρ₁ of a series.
fn sigma_and_tau(xs: &[f64], dt: f64) -> (f64, f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n;
    let cov1 = xs
        .windows(2)
        .map(|w| (w[0] - mean) * (w[1] - mean))
        .sum::<f64>()
        / (n - 1.0);
    let rho = cov1 / var;
    (var.sqrt(), -dt / rho.ln())
}

fn sigma(xs: &[f64]) -> f64 {
    sigma_and_tau(xs, 1.0).0
}

fn close(what: &str, measured: f64, configured: f64, tolerance: f64) {
    let rel = (measured - configured).abs() / configured;
    println!(
        "{what}: measured {measured:.6}, configured {configured:.6}, off {:.2} %",
        rel * 100.0
    );
    assert!(
        rel < tolerance,
        "{what}: measured {measured}, configured {configured}"
    );
}

/// A configuration whose correlation times are short enough that 200,000 epochs at
/// 10 Hz hold thousands of them, different per mode and part so a mix-up shows.
fn short_tau_config() -> GnssConfig {
    let mut c = GnssConfig::default();
    for (k, e) in [&mut c.rtk_fixed, &mut c.rtk_float, &mut c.fix]
        .into_iter()
        .enumerate()
    {
        e.tau_common_s = 2.0 + k as f64;
        e.tau_drone_s = 1.0 + 0.5 * k as f64;
    }
    c.validate().unwrap();
    c
}

const EPOCHS: u64 = 200_000;

#[test]
fn gauss_markov_parts_have_the_configured_sigma_and_tau() {
    let config = short_tau_config();
    let dt = config.period_s();
    let mut common = GnssCommon::new(&config, 11);
    let mut rx = GnssReceiver::new(&config, 11, 5, GnssMode::RtkFixed);
    // series[part][mode][axis]
    let mut series = vec![vec![vec![Vec::new(); 3]; 3]; 2];
    let mut white = vec![vec![Vec::new(); 3]; 1];
    for k in 0..EPOCHS {
        if k > 0 {
            common.step();
        }
        let fix = rx.step(&common, true, Vec3::zeros(), Vec3::zeros());
        assert_eq!(fix.mode, GnssMode::RtkFixed);
        for mode in GnssMode::ALL {
            let (c, d) = (common.error_m(mode), rx.drone_error_m(mode));
            for axis in 0..3 {
                series[0][mode.index()][axis].push(c[axis]);
                series[1][mode.index()][axis].push(d[axis]);
            }
        }
        let w = fix.position - common.error_m(fix.mode) - rx.drone_error_m(fix.mode);
        for axis in 0..3 {
            white[0][axis].push(w[axis]);
        }
    }
    for mode in GnssMode::ALL {
        let e = config.errors(mode);
        for (part, sig, tau) in [
            ("common", e.sigma_common(), e.tau_common_s),
            ("drone", e.sigma_drone(), e.tau_drone_s),
        ] {
            let p = usize::from(part == "drone");
            for (axis, name) in ["x", "y", "z"].iter().enumerate() {
                let (s, t) = sigma_and_tau(&series[p][mode.index()][axis], dt);
                close(
                    &format!("{} {part} σ_{name}", mode.name()),
                    s,
                    sig[axis],
                    0.10,
                );
                close(&format!("{} {part} τ_{name}", mode.name()), t, tau, 0.10);
            }
        }
    }
    let sw = config.rtk_fixed.sigma_white();
    for (axis, name) in ["x", "y", "z"].iter().enumerate() {
        close(
            &format!("rtk_fixed white σ_{name}"),
            sigma(&white[0][axis]),
            sw[axis],
            0.05,
        );
    }
}

#[test]
fn white_position_and_velocity_noise_of_each_mode() {
    // Each receiver is held in its mode: fixed with corrections throughout, fix
    // without any.
    let config = GnssConfig::default();
    for (mode, corrections) in [(GnssMode::RtkFixed, true), (GnssMode::Fix, false)] {
        let mut common = GnssCommon::new(&config, 3);
        let mut rx = GnssReceiver::new(&config, 3, 9 + mode as u32, mode);
        let mut pos = vec![Vec::new(); 3];
        let mut vel = vec![Vec::new(); 3];
        for k in 0..EPOCHS {
            if k > 0 {
                common.step();
            }
            let v_true = Vec3::new(1.0, -2.0, 0.5);
            let fix = rx.step(&common, corrections, Vec3::zeros(), v_true);
            assert_eq!(fix.mode, mode);
            let w = fix.position - common.error_m(mode) - rx.drone_error_m(mode);
            let u = fix.velocity - v_true;
            for axis in 0..3 {
                pos[axis].push(w[axis]);
                vel[axis].push(u[axis]);
            }
        }
        let e = config.errors(mode);
        for axis in 0..3 {
            close(
                &format!("{} white σ[{axis}]", mode.name()),
                sigma(&pos[axis]),
                e.sigma_white()[axis],
                0.05,
            );
            close(
                &format!("{} velocity σ[{axis}]", mode.name()),
                sigma(&vel[axis]),
                e.sigma_velocity_mps,
                0.05,
            );
        }
    }
}

#[test]
fn default_errors_follow_the_data_sheet_conversions() {
    let c = GnssConfig::default();
    c.validate().unwrap();
    let total = |e: &GnssModeErrors| {
        let s = |a: f64, b: f64, c: f64| (a * a + b * b + c * c).sqrt();
        (
            s(e.sigma_common_h_m, e.sigma_drone_h_m, e.sigma_white_h_m),
            s(e.sigma_common_v_m, e.sigma_drone_v_m, e.sigma_white_v_m),
        )
    };
    // RTK fixed: 0.011 m CEP and R50 at 1 km; fix: 1.5 m CEP, 2.0 m R50.
    let (h, v) = total(&c.rtk_fixed);
    assert!((h * gnss::CEP_PER_SIGMA - 0.011).abs() < 1e-12);
    assert!((v * gnss::R50_PER_SIGMA - 0.011).abs() < 1e-12);
    assert!(
        (1.5..=2.0).contains(&(v / h)),
        "vertical / horizontal {}",
        v / h
    );
    let (h, v) = total(&c.fix);
    assert!((h * gnss::CEP_PER_SIGMA - 1.5).abs() < 1e-12);
    assert!((v * gnss::R50_PER_SIGMA - 2.0).abs() < 1e-12);
    // The CEP constant is the median radius of a circular Gaussian: P(r ≤ CEP) = 1/2.
    let cep = gnss::CEP_PER_SIGMA;
    assert!((1.0 - (-cep * cep / 2.0).exp() - 0.5).abs() < 1e-15);
}

#[test]
fn default_correlation_times_hold_across_drones_and_seeds() {
    // With the default (long) τ one run is too short to measure them, so the ensemble
    // is used: x at epoch 0 and at epoch L over many keys, ρ(L) = e^{−L Δt / τ}.
    let config = GnssConfig::default();
    let dt = config.period_s();
    let lag = 300u64;
    let keys = 1500u32;
    let mut drone = vec![[Vec::new(), Vec::new()]; 3];
    let mut field = vec![[Vec::new(), Vec::new()]; 3];
    for key in 0..keys {
        let mut common = GnssCommon::new(&config, 1000 + u64::from(key));
        let mut rx = GnssReceiver::new(&config, 7, key, GnssMode::RtkFixed);
        for k in 0..=lag {
            if k > 0 {
                common.step();
            }
            rx.step(&common, true, Vec3::zeros(), Vec3::zeros());
            if k == 0 || k == lag {
                let at = usize::from(k == lag);
                for mode in GnssMode::ALL {
                    let (c, d) = (common.error_m(mode), rx.drone_error_m(mode));
                    // Normalised by each axis' σ so x, y and z pool.
                    let e = config.errors(mode);
                    for axis in 0..3 {
                        field[mode.index()][at].push(c[axis] / e.sigma_common()[axis]);
                        drone[mode.index()][at].push(d[axis] / e.sigma_drone()[axis]);
                    }
                }
            }
        }
    }
    for mode in GnssMode::ALL {
        let e = config.errors(mode);
        for (part, pairs, tau) in [
            ("common", &field[mode.index()], e.tau_common_s),
            ("drone", &drone[mode.index()], e.tau_drone_s),
        ] {
            let n = pairs[0].len() as f64;
            let var0 = pairs[0].iter().map(|x| x * x).sum::<f64>() / n;
            let var1 = pairs[1].iter().map(|x| x * x).sum::<f64>() / n;
            let cov = pairs[0]
                .iter()
                .zip(&pairs[1])
                .map(|(a, b)| a * b)
                .sum::<f64>()
                / n;
            let rho = cov / (var0 * var1).sqrt();
            close(
                &format!("{} {part} σ/σ_cfg at epoch 0", mode.name()),
                var0.sqrt(),
                1.0,
                0.10,
            );
            close(
                &format!("{} {part} σ/σ_cfg at epoch {lag}", mode.name()),
                var1.sqrt(),
                1.0,
                0.10,
            );
            close(
                &format!("{} {part} τ (ensemble)", mode.name()),
                -(lag as f64) * dt / rho.ln(),
                tau,
                0.10,
            );
        }
    }
}

/// The mode at every epoch of a correction timeline; `lost(k)` says corrections are
/// missing at epoch k.
fn modes(config: &GnssConfig, epochs: u64, lost: impl Fn(u64) -> bool) -> Vec<GnssMode> {
    let mut link = RtkOutage::new(config, GnssMode::RtkFixed);
    (0..epochs).map(|k| link.step(k, !lost(k))).collect()
}

/// First epoch at or after `from` in `mode`.
fn first(modes: &[GnssMode], from: usize, mode: GnssMode) -> usize {
    from + modes[from..].iter().position(|m| *m == mode).unwrap()
}

#[test]
fn outage_goes_fixed_float_fix_and_refixes_at_the_configured_times() {
    let config = GnssConfig::default();
    let o = config.outage;
    let rate = config.rate_hz;
    let at = |s: f64| (s * rate).round() as usize;
    // Lost from epoch 100 for 70 s (past float_to_fix), then back.
    let (lost_at, back_at) = (100, 100 + at(70.0));
    let m = modes(&config, 2000, |k| {
        (lost_at as u64..back_at as u64).contains(&k)
    });
    assert!(
        m[..lost_at + at(o.fixed_to_float_s)]
            .iter()
            .all(|m| *m == GnssMode::RtkFixed)
    );
    assert_eq!(
        first(&m, 0, GnssMode::RtkFloat),
        lost_at + at(o.fixed_to_float_s)
    );
    assert_eq!(first(&m, 0, GnssMode::Fix), lost_at + at(o.float_to_fix_s));
    assert!(
        m[lost_at + at(o.float_to_fix_s)..back_at]
            .iter()
            .all(|m| *m == GnssMode::Fix)
    );
    // Corrections back: float at once, fixed refix_s later, and stays fixed.
    assert_eq!(m[back_at], GnssMode::RtkFloat);
    assert_eq!(
        first(&m, back_at, GnssMode::RtkFixed),
        back_at + at(o.refix_s)
    );
    assert!(
        m[back_at + at(o.refix_s)..]
            .iter()
            .all(|m| *m == GnssMode::RtkFixed)
    );
    println!(
        "outage at epoch {lost_at}: float at {}, fix at {}, back at {back_at}, fixed at {}",
        first(&m, 0, GnssMode::RtkFloat),
        first(&m, 0, GnssMode::Fix),
        first(&m, back_at, GnssMode::RtkFixed)
    );

    // A gap shorter than fixed_to_float_s is bridged.
    let short = modes(&config, 1000, |k| {
        (100..100 + at(o.fixed_to_float_s) as u64 - 1).contains(&k)
    });
    assert!(short.iter().all(|m| *m == GnssMode::RtkFixed));
    // A gap between the two thresholds: float, then fixed refix_s after the return.
    let back = 100 + at(20.0);
    let mid = modes(&config, 1000, |k| (100..back as u64).contains(&k));
    assert_eq!(
        first(&mid, 0, GnssMode::RtkFloat),
        100 + at(o.fixed_to_float_s)
    );
    assert!(!mid.contains(&GnssMode::Fix));
    assert_eq!(first(&mid, back, GnssMode::RtkFixed), back + at(o.refix_s));
    // Custom timeline: the thresholds come from the configuration.
    let mut custom = config;
    custom.outage = RtkOutageConfig {
        fixed_to_float_s: 2.0,
        float_to_fix_s: 5.0,
        refix_s: 3.0,
    };
    let m = modes(&custom, 300, |k| (10..110).contains(&k));
    assert_eq!(first(&m, 0, GnssMode::RtkFloat), 30);
    assert_eq!(first(&m, 0, GnssMode::Fix), 60);
    assert_eq!(first(&m, 110, GnssMode::RtkFixed), 140);
}

#[test]
fn receiver_mode_and_errors_follow_the_link() {
    let config = GnssConfig::default();
    let mut common = GnssCommon::new(&config, 1);
    let mut rx = GnssReceiver::new(&config, 1, 0, GnssMode::RtkFixed);
    let truth = Vec3::new(10.0, 20.0, 30.0);
    let mut worst = [0.0f64; 3];
    for k in 0..3000 {
        if k > 0 {
            common.step();
        }
        let fix = rx.step(&common, k < 1000, truth, Vec3::zeros());
        assert_eq!(fix.t_valid_s, k as f64 / config.rate_hz);
        assert_eq!(
            config.delivery_time_s(&fix),
            fix.t_valid_s + config.latency_s
        );
        let m = fix.mode.index();
        worst[m] = worst[m].max((fix.position - truth).norm());
    }
    println!("largest error by mode (fixed, float, fix): {worst:?} m");
    assert_eq!(rx.mode(), GnssMode::Fix);
    assert!(worst[0] < 0.1 && worst[2] > 1.0, "{worst:?}");
}

#[test]
fn same_key_same_bits_in_any_stepping_order() {
    let config = GnssConfig::default();
    let drones: Vec<u32> = (0..8).collect();
    let run = |order: &[u32]| {
        let mut common = GnssCommon::new(&config, 42);
        let mut rx: Vec<GnssReceiver> = drones
            .iter()
            .map(|&d| GnssReceiver::new(&config, 42, d, GnssMode::RtkFixed))
            .collect();
        let mut imu: Vec<Imu> = drones
            .iter()
            .map(|&d| Imu::new(&ImuConfig::default(), 42, d))
            .collect();
        let mut out = vec![Vec::new(); drones.len()];
        for k in 0..400u64 {
            if k > 0 {
                common.step();
            }
            for &d in order {
                let i = d as usize;
                let fix = rx[i].step(
                    &common,
                    k % 200 < 150,
                    Vec3::new(d as f64, 0.0, 10.0),
                    Vec3::zeros(),
                );
                let truth = ImuTruth {
                    accel_world_mps2: Vec3::zeros(),
                    attitude: attitude_from_euler(Vec3::zeros()),
                    omega_body_radps: Vec3::zeros(),
                };
                let s = imu[i].step(k, 0.004, &truth);
                out[i].extend(
                    fix.position
                        .iter()
                        .chain(fix.velocity.iter())
                        .map(|x| x.to_bits()),
                );
                out[i].extend(
                    s.specific_force_mps2
                        .iter()
                        .chain(s.angular_velocity_radps.iter())
                        .map(|x| x.to_bits()),
                );
            }
        }
        out
    };
    let forward = run(&drones);
    let reverse: Vec<u32> = drones.iter().rev().copied().collect();
    let shuffled = [3, 7, 0, 5, 1, 6, 2, 4];
    assert_eq!(forward, run(&reverse));
    assert_eq!(forward, run(&shuffled));
    // Different drones draw different errors.
    assert_ne!(forward[0], forward[1]);
}

/// The IMU with biases switched off except what a test wants.
fn quiet_imu() -> ImuConfig {
    let mut c = ImuConfig::default();
    for n in [&mut c.gyroscope, &mut c.accelerometer] {
        n.random_walk = 0.0;
        n.turn_on_bias_sigma = 0.0;
    }
    c
}

#[test]
fn imu_white_noise_matches_the_noise_density() {
    let config = quiet_imu();
    let defaults = ImuConfig::default();
    let dt = 0.004;
    let mut imu = Imu::new(&config, 5, 2);
    let truth = ImuTruth {
        accel_world_mps2: Vec3::zeros(),
        attitude: attitude_from_euler(Vec3::zeros()),
        omega_body_radps: Vec3::zeros(),
    };
    let (mut f, mut w) = (vec![Vec::new(); 3], vec![Vec::new(); 3]);
    for k in 0..EPOCHS {
        let s = imu.step(k, dt, &truth);
        let fb = s.specific_force_mps2 - Vec3::new(0.0, 0.0, config.gravity_mps2);
        for axis in 0..3 {
            f[axis].push(fb[axis]);
            w[axis].push(s.angular_velocity_radps[axis]);
        }
    }
    for axis in 0..3 {
        close(
            &format!("accel white σ[{axis}]"),
            sigma(&f[axis]),
            defaults.accelerometer.noise_density / dt.sqrt(),
            0.05,
        );
        close(
            &format!("gyro white σ[{axis}]"),
            sigma(&w[axis]),
            defaults.gyroscope.noise_density / dt.sqrt(),
            0.05,
        );
    }
}

#[test]
fn imu_bias_random_walk_grows_as_b_squared_t() {
    // Pure random walk (τ_b = None) and the iris model's Gauss–Markov bias, over many
    // keyed drones: Var(b_T − b_0) = B² T, or B² τ/2 (1 − e^{−2T/τ}).
    let dt = 0.01;
    let steps = 2000u64;
    let t = dt * steps as f64;
    for pure in [true, false] {
        let mut config = ImuConfig::default();
        if pure {
            config.gyroscope.bias_correlation_time_s = None;
            config.accelerometer.bias_correlation_time_s = None;
        }
        let truth = ImuTruth {
            accel_world_mps2: Vec3::zeros(),
            attitude: attitude_from_euler(Vec3::zeros()),
            omega_body_radps: Vec3::zeros(),
        };
        let (mut da, mut dg) = (Vec::new(), Vec::new());
        for drone in 0..1000 {
            let mut imu = Imu::new(&config, 17, drone);
            let (a0, g0) = (imu.accel_bias(), imu.gyro_bias());
            for k in 0..steps {
                imu.step(k, dt, &truth);
            }
            da.extend((imu.accel_bias() - a0 * phi_t(&config.accelerometer, t)).iter());
            dg.extend((imu.gyro_bias() - g0 * phi_t(&config.gyroscope, t)).iter());
        }
        let mean_sq = |xs: &[f64]| xs.iter().map(|x| x * x).sum::<f64>() / xs.len() as f64;
        for (name, xs, n) in [
            ("accel", &da, &config.accelerometer),
            ("gyro", &dg, &config.gyroscope),
        ] {
            let expected = match n.bias_correlation_time_s {
                None => n.random_walk * n.random_walk * t,
                Some(tau) => {
                    n.random_walk * n.random_walk * tau / 2.0 * (1.0 - (-2.0 * t / tau).exp())
                }
            };
            close(
                &format!("{name} bias variance after {t} s (pure walk: {pure})"),
                mean_sq(xs),
                expected,
                0.10,
            );
        }
    }
}

/// e^{−T/τ}: how much of the initial bias is left after `t` s (1 for a pure walk).
fn phi_t(n: &InertialNoise, t: f64) -> f64 {
    n.bias_correlation_time_s
        .map_or(1.0, |tau| (-t / tau).exp())
}

#[test]
fn turn_on_bias_has_its_sigma() {
    let config = ImuConfig::default();
    let (mut a, mut g) = (Vec::new(), Vec::new());
    for drone in 0..20_000 {
        let imu = Imu::new(&config, 23, drone);
        a.extend(imu.accel_bias().iter());
        g.extend(imu.gyro_bias().iter());
    }
    close(
        "accel turn-on σ",
        sigma(&a),
        config.accelerometer.turn_on_bias_sigma,
        0.05,
    );
    close(
        "gyro turn-on σ",
        sigma(&g),
        config.gyroscope.turn_on_bias_sigma,
        0.05,
    );
}

#[test]
fn specific_force_is_gravity_rotated_into_the_body() {
    let mut config = quiet_imu();
    config.accelerometer.noise_density = 0.0;
    config.gyroscope.noise_density = 0.0;
    let mut imu = Imu::new(&config, 1, 0);
    let theta = Vec3::new(0.1, -0.2, 0.7);
    let r = attitude_from_euler(theta);
    // R e_z is the plant's thrust direction (docs of dynamics::quadrotor).
    let (sp, cp) = theta.x.sin_cos();
    let (st, ct) = theta.y.sin_cos();
    let (sy, cy) = theta.z.sin_cos();
    let thrust_dir = Vec3::new(cp * st * cy + sp * sy, cp * st * sy - sp * cy, cp * ct);
    assert!((r * Vec3::z() - thrust_dir).norm() < 1e-15);
    // Hovering, tilted: the accelerometer reads Rᵀ (0, 0, g).
    let omega = body_rates(theta, Vec3::new(0.3, 0.0, 0.0));
    let s = imu.step(
        0,
        0.004,
        &ImuTruth {
            accel_world_mps2: Vec3::zeros(),
            attitude: r,
            omega_body_radps: omega,
        },
    );
    let expected = r.inverse() * Vec3::new(0.0, 0.0, 9.81);
    assert!((s.specific_force_mps2 - expected).norm() < 1e-12);
    assert_eq!(s.angular_velocity_radps, Vec3::new(0.3, 0.0, 0.0));
    // Free fall reads zero; level hover reads +g on z.
    let level = attitude_from_euler(Vec3::zeros());
    let fall = imu.step(
        1,
        0.004,
        &ImuTruth {
            accel_world_mps2: Vec3::new(0.0, 0.0, -9.81),
            attitude: level,
            omega_body_radps: Vec3::zeros(),
        },
    );
    assert!(fall.specific_force_mps2.norm() < 1e-12);
}

/// A change that breaks one field of a valid configuration.
type Breaker = Box<dyn Fn(&mut GnssConfig)>;

#[test]
fn validation_names_the_field() {
    let cases: Vec<(Breaker, &str)> = vec![
        (Box::new(|c| c.rate_hz = 0.0), "gnss.rate_hz"),
        (Box::new(|c| c.latency_s = -0.1), "gnss.latency_s"),
        (
            Box::new(|c| c.rtk_float.tau_drone_s = 0.0),
            "gnss.rtk_float.tau_drone_s",
        ),
        (
            Box::new(|c| c.fix.sigma_common_v_m = f64::NAN),
            "gnss.fix.sigma_common_v_m",
        ),
        (
            Box::new(|c| c.rtk_fixed.sigma_velocity_mps = -1.0),
            "gnss.rtk_fixed.sigma_velocity_mps",
        ),
        (
            Box::new(|c| c.outage.float_to_fix_s = 10.0),
            "gnss.outage.float_to_fix_s",
        ),
        (Box::new(|c| c.outage.refix_s = 1e6), "gnss.outage.refix_s"),
    ];
    for (break_it, field) in cases {
        let mut c = GnssConfig::default();
        break_it(&mut c);
        let e = c.validate().unwrap_err();
        let SensorConfigError::OutOfRange { field: f, .. } = &e;
        assert_eq!(f, field);
        let message = e.to_string();
        println!("{message}");
        assert!(
            message.starts_with(field) && message.contains("from"),
            "{message}"
        );
    }
    let mut imu = ImuConfig::default();
    imu.gyroscope.bias_correlation_time_s = Some(0.0);
    let e = imu.validate().unwrap_err();
    assert!(
        e.to_string()
            .starts_with("imu.gyroscope.bias_correlation_time_s"),
        "{e}"
    );
    let mut imu = ImuConfig::default();
    imu.accelerometer.noise_density = -1.0;
    assert!(
        imu.validate()
            .unwrap_err()
            .to_string()
            .starts_with("imu.accelerometer.noise_density")
    );
    ImuConfig::default().validate().unwrap();
}

#[test]
fn configs_load_from_toml_with_defaults_and_refuse_unknown_fields() {
    let c: GnssConfig = toml::from_str("rate_hz = 5.0\n[outage]\nrefix_s = 20.0\n").unwrap();
    assert_eq!(c.rate_hz, 5.0);
    assert_eq!(c.outage.refix_s, 20.0);
    assert_eq!(c.outage.float_to_fix_s, 60.0);
    assert_eq!(c.rtk_fixed, GnssConfig::default().rtk_fixed);
    assert!(toml::from_str::<GnssConfig>("rate_hz = 5.0\nrtk_fix = 1\n").is_err());
    let mode: GnssMode = serde_json::from_str("\"rtk_float\"").unwrap();
    assert_eq!(mode, GnssMode::RtkFloat);
    assert_eq!(
        serde_json::to_string(&GnssMode::RtkFixed).unwrap(),
        "\"rtk_fixed\""
    );
    let i: ImuConfig = toml::from_str("gravity_mps2 = 9.8068\n").unwrap();
    assert_eq!(i.gyroscope, InertialNoise::iris_gyroscope());
}
