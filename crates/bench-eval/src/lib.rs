//! placeholder
pub mod datasets;
