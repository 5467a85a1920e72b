//! The columns of the flight table: one row per recorded tick and drone, each column
//! named with its unit (`x_m`, `vx_mps`, `phi_rad`, `thrust_n`, …) and read from one
//! field of the log's [`LogFrame`](swarmshow_runtime::log::LogFrame) (state, command, telemetry,
//! liveness, disturbance) or, for the slot P_i^d(t), from the run's plan or show.
//!
//! Columns come in groups named after the quantity they show (`position`, `u_p`,
//! `d_hat`, …); `--fields` takes group or column names. Two groups exist only in some
//! runs: `w_hat` where the translational observer flies, `led` in show flights. The
//! key columns `tick`, `time_s` and `drone` are always written, first.

use swarmshow_core::Vec3;
use swarmshow_core::msg::{Command, StateVector, failsafe, nav_mode};

use super::ExportError;

/// The type of a column's values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// 64-bit float (Parquet DOUBLE).
    F64,
    /// 64-bit signed integer (Parquet INT64).
    I64,
    /// 32-bit signed integer (Parquet INT32).
    I32,
    /// Boolean (Parquet BOOLEAN; `1`/`0` in CSV).
    Bool,
    /// 0–255 (Parquet INT32 annotated as unsigned 8-bit).
    U8,
    /// A name (Parquet BYTE_ARRAY annotated as a UTF-8 string; the name itself in CSV).
    Str,
}

impl Kind {
    /// The type as docs/export.md names it.
    pub fn name(self) -> &'static str {
        match self {
            Kind::F64 => "float64",
            Kind::I64 => "int64",
            Kind::I32 => "int32",
            Kind::Bool => "bool",
            Kind::U8 => "uint8",
            Kind::Str => "string",
        }
    }
}

/// One drone at one recorded tick: everything a column reads.
#[derive(Debug, Clone, Copy)]
pub struct Row<'a> {
    /// Tick k.
    pub tick: u64,
    /// Simulation time k · dt, s.
    pub time_s: f64,
    /// Drone id.
    pub drone: u32,
    /// The drone's true state (P, V, Θ, Ω).
    pub state: &'a StateVector,
    /// Its command of this tick (zero when lost).
    pub command: &'a Command,
    /// Whether it is alive.
    pub alive: bool,
    /// The attitude disturbance D_i(t) the plant applied, rad/s².
    pub disturbance: &'a [f64; 3],
    /// Its slot P_i^d(t), m (zero when no `reference` column is written).
    pub reference: Vec3,
}

/// How a column reads its value from a [`Row`].
#[derive(Clone, Copy)]
pub enum Get {
    /// A float.
    F64(fn(&Row) -> f64),
    /// A 64-bit integer.
    I64(fn(&Row) -> i64),
    /// A 32-bit integer.
    I32(fn(&Row) -> i32),
    /// A flag.
    Bool(fn(&Row) -> bool),
    /// A byte.
    U8(fn(&Row) -> u8),
    /// A name from a fixed set (a code's name).
    Str(fn(&Row) -> &'static str),
}

impl Get {
    /// The type of the values.
    pub fn kind(&self) -> Kind {
        match self {
            Get::F64(_) => Kind::F64,
            Get::I64(_) => Kind::I64,
            Get::I32(_) => Kind::I32,
            Get::Bool(_) => Kind::Bool,
            Get::U8(_) => Kind::U8,
            Get::Str(_) => Kind::Str,
        }
    }
}

impl std::fmt::Debug for Get {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Get::{:?}", self.kind())
    }
}

/// Which runs have a column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Needs {
    /// Every run.
    Always,
    /// Runs that fly the translational observer (`control.translational_observer_rad_s`).
    Observer,
    /// Show flights (a `[show]` section).
    Show,
}

/// What a run has, for the columns that exist only in some runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunTraits {
    /// The drones fly the translational observer.
    pub observer: bool,
    /// The run flew a show.
    pub show: bool,
}

