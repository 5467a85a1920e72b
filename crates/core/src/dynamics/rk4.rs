//! The one classical Runge–Kutta step used everywhere a state is integrated: the
//! bodies (`quadrotor`), the attitude command filter and the ESO (`control`).
//!
//! A state is `N` vectors. One step of length h from x₀ with derivative f:
//! k₁ = f(x₀), k₂ = f(x₀ + k₁·h/2), k₃ = f(x₀ + k₂·h/2), k₄ = f(x₀ + k₃·h),
//! x₁ = x₀ + (k₁ + 2k₂ + 2k₃ + k₄)·h/6, evaluated per vector in exactly this order
//! (the state hash depends on every bit of it).

use crate::Vec3;

/// The stage of an RK4 step at which `f` is evaluated: its time is t₀, t₀ + h/2 (twice)
/// or t₀ + h.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// k₁, at t₀.
    Start,
    /// k₂ and k₃, at t₀ + h/2.
    Mid,
    /// k₄, at t₀ + h.
    End,
}

/// One RK4 step of length `h` from `x0`; `f(stage, x)` is the derivative at `x`, at the
/// stage's time.
pub fn step<const N: usize>(
    x0: &[Vec3; N],
    h: f64,
    mut f: impl FnMut(Stage, &[Vec3; N]) -> [Vec3; N],
) -> [Vec3; N] {
    let along = |k: &[Vec3; N], s: f64| -> [Vec3; N] { std::array::from_fn(|i| x0[i] + k[i] * s) };
    let k1 = f(Stage::Start, x0);
    let k2 = f(Stage::Mid, &along(&k1, 0.5 * h));
    let k3 = f(Stage::Mid, &along(&k2, 0.5 * h));
    let k4 = f(Stage::End, &along(&k3, h));
    let sixth = h / 6.0;
    std::array::from_fn(|i| x0[i] + (k1[i] + k2[i] * 2.0 + k3[i] * 2.0 + k4[i]) * sixth)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrates_a_harmonic_oscillator_to_fourth_order() {
        // x'' = −x from (1, 0): after t = 1, x = cos 1, v = −sin 1; halving h cuts the
        // error ≈ 16×.
        let run = |steps: u32| {
            let h = 1.0 / f64::from(steps);
            let mut x = [Vec3::new(1.0, 0.0, 0.0), Vec3::zeros()];
            for _ in 0..steps {
                x = step(&x, h, |_, s| [s[1], -s[0]]);
            }
            ((x[0].x - 1f64.cos()).abs(), (x[1].x + 1f64.sin()).abs())
        };
        let (e10, _) = run(10);
        let (e20, v20) = run(20);
        assert!(e10 < 1e-5 && v20 < 1e-6, "{e10} {v20}");
        let ratio = e10 / e20;
        assert!((14.0..18.0).contains(&ratio), "order ratio {ratio}");
    }

    #[test]
    fn the_stages_come_in_order_start_mid_mid_end() {
        let mut seen = Vec::new();
        step(&[Vec3::zeros()], 0.1, |s, _| {
            seen.push(s);
            [Vec3::zeros()]
        });
        assert_eq!(seen, [Stage::Start, Stage::Mid, Stage::Mid, Stage::End]);
    }
}
