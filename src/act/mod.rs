//! The body's motion: the arm's kinematic model (FK from the URDF, Jacobians) and inverse
//! kinematics. Kinematics are functions of `q`, never a chain mutated in place.
//!
//! Must not talk to the LLM. Limitations: IK is damped least squares with joint-limit clamping.

pub mod collision;
mod error;
pub mod ik;
pub mod kinematics;
pub mod motion;
pub mod primitives;
pub mod rrt;
pub mod trajectory;

pub use error::ActError;
pub use ik::{IkParams, solve_ik};
pub use kinematics::ArmModel;