impl RunTraits {
    fn has(self, needs: Needs) -> Result<(), &'static str> {
        match needs {
            Needs::Always => Ok(()),
            Needs::Observer if self.observer => Ok(()),
            Needs::Observer => {
                Err("the run flew no translational observer (control.translational_observer_rad_s)")
            }
            Needs::Show if self.show => Ok(()),
            Needs::Show => Err("the run flew no show; LED colours exist only in show flights"),
        }
    }
}

/// One column of the flight table.
#[derive(Debug, Clone, Copy)]
pub struct Field {
    /// Column name, with its unit (`x_m`).
    pub name: &'static str,
    /// The group `--fields` can name instead (`position`).
    pub group: &'static str,
    /// Unit, as docs/export.md shows it (`m`), empty for ids, counts and flags.
    pub unit: &'static str,
    /// What it is, one line.
    pub meaning: &'static str,
    /// Which runs have it.
    pub needs: Needs,
    /// How it is read.
    pub get: Get,
}

impl Field {
    /// The type of its values.
    pub fn kind(&self) -> Kind {
        self.get.kind()
    }
}

const fn f64c(
    name: &'static str,
    group: &'static str,
    unit: &'static str,
    meaning: &'static str,
    get: fn(&Row) -> f64,
) -> Field {
    Field {
        name,
        group,
        unit,
        meaning,
        needs: Needs::Always,
        get: Get::F64(get),
    }
}

const fn with_needs(mut f: Field, needs: Needs) -> Field {
    f.needs = needs;
    f
}

/// Three float columns of one vector quantity, x/y/z or φ/θ/ψ.
macro_rules! triple {
    ($group:literal, $unit:literal, $meaning:literal, [$a:literal, $b:literal, $c:literal], |$r:ident, $k:ident| $e:expr) => {
        [
            f64c($a, $group, $unit, $meaning, |$r| {
                let $k = 0;
                $e
            }),
            f64c($b, $group, $unit, $meaning, |$r| {
                let $k = 1;
                $e
            }),
            f64c($c, $group, $unit, $meaning, |$r| {
                let $k = 2;
                $e
            }),
        ]
    };
}

const KEY: [Field; 3] = [
    Field {
        name: "tick",
        group: "key",
        unit: "",
        meaning: "Tick k of the control loop",
        needs: Needs::Always,
        get: Get::I64(|r| r.tick as i64),
    },
    f64c("time_s", "key", "s", "Simulation time t = k · dt", |r| {
        r.time_s
    }),
    Field {
        name: "drone",
        group: "key",
        unit: "",
        meaning: "Drone id i",
        needs: Needs::Always,
        get: Get::I32(|r| r.drone as i32),
    },
];

const ALIVE: Field = Field {
    name: "alive",
    group: "alive",
    unit: "",
    meaning: "Liveness: 0 once the plant declared the drone lost",
    needs: Needs::Always,
    get: Get::Bool(|r| r.alive),
};

