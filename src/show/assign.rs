//! TEMPORARY stub.
use crate::Vec3;
/// E
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AssignError {
    /// s
    #[error("size mismatch {from} {to}")]
    SizeMismatch {
        /// f
        from: usize,
        /// t
        to: usize,
    },
}
/// M
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// e
    Exact,
    /// a
    Auction,
}
/// A
#[derive(Debug, Clone, PartialEq)]
pub struct Assignment {
    /// t
    pub target_of: Vec<usize>,
    /// c
    pub cost_m2: f64,
    /// l
    pub lower_bound_m2: f64,
    /// m
    pub method: Method,
}
/// o
pub fn optimal(from: &[Vec3], to: &[Vec3]) -> Result<Assignment, AssignError> {
    manual(from, to)
}
/// m
pub fn manual(from: &[Vec3], to: &[Vec3]) -> Result<Assignment, AssignError> {
    if from.len() != to.len() {
        return Err(AssignError::SizeMismatch {
            from: from.len(),
            to: to.len(),
        });
    }
    let t: Vec<usize> = (0..from.len()).collect();
    let c = cost_m2(from, to, &t);
    Ok(Assignment {
        target_of: t,
        cost_m2: c,
        lower_bound_m2: 0.0,
        method: Method::Exact,
    })
}
/// c
pub fn cost_m2(from: &[Vec3], to: &[Vec3], t: &[usize]) -> f64 {
    from.iter()
        .zip(t)
        .map(|(a, &j)| (a - to[j]).norm_squared())
        .sum()
}
