//! The body: the nine primitives executed from sensed points (`primitives`), free space for
//! the held object on an occupied support (`free_space`), a plan checked against the arm before
//! anything moves (`preflight`), the arm's kinematic model (FK from the URDF, Jacobians),
//! inverse kinematics (damped least squares, a box-constrained QP once a joint limit binds), the
//! collision model of the arm against the sensed boxes (`collision`), RRT-Connect transits
//! (`rrt`), time parameterisation (`trajectory`) and the motions that step the world with an
//! observer (`motion`).
//! Kinematics are functions of `q`, never a chain mutated in place. Must not talk to the LLM.

pub mod collision;
mod error;
pub mod free_space;
pub mod ik;
pub mod kinematics;
pub mod motion;
mod preflight;
pub mod primitives;
pub mod rrt;
pub mod trajectory;

pub use error::ActError;
pub use ik::{IkParams, solve_ik};
pub use kinematics::ArmModel;
pub use preflight::preflight;
