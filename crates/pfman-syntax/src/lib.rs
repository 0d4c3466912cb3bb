//! pfman-syntax (placeholder)
