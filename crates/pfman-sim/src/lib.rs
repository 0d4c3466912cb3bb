//! pfman-sim (placeholder)
