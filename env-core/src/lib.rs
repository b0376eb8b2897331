//! # velogym-core
//!
//! The bicycle-riding model of J. T. Parks, *Simulation of Riding a Bicycle
//! Using Simulink* (CSU Sacramento, 2010), in SI units, with its fuzzy
//! controllers and the reinforcement-learning environment logic. Pure Rust:
//! the Python bindings live in the `velogym-py` crate.
//!
//! Modules, one idea each:
//! - [`check`]: the one range check and the number format of messages.
//! - [`bike`]: frame/aerodynamic parameters and the thesis presets (Table 2-2).
//! - [`rider`]: the rider's mass and pedal force.
//! - [`drivetrain`]: crank, wheel, efficiency, chainrings, cassette, gear.
//! - [`dynamics`]: the forces (eqs 2-7..2-15) and the fixed-step RK4 integrator.
//! - [`course`]: grade by distance or time (constant, thesis ramp, elevation profile, GPX).
//! - [`wind`]: head/tail wind (steady, Ornstein–Uhlenbeck gusts, drifting mean).
//! - [`fuzzy`]: a Mamdani engine with MATLAB Fuzzy Logic Toolbox semantics and `.fis` I/O.
//! - [`control`]: the thesis's fuzzy force controller and gear shifter.
//! - [`command`]: open-loop force and gear commands (constant, time tables).
//! - [`power_curve`]: resistive power against speed (thesis Figure 4-3).
//! - [`reproduce`]: the thesis's chapter 4 recomputed, figures and checks.
//! - [`sim`]: the control-step simulation loop and its trace.
//! - [`trig`]: a branch-free cosine (the crank force), the same bits scalar or SIMD.
//! - [`env`]: the RL environment (tasks, observations, actions, reward, episode end, random draws).
//! - [`batch`]: many environments stepped in parallel (rayon), bit-identical to single ones.
//! - [`rollout`]: whole episodes ridden by a baseline policy, in parallel (stress tests).
//! - [`policy`]: baseline policies from observations (fuzzy force, fuzzy shift, both, PID,
//!   PID with a threshold shifter, constant).
//! - [`scenario`]: TOML/JSON scenario files.
//! - [`stats`]: aggregate metrics over a suite (IQM, stratified bootstrap CIs, probability of improvement; rliable).
//! - [`proportions`]: intervals of rates over rides (Wilson; Newcombe's paired difference for two controllers on the same rides).

pub mod batch;
pub mod bike;
pub mod check;
pub mod command;
pub mod control;
pub mod course;
pub mod drivetrain;
pub mod dynamics;
pub mod env;
pub mod fuzzy;
pub mod integration_error;
mod json;
pub mod policy;
pub mod power_curve;
pub mod proportions;
pub mod reproduce;
pub mod rider;
pub mod rollout;
pub mod scenario;
pub mod sim;
pub mod stats;
pub mod trig;
pub mod wind;

/// Standard gravity, m/s².
pub const GRAVITY_MPS2: f64 = 9.80665;