const POSITION: [Field; 3] = triple!(
    "position",
    "m",
    "Position P, world frame, z up",
    ["x_m", "y_m", "z_m"],
    |r, k| r.state[k]
);
const VELOCITY: [Field; 3] = triple!(
    "velocity",
    "m/s",
    "Velocity V = Ṗ, world frame",
    ["vx_mps", "vy_mps", "vz_mps"],
    |r, k| r.state[3 + k]
);
const ATTITUDE: [Field; 3] = triple!(
    "attitude",
    "rad",
    "Euler angles Θ = (φ roll, θ pitch, ψ yaw)",
    ["phi_rad", "theta_rad", "psi_rad"],
    |r, k| r.state[6 + k]
);
const RATES: [Field; 3] = triple!(
    "rates",
    "rad/s",
    "Rate state Ω = Θ̇ of the model (Euler-angle rates)",
    ["phi_dot_radps", "theta_dot_radps", "psi_dot_radps"],
    |r, k| r.state[9 + k]
);
const REFERENCE: [Field; 3] = triple!(
    "reference",
    "m",
    "Slot P_i^d(t): leader P_0(t) − offset Δ_i0, or the show's designed position",
    ["x_ref_m", "y_ref_m", "z_ref_m"],
    |r, k| r.reference[k]
);
const THRUST: Field = f64c(
    "thrust_n",
    "thrust",
    "N",
    "Commanded collective thrust T (0 for the point-mass model)",
    |r| r.command.thrust,
);
const MOMENTS: [Field; 3] = triple!(
    "moments",
    "N·m",
    "Commanded body moments U^Θ = (τ_φ, τ_θ, τ_ψ) (0 for the point-mass model)",
    ["tau_phi_nm", "tau_theta_nm", "tau_psi_nm"],
    |r, k| r.command.moments[k]
);
const U_P: [Field; 3] = triple!(
    "u_p",
    "m/s²",
    "Virtual control U^P (consensus + pinning + APF + feedforward); the point-mass model's acceleration command",
    ["u_p_x_mps2", "u_p_y_mps2", "u_p_z_mps2"],
    |r, k| r.command.telemetry.u_p[k]
);
const F_APF: [Field; 3] = triple!(
    "f_apf",
    "m/s²",
    "Repulsive force F^APF included in U^P",
    ["f_apf_x_mps2", "f_apf_y_mps2", "f_apf_z_mps2"],
    |r, k| r.command.telemetry.f_apf[k]
);
const DISTURBANCE: [Field; 3] = triple!(
    "disturbance",
    "rad/s²",
    "Attitude disturbance D_i(t) the plant applied",
    ["d_phi_radps2", "d_theta_radps2", "d_psi_radps2"],
    |r, k| r.disturbance[k]
);
const D_HAT: [Field; 3] = triple!(
    "d_hat",
    "rad/s²",
    "ESO disturbance estimate D̂ (0 without the ESO)",
    ["d_hat_phi_radps2", "d_hat_theta_radps2", "d_hat_psi_radps2"],
    |r, k| r.command.telemetry.d_hat[k]
);
const W_HAT: [Field; 3] = [
    with_needs(
        f64c(
            "w_hat_x_mps2",
            "w_hat",
            "m/s²",
            "Translational observer's wind estimate ŵ taken out of U^P",
            |r| r.command.telemetry.w_hat[0],
        ),
        Needs::Observer,
    ),
    with_needs(
        f64c(
            "w_hat_y_mps2",
            "w_hat",
            "m/s²",
            "Translational observer's wind estimate ŵ taken out of U^P",
            |r| r.command.telemetry.w_hat[1],
        ),
        Needs::Observer,
    ),
    with_needs(
        f64c(
            "w_hat_z_mps2",
            "w_hat",
            "m/s²",
            "Translational observer's wind estimate ŵ taken out of U^P",
            |r| r.command.telemetry.w_hat[2],
        ),
        Needs::Observer,
    ),
];
const THETA_D: [Field; 3] = triple!(
    "theta_d",
    "rad",
    "Desired attitude Θ^d after the command filter",
    ["phi_d_rad", "theta_d_rad", "psi_d_rad"],
    |r, k| r.command.telemetry.theta_d[k]
);
const OMEGA_R: [Field; 3] = triple!(
    "omega_r",
    "rad/s",
    "Backstepping virtual rate Ω^r = Θ̇^d − K1^Θ Θ̃",
    ["phi_dot_r_radps", "theta_dot_r_radps", "psi_dot_r_radps"],
    |r, k| r.command.telemetry.omega_r[k]
);
const THETA_HAT: [Field; 3] = triple!(
    "theta_hat",
    "rad",
    "ESO attitude estimate Θ̂ (0 without the ESO)",
    ["phi_hat_rad", "theta_hat_rad", "psi_hat_rad"],
    |r, k| r.command.telemetry.theta_hat[k]
);
const OMEGA_HAT: [Field; 3] = triple!(
    "omega_hat",
    "rad/s",
    "ESO rate estimate Ω̂ (0 without the ESO)",
    [
        "phi_dot_hat_radps",
        "theta_dot_hat_radps",
        "psi_dot_hat_radps"
    ],
    |r, k| r.command.telemetry.omega_hat[k]
);
const P_ERR: [Field; 3] = triple!(
    "p_err",
    "m",
    "Position tracking error P̃ = P − P^d as the drone measured it",
    ["p_err_x_m", "p_err_y_m", "p_err_z_m"],
    |r, k| r.command.telemetry.p_err[k]
);
const V_ERR: [Field; 3] = triple!(
    "v_err",
    "m/s",
    "Velocity tracking error Ṽ = V − Ṗ^d as the drone measured it",
    ["v_err_x_mps", "v_err_y_mps", "v_err_z_mps"],
    |r, k| r.command.telemetry.v_err[k]
);
const COUNTS: [Field; 2] = [
    Field {
        name: "neighbours_used",
        group: "neighbours_used",
        unit: "",
        meaning: "Neighbour shares used in the consensus term",
        needs: Needs::Always,
        get: Get::I32(|r| r.command.telemetry.neighbours_used as i32),
    },
    Field {
        name: "apf_capped",
        group: "apf_capped",
        unit: "",
        meaning: "Repulsion terms evaluated inside R_s (capped force)",
        needs: Needs::Always,
        get: Get::I32(|r| r.command.telemetry.apf_capped as i32),
    },
];
const fn led(name: &'static str, get: fn(&Row) -> u8) -> Field {
    Field {
        name,
        group: "led",
        unit: "0–255",
        meaning: "LED colour the drone showed (dark when lost)",
        needs: Needs::Show,
        get: Get::U8(get),
    }
}
const LED: [Field; 3] = [
    led("led_r", |r| r.command.telemetry.led[0]),
    led("led_g", |r| r.command.telemetry.led[1]),
    led("led_b", |r| r.command.telemetry.led[2]),
];

