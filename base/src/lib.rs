//! Shoal's shared vocabulary, pure and small: the one wire encoding every process and every
//! model uses ([`codec`]), and the located configuration error every validator returns
//! ([`FieldError`], [`check_range`]). Every other Shoal crate may depend on it; it depends on
//! none of them.

pub mod codec;
mod field;
mod time;

pub use field::{check_finite2, check_range, check_tick, short_number, FieldError};
pub use time::tick_time_s;
