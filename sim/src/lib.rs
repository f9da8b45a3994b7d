//! `sim`: the glue of the single-camera slope-estimation simulator.
//!
//! It ties the leaf crates together: [`config`] reads scenarios and worlds,
//! [`camera`] and [`render`] turn a rover pose into a frame, [`rover`] moves
//! the rover over the terrain and senses its attitude, [`run`] is the closed
//! loop, [`truth`] computes ground truth with parry, [`report`] runs a
//! scenario into an output folder, [`output`], [`plot`] and [`record`] write
//! CSV/JSON, PNG plots and Rerun recordings, [`picture`] and [`photo`] read
//! photographs at a capped resolution and estimate on them, [`study`] is the
//! accuracy study, [`sweep`] runs campaigns and [`cli`] is the command line
//! (nothing else imports it). Only this crate does file IO.

pub mod behaviour;
pub mod camera;
pub mod cli;
pub mod config;
pub mod fixtures;
pub mod limits;
pub mod output;
pub mod photo;
pub mod picture;
pub mod plot;
pub mod record;
pub mod render;
pub mod report;
pub mod rover;
pub mod run;
pub mod seeds;
pub mod stats;
pub mod study;
pub mod sweep;
pub mod truth;
