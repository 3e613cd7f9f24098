//! Exit codes of `bbsea`.

/// Everything worked.
pub const SUCCESS: u8 = 0;
/// A command failed: bad input, a failed stage; the message says which.
pub const FAILURE: u8 = 1;
/// The command line itself was wrong (clap's code).
pub const USAGE: u8 = 2;
