//! TEMPORARY stub until the safety check lands.
use crate::Vec3;
/// Limits.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Limits {
    /// m
    pub min_distance_m: f64,
    /// m
    pub min_nav_altitude_m: f64,
    /// m
    pub max_altitude_m: f64,
    /// m/s
    pub max_speed_xy_mps: f64,
    /// m/s
    pub max_speed_z_mps: f64,
    /// m/s
    pub max_speed_z_up_mps: Option<f64>,
    /// m/s2
    pub max_accel_mps2: f64,
}
impl Default for Limits {
    fn default() -> Self {
        Self {
            min_distance_m: 3.0,
            min_nav_altitude_m: 2.5,
            max_altitude_m: 150.0,
            max_speed_xy_mps: 10.0,
            max_speed_z_mps: 2.0,
            max_speed_z_up_mps: None,
            max_accel_mps2: 4.0,
        }
    }
}
/// K.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Kinematics {
    /// p
    pub p: Vec3,
    /// v
    pub v: Vec3,
    /// a
    pub a: Vec3,
}
/// Frames.
pub trait ShowFrames {
    /// n
    fn drones(&self) -> usize;
    /// name
    fn name(&self, i: usize) -> String;
    /// d
    fn duration_s(&self) -> f64;
    /// fill
    fn fill(&self, t: f64, out: &mut [Kinematics]);
}
impl Limits {
    /// v
    pub fn validate(&self) -> Result<(), String> {
        Ok(())
    }
}
