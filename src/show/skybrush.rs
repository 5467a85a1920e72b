//! TEMPORARY stub.
/// d
#[derive(Debug, Clone, PartialEq)]
pub struct SampledDrone {
    /// n
    pub name: String,
    /// t
    pub times_ms: Vec<u64>,
    /// p
    pub positions: Vec<[f64; 3]>,
    /// c
    pub colours: Vec<[u8; 3]>,
}
/// p
#[derive(Debug, Clone, PartialEq)]
pub struct FormationPoint {
    /// n
    pub name: String,
    /// p
    pub position: [f64; 3],
    /// c
    pub colour: Option<[u8; 3]>,
}
/// e
#[derive(Debug, thiserror::Error)]
pub enum SkybrushError {
    /// x
    #[error("{0}")]
    Other(String),
}
/// r
pub fn parse_formation_csv(
    origin: &str,
    _text: &str,
) -> Result<Vec<FormationPoint>, SkybrushError> {
    Err(SkybrushError::Other(origin.into()))
}
/// r
pub fn read_zip(p: &std::path::Path) -> Result<Vec<SampledDrone>, SkybrushError> {
    Err(SkybrushError::Other(p.display().to_string()))
}
/// w
pub fn write_zip(p: &std::path::Path, _d: &[SampledDrone]) -> Result<(), SkybrushError> {
    Err(SkybrushError::Other(p.display().to_string()))
}