const EST_POSITION: [Field; 3] = triple!(
    "est_position",
    "m",
    "Position estimate P̂ the drone flew on (its measured state with navigation.mode = truth)",
    ["est_x_m", "est_y_m", "est_z_m"],
    |r, k| r.command.telemetry.nav_p[k]
);
const EST_VELOCITY: [Field; 3] = triple!(
    "est_velocity",
    "m/s",
    "Velocity estimate V̂ the drone flew on",
    ["est_vx_mps", "est_vy_mps", "est_vz_mps"],
    |r, k| r.command.telemetry.nav_v[k]
);
const EST_ATTITUDE: [Field; 3] = triple!(
    "est_attitude",
    "rad",
    "Attitude estimate Θ̂ the drone flew on (φ roll, θ pitch, ψ yaw)",
    ["est_phi_rad", "est_theta_rad", "est_psi_rad"],
    |r, k| r.command.telemetry.nav_theta[k]
);
const EST_SIGMA: [Field; 3] = triple!(
    "est_sigma",
    "m",
    "Standard deviation of the position estimate per axis (0 with navigation.mode = truth)",
    ["est_sigma_x_m", "est_sigma_y_m", "est_sigma_z_m"],
    |r, k| r.command.telemetry.nav_sigma_p[k]
);

/// |P̂ − P|: how far the position the drone flew on was from its true position, m.
pub fn est_error(state: &StateVector, nav_p: &[f64; 3]) -> f64 {
    let dx = nav_p[0] - state[0];
    let dy = nav_p[1] - state[1];
    let dz = nav_p[2] - state[2];
    (dx * dx + dy * dy + dz * dz).sqrt()
}

const EST_ERROR: Field = f64c(
    "est_error_m",
    "est_error",
    "m",
    "Position estimate error ‖P̂ − P‖ against the true position",
    |r| est_error(r.state, &r.command.telemetry.nav_p),
);
const NAV_STATE: [Field; 3] = [
    Field {
        name: "nav_mode",
        group: "nav_mode",
        unit: "",
        meaning: "Positioning the drone flew on: truth, rtk_fixed, rtk_float, fix or no_fix",
        needs: Needs::Always,
        get: Get::Str(|r| nav_mode::name(r.command.telemetry.nav_mode)),
    },
    Field {
        name: "failsafe",
        group: "failsafe",
        unit: "",
        meaning: "Bits of the failsafes that have fired, latched: 1 positioning, 2 geofence, 4 no_shares",
        needs: Needs::Always,
        get: Get::U8(|r| r.command.telemetry.failsafe),
    },
    Field {
        name: "failsafe_action",
        group: "failsafe_action",
        unit: "",
        meaning: "What the drone does about them: none, continue, hold, land, return or landed",
        needs: Needs::Always,
        get: Get::Str(|r| failsafe::action_name(r.command.telemetry.failsafe_action)),
    },
];

