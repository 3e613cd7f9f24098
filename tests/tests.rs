//! The integration tests: one binary (libtorch links once), one module per room.

mod util;

mod policy;
mod scenes;
mod sense;
mod sim;
