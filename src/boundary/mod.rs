//! Boundaries: solid walls (top and bottom), periodicity in x, and the body-force schedule.

pub mod body_force;
pub mod mirror;
pub mod periodic;
pub mod porous;
pub mod walls;