/// Every column, in table order.
pub static FIELDS: &[Field] = &concat_fields();

const N_FIELDS: usize = 77;

const fn concat_fields() -> [Field; N_FIELDS] {
    let parts: [&[Field]; 28] = [
        &KEY,
        &[ALIVE],
        &POSITION,
        &VELOCITY,
        &ATTITUDE,
        &RATES,
        &REFERENCE,
        &[THRUST],
        &MOMENTS,
        &U_P,
        &F_APF,
        &DISTURBANCE,
        &D_HAT,
        &W_HAT,
        &THETA_D,
        &OMEGA_R,
        &THETA_HAT,
        &OMEGA_HAT,
        &P_ERR,
        &V_ERR,
        &COUNTS,
        &LED,
        &EST_POSITION,
        &EST_VELOCITY,
        &EST_ATTITUDE,
        &EST_SIGMA,
        &[EST_ERROR],
        &NAV_STATE,
    ];
    let mut out = [ALIVE; N_FIELDS];
    let (mut n, mut p) = (0, 0);
    while p < parts.len() {
        let mut k = 0;
        while k < parts[p].len() {
            out[n] = parts[p][k];
            n += 1;
            k += 1;
        }
        p += 1;
    }
    assert!(n == N_FIELDS, "N_FIELDS is the number of columns");
    out
}

/// The key columns, written first in every table.
pub fn key() -> &'static [Field] {
    &FIELDS[..KEY.len()]
}

/// The group names, in table order, each once.
pub fn groups() -> Vec<&'static str> {
    let mut out: Vec<&'static str> = Vec::new();
    for f in FIELDS {
        if out.last() != Some(&f.group) {
            out.push(f.group);
        }
    }
    out
}

/// The columns of a table of a run with `traits`: every column the run has when
/// `names` is `None`; otherwise the key columns, then each named column or group in
/// the order given. An unknown name, a column the run does not have and a column
/// named twice are refused.
pub fn select(
    names: Option<&[String]>,
    traits: RunTraits,
) -> Result<Vec<&'static Field>, ExportError> {
    let Some(names) = names else {
        return Ok(FIELDS
            .iter()
            .filter(|f| traits.has(f.needs).is_ok())
            .collect());
    };
    let mut out: Vec<&'static Field> = key().iter().collect();
    let mut named: Vec<&str> = Vec::new();
    for name in names {
        let name = name.trim();
        let chosen: Vec<&'static Field> = FIELDS
            .iter()
            .filter(|f| f.name == name || f.group == name)
            .collect();
        if chosen.is_empty() {
            return Err(ExportError::UnknownField {
                field: name.to_string(),
                groups: groups().join(", "),
                columns: FIELDS.iter().map(|f| f.name).collect::<Vec<_>>().join(", "),
            });
        }
        if named.contains(&name) {
            return Err(ExportError::Invalid {
                option: "--fields".into(),
                message: format!("`{name}` is named twice"),
            });
        }
        named.push(name);
        for f in chosen {
            if let Err(reason) = traits.has(f.needs) {
                return Err(ExportError::NotInRun {
                    field: name.to_string(),
                    reason,
                });
            }
            if f.group == "key" {
                continue;
            }
            if out.iter().any(|g| g.name == f.name) {
                return Err(ExportError::Invalid {
                    option: "--fields".into(),
                    message: format!("column `{}` is named twice (`{name}` holds it)", f.name),
                });
            }
            out.push(f);
        }
    }
    Ok(out)
}

