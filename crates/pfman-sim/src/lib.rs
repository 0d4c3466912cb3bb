//! pfman-sim (placeholder)
pub mod reference;
