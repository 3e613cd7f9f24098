//! The one error type of `policy/`.

/// The one error type of `policy/`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PolicyError {
    /// libtorch reported an error.
    #[error("libtorch: {0}")]
    Torch(#[from] tch::TchError),
    /// The demonstrations could not be read or do not fit the policy.
    #[error("data: {0}")]
    Data(String),
    /// A checkpoint could not be written or read, or does not fit.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    /// The sentence encoder's files could not be read or do not fit.
    #[error("text model: {0}")]
    TextModel(String),
    /// The settings cannot train.
    #[error("{0}")]
    Config(String),
    /// Scoring an epoch's checkpoint by rollouts failed.
    #[error("choosing the checkpoint: scoring epoch {epoch}")]
    Selection {
        /// The epoch (1-based).
        epoch: usize,
        /// What failed.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}