/// The schema of the flight table as docs/export.md shows it: one Markdown row per
/// column (name, type, unit, group, meaning, which runs have it).
pub fn schema_markdown() -> String {
    let mut out =
        String::from("| column | type | unit | group | meaning |\n|---|---|---|---|---|\n");
    for f in FIELDS {
        let only = match f.needs {
            Needs::Always => "",
            Needs::Observer => " (only where the translational observer flies)",
            Needs::Show => " (show flights only)",
        };
        out += &format!(
            "| `{}` | {} | {} | `{}` | {}{only} |\n",
            f.name,
            f.kind().name(),
            if f.unit.is_empty() { "-" } else { f.unit },
            f.group,
            f.meaning
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const ALL: RunTraits = RunTraits {
        observer: true,
        show: true,
    };
    const PLAIN: RunTraits = RunTraits {
        observer: false,
        show: false,
    };

    fn names(fields: &[&Field]) -> Vec<&'static str> {
        fields.iter().map(|f| f.name).collect()
    }

    fn list(s: &[&str]) -> Vec<String> {
        s.iter().map(|x| x.to_string()).collect()
    }

    #[test]
    fn column_names_are_unique_and_carry_their_unit() {
        let mut seen = std::collections::BTreeSet::new();
        for f in FIELDS {
            assert!(seen.insert(f.name), "{} twice", f.name);
            let suffix = match f.unit {
                "m" => "_m",
                "m/s" => "_mps",
                "m/s²" => "_mps2",
                "rad" => "_rad",
                "rad/s" => "_radps",
                "rad/s²" => "_radps2",
                "N" => "_n",
                "N·m" => "_nm",
                "s" => "_s",
                _ => "",
            };
            assert!(f.name.ends_with(suffix), "{} is in {}", f.name, f.unit);
            assert!(
                !f.name
                    .contains(|c: char| c.is_ascii_uppercase() || c == ' '),
                "{}",
                f.name
            );
        }
        assert_eq!(
            names(&key().iter().collect::<Vec<_>>()),
            ["tick", "time_s", "drone"]
        );
    }

    #[test]
    fn codes_out_of_range_read_as_unknown_names() {
        let state = [0.0; 12];
        let mut c = Command::default();
        c.telemetry.nav_mode = 200;
        c.telemetry.failsafe_action = 99;
        let row = Row {
            tick: 0,
            time_s: 0.0,
            drone: 0,
            state: &state,
            command: &c,
            alive: true,
            disturbance: &[0.0; 3],
            reference: Vec3::new(0.0, 0.0, 0.0),
        };
        for name in ["nav_mode", "failsafe_action"] {
            let get = FIELDS.iter().find(|f| f.name == name).map(|f| f.get);
            assert!(
                matches!(get, Some(Get::Str(g)) if g(&row) == "unknown"),
                "{name}"
            );
        }
    }

    #[test]
    fn the_default_selection_is_every_column_the_run_has() {
        assert_eq!(select(None, ALL).expect("all").len(), FIELDS.len());
        let plain = names(&select(None, PLAIN).expect("plain"));
        assert_eq!(plain.len(), FIELDS.len() - 6);
        assert!(
            !plain
                .iter()
                .any(|n| n.starts_with("led_") || n.starts_with("w_hat"))
        );
    }

    #[test]
    fn fields_select_exactly_the_named_columns_and_groups_after_the_key() {
        let got = select(Some(&list(&["z_m", "u_p", "alive"])), PLAIN).expect("valid");
        assert_eq!(
            names(&got),
            [
                "tick",
                "time_s",
                "drone",
                "z_m",
                "u_p_x_mps2",
                "u_p_y_mps2",
                "u_p_z_mps2",
                "alive"
            ]
        );
        // Naming a key column adds nothing.
        let got = select(Some(&list(&["drone", "x_m"])), PLAIN).expect("valid");
        assert_eq!(names(&got), ["tick", "time_s", "drone", "x_m"]);
    }

    #[test]
    fn bad_field_names_are_refused_with_what_is_allowed() {
        let e = select(Some(&list(&["x_meters"])), ALL).expect_err("unknown");
        let text = e.to_string();
        assert!(text.contains("x_meters") && text.contains("x_m") && text.contains("position"));
        let e = select(Some(&list(&["led"])), PLAIN).expect_err("not a show");
        assert!(e.to_string().contains("show"), "{e}");
        let e = select(Some(&list(&["w_hat_x_mps2"])), PLAIN).expect_err("no observer");
        assert!(e.to_string().contains("translational observer"), "{e}");
        let e = select(Some(&list(&["x_m", "position"])), PLAIN).expect_err("twice");
        assert!(e.to_string().contains("x_m"), "{e}");
        let e = select(Some(&list(&["x_m", "x_m"])), PLAIN).expect_err("twice");
        assert!(e.to_string().contains("twice"), "{e}");
    }

    #[test]
    fn each_column_reads_its_own_field() {
        let mut state = [0.0; 12];
        for (k, s) in state.iter_mut().enumerate() {
            *s = 100.0 + k as f64;
        }
        let mut c = Command {
            thrust: 12.5,
            moments: [0.1, 0.2, 0.3],
            ..Command::default()
        };
        let t = &mut c.telemetry;
        t.u_p = [1.0, 2.0, 3.0];
        t.f_apf = [4.0, 5.0, 6.0];
        t.d_hat = [7.0, 8.0, 9.0];
        t.w_hat = [10.0, 11.0, 12.0];
        t.led = [1, 2, 3, 0];
        t.neighbours_used = 4;
        t.nav_p = [100.0 + 3.0, 101.0 - 4.0, 102.0];
        t.nav_v = [30.0, 31.0, 32.0];
        t.nav_theta = [0.4, 0.5, 0.6];
        t.nav_sigma_p = [0.01, 0.02, 0.03];
        t.nav_mode = nav_mode::RTK_FLOAT;
        t.failsafe = failsafe::POSITIONING | failsafe::NO_SHARES;
        t.failsafe_action = failsafe::ACTION_HOLD;
        let row = Row {
            tick: 42,
            time_s: 0.084,
            drone: 3,
            state: &state,
            command: &c,
            alive: true,
            disturbance: &[-1.0, -2.0, -3.0],
            reference: Vec3::new(20.0, 21.0, 22.0),
        };
        let f64_of = |name: &str| match FIELDS.iter().find(|f| f.name == name).map(|f| f.get) {
            Some(Get::F64(g)) => g(&row),
            other => panic!("{name}: {other:?}"),
        };
        assert_eq!(f64_of("z_m"), 102.0);
        assert_eq!(f64_of("vx_mps"), 103.0);
        assert_eq!(f64_of("psi_rad"), 108.0);
        assert_eq!(f64_of("phi_dot_radps"), 109.0);
        assert_eq!(f64_of("y_ref_m"), 21.0);
        assert_eq!(f64_of("thrust_n"), 12.5);
        assert_eq!(f64_of("tau_psi_nm"), 0.3);
        assert_eq!(f64_of("u_p_y_mps2"), 2.0);
        assert_eq!(f64_of("f_apf_z_mps2"), 6.0);
        assert_eq!(f64_of("d_theta_radps2"), -2.0);
        assert_eq!(f64_of("d_hat_psi_radps2"), 9.0);
        assert_eq!(f64_of("w_hat_x_mps2"), 10.0);
        assert_eq!(f64_of("time_s"), 0.084);
        assert_eq!(f64_of("est_x_m"), 103.0);
        assert_eq!(f64_of("est_z_m"), 102.0);
        assert_eq!(f64_of("est_vy_mps"), 31.0);
        assert_eq!(f64_of("est_psi_rad"), 0.6);
        assert_eq!(f64_of("est_sigma_y_m"), 0.02);
        // (3, −4, 0) off the true position.
        assert_eq!(f64_of("est_error_m"), 5.0);
        let str_of = |name: &str| match FIELDS.iter().find(|f| f.name == name).map(|f| f.get) {
            Some(Get::Str(g)) => g(&row),
            other => panic!("{name}: {other:?}"),
        };
        assert_eq!(str_of("nav_mode"), "rtk_float");
        assert_eq!(str_of("failsafe_action"), "hold");
        let bits = FIELDS.iter().find(|f| f.name == "failsafe").map(|f| f.get);
        assert!(matches!(bits, Some(Get::U8(g)) if g(&row) == 5));
        let led_g = FIELDS.iter().find(|f| f.name == "led_g").map(|f| f.get);
        assert!(matches!(led_g, Some(Get::U8(g)) if g(&row) == 2));
        let n = FIELDS
            .iter()
            .find(|f| f.name == "neighbours_used")
            .map(|f| f.get);
        assert!(matches!(n, Some(Get::I32(g)) if g(&row) == 4));
    }
}
