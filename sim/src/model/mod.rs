//! The physical model the closed loop runs on, apart from the renderer:
//! the pinhole [`camera`] on its mount, the [`rover`] and its noisy attitude
//! sensor, the per-stream [`seeds`] every noise source draws from, the
//! [`terrain`] as parry sees it, and the parry-based ground [`truth`] every
//! accuracy figure is measured against.
//!
//! Depends on [`crate::scenario`] only (for the parameter tables).

pub mod camera;
pub mod rover;
pub mod seeds;
pub mod terrain;
pub mod truth;
